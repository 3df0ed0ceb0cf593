"""FK oracle: the jitted JAX kernel against the float64 NumPy reference, over batch shapes."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from meojax import rotations as r
from meojax.kinematics import forward_kinematics
from meojax.kinematics.reference import forward_kinematics_np, quat_to_matrix_np
from meojax.skeleton import JOINTS, MIRROR, PARENTS, SMPL22

fk = jax.jit(forward_kinematics, static_argnums=0)


@pytest.mark.parametrize("batch", [(), (7,), (3, 5)])
def test_fk_matches_float64_reference(batch):
    rng = np.random.default_rng(len(batch))
    q = rng.normal(size=batch + (22, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    root = rng.normal(size=batch + (3,))
    R, P = fk(SMPL22, jnp.asarray(q, jnp.float32), jnp.asarray(root, jnp.float32))
    R_ref, P_ref = forward_kinematics_np(SMPL22, quat_to_matrix_np(q), root)
    np.testing.assert_allclose(np.asarray(P), P_ref, atol=2e-5)
    np.testing.assert_allclose(np.asarray(R), R_ref, atol=2e-5)


@pytest.mark.parametrize("joints", [(7, 10, 8, 11), (21,), (0, 15, 20, 20)])
def test_fk_of_some_joints_is_their_rows_of_the_whole_tree(joints):
    rng = np.random.default_rng(11)
    q = rng.normal(size=(9, 22, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    root = rng.normal(size=(9, 3))
    R, P = jax.jit(forward_kinematics, static_argnums=(0, 3))(SMPL22, jnp.asarray(q, jnp.float32), jnp.asarray(root, jnp.float32), joints)
    R_ref, P_ref = forward_kinematics_np(SMPL22, quat_to_matrix_np(q), root)
    assert R.shape == (9, len(joints), 3, 3) and P.shape == (9, len(joints), 3)
    np.testing.assert_allclose(np.asarray(P), P_ref[:, list(joints)], atol=2e-5)
    np.testing.assert_allclose(np.asarray(R), R_ref[:, list(joints)], atol=2e-5)


def test_fk_is_vmap_consistent():
    rng = np.random.default_rng(3)
    q = r.quat_normalize(jnp.asarray(rng.normal(size=(4, 22, 4)), jnp.float32))
    root = jnp.asarray(rng.normal(size=(4, 3)), jnp.float32)
    _, P_batched = fk(SMPL22, q, root)
    _, P_vmapped = jax.vmap(lambda a, b: forward_kinematics(SMPL22, a, b))(q, root)
    np.testing.assert_allclose(np.asarray(P_batched), np.asarray(P_vmapped), atol=1e-6)


def test_rest_pose_is_smpl_t_pose():
    _, P = fk(SMPL22, r.quat_identity((22,)), jnp.zeros(3))
    P = np.asarray(P)
    i = JOINTS.index
    assert P[i("head"), 1] > P[i("neck"), 1] > P[i("pelvis"), 1] > P[i("left_knee"), 1] > P[i("left_ankle"), 1]
    assert P[i("left_wrist"), 0] > 0.5 and P[i("right_wrist"), 0] < -0.5  # arms out, left on +x
    assert abs(P[i("left_wrist"), 1] - P[i("left_shoulder"), 1]) < 0.05  # a T, not an A
    assert P[i("left_foot"), 2] > P[i("left_ankle"), 2]  # toes point forward, +z
    np.testing.assert_allclose(P[list(MIRROR)] * [-1, 1, 1], P, atol=1e-6)  # left-right symmetric


def test_tree_is_topologically_sorted():
    assert all(p < j for j, p in enumerate(PARENTS) if j > 0) and PARENTS[0] == -1
    assert all(MIRROR[MIRROR[j]] == j for j in range(22))

"""Motion operations: slicing, resampling, mirroring, concatenation, canonicalising."""

import jax
import jax.numpy as jnp
import numpy as np

import meojax as mj
from meojax import rotations as r
from meojax.motion import Motion, canonicalize, concatenate, facing_angle, mirror, motion_from_arrays, resample
from meojax.skeleton import FOOT_CONTACT_HEIGHT, JOINTS, MIRROR


def random_motion(T=40, seed=0, fps=30.0) -> Motion:
    rng = np.random.default_rng(seed)
    aa = np.cumsum(rng.normal(scale=0.05, size=(T, 22, 3)), axis=0)
    root = np.cumsum(rng.normal(scale=0.01, size=(T, 3)), axis=0) + [0, 0.9, 0]
    return motion_from_arrays(root, r.axis_angle_to_quat(jnp.asarray(aa, jnp.float32)), fps)


def test_motion_is_a_pytree_with_static_fps():
    m = random_motion()
    leaves, treedef = jax.tree_util.tree_flatten(m)
    assert len(leaves) == 2
    m2 = jax.tree_util.tree_unflatten(treedef, leaves)
    assert m2.fps == m.fps and jax.jit(lambda m: m)(m).fps == m.fps


def test_slicing():
    m = random_motion()
    assert m[5:15].num_frames == 10 and m[3].num_frames == 1 and m[::2].num_frames == 20
    assert m[::2].fps == m.fps / 2 and m[5:15].fps == m.fps


def test_resample_keeps_endpoints_and_duration():
    m = random_motion(T=31)
    up = resample(m, 60.0)
    assert up.num_frames == 61 and up.fps == 60.0
    np.testing.assert_allclose(mj.joint_positions(up)[::2], mj.joint_positions(m), atol=1e-5)
    back = resample(up, 30.0)
    np.testing.assert_allclose(mj.joint_positions(back), mj.joint_positions(m), atol=1e-5)


def test_mirror_reflects_positions_and_is_an_involution():
    m = random_motion()
    P, Pm = mj.joint_positions(m), mj.joint_positions(mirror(m))
    np.testing.assert_allclose(Pm, P[:, list(MIRROR)] * [-1, 1, 1], atol=1e-5)
    np.testing.assert_allclose(mj.joint_positions(mirror(mirror(m))), P, atol=1e-5)


def test_concatenate():
    a, b = random_motion(T=10), random_motion(T=7, seed=1)
    c = concatenate([a, b])
    assert c.num_frames == 17
    np.testing.assert_allclose(mj.joint_positions(c)[10:], mj.joint_positions(b), atol=1e-6)


def test_canonicalize_floor_and_facing():
    m = random_motion()
    turned = m.replace(rotations=m.rotations.at[:, 0].set(r.quat_multiply(r.axis_angle_to_quat(jnp.array([0, 1.2, 0])), m.rotations[:, 0])))
    c = canonicalize(turned)
    P = mj.joint_positions(c)
    feet = [JOINTS.index(n) for n in ("left_ankle", "right_ankle", "left_foot", "right_foot")]
    assert abs(P[:, feet, 1].min() - FOOT_CONTACT_HEIGHT) < 1e-5
    assert abs(float(facing_angle(c)[0])) < 1e-4
    np.testing.assert_allclose(P[0, 0, [0, 2]], 0.0, atol=1e-5)
    # a rigid motion: shape unchanged
    P0 = mj.joint_positions(turned)
    np.testing.assert_allclose(np.linalg.norm(P - P[:, :1], axis=-1), np.linalg.norm(P0 - P0[:, :1], axis=-1), atol=1e-5)

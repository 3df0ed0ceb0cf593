"""Inverse kinematics: laws (reach, swivel plane, untouched joints, orientation), edge cases
(unreachable, folded, straight), finiteness of values and gradients, vmap = loop.

Positions are checked with the float64 NumPy FK (the oracle), not the kernel under test.
"""

from __future__ import annotations

import functools
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from meojax import rotations as rot
from meojax.kinematics import (
    LEFT_ARM,
    LEFT_LEG,
    RIGHT_ARM,
    RIGHT_LEG,
    IKTargets,
    ik_targets,
    merge_targets,
    pin_targets,
    plant_legs,
    reach_with_end,
    solve_ik,
    two_bone_ik,
    two_bone_ik_limbs,
)
from meojax.kinematics.iterative import _linearize
from meojax.kinematics.two_bone import HYPEREXTENDED_DEG
from meojax.kinematics.reference import forward_kinematics_np, quat_to_matrix_np
from meojax.skeleton import JOINT_INDEX, SMPL22

CMU = "/work/shared/data/fixtures/cmu_01_01.bvh"
CHAINS = {"left_leg": LEFT_LEG, "right_leg": RIGHT_LEG, "left_arm": LEFT_ARM, "right_arm": RIGHT_ARM}
N = 64  # two-bone batch (one compile per chain)
F = 16  # iterative batch
HEAD, LW, RW = JOINT_INDEX["head"], JOINT_INDEX["left_wrist"], JOINT_INDEX["right_wrist"]
FEET = (JOINT_INDEX["left_foot"], JOINT_INDEX["right_foot"])
UPPER = np.zeros(22, bool)
UPPER[[JOINT_INDEX[n] for n in ("spine1", "spine2", "spine3", "neck", "head", "left_collar", "right_collar",
                                "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
                                "left_wrist", "right_wrist")]] = True


# --------------------------------------------------------------------------- compiled once per module


@functools.partial(jax.jit, static_argnames=("chain", "keep_end_orientation"))
def _two_bone(quats, root, target, chain, keep_end_orientation=True):
    return two_bone_ik(SMPL22, quats, root, chain, target, keep_end_orientation=keep_end_orientation)


@functools.partial(jax.jit, static_argnames=("chain", "keep_end_orientation"))
def _two_bone_batch(quats, root, target, chain, keep_end_orientation=True):
    one = functools.partial(two_bone_ik, SMPL22, chain=chain, keep_end_orientation=keep_end_orientation)
    return jax.vmap(lambda q, r, t: one(q, r, target=t))(quats, root, target)


def _solve_impl(quats, root, targets, free):
    return solve_ik(SMPL22, quats, root, targets, free_joints=free, move_root=True)


_solve = jax.jit(_solve_impl)
_solve_batch = jax.jit(jax.vmap(_solve_impl, in_axes=(0, 0, 0, None)))
_pins_batch = jax.jit(jax.vmap(lambda q, r: pin_targets(SMPL22, q, r, FEET, weight=4.0)))
ALL_FREE = jnp.ones(22, bool)


# --------------------------------------------------------------------------- helpers (NumPy oracle)


def fk(quats, root):
    """(R_world, positions) in float64."""
    return forward_kinematics_np(SMPL22, quat_to_matrix_np(quats), np.asarray(root, np.float64))


def _bone_lengths(chain):
    a, b, c = chain
    o = SMPL22.offsets_array
    return np.linalg.norm(o[b]), np.linalg.norm(o[c])


def random_poses(rng, n, scale=0.3):
    """Rest pose (identity, root (0, 0.9, 0)) plus random local perturbations."""
    aa = rng.normal(0.0, scale, (n, 22, 3))
    quats = rot.axis_angle_to_quat(jnp.asarray(aa, jnp.float32))
    root = jnp.asarray(np.array([0.0, 0.9, 0.0]) + rng.normal(0.0, 0.05, (n, 3)), jnp.float32)
    return quats, root


def cmu_poses(n):
    if not os.path.exists(CMU):
        pytest.skip(f"{CMU} not present")
    import meojax as mj

    m = mj.load(CMU)
    frames = np.linspace(0, m.num_frames - 1, n).astype(int)
    return m.rotations[frames], m.root[frames]


def bend_normal(P, chain):
    a, b, c = chain
    n = np.cross(P[..., b, :] - P[..., a, :], P[..., c, :] - P[..., b, :])
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def reachable_targets(rng, P, chain, margin=0.005):
    l1, l2 = _bone_lengths(chain)
    d = rng.normal(size=(P.shape[0], 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    dist = rng.uniform(abs(l1 - l2) + margin, l1 + l2 - margin, (P.shape[0], 1))
    return P[:, chain[0]] + d * dist


def same_rotation(q1, q2, atol):
    """Quaternions equal up to sign."""
    q1, q2 = np.asarray(q1), np.asarray(q2)
    return np.all(np.abs(np.abs(np.sum(q1 * q2, -1)) - 1.0) < atol)


# --------------------------------------------------------------------------- two-bone IK


def test_chain_constants():
    names = SMPL22.names
    assert [names[j] for j in LEFT_LEG] == ["left_hip", "left_knee", "left_ankle"]
    assert [names[j] for j in RIGHT_LEG] == ["right_hip", "right_knee", "right_ankle"]
    assert [names[j] for j in LEFT_ARM] == ["left_shoulder", "left_elbow", "left_wrist"]
    assert [names[j] for j in RIGHT_ARM] == ["right_shoulder", "right_elbow", "right_wrist"]
    with pytest.raises(ValueError):
        two_bone_ik(SMPL22, rot.quat_identity((22,)), jnp.zeros(3), (0, 4, 7), jnp.zeros(3))


@pytest.mark.parametrize("name", list(CHAINS))
def test_two_bone_reaches_reachable_targets(name):
    chain = CHAINS[name]
    rng = np.random.default_rng(hash(name) % 2**32)
    quats, root = random_poses(rng, N)
    _, P = fk(quats, root)
    target = reachable_targets(rng, P, chain)
    out = _two_bone_batch(quats, root, jnp.asarray(target, jnp.float32), chain=chain)
    _, P_out = fk(out, root)
    err = np.linalg.norm(P_out[:, chain[2]] - target, axis=-1)
    assert err.max() < 1e-4, err.max()
    # bones stay rigid and the upper joint does not move
    np.testing.assert_allclose(P_out[:, chain[0]], P[:, chain[0]], atol=1e-6)


@pytest.mark.parametrize("name", ["left_leg", "right_arm"])
def test_two_bone_keeps_swivel_plane(name):
    chain = CHAINS[name]
    a, b, c = chain
    rng = np.random.default_rng(1)
    quats, root = random_poses(rng, N)
    _, P = fk(quats, root)
    n_old = bend_normal(P, chain)
    # targets inside the plane of the three joints: the plane (and its normal) is kept exactly
    u = P[:, b] - P[:, a]
    e1 = u / np.linalg.norm(u, axis=-1, keepdims=True)
    e2 = np.cross(n_old, e1)
    l1, l2 = _bone_lengths(chain)
    phi = rng.uniform(0, 2 * np.pi, (N, 1))
    dist = rng.uniform(abs(l1 - l2) + 0.01, l1 + l2 - 0.01, (N, 1))
    target = P[:, a] + dist * (np.cos(phi) * e1 + np.sin(phi) * e2)
    out = _two_bone_batch(quats, root, jnp.asarray(target, jnp.float32), chain=chain)
    _, P_out = fk(out, root)
    assert np.linalg.norm(P_out[:, c] - target, axis=-1).max() < 1e-4
    assert np.abs(np.sum(bend_normal(P_out, chain) * n_old, -1)).min() > 1 - 1e-4
    assert np.abs(np.sum((P_out[:, b] - P[:, a]) * n_old, -1)).max() < 1e-4  # the knee stays in the plane

    # any target: the new plane contains the new axis and the old normal's projection onto it
    target = reachable_targets(rng, P, chain, margin=0.01)
    out = _two_bone_batch(quats, root, jnp.asarray(target, jnp.float32), chain=chain)
    _, P_out = fk(out, root)
    d = (target - P[:, a]) / np.linalg.norm(target - P[:, a], axis=-1, keepdims=True)
    expected = n_old - np.sum(n_old * d, -1, keepdims=True) * d
    expected /= np.linalg.norm(expected, axis=-1, keepdims=True)
    assert np.abs(np.sum(bend_normal(P_out, chain) * expected, -1)).min() > 1 - 1e-4


def _first(batched, *args, **static):
    """One pose through a batch-compiled function (reuses its compilation)."""
    return batched(*(jnp.broadcast_to(x, (N, *x.shape)) for x in args), **static)[0]


def _straight_limb(chain, quats):
    """Turn the middle joint so that the limb is exactly straight."""
    a, b, c = chain
    o = SMPL22.offsets_array
    return quats.at[b].set(rot.quat_between(jnp.asarray(o[c], jnp.float32), jnp.asarray(o[b], jnp.float32)))


@pytest.mark.parametrize("straight", [False, True])
def test_two_bone_bends_the_anatomical_way(straight):
    """From the rest pose (or a straight limb), a nearer target bends knees forward and elbows
    backward and down; a hyperextended knee also comes back to bending forward."""
    quats, root = rot.quat_identity((22,)), jnp.array([0.0, 0.9, 0.0])
    for chain, side in ((LEFT_LEG, 2), (RIGHT_LEG, 2), (LEFT_ARM, -2), (RIGHT_ARM, -2)):
        q = _straight_limb(chain, quats) if straight else quats
        _, P = fk(q, root)
        a, b, c = chain
        target = P[a] + 0.8 * (P[c] - P[a])
        out = _first(_two_bone_batch, q, root, jnp.asarray(target, jnp.float32), chain=chain)
        _, P_out = fk(out, root)
        assert np.linalg.norm(P_out[c] - target) < 1e-4
        axis = (target - P[a]) / np.linalg.norm(target - P[a])
        off = P_out[b] - P[a]
        off = off - off @ axis * axis  # where the middle joint sits off the line
        assert np.sign(side) * off[abs(side)] > 0.05, (chain, off)
        if chain in (LEFT_ARM, RIGHT_ARM) and not straight:
            assert off[1] < 0  # and down (a straight arm bends about its hinge: straight back)
    # hyperextended left knee (bent 6 degrees the wrong way)
    q = quats.at[LEFT_LEG[1]].set(rot.axis_angle_to_quat(jnp.array([-0.1, 0.0, 0.0])))
    _, P = fk(q, root)
    target = P[1] + 0.8 * (P[7] - P[1])
    _, P_out = fk(_first(_two_bone_batch, q, root, jnp.asarray(target, jnp.float32), chain=LEFT_LEG), root)
    assert P_out[4, 2] - P[1, 2] > 0.05


@pytest.mark.parametrize("degrees", [-30.0, -15.0, -6.0, 0.0, 40.0])
def test_two_bone_to_where_the_end_already_is_changes_nothing(degrees):
    """The identity law, for knees bent either way (retargeted motion has knees bent 10-30 degrees
    against the joint-limit table's hinge, a thigh twisted off it): the end asked to stay where
    it is leaves the limb as it is; a knee bent more than `HYPEREXTENDED_DEG` against the hinge
    keeps its side for a nearer target too."""
    quats, root = rot.quat_identity((22,)), jnp.array([0.0, 0.9, 0.0])
    q = quats.at[LEFT_LEG[1]].set(rot.axis_angle_to_quat(jnp.array([np.radians(degrees), 0.0, 0.0], jnp.float32)))
    _, P = fk(q, root)
    _, P_out = fk(_first(_two_bone_batch, q, root, jnp.asarray(P[7], jnp.float32), chain=LEFT_LEG), root)
    np.testing.assert_allclose(P_out, P, atol=1e-5)
    if degrees < -2 * HYPEREXTENDED_DEG:  # well past it (the rest pose's legs are not straight themselves)
        target = P[1] + 0.9 * (P[7] - P[1])
        _, P_near = fk(_first(_two_bone_batch, q, root, jnp.asarray(target, jnp.float32), chain=LEFT_LEG), root)
        def side(P, end):  # where the knee sits off the hip-ankle line, forward (+z) or back
            axis = (end - P[1]) / np.linalg.norm(end - P[1])
            off = P[4] - P[1]
            return np.sign((off - off @ axis * axis)[2])
        assert side(P_near, target) == side(P, P[7]) == -1  # the knee stays behind the line


def test_two_bone_pole_sets_the_bend_plane():
    rng = np.random.default_rng(14)
    quats, root = random_poses(rng, N)
    _, P = fk(quats, root)
    a, b, c = LEFT_LEG
    target = reachable_targets(rng, P, LEFT_LEG, margin=0.02)
    pole = P[:, b] + rng.normal(0.0, 0.5, (N, 3))
    solve = jax.jit(jax.vmap(lambda q, r, t, p: two_bone_ik(SMPL22, q, r, LEFT_LEG, t, pole=p)))
    out = solve(quats, root, jnp.asarray(target, jnp.float32), jnp.asarray(pole, jnp.float32))
    _, P_out = fk(out, root)
    assert np.linalg.norm(P_out[:, c] - target, axis=-1).max() < 1e-4
    # the knee lies in the plane (hip, target, pole), on the pole's side of the hip-target line
    axis = (target - P[:, a]) / np.linalg.norm(target - P[:, a], axis=-1, keepdims=True)
    side = lambda x: x - np.sum(x * axis, -1, keepdims=True) * axis  # noqa: E731
    knee, toward = side(P_out[:, b] - P[:, a]), side(pole - P[:, a])
    cos = np.sum(knee * toward, -1) / np.linalg.norm(knee, axis=-1) / np.linalg.norm(toward, axis=-1)
    assert cos.min() > 1 - 1e-4


@pytest.mark.parametrize("name", ["left_leg", "right_arm"])
def test_two_bone_unreachable_is_straight_toward_target(name):
    chain = CHAINS[name]
    a, b, c = chain
    rng = np.random.default_rng(2)
    quats, root = random_poses(rng, N)
    _, P = fk(quats, root)
    l1, l2 = _bone_lengths(chain)
    d = rng.normal(size=(N, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    target = P[:, a] + d * rng.uniform(l1 + l2 + 1e-3, 5.0, (N, 1))
    out = _two_bone_batch(quats, root, jnp.asarray(target, jnp.float32), chain=chain)
    assert np.isfinite(out).all()
    _, P_out = fk(out, root)
    np.testing.assert_allclose(P_out[:, c], P[:, a] + (l1 + l2) * d, atol=1e-4)
    # the middle joint lies on the straight line
    np.testing.assert_allclose(P_out[:, b], P[:, a] + l1 * d, atol=1e-4)


@pytest.mark.parametrize("name", ["left_leg", "right_arm"])
def test_two_bone_target_too_near_is_folded_and_finite(name):
    chain = CHAINS[name]
    a, b, c = chain
    rng = np.random.default_rng(3)
    quats, root = random_poses(rng, N)
    _, P = fk(quats, root)
    l1, l2 = _bone_lengths(chain)
    # at the upper joint exactly, a hair away, and inside the unreachable inner ball
    near = np.concatenate([
        np.zeros((N // 4, 3)), rng.normal(0, 1e-7, (N // 4, 3)), rng.normal(0, abs(l1 - l2) / 4, (N // 2, 3)),
    ])
    target = P[:, a] + near
    out = _two_bone_batch(quats, root, jnp.asarray(target, jnp.float32), chain=chain)
    assert np.isfinite(out).all()
    _, P_out = fk(out, root)
    np.testing.assert_allclose(np.linalg.norm(P_out[:, c] - P[:, a], axis=-1), abs(l1 - l2), atol=1e-4)


@pytest.mark.parametrize("keep", [True, False])
def test_two_bone_changes_only_the_chain_and_keeps_end_orientation(keep):
    chain = LEFT_ARM
    a, b, c = chain
    rng = np.random.default_rng(4)
    quats, root = random_poses(rng, N)
    R, P = fk(quats, root)
    target = reachable_targets(rng, P, chain)
    out = _two_bone_batch(quats, root, jnp.asarray(target, jnp.float32), chain=chain, keep_end_orientation=keep)
    changed = [a, b, c] if keep else [a, b]
    others = [j for j in range(22) if j not in changed]
    np.testing.assert_array_equal(np.asarray(out)[:, others], np.asarray(quats)[:, others])
    R_out, _ = fk(out, root)
    if keep:
        np.testing.assert_allclose(R_out[:, c], R[:, c], atol=1e-5)
    else:
        # the hand turns with the forearm
        np.testing.assert_allclose(R_out[:, c], R_out[:, b] @ quat_to_matrix_np(quats[:, c]), atol=1e-5)
    # every joint outside the arm below the shoulder stays where it was
    _, P_out = fk(out, root)
    outside = [j for j in range(22) if j not in (b, c)]
    np.testing.assert_allclose(P_out[:, outside], P[:, outside], atol=1e-6)


def test_two_bone_gradients_are_finite():
    rng = np.random.default_rng(5)
    quats, root = random_poses(rng, N)
    quats = quats.at[: N // 4].set(jax.vmap(lambda q: _straight_limb(LEFT_LEG, q))(quats[: N // 4]))
    _, P = fk(quats, root)
    a, c = LEFT_LEG[0], LEFT_LEG[2]
    target = np.concatenate([
        P[: N // 4, c] + rng.normal(0, 0.05, (N // 4, 3)),  # straight limb
        P[N // 4 : N // 2, a] + rng.normal(0, 3.0, (N // 4, 3)),  # far
        P[N // 2 : 3 * N // 4, a],  # at the hip
        P[3 * N // 4 :, c],  # where it already is
    ])

    def loss(q, r, t):
        out = two_bone_ik(SMPL22, q, r, LEFT_LEG, t)
        return jnp.sum(out * jnp.arange(1.0, 5.0))

    grads = jax.jit(jax.vmap(jax.grad(loss, argnums=(0, 1, 2))))(quats, root, jnp.asarray(target, jnp.float32))
    for g in grads:
        assert np.isfinite(np.asarray(g)).all()


def test_two_bone_vmap_equals_loop():
    rng = np.random.default_rng(6)
    quats, root = random_poses(rng, N)
    _, P = fk(quats, root)
    target = jnp.asarray(P[:, RIGHT_LEG[2]] + rng.normal(0, 0.1, (N, 3)), jnp.float32)
    batched = _two_bone_batch(quats, root, target, chain=RIGHT_LEG)
    looped = np.stack([_two_bone(quats[i], root[i], target[i], chain=RIGHT_LEG) for i in range(16)])
    np.testing.assert_allclose(np.asarray(batched)[:16], looped, atol=1e-5)


@pytest.mark.parametrize("pair", [(LEFT_LEG, RIGHT_LEG), (LEFT_ARM, RIGHT_ARM)], ids=["legs", "arms"])
@pytest.mark.parametrize("ends", [False, True], ids=["two_bone_ik", "reach_with_end"])
def test_limbs_solved_at_once_are_the_limbs_solved_one_after_the_other(pair, ends):
    rng = np.random.default_rng(13)
    quats, root = random_poses(rng, N)
    _, P = fk(quats, root)
    targets = jnp.asarray(np.stack([P[:, c[2]] for c in pair], 1) + rng.normal(0, 0.1, (N, 2, 3)), jnp.float32)
    turns = jnp.asarray(quat_to_matrix_np(np.asarray(random_poses(rng, N)[0])[:, :2]), jnp.float32)

    def one_by_one(q, r, t, e):
        for k, chain in enumerate(pair):
            q = reach_with_end(SMPL22, q, r, chain, t[k], e[k]) if ends else two_bone_ik(SMPL22, q, r, chain, t[k])
        return q

    at_once = jax.jit(jax.vmap(lambda q, r, t, e: two_bone_ik_limbs(SMPL22, q, r, pair, t, e if ends else None)))
    np.testing.assert_allclose(np.asarray(at_once(quats, root, targets, turns)),
                               np.asarray(jax.jit(jax.vmap(one_by_one))(quats, root, targets, turns)), atol=1e-5)


def test_planting_legs_of_weight_zero_leaves_the_pose_bit_for_bit():
    rng = np.random.default_rng(14)
    quats, root = random_poses(rng, 8)
    _, P = fk(quats, root)
    goals = jnp.asarray(P[:, [LEFT_LEG[2], RIGHT_LEG[2]]] + 0.05, jnp.float32)
    ends = jnp.broadcast_to(jnp.eye(3), (8, 2, 3, 3))
    for weight, moved in (((0.0, 0.0), ()), ((0.0, 0.5), RIGHT_LEG), ((1.0, 0.0), LEFT_LEG)):
        out = np.asarray(jax.jit(jax.vmap(lambda q, r, g, e: plant_legs(SMPL22, q, r, g, e, jnp.asarray(weight))))(
            quats, root, goals, ends))
        kept = np.setdiff1d(np.arange(22), moved)
        assert (out[:, kept] == np.asarray(quats)[:, kept]).all()
        assert not np.allclose(out[:, list(moved)], np.asarray(quats)[:, list(moved)]) or not moved


def test_two_bone_on_real_frames():
    quats, root = cmu_poses(N)
    rng = np.random.default_rng(7)
    _, P = fk(quats, root)
    for chain in (LEFT_LEG, RIGHT_ARM):
        n_old = bend_normal(P, chain)
        # step the end joint a few centimetres within the bend plane (a foot or hand edit)
        a, b, c = chain
        e = P[:, c] - P[:, a]
        e /= np.linalg.norm(e, axis=-1, keepdims=True)
        shift = rng.normal(0, 0.05, (N, 3))
        shift -= np.sum(shift * n_old, -1, keepdims=True) * n_old
        target = P[:, c] + shift
        l1, l2 = _bone_lengths(chain)
        dist = np.linalg.norm(target - P[:, a], axis=-1)
        bent = np.linalg.norm(np.cross(P[:, b] - P[:, a], P[:, c] - P[:, b]), axis=-1) / (l1 * l2) > 0.02
        ok = (dist < l1 + l2 - 1e-3) & bent
        assert ok.sum() > N // 2
        out = _two_bone_batch(quats, root, jnp.asarray(target, jnp.float32), chain=chain)
        R_out, P_out = fk(out, root)
        assert np.linalg.norm(P_out[ok, c] - target[ok], axis=-1).max() < 1e-4
        assert np.abs(np.sum(bend_normal(P_out, chain)[ok] * n_old[ok], -1)).min() > 1 - 1e-3
        np.testing.assert_allclose(R_out[:, c], fk(quats, root)[0][:, c], atol=1e-5)


# --------------------------------------------------------------------------- iterative IK


def _reachable_upper_body_goals(rng, quats, root, scale=0.3):
    """Head and wrist targets taken from the same pose with the upper body turned: reachable by
    construction, and the feet (below the pelvis) are unaffected."""
    aa = rng.normal(0.0, scale, (quats.shape[0], 22, 3)) * UPPER[:, None]
    goal_pose = rot.quat_multiply(quats, rot.axis_angle_to_quat(jnp.asarray(aa, jnp.float32)))
    _, P_goal = fk(goal_pose, root)
    return P_goal[:, [HEAD, LW, RW]]


def _targets_with_pins(quats, root, goals):
    hands = IKTargets(jnp.broadcast_to(jnp.array([HEAD, LW, RW], jnp.int32), (quats.shape[0], 3)),
                      jnp.asarray(goals, jnp.float32), jnp.ones((quats.shape[0], 3), jnp.float32))
    return jax.vmap(merge_targets)(hands, _pins_batch(quats, root))


@pytest.mark.parametrize("source", ["random", "cmu"])
def test_solve_ik_reaches_targets_with_feet_pinned(source):
    rng = np.random.default_rng(8)
    quats, root = random_poses(rng, F, scale=0.15) if source == "random" else cmu_poses(F)
    _, P = fk(quats, root)
    goals = _reachable_upper_body_goals(rng, quats, root)
    targets = _targets_with_pins(quats, root, goals)
    q_out, r_out = _solve_batch(quats, root, targets, ALL_FREE)
    assert np.isfinite(q_out).all() and np.isfinite(r_out).all()
    _, P_out = fk(q_out, r_out)
    err = np.linalg.norm(P_out[:, [HEAD, LW, RW]] - goals, axis=-1)
    feet = np.linalg.norm(P_out[:, list(FEET)] - P[:, list(FEET)], axis=-1)
    assert err.max() < 0.01, err.max()
    assert feet.max() < 0.01, feet.max()


def test_solve_ik_vmap_equals_loop():
    rng = np.random.default_rng(9)
    quats, root = random_poses(rng, F, scale=0.15)
    targets = _targets_with_pins(quats, root, _reachable_upper_body_goals(rng, quats, root))
    q_b, r_b = _solve_batch(quats, root, targets, ALL_FREE)
    for i in range(F):
        q_i, r_i = _solve(quats[i], root[i], jax.tree.map(lambda x: x[i], targets), ALL_FREE)
        _, P_b = fk(q_b[i], r_b[i])
        _, P_i = fk(q_i, r_i)
        np.testing.assert_allclose(P_b, P_i, atol=1e-4)


def test_solve_ik_keeps_fixed_joints_and_root():
    rng = np.random.default_rng(10)
    quats, root = random_poses(rng, 1)
    quats, root = quats[0], root[0]
    _, P = fk(quats, root)
    free = jnp.zeros(22, bool).at[jnp.array(LEFT_ARM)].set(True)
    target = P[LW] + np.array([0.0, 0.05, 0.05])
    q_out, r_out = jax.jit(lambda q, r, t, f: solve_ik(SMPL22, q, r, t, free_joints=f))(
        quats, root, ik_targets({LW: jnp.asarray(target, jnp.float32)}), free)
    np.testing.assert_array_equal(np.asarray(r_out), np.asarray(root))
    fixed = np.flatnonzero(~np.asarray(free))
    np.testing.assert_array_equal(np.asarray(q_out)[fixed], np.asarray(quats)[fixed])
    assert np.linalg.norm(fk(q_out, r_out)[1][LW] - target) < 1e-3


def test_solve_ik_unreachable_target_is_nearest_and_finite():
    rng = np.random.default_rng(11)
    quats, root = random_poses(rng, 1, scale=0.1)
    quats, root = quats[0], root[0]
    _, P = fk(quats, root)
    far = P[JOINT_INDEX["left_shoulder"]] + np.array([3.0, 0.5, 0.0])
    goals = np.stack([P[HEAD], far, P[RW]])
    targets = _targets_with_pins(quats[None], root[None], goals[None])
    targets = jax.tree.map(lambda x: x[0], targets)
    q_out, r_out = _solve(quats, root, targets, ALL_FREE)
    assert np.isfinite(q_out).all() and np.isfinite(r_out).all()
    _, P_out = fk(q_out, r_out)
    sh, el, wr = (P_out[j] for j in LEFT_ARM)
    to_far = (far - sh) / np.linalg.norm(far - sh)
    # the arm is nearly straight and points at the target
    assert (wr - sh) @ to_far / np.linalg.norm(wr - sh) > 0.99
    assert np.linalg.norm(wr - sh) > 0.99 * sum(_bone_lengths(LEFT_ARM))
    assert np.linalg.norm(P_out[LW] - far) < np.linalg.norm(P[LW] - far) - 0.1


def test_solve_ik_derivative_is_finite():
    # forward mode: reverse mode works too, but transposing the loop compiles for ~10 s here
    rng = np.random.default_rng(12)
    quats, root = random_poses(rng, 1, scale=0.15)
    quats, root = quats[0], root[0]
    _, P = fk(quats, root)

    def loss(goal):
        q, r = solve_ik(SMPL22, quats, root, {LW: goal, RW: jnp.asarray(P[RW] + 5.0, jnp.float32)}, iterations=8)
        return jnp.sum(q) + jnp.sum(r)

    derivative = jax.jit(jax.jacfwd(loss))
    for goal in (P[LW] + 0.05, P[LW] + 5.0, P[LW]):
        g = derivative(jnp.asarray(goal, jnp.float32))
        assert np.isfinite(np.asarray(g)).all()


def test_analytic_jacobian_equals_jacfwd():
    rng = np.random.default_rng(13)
    quats, root = random_poses(rng, 1)
    quats, root = quats[0], root[0]
    joints = jnp.array([HEAD, LW, RW, FEET[0], JOINT_INDEX["pelvis"]])
    goal = jnp.zeros((5, 3))
    sqrt_w = jnp.asarray([1.0, 2.0, 0.5, 1.0, 1.0])
    free, prior = jnp.ones(69), jnp.full(69, 1e-4)
    x = jnp.asarray(rng.normal(0, 0.5, 69), jnp.float32).at[:3].set(1e-5)  # one tiny angle too

    def lin(x):
        return _linearize(SMPL22, quats, root, x, joints, goal, sqrt_w, free, prior)

    _, jac, _ = jax.jit(lin)(x)
    expected = jax.jit(jax.jacfwd(lambda x: lin(x)[0]))(x)
    np.testing.assert_allclose(jac, expected, atol=2e-5)


def test_target_forms():
    a = ik_targets({LW: jnp.ones(3), RW: jnp.zeros(3)}, weights=2.0)
    b = ik_targets((np.array([LW, RW]), np.stack([np.ones(3), np.zeros(3)]), np.array([2.0, 2.0])))
    for x, y in zip(a, b):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    assert ik_targets(a) is not None and a.weights.shape == (2,)
    m = merge_targets(a, {HEAD: jnp.zeros(3)})
    assert m.joints.tolist() == [LW, RW, HEAD] and m.weights.tolist() == [2.0, 2.0, 1.0]
    pins = _pins_batch(rot.quat_identity((1, 22)), jnp.array([[0.0, 0.9, 0.0]]))
    _, P = fk(rot.quat_identity((22,)), np.array([0.0, 0.9, 0.0]))
    np.testing.assert_allclose(pins.positions[0], P[list(FEET)], atol=1e-6)
    assert pins.weights.tolist() == [[4.0, 4.0]]

"""Analytic two-bone IK (hip-knee-ankle, shoulder-elbow-wrist) for one pose.

The solve is two rigid moves, so that bone lengths and the limb's twist are kept:

1. the middle joint (knee, elbow) turns about the normal of its bend plane until the distance
   from the upper joint to the end equals the (clamped) distance to the target (law of cosines),
   so its local rotation changes only about that normal (the hinge, for a hinged knee);
2. the whole limb turns about the upper joint (hip, shoulder) by the rotation that points the
   upper-to-end axis at the target and keeps the bend plane as close to the original as possible
   (the old plane's normal projected onto the plane perpendicular to the new axis).

A target inside the plane of the three joints therefore keeps that plane exactly. Distances out of
reach are clamped: too far gives the limb fully extended toward the target, too near gives it
folded as far as the bone lengths allow. Every division, square root and arc-cosine is guarded,
so the result and its gradient are finite for any target, including the root joint itself.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import rotations as rot
from ..skeleton import JOINT_INDEX, JOINT_LIMITS, Skeleton
from .fk import path_joints


def _chain(*names: str) -> tuple[int, int, int]:
    return tuple(JOINT_INDEX[n] for n in names)  # type: ignore[return-value]


LEFT_LEG = _chain("left_hip", "left_knee", "left_ankle")
"""(hip, knee, ankle) on SMPL-22."""
RIGHT_LEG = _chain("right_hip", "right_knee", "right_ankle")
LEFT_ARM = _chain("left_shoulder", "left_elbow", "left_wrist")
"""(shoulder, elbow, wrist) on SMPL-22."""
RIGHT_ARM = _chain("right_shoulder", "right_elbow", "right_wrist")

_TINY = 1e-12
_STRAIGHT = 1e-3
"""Below this sin(bend angle) the limb counts as straight and its bend plane comes from the hinge."""
HYPEREXTENDED_DEG = 10.0
"""A limb bent against its flexion axis by less than this is hyperextended (`two_bone_ik`)."""
_HYPEREXTENDED = float(np.sin(np.radians(HYPEREXTENDED_DEG)))


def _norm(v):
    """Norm with a finite (zero) gradient at the zero vector."""
    sq = jnp.sum(v * v, axis=-1)
    return jnp.where(sq > _TINY, jnp.sqrt(jnp.where(sq > _TINY, sq, 1.0)), 0.0)


def _unit(v, fallback, min_norm=1e-6):
    """v / |v|, or `fallback` (already unit) when |v| < min_norm."""
    n = _norm(v)
    ok = n > min_norm
    return jnp.where(ok, v / jnp.where(ok, n, 1.0), fallback)


def _reject(v, axis):
    """The part of v perpendicular to the unit vector `axis`."""
    return v - rot.vdot(v, axis) * axis


def _any_perpendicular(x):
    """A unit vector perpendicular to the unit vector x."""
    helper = jnp.where(jnp.abs(x[0]) < 0.9, jnp.array([1.0, 0.0, 0.0], x.dtype), jnp.array([0.0, 1.0, 0.0], x.dtype))
    return _unit(jnp.cross(x, helper), jnp.array([0.0, 0.0, 1.0], x.dtype))


def _frame(x, y):
    """Right-handed orthonormal frame (3, 3) with columns [x, y', x cross y'], y' = y made
    perpendicular to the unit vector x (any perpendicular if y is parallel to x)."""
    y = _unit(_reject(y, x), _any_perpendicular(x))
    return jnp.stack([x, y, jnp.cross(x, y)], axis=-1)


def _safe_sqrt(x):
    ok = x > _TINY
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, x, 1.0)), 0.0)


def hinge_axis(skeleton: Skeleton, joint: int) -> np.ndarray:
    """The middle joint's flexion axis in its parent's frame: the direction a straight limb bends.

    From the skeleton's joint-limit table (knees bend backward, elbows forward in the T-pose);
    a joint with no entry bends about its parent's local x.
    """
    limit = JOINT_LIMITS.get((skeleton.names[joint], "flex"))
    return np.asarray(limit.axis if limit is not None else (1.0, 0.0, 0.0), np.float64)


class _Limb(NamedTuple):
    """A chain's static data as arrays (`_limb`), so that limbs whose paths from the root have one
    length (both legs, both arms) are solved by one vmapped `_solve`."""

    path: np.ndarray
    """(L,) the joints from the root down to the chain's end (its last three are the chain)."""
    offsets: np.ndarray
    """(L, 3) their offsets from their parents (the root's unused)."""
    hinge: np.ndarray
    """(3,) the middle joint's flexion axis in the upper joint's frame (`hinge_axis`)."""
    lengths: np.ndarray
    """(3,) l1 * l2, l1 ** 2 and 2 * l1 of the two bones (l1 the upper), each rounded once from
    float64 as a Python constant would be."""


def _limb(skeleton: Skeleton, chain) -> _Limb:
    a, b, c = _check_chain(skeleton, chain)
    path = np.array(path_joints(skeleton, [c]))  # parents first: the root down to the chain's end
    offsets = skeleton.offsets_array.astype(np.float64)
    l1, l2 = float(np.linalg.norm(offsets[b])), float(np.linalg.norm(offsets[c]))
    return _Limb(path, offsets[path].astype(np.float32), hinge_axis(skeleton, b).astype(np.float32),
                 np.array([l1 * l2, l1**2, 2.0 * l1], np.float32))


def _check_chain(skeleton: Skeleton, chain) -> tuple[int, int, int]:
    a, b, c = (int(j) for j in chain)
    if skeleton.parents[b] != a or skeleton.parents[c] != b:
        names = [skeleton.names[j] for j in (a, b, c)]
        raise ValueError(f"two-bone chain {names} is not parent -> child -> grandchild in the skeleton")
    return a, b, c


def two_bone_ik(
    skeleton: Skeleton,
    quats: jax.Array,
    root: jax.Array,
    chain: tuple[int, int, int],
    target: jax.Array,
    *,
    keep_end_orientation: bool = True,
    pole: jax.Array | None = None,
) -> jax.Array:
    """Move the end of a three-joint chain to `target` by re-solving its first two joints.

    Args:
      skeleton: static skeleton.
      quats: Float[Array, "joints 4"] local rotations (w, x, y, z).
      root: Float[Array, "3"] root position.
      chain: static (upper, middle, end) joint indices, e.g. `LEFT_ARM` = (shoulder, elbow, wrist);
        each joint is the parent of the next.
      target: Float[Array, "3"] world position for the end joint.
      keep_end_orientation: static; re-solve the end joint's local rotation so that its world
        rotation (a hand's or foot's orientation) stays what it was. If False the end joint's
        local rotation is untouched and it turns with the limb.
      pole: optional Float[Array, "3"] world point the middle joint should bend toward; by default
        the limb keeps its current bend plane (the plane of the three joints, or when the limb is
        straight the plane its middle joint flexes in, see `hinge_axis`).

    Returns:
      Float[Array, "joints 4"]: the new local rotations; only `chain`'s joints differ from `quats`
      (the end joint only when `keep_end_orientation`). A target out of reach gives the nearest
      reachable pose: the limb straight and pointing at it, or folded when it is too near.

    The bend side: a limb keeps the side it is bent to, so a target where its end already is
    leaves it as it is. Only a limb hyperextended by a few degrees (bent against its flexion axis
    by less than `HYPEREXTENDED_DEG`) bends the anatomical way when the target comes nearer, in
    the same plane; a limb bent further against that axis is bent that way (retargeted motion
    often has a thigh or arm twisted off the axis the joint-limit table assumes) and keeps its side.
    """
    limb = _limb(skeleton, chain)
    dtype = quats.dtype
    solved = _solve(quats[limb.path], jnp.asarray(root, dtype), *limb[1:], jnp.asarray(target, dtype),
                    None if pole is None else jnp.asarray(pole, dtype), None, keep_end_orientation)
    return _put(quats, (chain,), solved[None], keep_end_orientation)


def two_bone_ik_limbs(skeleton: Skeleton, quats: jax.Array, root: jax.Array, chains, targets: jax.Array,
                      end_rotations: jax.Array | None = None) -> jax.Array:
    """Several chains (static, sharing no joint, their paths from the root of one length: both
    legs, both arms) each solved from the same pose `quats` as `two_bone_ik` solves it (or, with
    `end_rotations` (n, 3, 3), as `reach_with_end` does), in one vmapped solve; `targets` (n, 3).
    Returns the pose with every chain solved: what solving them one after the other gives, since
    no chain lies on another's path."""
    limbs = [_limb(skeleton, c) for c in chains]
    if len({len(limb.path) for limb in limbs}) != 1:
        raise ValueError("two_bone_ik_limbs solves chains whose paths from the root have one length")
    dtype = quats.dtype
    stacked = [np.stack(field) for field in zip(*limbs)]
    ends = None if end_rotations is None else jnp.asarray(end_rotations, dtype)
    solve = jax.vmap(lambda q, r, o, h, n, t, e: _solve(q, r, o, h, n, t, None, e, True),
                     in_axes=(0, None, 0, 0, 0, 0, None if ends is None else 0))
    solved = solve(quats[stacked[0]], jnp.asarray(root, dtype), *stacked[1:], jnp.asarray(targets, dtype), ends)
    return _put(quats, chains, solved, True)


def _put(quats, chains, solved, with_end: bool):
    """`quats` with each chain's (upper, middle[, end]) local rotations from `solved` (n, 3, 4)."""
    k = 3 if with_end else 2
    joints = np.array([tuple(c)[:k] for c in chains]).reshape(-1)
    return quats.at[joints].set(solved[:, :k].reshape(-1, 4).astype(quats.dtype))


def _solve(path_quats, root, offsets, hinge_local, lengths, target, pole, end_rotation, keep_end_orientation: bool):
    """One limb's solve on its path's local rotations (L, 4) (`_Limb` for the rest): the new local
    rotations (3, 4) of its upper, middle and end joints (the end's as given unless
    `keep_end_orientation`; turned to the world `end_rotation` under the middle joint when that
    is given)."""
    dtype = path_quats.dtype
    R_local = rot.quat_to_matrix(path_quats)
    world = [(R_local[0], root)]
    for i in range(1, len(R_local)):
        R_p, p_p = world[-1]
        world.append((R_p @ R_local[i], p_p + rot.matvec(R_p, offsets[i].astype(dtype))))
    (R_a, pa), (R_b, pb), (_, pc) = world[-3:]
    R_p = world[-4][0] if len(world) > 3 else jnp.eye(3, dtype=dtype)
    l1l2, l1_sq, two_l1 = lengths[0], lengths[1], lengths[2]

    u, v = pb - pa, pc - pb
    u_hat = _unit(u, jnp.array([1.0, 0.0, 0.0], dtype))
    hinge = rot.matvec(R_a, hinge_local.astype(dtype))

    to_target = target - pa
    distance = _norm(to_target)
    # Bend-plane normal, oriented so that positive bend is the side the limb is bent to, but a
    # few degrees of hyperextension flip to flexion for a nearer target; from the hinge when straight.
    bend = jnp.cross(u, v) / l1l2
    hyperextended = (rot.vdot(bend, hinge) < 0) & (_norm(bend) < _HYPEREXTENDED)
    bend = jnp.where(hyperextended & (distance < _norm(pc - pa) - 1e-6), -bend, bend)
    straight = _norm(bend) < _STRAIGHT
    normal = jnp.where(straight, _reject(hinge, u_hat), bend)
    normal = _unit(_reject(normal, u_hat), _any_perpendicular(u_hat))

    # 1. Middle joint: the in-plane angle from u to v that gives |end - upper| = the clamped distance.
    v_in = _reject(v, normal)
    r = jnp.maximum(_norm(v_in), 1e-9)
    angle_old = jnp.arctan2(rot.vdot(jnp.cross(u, v_in), normal), rot.vdot(u, v_in))
    # |u + v'|^2 = l1^2 + |v|^2 + 2 l1 r cos(angle)
    cos_new = jnp.clip((distance**2 - l1_sq - rot.vdot(v, v)) / (two_l1 * r), -1.0, 1.0)
    angle_new = jnp.arctan2(_safe_sqrt(1.0 - cos_new**2), cos_new)
    turn_middle = rot.axis_angle_to_matrix(normal * (angle_new - angle_old))

    # 2. Whole limb about the upper joint: old (axis, normal) frame -> new (axis, normal) frame.
    end = u + rot.matvec(turn_middle, v)
    axis_old = _unit(end, u_hat)
    axis_new = _unit(to_target, _unit(pc - pa, u_hat))
    # Folded to zero length (equal bones): any axis reaches; keep the limb where it is.
    axis_old = jnp.where(_norm(end) > 1e-6, axis_old, axis_new)
    if pole is None:
        projected = _reject(normal, axis_new)
        # target along the old normal: the smallest rotation taking axis_old to axis_new maps the
        # normal to -/+ axis_old
        swing = -jnp.sign(rot.vdot(normal, axis_new) + 1e-30) * axis_old
        normal_new = _unit(projected, _unit(_reject(swing, axis_new), _any_perpendicular(axis_new)), 1e-4)
    else:
        toward = _reject(jnp.asarray(pole, dtype) - pa, axis_new)
        normal_new = _unit(jnp.cross(toward, axis_new), _unit(_reject(normal, axis_new), _any_perpendicular(axis_new)))
    swing_limb = _frame(axis_new, normal_new) @ _frame(axis_old, normal).T

    def conj(R, M):
        """The world rotation M seen from the frame R: a joint's local L becomes conj(W, M) L."""
        return R.T @ M @ R

    mul = lambda M, q: rot.quat_normalize(rot.quat_multiply(rot.matrix_to_quat(M), q))  # noqa: E731
    new_a = mul(conj(R_p, swing_limb), path_quats[-3])
    new_b = mul(conj(R_a, turn_middle), path_quats[-2])
    if end_rotation is not None:  # the middle joint's new world rotation, as forward kinematics has it
        R_middle = (R_p @ rot.quat_to_matrix(new_a)) @ rot.quat_to_matrix(new_b)
        new_c = rot.matrix_to_quat(R_middle.T @ end_rotation)
    elif keep_end_orientation:
        new_c = mul(conj(R_b, (swing_limb @ turn_middle).T), path_quats[-1])
    else:
        new_c = path_quats[-1]
    return jnp.stack([new_a, new_b, new_c])


REACH_SLACK = 0.995
"""A limb that must hold its end somewhere (a planted foot, a held hand, a longer step) reaches at
most this fraction of its length: a locked knee or elbow would leave the motion no give."""


def limb_reach(skeleton: Skeleton, chain: tuple[int, int, int]) -> float:
    """How far a three-joint chain reaches: its two bones' rest lengths, times `REACH_SLACK`
    (metres)."""
    offsets = skeleton.offsets_array
    return REACH_SLACK * float(np.linalg.norm(offsets[chain[1]]) + np.linalg.norm(offsets[chain[2]]))


def plant_legs(skeleton: Skeleton, quats: jax.Array, root: jax.Array, goals: jax.Array, ends: jax.Array,
               weight: jax.Array, chains=(LEFT_LEG, RIGHT_LEG)) -> jax.Array:
    """One pose (J, 4) with each leg (`chains`, left and right) solved so that its ankle reaches
    `goals` (2, 3) and its foot has the world rotation `ends` (2, 3, 3) (`reach_with_end`, both in
    one solve), blended in by `weight` (2,) in [0, 1]: a leg of weight 0, and every joint not in a
    leg's chain, keeps its rotation bit for bit."""
    solved = two_bone_ik_limbs(skeleton, quats, root, chains, goals, ends)
    w = chain_values(skeleton, chains, weight)
    return jnp.where(w[:, None] > 0, rot.quat_slerp(quats, solved, w), quats)


def chain_values(skeleton: Skeleton, chains, values: jax.Array) -> jax.Array:
    """(J,) each chain's value of `values` (n,) on its three joints, zero (False) elsewhere."""
    index = np.zeros(skeleton.num_joints, np.int32)
    for k, chain in enumerate(chains):
        index[list(chain)] = k + 1
    return jnp.concatenate([jnp.zeros((1,), values.dtype), values])[index]


def reach_with_end(skeleton: Skeleton, quats: jax.Array, root: jax.Array, chain: tuple[int, int, int],
                   target: jax.Array, end_rotation: jax.Array) -> jax.Array:
    """`two_bone_ik` to `target`, then the end joint turned to the world rotation `end_rotation`
    (3, 3) under the middle joint's new world rotation: a planted foot's ankle back on its plant and
    the foot turned as it was, so the toe stays too."""
    return two_bone_ik_limbs(skeleton, quats, root, (chain,), jnp.asarray(target)[None], jnp.asarray(end_rotation)[None])

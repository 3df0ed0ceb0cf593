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

import jax
import jax.numpy as jnp
import numpy as np

from .. import rotations as rot
from ..skeleton import JOINT_INDEX, JOINT_LIMITS, Skeleton
from .fk import forward_kinematics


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
    return v - jnp.dot(v, axis) * axis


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


def _path_fk(skeleton: Skeleton, quats, root, joint: int):
    """World rotations and positions of `joint` and its ancestors only: {index: (R (3, 3), p (3,))}.

    A limb needs its own path to the root, not the whole tree (a third of the work for an arm).
    """
    path = [joint]
    while skeleton.parents[path[-1]] >= 0:
        path.append(skeleton.parents[path[-1]])
    offsets = skeleton.offsets_array
    R_local = rot.quat_to_matrix(quats[jnp.asarray(path[::-1])])
    world = {}
    for i, j in enumerate(path[::-1]):
        parent = skeleton.parents[j]
        if parent < 0:
            world[j] = (R_local[i], root)
        else:
            R_p, p_p = world[parent]
            world[j] = (R_p @ R_local[i], p_p + R_p @ jnp.asarray(offsets[j], quats.dtype))
    return world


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
    a, b, c = _check_chain(skeleton, chain)
    dtype = quats.dtype
    world = _path_fk(skeleton, quats, jnp.asarray(root, dtype), c)
    target = jnp.asarray(target, dtype)
    (R_a, pa), (R_b, pb), (_, pc) = world[a], world[b], world[c]
    parent = skeleton.parents[a]
    R_p = world[parent][0] if parent >= 0 else jnp.eye(3, dtype=dtype)

    offsets = skeleton.offsets_array
    l1 = float(np.linalg.norm(offsets[b]))
    l2 = float(np.linalg.norm(offsets[c]))
    u, v = pb - pa, pc - pb
    u_hat = _unit(u, jnp.array([1.0, 0.0, 0.0], dtype))
    hinge = R_a @ jnp.asarray(hinge_axis(skeleton, b), dtype)

    to_target = target - pa
    distance = _norm(to_target)
    # Bend-plane normal, oriented so that positive bend is the side the limb is bent to, but a
    # few degrees of hyperextension flip to flexion for a nearer target; from the hinge when straight.
    bend = jnp.cross(u, v) / (l1 * l2)
    hyperextended = (jnp.dot(bend, hinge) < 0) & (_norm(bend) < _HYPEREXTENDED)
    bend = jnp.where(hyperextended & (distance < _norm(pc - pa) - 1e-6), -bend, bend)
    straight = _norm(bend) < _STRAIGHT
    normal = jnp.where(straight, _reject(hinge, u_hat), bend)
    normal = _unit(_reject(normal, u_hat), _any_perpendicular(u_hat))

    # 1. Middle joint: the in-plane angle from u to v that gives |end - upper| = the clamped distance.
    v_in = _reject(v, normal)
    r = jnp.maximum(_norm(v_in), 1e-9)
    angle_old = jnp.arctan2(jnp.dot(jnp.cross(u, v_in), normal), jnp.dot(u, v_in))
    # |u + v'|^2 = l1^2 + |v|^2 + 2 l1 r cos(angle)
    cos_new = jnp.clip((distance**2 - l1**2 - jnp.dot(v, v)) / (2.0 * l1 * r), -1.0, 1.0)
    angle_new = jnp.arctan2(_safe_sqrt(1.0 - cos_new**2), cos_new)
    turn_middle = rot.axis_angle_to_matrix(normal * (angle_new - angle_old))

    # 2. Whole limb about the upper joint: old (axis, normal) frame -> new (axis, normal) frame.
    end = u + turn_middle @ v
    axis_old = _unit(end, u_hat)
    axis_new = _unit(to_target, _unit(pc - pa, u_hat))
    # Folded to zero length (equal bones): any axis reaches; keep the limb where it is.
    axis_old = jnp.where(_norm(end) > 1e-6, axis_old, axis_new)
    if pole is None:
        projected = _reject(normal, axis_new)
        # target along the old normal: the smallest rotation taking axis_old to axis_new maps the
        # normal to -/+ axis_old
        swing = -jnp.sign(jnp.dot(normal, axis_new) + 1e-30) * axis_old
        normal_new = _unit(projected, _unit(_reject(swing, axis_new), _any_perpendicular(axis_new)), 1e-4)
    else:
        toward = _reject(jnp.asarray(pole, dtype) - pa, axis_new)
        normal_new = _unit(jnp.cross(toward, axis_new), _unit(_reject(normal, axis_new), _any_perpendicular(axis_new)))
    swing_limb = _frame(axis_new, normal_new) @ _frame(axis_old, normal).T

    def conj(R, M):
        """The world rotation M seen from the frame R: a joint's local L becomes conj(W, M) L."""
        return R.T @ M @ R

    mul = lambda M, q: rot.quat_normalize(rot.quat_multiply(rot.matrix_to_quat(M), q))  # noqa: E731
    out = quats.at[a].set(mul(conj(R_p, swing_limb), quats[a]))
    out = out.at[b].set(mul(conj(R_a, turn_middle), quats[b]))
    if keep_end_orientation:
        out = out.at[c].set(mul(conj(R_b, (swing_limb @ turn_middle).T), quats[c]))
    return out


REACH_SLACK = 0.995
"""A limb that must hold its end somewhere (a planted foot, a held hand, a longer step) reaches at
most this fraction of its length: a locked knee or elbow would leave the motion no give."""


def limb_reach(skeleton: Skeleton, chain: tuple[int, int, int]) -> float:
    """How far a three-joint chain reaches: its two bones' rest lengths, times `REACH_SLACK`
    (metres)."""
    offsets = skeleton.offsets_array
    return REACH_SLACK * float(np.linalg.norm(offsets[chain[1]]) + np.linalg.norm(offsets[chain[2]]))


def reach_with_end(skeleton: Skeleton, quats: jax.Array, root: jax.Array, chain: tuple[int, int, int],
                   target: jax.Array, end_rotation: jax.Array) -> jax.Array:
    """`two_bone_ik` to `target`, then the end joint turned to the world rotation `end_rotation`
    (3, 3) under the middle joint's new world rotation: a planted foot's ankle back on its plant and
    the foot turned as it was, so the toe stays too."""
    solved = two_bone_ik(skeleton, quats, root, chain, target)
    R_middle = forward_kinematics(skeleton, solved, root)[0][chain[1]]
    return solved.at[chain[2]].set(rot.matrix_to_quat(R_middle.T @ end_rotation))

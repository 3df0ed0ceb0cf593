"""Statements -> keyframe poses: each pose statement of a plan edits the poses of the frames it
covers, on a batch of motions at once.

Statements apply in program order: rotations toward a joint limit in the joint's local frame
(`edits.spatial.rotate_toward_limit`), IK for `translate` and `place` (the pelvis and spine
joining in when a limb cannot reach), `fix` holding its joint as the hard constraint
(`hold_effector`; a foot held whole, heel and toe, `hold_foot`), mirroring. The statements with a
goal in the world (translate, place, fix) then run again (`GOAL_SWEEPS`), so that one whose IK
moved the body does not undo another's goal at the same frame; relative ones (rotate, mirror) run
once.

Only the frames a statement covers are computed: their (motion, frame) pairs are gathered from
host arrays, padded to a power of two (so a kernel compiles once per size class, not once per
range length), solved by one vmapped kernel and scattered back. The kernels take the joint, axis
and amounts as arguments (the IK kernel takes the joint as a static argument): keyed on the
statement kind, never on the program.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ..constraints.plan import (
    LEG_JOINTS, FixTarget, MirrorTarget, PauseTarget, PlaceTarget, Plan, ResolvedConstraint, RetimeTarget,
    RotateTarget, ScaleTarget, TranslateTarget, TurnTarget,
)
from ..edits.scale import plant_feet_frames, scale_movement, scale_path
from ..edits.spatial import (
    hold_effector, hold_foot, limit_of, mirror_limb, move_effector, place_foot, rotate_toward_limit, swing_of,
)
from ..edits.turn import turn_chain
from ..errors import EditError
from ..kernels import kernel
from ..kinematics import forward_kinematics
from ..kinematics.reference import matrix_to_quat_np, quat_to_matrix_np
from ..motion import body_axes_from_positions
from ..skeleton import FOOT_CONTACT_HEIGHT, JOINT_INDEX, SMPL22

J = JOINT_INDEX
GOAL_TARGETS = (TranslateTarget, PlaceTarget, FixTarget)
"""Statements with a goal in the world: re-solved in sweeps, and written into an edit's trace."""
GOAL_SWEEPS = 3
"""Passes over the statements with world goals when a program has several."""
PLACE_MARGIN_M = 0.02
"""Placements aim this far past the clearance, so that "at least the clearance" holds."""
FOOT_HOLDS = {J[f"{side}_{joint}"]: J[f"{side}_ankle"] for side in ("left", "right") for joint in ("ankle", "foot")}
"""`fix` of either joint of a foot holds the whole foot: the joint -> its ankle."""


@dataclasses.dataclass(frozen=True)
class Keyframes:
    """A batch's poses after its statements: (B, n, ...) host arrays."""

    root: np.ndarray
    """(B, n, 3) root positions: the source's, edited on the keyframes."""
    rotations: np.ndarray
    """(B, n, 22, 4) local rotations, likewise."""
    known: np.ndarray
    """(B, n) bool: the frames some statement set (the keyframes)."""


def frames_of(c: ResolvedConstraint) -> np.ndarray:
    """The frames whose poses a statement sets: every frame of a range; the `at` frame; for
    `starting`, the frame the pose is reached."""
    if c.timing == "range":
        return np.arange(c.frames[0], c.frames[1] + 1)
    return np.array([c.frames[-1]])


def pose_steps(plan: Plan) -> list[int]:
    """Indices of the statements that set poses (all but `speed` and `pause`), in program order."""
    return [k for k, c in enumerate(plan.constraints) if not isinstance(c.target, (RetimeTarget, PauseTarget))]


def sweeps(plan: Plan) -> list[list[int]]:
    """The passes over the pose statements: all of them once, then the world-goal ones again
    `GOAL_SWEEPS - 1` times when there are several."""
    steps = pose_steps(plan)
    goals = [k for k in steps if isinstance(plan.constraints[k].target, GOAL_TARGETS)]
    return [steps] + [goals] * (GOAL_SWEEPS - 1 if len(goals) > 1 else 0)


def solve_keyframes(plans: list[Plan], root: np.ndarray, rotations: np.ndarray, P_src: list[np.ndarray]) -> Keyframes:
    """The keyframes of one program resolved on each motion of a batch (`plans`), from the padded
    source poses (`root` (B, n, 3), `rotations` (B, n, 22, 4)) and the source's joint positions
    (each (T, 22, 3)). Raises EditError where a statement leaves a pose that is not finite."""
    q, root = rotations.copy(), root.copy()
    lengths = [len(P) for P in P_src]
    known = np.zeros(q.shape[:2], bool)
    mirrored_from = None  # the poses before the first mirror: mirrors copy from them, so two swap
    for steps in sweeps(plans[0]):
        for k in steps:
            c0 = plans[0].constraints[k]
            current = _positions_now(q, root, lengths) if isinstance(c0.target, PlaceTarget) else None
            if isinstance(c0.target, MirrorTarget) and mirrored_from is None:
                mirrored_from = q.copy()
            batch_frames, q, root = apply_statement([p.constraints[k] for p in plans], q, root, P_src, current,
                                                    mirrored_from)
            bad = ~(np.isfinite(np.asarray(q)).all(axis=(1, 2, 3)) & np.isfinite(np.asarray(root)).all(axis=(1, 2)))
            if bad.any():
                fr = batch_frames[int(np.flatnonzero(bad)[0])]
                raise EditError(f"line {c0.line}: `{c0.statement}` gave no valid pose at frames {fr[0]}-{fr[-1]}")
            for b, fr in enumerate(batch_frames):
                known[b, fr] = True
    return Keyframes(root, q, known)


def apply_statement(cs: list[ResolvedConstraint], q, root, P_src, P_now, mirrored_from=None):
    """Edit the poses of the frames each motion's constraint covers (the same statement resolved
    on each motion of the batch); only those frames are computed. A placement aims at its target
    joint where it is now (`P_now`), after the statements before it; a mirror copies the opposite
    limb as it was before the program's first mirror (`mirrored_from`, default `q`), so that
    `mirror left_leg` with `mirror right_leg` swaps the legs. Returns (each motion's frames,
    rotations, root)."""
    c = cs[0]
    batch_frames = [frames_of(ci) for ci in cs]
    bi, fi = _gather_index(batch_frames)
    joint = J[c.joints[0]] if c.joints else None
    if isinstance(c.target, RotateTarget):
        axis, limit = limit_of(c.joints[0], c.node.direction)
        fraction = c.target.fraction if c.target.fraction is not None else 0.0
        degrees = c.target.degrees if c.target.degrees is not None else 0.0
        # the joint, axis and amounts are arguments: one rotation kernel serves every joint
        axis, toward, rest = _swing_args(c.joints[0], c.node.direction, axis)
        new_q = rotate_kernel(q[bi, fi], np.int32(joint), axis, np.float32(limit), np.float32(fraction),
                              np.float32(degrees), toward, rest)
        return batch_frames, _scatter(q, bi, fi, new_q), root
    if isinstance(c.target, MirrorTarget) and c.target.plane is not None:
        return batch_frames, *_mirror_body(cs, batch_frames, q, root, q if mirrored_from is None else mirrored_from)
    if isinstance(c.target, MirrorTarget):
        opposite = [J[j] for j in c.target.source_joints]
        poses = q[bi, fi].copy()
        poses[:, opposite] = (q if mirrored_from is None else mirrored_from)[bi, fi][:, opposite]
        new_q = np.array(mirror_kernel(poses, np.array([J[j] for j in c.joints], np.int32)))
        new_q[:, opposite] = q[bi, fi][:, opposite]
        return batch_frames, _scatter(q, bi, fi, new_q), root
    if isinstance(c.target, TurnTarget):
        axes = np.concatenate([ci.target.axes for ci in cs]).astype(np.float32)
        axes = np.concatenate([axes, np.repeat(axes[-1:], len(bi) - len(axes), 0)])
        joints = tuple(J[j] for j in c.joints)
        new_q = turn_kernel(q[bi, fi], root[bi, fi], axes, np.float32(np.radians(c.target.degrees)), joints=joints,
                            local=c.target.local)
        return batch_frames, _scatter(q, bi, fi, new_q), root
    if isinstance(c.target, ScaleTarget):
        return batch_frames, *_scale(cs, batch_frames, q, root, P_src)
    if isinstance(c.target, FixTarget) and joint in FOOT_HOLDS:
        return batch_frames, *_hold_feet(cs, batch_frames, bi, fi, q, root, P_src, FOOT_HOLDS[joint])
    goals = np.zeros(q.shape[:2] + (3,), np.float32)
    for b, (ci, P) in enumerate(zip(cs, P_src)):
        goals[b, : len(P)] = P[:, joint]
        t = ci.target
        if isinstance(t, TranslateTarget):
            goals[b, list(t.frames)] = t.target
        elif isinstance(t, PlaceTarget):
            goals[b, list(t.frames)] = place_goals(ci, t, P, P_now[b])
        elif isinstance(t, FixTarget):
            goals[b, batch_frames[b]] = t.position
        else:
            raise AssertionError(f"unhandled constraint {ci.kind}")
    if isinstance(c.target, PlaceTarget) and c.target.target == "ground" and c.target.relation == "on" and joint in FOOT_HOLDS:
        return batch_frames, *_feet_flat(q, root, bi, fi, goals[bi, fi], joint)
    new_q, new_root = move_kernel(q[bi, fi], root[bi, fi], goals[bi, fi], joint=joint, hold=isinstance(c.target, FixTarget))
    return batch_frames, _scatter(q, bi, fi, new_q), _scatter(root, bi, fi, new_root)


def _hold_feet(cs, batch_frames, bi, fi, q, root, P_src, ankle: int):
    """`fix` of an ankle or a foot on each motion's range: the whole foot stays as it is at the
    range's first frame, its ankle where the input has it and the foot turned as it is in the pose
    so far there (`edits.spatial.hold_foot`), so that neither the heel nor the toe moves."""
    first = np.array([fr[0] for fr in batch_frames])
    R_world = np.asarray(fk_world_kernel(q[np.arange(len(cs)), first], root[np.arange(len(cs)), first]))
    goals = np.stack([P[f, ankle] for P, f in zip(P_src, first)]).astype(np.float32)
    new_q, new_root = hold_foot_kernel(q[bi, fi], root[bi, fi], goals[bi], R_world[bi, ankle].astype(np.float32),
                                       ankle=ankle)
    return _scatter(q, bi, fi, new_q), _scatter(root, bi, fi, new_root)


def _feet_flat(q, root, bi, fi, goals, joint: int):
    """`place` of an ankle or a foot `on ground` (`goals`: where `place_goals` puts that joint): the
    foot flat on the floor, turned the way it points now, level as in the rest pose, so that its
    toe is at the height of a planted foot's lowest joint and its ankle as high above the floor as
    a standing foot holds it (`edits.spatial.place_foot`: the other foot stays)."""
    ankle = FOOT_HOLDS[joint]
    toe = SMPL22.offsets_array[SMPL22.children[ankle][0]].astype(np.float64)
    R = np.asarray(fk_world_kernel(q[bi, fi], root[bi, fi]), np.float64)[:, ankle]
    points = R @ toe
    level = _about_vertical(np.arctan2(points[:, 0], points[:, 2]) - np.arctan2(toe[0], toe[2]))  # the foot's heading, no tilt
    if joint != ankle:  # the toe's goal: its ankle behind it, as the level foot holds it
        goals = goals - level @ toe
    new_q, new_root = place_foot_kernel(q[bi, fi], root[bi, fi], goals.astype(np.float32), level.astype(np.float32), ankle=ankle)
    return _scatter(q, bi, fi, new_q), _scatter(root, bi, fi, new_root)


def _about_vertical(theta) -> np.ndarray:
    """The rotation matrices (..., 3, 3) by `theta` radians about the vertical (+y)."""
    c, s = np.cos(theta), np.sin(theta)
    o, i = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, o, s], -1), np.stack([o, i, o], -1), np.stack([-s, o, c], -1)], -2)


def _scale(cs: list[ResolvedConstraint], batch_frames, q, root, P_src):
    """A `scale` on each motion's range: the movement scaled (or the path), then the feet the
    source plants on those frames back where it plants them (where the path scales, where the
    scaled floor puts them). One clip at a time, each range padded to a power of two."""
    q, root = q.copy(), root.copy()
    joints = np.zeros(len(J), bool)
    joints[[J[j] for j in cs[0].target.joints]] = True
    for b, (ci, frames) in enumerate(zip(cs, batch_frames)):
        t = ci.target
        if t.factor == 1.0:
            continue  # by 1x: the source, bit for bit
        n = len(frames)
        size = 1 << (n - 1).bit_length()
        pad = np.concatenate([frames, np.full(size - n, frames[-1])])
        valid = np.arange(size) < n
        planted = np.concatenate([t.planted, np.zeros((size - n, 2), bool)]) & (t.root or bool(joints[LOWER_BODY].any()))
        new_q, new_root = scale_kernel(
            q[b, pad], root[b, pad], valid, joints, np.bool_(t.root), np.float32(t.factor), np.float32(t.smooth_frames),
            planted.astype(np.float32), P_src[b][pad][:, list(ANKLES)].astype(np.float32),
            (root[b, frames[0]] * [1, 0, 1]).astype(np.float32), path=t.path)
        q[b, frames], root[b, frames] = np.asarray(new_q)[:n], np.asarray(new_root)[:n]
    return q, root


def _mirror_body(cs: list[ResolvedConstraint], batch_frames, q, root, source):
    """`mirror body` on each motion's range: every joint takes its opposite's local rotation,
    reflected (`edits.spatial.mirror_limb` over all joints), and the pelvis's world rotation and the
    path are reflected about the vertical plane through the pelvis at the range's first frame, along
    the facing there (M = Y(θ) F Y(-θ), F the reflection x -> -x of the character's frame)."""
    q, root = q.copy(), root.copy()
    every = np.arange(len(J), dtype=np.int32)
    F = np.diag([-1.0, 1.0, 1.0])
    for b, (ci, frames) in enumerate(zip(cs, batch_frames)):
        origin, theta = ci.target.plane[:3], float(ci.target.plane[3])
        Y = _about_vertical(theta)
        M = Y @ F @ Y.T
        poses = np.array(mirror_kernel(source[b, frames], every), np.float64)
        pelvis = quat_to_matrix_np(np.asarray(source[b, frames, 0], np.float64))
        poses[:, 0] = matrix_to_quat_np(M @ pelvis @ M)
        q[b, frames] = poses.astype(q.dtype)
        root[b, frames] = (origin + (np.asarray(root[b, frames], np.float64) - origin) @ M.T).astype(root.dtype)
    return q, root


ANKLES = (J["left_ankle"], J["right_ankle"])
LOWER_BODY = [J[n] for n in ("pelvis",) + LEG_JOINTS]
"""A scale of any of these moves the feet: they are planted again."""
FEET_JOINTS = (J["left_foot"], J["right_foot"])


def _swing_args(joint: str, direction: str, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rotation kernel's (axis, toward, rest): for a limb swung in its plane
    (`edits.spatial.swing_of`: a shoulder's flexion and extension) the plane's
    axis and the swing's; for a turn about the joint's fixed `axis`, that axis and zeros."""
    swing = swing_of(joint, direction)
    if swing is None:
        return np.asarray(axis, np.float32), np.zeros(3, np.float32), np.zeros(3, np.float32)
    return swing


def ground_height(joint: str) -> float:
    """How high above the floor `place JOINT on ground` puts the joint: an ankle as high as a flat
    foot holds it (its toe base at `FOOT_CONTACT_HEIGHT`, in the rest pose's foot), any other joint
    (a toe base, a hand) at `FOOT_CONTACT_HEIGHT`."""
    if joint.endswith("_ankle"):
        return FOOT_CONTACT_HEIGHT - float(SMPL22.offsets_array[J[joint.replace("_ankle", "_foot")], 1])
    return FOOT_CONTACT_HEIGHT


def place_goals(c: ResolvedConstraint, t: PlaceTarget, P_src: np.ndarray, P_now: np.ndarray | None = None) -> np.ndarray:
    """The world positions a `place` statement sends its joint to, per frame of `t.frames`: the
    relation's offset from the target joint as it is in `P_now` (default: the source), the body
    axes of the source."""
    frames = list(t.frames)
    jp = t.joint_position
    up = np.array([0.0, 1.0, 0.0])
    d = t.clearance_m + PLACE_MARGIN_M
    if t.target_position is None:  # the ground
        tp = jp * [1, 0, 1] + [0.0, ground_height(c.joints[0]), 0.0]
    else:
        tp = (P_now if P_now is not None else P_src)[frames][:, J[t.target]]
    fwd, left = body_axes_from_positions(P_src[frames])
    name = c.joints[0]
    side = 1.0 if name.startswith("left_") else -1.0 if name.startswith("right_") else 1.0
    to_target = tp - jp
    dist = np.linalg.norm(to_target, axis=-1, keepdims=True)
    toward = to_target / np.maximum(dist, 1e-9)
    return {
        "above": lambda: tp + up * d,
        "below": lambda: tp - up * d,
        "in_front_of": lambda: tp + fwd * d,
        "behind": lambda: tp - fwd * d,
        "beside": lambda: tp + left * side * d,
        "towards": lambda: jp + toward * np.minimum(t.clearance_m, dist),
        "away_from": lambda: jp - toward * t.clearance_m,
        "on": lambda: tp,
    }[t.relation]()


def _gather_index(batch_frames: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(motion, frame) index pairs of every edited frame of the batch, padded to a power of two by
    repeating the last pair, so a kernel compiles once per size class, not once per range length."""
    b = np.concatenate([np.full(len(f), i) for i, f in enumerate(batch_frames)])
    f = np.concatenate(batch_frames)
    size = 1 << (len(f) - 1).bit_length()
    pad = size - len(f)
    return np.concatenate([b, np.full(pad, b[-1])]), np.concatenate([f, np.full(pad, f[-1])])


def _scatter(a: np.ndarray, bi: np.ndarray, fi: np.ndarray, values) -> np.ndarray:
    out = a.copy()
    out[bi, fi] = np.asarray(values)
    return out


def _positions_now(q, root, lengths) -> list[np.ndarray]:
    """Joint positions of the poses edited so far, per motion (to re-aim placements at joints
    that other statements moved)."""
    P = np.asarray(fk_kernel(q, root), np.float64)
    return [P[b, :T] for b, T in enumerate(lengths)]


@kernel("engine.fk", label=lambda q, root: "the forward-kinematics kernel")
def fk_kernel(q, root):
    return forward_kinematics(SMPL22, q, root)[1]


@kernel("engine.fk_world", label=lambda q, root: "the forward-kinematics kernel (rotations)")
def fk_world_kernel(q, root):
    return forward_kinematics(SMPL22, q, root)[0]


@kernel("engine.hold_foot", static_argnames=("ankle",), label=lambda *args, **kw: "the foot-holding kernel")
def hold_foot_kernel(q, root, goals, rotations, *, ankle):
    return jax.vmap(lambda a, b, g, r: hold_foot(a, b, ankle, g, r))(q, root, goals, rotations)


@kernel("engine.place_foot", static_argnames=("ankle",), label=lambda *args, **kw: "the foot-placing kernel")
def place_foot_kernel(q, root, goals, rotations, *, ankle):
    return jax.vmap(lambda a, b, g, r: place_foot(a, b, ankle, g, r))(q, root, goals, rotations)


@kernel("engine.rotate", label=lambda *args: "the rotation kernel")
def rotate_kernel(q, joint, axis, limit, fraction, degrees, toward, rest):
    return jax.vmap(lambda qq: rotate_toward_limit(qq, joint, axis, limit, fraction, degrees, toward, rest))(q)


@kernel("engine.mirror", label=lambda *args: "the mirroring kernel")
def mirror_kernel(q, joints):
    return jax.vmap(lambda qq: mirror_limb(qq, joints))(q)


@kernel("engine.turn", static_argnames=("joints", "local"), label=lambda *args, **kw: "the turning kernel")
def turn_kernel(q, root, axes, radians, *, joints, local=False):
    return jax.vmap(lambda qq, rr, a: turn_chain(qq, rr, joints, a, radians, local))(q, root, axes)


@kernel("engine.scale", static_argnames=("path",), label=lambda q, *rest: f"the scaling kernel for {q.shape[0]}-frame ranges")
def scale_kernel(q, root, valid, joints, bounce, factor, sigma, planted, ankles, anchor, *, path):
    """One clip's range: the movement scaled (or, `path`, the path travelled), then the feet
    planted: where the source plants them, or on every frame where the scaled floor puts them."""
    feet = jax.vmap(lambda qq, rr: forward_kinematics(SMPL22, qq, rr, joints=FEET_JOINTS)[0])(q, root)
    if path:
        root, goals = scale_path(q, root, ankles, valid, factor, anchor, sigma)
        weight = jnp.ones_like(planted)
    else:
        q, root = scale_movement(q, root, valid, joints, bounce, factor, sigma)
        goals, weight = ankles, planted
    return plant_feet_frames(q, root, goals, feet, weight * valid[:, None]), root


@kernel("engine.move", static_argnames=("joint", "hold"), label=lambda *args: "an inverse-kinematics kernel")
def move_kernel(q, root, goals, *, joint, hold=False):
    move = hold_effector if hold else move_effector
    return jax.vmap(lambda a, b, g: move(a, b, joint, g))(q, root, goals)

"""The fidelity tests of docs/language.md ("What each statement must achieve"), as reusable checks.

`fidelity_checks(result, source)` measures, on joint positions, whether each statement of an
applied program did what it says, and whether the frames far from every edit stayed as they were;
`idle_rotations(plan, motion)`, before the edit, the rotations that would change nothing.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..constraints.plan import (
    FixTarget, MirrorTarget, PauseTarget, PlaceTarget, RetimeTarget, RotateTarget, TranslateTarget,
)
from ..kinematics.reference import motion_positions
from ..motion import body_axes_from_positions
from ..skeleton import FOOT_CONTACT_HEIGHT, JOINT_INDEX

J = JOINT_INDEX
UNCHANGED_TOLERANCE_M = 0.001


@dataclasses.dataclass(frozen=True)
class Check:
    """One fidelity test: what was measured, against what bound, and whether it held."""

    statement: str
    """The statement (or "unchanged frames")."""
    line: int
    """Its line in the program (0 for checks of the whole edit)."""
    passed: bool
    measured: float
    """The measured quantity (metres, degrees or frames, as `what` says)."""
    bound: float
    """The bound it is held to."""
    what: str
    """What `measured` is, in words."""


def _angle_about(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    return np.degrees(2.0 * np.arctan2(q[..., 1:] @ axis, q[..., 0]))


def _turn(q: np.ndarray, c, axis: np.ndarray) -> np.ndarray:
    """A rotated joint's angle (degrees) the way its statement turns it: about the joint-limit
    axis, or, for a limb swung in its plane (a shoulder's flexion and extension,
    `edits.spatial.swing_of`), the limb's `swing_angle` in that plane from the rest pose's."""
    from ..edits.spatial import swing_angle, swing_of
    from ..rotations import quat_rotate

    swing = swing_of(c.joints[0], c.node.direction)
    if swing is None:
        return _angle_about(q, axis)
    plane, toward, rest = swing
    d = np.asarray(quat_rotate(np.asarray(q, np.float32), rest), np.float64)
    angle = np.arctan2(d @ toward, -d[..., 1] + np.abs(d @ plane))
    return np.degrees(angle - float(swing_angle(rest, plane, toward)))


def _lowest(P: np.ndarray, joint: str) -> np.ndarray:
    """The height per frame of what stands on the floor: for an ankle or a foot, the lower of its
    foot's two joints (a foot flat on the floor stands on its toe base, the ankle above it); for
    another joint, the joint itself."""
    if not joint.endswith(("_ankle", "_foot")):
        return P[:, J[joint], 1]
    side = joint.split("_")[0]
    return P[:, [J[f"{side}_ankle"], J[f"{side}_foot"]], 1].min(-1)


def _frames(c) -> np.ndarray:
    """The frames a statement sets: every frame of its range, else the frame its pose is at."""
    return np.arange(c.frames[0], c.frames[1] + 1) if c.timing == "range" else np.array([c.frames[-1]])


def _asked_turn(t: RotateTarget, before: np.ndarray) -> np.ndarray:
    """The degrees a `rotate` asks of its joint per frame, from its angle `before`: the fraction of
    the way to the limit (none past it), or the exact degrees."""
    if t.fraction is None:
        return np.full_like(before, t.degrees)
    return np.maximum(t.limit_deg - before, 0) * t.fraction


IDLE_DEG = 2.0
"""A `rotate` toward a limit that turns its joint less than this on every frame it sets changes nothing."""


def idle_rotations(plan, motion) -> list[str]:
    """The `rotate` statements of a resolved `plan` that turn toward a limit by a fraction and would
    turn their joint less than `IDLE_DEG` on every frame they set, because it is at (or past) that
    limit there already ("a tighter tuck" at a backflip's top): one sentence each, with the joint's
    angle and limit and what to say instead. A session's translation feedback refuses them, so
    that words do not come back as an unchanged motion."""
    q = np.asarray(motion.rotations, np.float64)
    out = []
    for c in plan.constraints:
        t = c.target
        if not isinstance(t, RotateTarget) or t.fraction is None:
            continue
        frames = _frames(c)
        before = _turn(q[frames, J[c.joints[0]]], c, np.asarray(t.axis, np.float64))
        turn = _asked_turn(t, before)
        if turn.max() < IDLE_DEG:
            out.append(f"line {c.line} (`{c.statement}`): {c.joints[0]} is at its {t.direction} limit there already "
                       f"({before.max():.0f} deg of {t.limit_deg:g}), so it would turn {turn.max():.1f} deg; say an angle "
                       f"('by 20deg', which goes past the limit) or move another joint")
    return out


def fidelity_checks(result, source) -> list[Check]:
    """Every statement's check, plus the unchanged-frames check, for an `ApplyResult`."""
    plan, fmap = result.plan, np.asarray(result.frame_map)
    P0, P1 = motion_positions(source), motion_positions(result.motion)
    q0, q1 = np.asarray(source.rotations, np.float64), np.asarray(result.motion.rotations, np.float64)
    checks: list[Check] = []
    for c in plan.constraints:
        t = c.target
        line, text = c.line, c.statement
        if isinstance(t, TranslateTarget):
            j = J[c.joints[0]]
            f = np.array(t.frames)
            err = np.linalg.norm(P1[fmap[f], j] - t.target, axis=-1).max()
            bound = max(0.3 * t.metres, 0.03)
            checks.append(Check(text, line, bool(err <= bound), float(err), bound, "m from the target position"))
        elif isinstance(t, RotateTarget):
            j = J[c.joints[0]]
            axis = np.asarray(t.axis, np.float64)
            frames = _frames(c)
            before, after = _turn(q0[frames, j], c, axis), _turn(q1[fmap[frames], j], c, axis)
            asked = _asked_turn(t, before)
            err = np.abs((after - before) - asked).max()
            checks.append(Check(text, line, bool(err <= 5.0), float(err), 5.0, "degrees off the requested turn"))
        elif isinstance(t, PlaceTarget):
            j = J[c.joints[0]]
            f = np.array(t.frames)
            jp = P1[fmap[f], j]
            tp = P1[fmap[f], J[t.target]] if t.target != "ground" else jp * [1, 0, 1]
            fwd, left = body_axes_from_positions(P1[fmap[f]])
            d = jp - tp
            side = -1.0 if c.joints[0].startswith("right_") else 1.0
            horiz = np.linalg.norm(d[:, [0, 2]], axis=-1)
            tol = 0.02
            if t.relation == "above":
                ok, val = (d[:, 1] >= t.clearance_m - tol) & (horiz <= 0.10), float(d[:, 1].min())
            elif t.relation == "below":
                ok, val = (-d[:, 1] >= t.clearance_m - tol) & (horiz <= 0.10), float((-d[:, 1]).min())
            elif t.relation in ("in_front_of", "behind"):
                s = (d * fwd).sum(-1) * (1 if t.relation == "in_front_of" else -1)
                ok, val = s >= t.clearance_m - tol, float(s.min())
            elif t.relation == "beside":
                s = (d * left).sum(-1) * side
                ok, val = s >= t.clearance_m - tol, float(s.min())
            elif t.relation == "on":
                gap = (np.abs(_lowest(P1[fmap[f]], c.joints[0]) - FOOT_CONTACT_HEIGHT) if t.target == "ground"
                       else np.linalg.norm(d, axis=-1))
                ok, val = gap <= 0.03, float(gap.max())
            else:  # towards / away_from: the distance changed by most of the clearance
                before = np.linalg.norm(t.joint_position - t.target_position, axis=-1)
                after = np.linalg.norm(d, axis=-1)
                change = (before - after) if t.relation == "towards" else (after - before)
                want = np.minimum(t.clearance_m, before) if t.relation == "towards" else t.clearance_m
                ok, val = change >= 0.7 * want, float(change.min())
            checks.append(Check(text, line, bool(np.all(ok)), val, t.clearance_m, f"m ({t.relation}) at the worst frame"))
        elif isinstance(t, FixTarget):
            j = J[c.joints[0]]
            f = fmap[np.arange(c.frames[0], c.frames[1] + 1)]
            drift = np.linalg.norm(P1[f, j] - P1[f[0], j], axis=-1).max()
            checks.append(Check(text, line, bool(drift <= 0.02), float(drift), 0.02, "m of drift over the range"))
        elif isinstance(t, RetimeTarget):
            first, last = c.frames
            new = int(fmap[last] - fmap[first])
            checks.append(Check(text, line, abs(new - t.new_frames) <= 1, float(new), float(t.new_frames), "frames in the segment (requested in bound)"))
        elif isinstance(t, PauseTarget):
            f = fmap[c.frames[0]]
            held = P1[f: f + t.frames + 1]
            drift = np.abs(held - held[:1]).max()
            checks.append(Check(text, line, bool(drift <= 0.001 and len(held) == t.frames + 1), float(drift), 0.001, "m of movement while held"))
        elif isinstance(t, MirrorTarget):
            frames = fmap[np.arange(c.frames[0], c.frames[1] + 1)]
            worst = 0.0
            for name, src in zip(c.joints, t.source_joints):
                a = q1[frames, J[name]]
                b = q1[frames, J[src]] * np.array([1.0, 1.0, -1.0, -1.0])
                dot = np.abs((a * b).sum(-1)) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
                worst = max(worst, float(np.degrees(2 * np.arccos(np.clip(dot, -1, 1))).max()))
            checks.append(Check(text, line, worst <= 2.0, worst, 2.0, "degrees between the limb and the mirrored opposite limb"))
    checks.append(_unchanged(result, P0, P1, fmap))
    return checks


def _unchanged(result, P0, P1, fmap) -> Check:
    """Frames further than the transition window from every edit stay as they were (1 mm)."""
    plan = result.plan
    far = ~plan.window_mask()
    if not far.any():
        return Check("unchanged frames", 0, True, 0.0, UNCHANGED_TOLERANCE_M, "m (no frame is far from an edit)")
    f = np.flatnonzero(far)
    # a retime moves frames along the timeline, not in space: compare each with the frame it became
    err = float(np.abs(P1[fmap[f]] - P0[f]).max())
    return Check("unchanged frames", 0, err <= UNCHANGED_TOLERANCE_M, err, UNCHANGED_TOLERANCE_M, "m, the largest change on a frame far from every edit")

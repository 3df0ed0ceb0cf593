"""A constraint graph resolved against one motion: the `Plan` the edit engine carries out.

`resolve(graph, motion)` turns every moment into a frame and every constraint into its frames, its
joints and its target, in words and, where the source motion alone determines them, in numbers
(a translation's target position, a placement's current distances, a segment's new duration).
`Plan.explain()` says all of it in plain text, so that a user can predict the edit before it runs.

Frames are those of the loaded motion. A `speed` or `pause` changes the motion's length: the plan
gives the resulting length, and its frame numbers stay those of the input.

Transition window: each edited frame or range changes the motion up to `Plan.window_seconds`
(`infill.base.TRANSITION_SECONDS` unless the edit asks for another) on each side as the motion
moves into and out of the edit (clipped to the motion); frames further than that from every edit
stay as they are (docs/language.md, "What each statement must achieve").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from meojax.errors import EditError
from meojax.infill.base import TRANSITION_SECONDS, window_margin
from meojax.language.vocabulary import LIMBS
from meojax.limits import MAX_FRAMES
from meojax.kinematics.reference import motion_positions
from meojax.motion import facing_from_positions
from meojax.skeleton import JOINT_INDEX, JOINT_LIMITS, JOINTS, MIRROR as _MIRROR_INDEX

from .graph import (
    AtTiming, Constraint, ConstraintGraph, FixNode, GraphTiming, MirrorNode, PauseNode, PlaceNode,
    RangeTiming, RetimeNode, RotateNode, ScaleNode, StartingTiming, TranslateNode, TurnNode, side_of,
)
from .moments import Reached, ResolvedMoment, anchor_text, foot_contacts, reached_frame, resolve_moments

PLACE_HORIZONTAL_TOLERANCE_M = 0.10
"""`above` / `below`: J must be within this of TARGET horizontally (docs/language.md)."""
CONTACT_TOLERANCE_M = 0.03
"""`on`: J must be within this of TARGET."""


# Targets -------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False, kw_only=True)
class RotateTarget:
    """How far a rotated joint turns: a fraction of the way to its limit, or exact degrees."""

    direction: str
    """flex, extend, abduct, adduct, twist_in or twist_out."""
    fraction: float | None
    """Fraction of the way from the current angle to `limit_deg`; None for exact degrees."""
    degrees: float | None
    """The exact angle; None for a fraction."""
    limit_deg: float
    """The joint's anatomical limit in that direction, from the rest pose
    (`skeleton.JOINT_LIMITS`)."""
    axis: tuple[float, float, float]
    """The rotation axis in the joint's local frame; a positive angle turns in `direction`."""


@dataclass(frozen=True, eq=False, kw_only=True)
class TranslateTarget:
    """Where a translated joint goes, at each frame the constraint holds at."""

    direction: str
    """up, down, forward, backward, left, right, outward or inward."""
    metres: float
    """The distance it moves."""
    frames: tuple[int, ...]
    """The frames the target positions are for: the `at` frame, the frame a `starting`
    sub-movement reaches, or every frame of a range."""
    unit: np.ndarray
    """(len(frames), 3) the world direction of the move at each frame (body frame: up = +y,
    forward = facing, left = the character's left, outward = away from the midline)."""
    current: np.ndarray
    """(len(frames), 3) the joint's world position in the input motion."""
    target: np.ndarray
    """(len(frames), 3) `current + metres * unit`: where the joint is asked to be."""


@dataclass(frozen=True, eq=False, kw_only=True)
class PlaceTarget:
    """The relation a placed joint is put in, and where both ends of it are now."""

    relation: str
    """above, below, in_front_of, behind, beside, towards, away_from or on."""
    target: str
    """The target joint, or `ground`."""
    clearance_m: float
    """The clearance asked for (0 for `on`)."""
    frames: tuple[int, ...]
    """The frames the positions are for (as for `TranslateTarget.frames`)."""
    joint_position: np.ndarray
    """(len(frames), 3) the placed joint's world position in the input motion."""
    target_position: np.ndarray | None
    """(len(frames), 3) the target joint's world position in the input; None for the ground
    (the plane y = 0)."""


@dataclass(frozen=True, eq=False, kw_only=True)
class FixTarget:
    """Where a fixed joint stays."""

    position: np.ndarray
    """(3,) its world position at the range's first frame in the input motion."""
    drift_m: float
    """How far the input motion takes it from there within the range (what the fix removes)."""


@dataclass(frozen=True, eq=False, kw_only=True)
class RetimeTarget:
    """A segment's old and new duration. Durations count frame intervals: frames 10-40 last 30."""

    tempo: str
    """faster or slower."""
    factor: float
    """The speed factor as written (above 1)."""
    old_frames: int
    """The segment's duration in the input, in frames."""
    new_frames: int
    """Its duration after the retime: old_frames x 1/factor (faster) or x factor (slower),
    rounded half up."""


@dataclass(frozen=True, eq=False, kw_only=True)
class PauseTarget:
    """A held pose."""

    frames: int
    """How many frames the pose at the paused frame is held for; the motion gets this longer."""


@dataclass(frozen=True, eq=False, kw_only=True)
class MirrorTarget:
    """Which limb copies which."""

    limb: str
    """The limb that changes."""
    source: str
    """The opposite limb, whose movement it takes, mirrored."""
    source_joints: tuple[str, ...]
    """The joints of `source`, matching `ResolvedConstraint.joints` one to one."""
    plane: np.ndarray | None = None
    """For `mirror body`: (origin (3,), facing angle) of the vertical plane the motion is mirrored
    about, the pelvis and facing at the range's first frame, as ((4,) array); None for a limb."""


@dataclass(frozen=True, eq=False, kw_only=True)
class TurnTarget:
    """Joints turned about an axis of the character's frame (`turn`, `lean`)."""

    degrees: float
    """The whole angle, shared equally by the joints."""
    axes: np.ndarray
    """(len(frames), 3) the world axis at each frame the pose holds at (`frames`); a positive angle
    about it turns the way the statement says."""
    frames: tuple[int, ...]
    """The frames the turned pose holds at."""
    local: bool = False
    """Whether `axes` are in the frame of the first joint's parent (a nod: about the neck's own
    left-right axis) rather than the world's."""


@dataclass(frozen=True, eq=False, kw_only=True)
class ScaleTarget:
    """A movement made larger or smaller about its own smooth path (`scale`)."""

    factor: float
    """The factor on the movement (below 1: smaller)."""
    joints: tuple[str, ...]
    """The joints whose local rotations scale about their smoothed curves."""
    root: bool
    """Whether the pelvis's height scales about its smoothed curve."""
    path: bool
    """Whether the horizontal path scales about the range's first frame, the steps with it."""
    smooth_frames: float
    """The standard deviation, in frames, of the Gaussian that smooths the path the movement is
    measured from (`SCALE_SMOOTH_SECONDS` at the motion's rate)."""
    planted: np.ndarray
    """(frames of the range, 2) bool: where the input plants the left and right foot
    (`moments.foot_contacts`); those stay planted."""


SCALE_SMOOTH_SECONDS = 1.0
"""`scale` measures a movement from its path smoothed by a Gaussian of this standard deviation: a
swing, a bounce or a kick is faster than that, a drift or a turn slower."""

Target = (
    RotateTarget | TranslateTarget | PlaceTarget | FixTarget | RetimeTarget | PauseTarget
    | MirrorTarget | TurnTarget | ScaleTarget
)


@dataclass(frozen=True, eq=False, kw_only=True)
class ResolvedConstraint:
    """One edit statement resolved against the motion."""

    node: Constraint
    """The graph node it comes from (its amounts, line and statement)."""
    timing: str
    """`at` (one frame), `starting` (the frame it begins, the frame it reaches its pose) or
    `range` (first and last frame, inclusive)."""
    frames: tuple[int, ...]
    """(frame,) for `at`, (start, reached) for `starting`, (first, last) for `range`."""
    joints: tuple[str, ...]
    """The joints the statement edits (every joint for a retime or pause)."""
    target: Target
    """What is asked of them, in numbers."""
    description: str
    """The target in words, one or more lines."""
    reached: Reached | None = None
    """For `starting`: how the frame the pose is reached at was found."""

    @property
    def line(self) -> int:
        return self.node.line

    @property
    def statement(self) -> str:
        return self.node.statement

    @property
    def kind(self) -> str:
        return self.node.kind

    @property
    def span(self) -> tuple[int, int]:
        """The first and last frame the statement edits directly (inclusive)."""
        return self.frames[0], self.frames[-1]

    @property
    def length_change(self) -> int:
        """Frames the statement adds to the motion (negative: removes)."""
        if isinstance(self.target, RetimeTarget):
            return self.target.new_frames - self.target.old_frames
        if isinstance(self.target, PauseTarget):
            return self.target.frames
        return 0


# The plan ------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Plan:
    """A program's moments and constraints as frames of one motion."""

    moments: dict[str, ResolvedMoment]
    """Every moment of the program, by name (`let` names and inline moments' text), in
    dependency order."""
    constraints: tuple[ResolvedConstraint, ...]
    """One per edit statement, in source order; all apply together in one pass."""
    num_frames: int
    """Frames of the input motion."""
    fps: float
    """The input motion's frame rate."""
    window_seconds: float = TRANSITION_SECONDS
    """How far (s) on each side of an edited frame the motion may change (the edit's transition
    window: `apply(..., window_seconds=...)`)."""

    @property
    def transition_frames(self) -> int:
        """`window_seconds` in frames: the default margin of `window`."""
        return window_margin(self.fps, self.window_seconds)

    @property
    def result_num_frames(self) -> int:
        """Frames of the edited motion: the input's, changed by every retime and pause."""
        return self.num_frames + sum(c.length_change for c in self.constraints)

    def edited_frames(self) -> tuple[int, ...]:
        """Frames (of the input) some statement edits directly, sorted."""
        frames: set[int] = set()
        for constraint in self.constraints:
            first, last = constraint.span
            frames.update(range(first, last + 1))
        return tuple(sorted(frames))

    def window(self, margin_frames: int | None = None) -> tuple[tuple[int, int], ...]:
        """The frames the edit may change: every edited frame widened by `margin_frames` on each
        side (default `transition_frames`), clipped to the motion, as sorted, disjoint, inclusive
        (first, last) intervals."""
        margin = self.transition_frames if margin_frames is None else int(margin_frames)
        spans = sorted(
            (max(c.span[0] - margin, 0), min(c.span[1] + margin, self.num_frames - 1))
            for c in self.constraints
        )
        merged: list[list[int]] = []
        for first, last in spans:
            if merged and first <= merged[-1][1] + 1:
                merged[-1][1] = max(merged[-1][1], last)
            else:
                merged.append([first, last])
        return tuple((first, last) for first, last in merged)

    def window_mask(self, margin_frames: int | None = None) -> np.ndarray:
        """(num_frames,) bool: True on the frames of `window(margin_frames)`."""
        mask = np.zeros(self.num_frames, bool)
        for first, last in self.window(margin_frames):
            mask[first:last + 1] = True
        return mask

    def explain(self) -> str:
        """What the edit will do, in plain text: the frame of every moment and why, what each
        statement moves, by how much, over which frames, which frames change, and the resulting
        length."""
        lines = [f"Motion: {self.num_frames} frames at {self.fps:g} fps "
                 f"({self.num_frames / self.fps:.2f} s)."]
        described = []
        for name, moment in self.moments.items():
            if name == f"frame {moment.frame}":
                continue  # as written; the statements that use it say the frame
            if moment.searched is not None:
                described.append(f"  {name} (line {moment.line}): {moment.explanation}")
            else:
                described.append(f"  {name}: frame {moment.frame} ({moment.explanation})")
        if described:
            lines += ["Moments:", *described]
        lines.append("Edits, applied together in one pass:")
        margin = self.transition_frames
        for constraint in self.constraints:
            lines.append(f"  line {constraint.line}: {constraint.statement}")
            lines.extend("    " + text for text in constraint.description.splitlines())
            first, last = constraint.span
            lo, hi = max(first - margin, 0), min(last + margin, self.num_frames - 1)
            edited = f"frame {first}" if first == last else f"frames {first}-{last}"
            lines.append(f"    changes {_frames(lo, hi)} ({edited} and up to {margin} frames, "
                         f"{self.window_seconds:g} s, on each side to move into and out of it)")
        window = self.window()
        changed = sum(last - first + 1 for first, last in window)
        kept = self.num_frames - changed
        text = ", ".join(_frames(first, last) for first, last in window)
        summary = f"Frames that change: {text} ({changed} of {self.num_frames})"
        summary += f"; the other {kept} stay as they are." if kept else "; no frame stays as it is."
        lines.append(summary)
        result = self.result_num_frames
        if result == self.num_frames:
            lines.append(f"Result: {result} frames, the same length.")
        else:
            change = result - self.num_frames
            lines.append(
                f"Result: {result} frames ({result / self.fps:.2f} s), {abs(change)} frames "
                f"{'longer' if change > 0 else 'shorter'}; the frame numbers above are the input's."
            )
        return "\n".join(lines)


def _frames(first: int, last: int) -> str:
    return f"frame {first}" if first == last else f"frames {first}-{last}"


# Resolution ----------------------------------------------------------------------------------


def resolve(graph: ConstraintGraph, motion, *, window_seconds: float = TRANSITION_SECONDS) -> Plan:
    """The plan of `graph` on `motion` (a `meojax.Motion`), its transition windows `window_seconds`
    on each side of the edited frames.

    Raises EditError, naming the statement's line and the frames, where the program cannot apply
    to this motion: a frame outside it, a search or range with no frames, retimed segments that
    overlap.
    """
    positions = motion_positions(motion)
    return resolve_positions(graph, positions, motion.fps, facing_from_positions(positions), window_seconds=window_seconds)


def resolve_positions(
    graph: ConstraintGraph, positions: np.ndarray, fps: float, facing: np.ndarray, *,
    window_seconds: float = TRANSITION_SECONDS,
) -> Plan:
    """`resolve` from world joint positions (num_frames, 22, 3) and the per-frame facing angle
    (num_frames,) in radians about +y, 0 = facing +z (`meojax.motion.facing_angle`)."""
    positions = np.asarray(positions, np.float64)
    facing = np.asarray(facing, np.float64)
    if facing.shape != positions.shape[:1]:
        raise ValueError(f"facing must be ({len(positions)},), got {facing.shape}")
    moments = resolve_moments(graph.moments, positions, fps)
    context = _Context(positions, fps, facing, moments)
    constraints = tuple(_resolve_constraint(node, context) for node in graph.constraints)
    _check_retimes(constraints)
    window_margin(fps, window_seconds)  # a negative window is refused here
    plan = Plan(moments=moments, constraints=constraints, num_frames=len(positions), fps=float(fps),
                window_seconds=float(window_seconds))
    if plan.result_num_frames > MAX_FRAMES:
        longer = [c for c in constraints if c.length_change > 0]
        raise EditError(
            f"the edited motion would have {plan.result_num_frames} frames (made longer by line"
            f"{'s' if len(longer) > 1 else ''} {', '.join(str(c.line) for c in longer)}); "
            f"meojax edits motions of up to {MAX_FRAMES} frames: pause for fewer frames or slow down less")
    return plan


@dataclass(frozen=True, eq=False)
class _Context:
    positions: np.ndarray
    fps: float
    facing: np.ndarray
    moments: dict[str, ResolvedMoment]

    def frame(self, name: str) -> int:
        return self.moments[name].frame


def body_directions(facing: np.ndarray) -> dict[str, np.ndarray]:
    """(..., 3) world unit vectors of up, forward and left for facing angles (radians about +y,
    0 = facing +z, where the character's left is +x)."""
    sin, cos, zero = np.sin(facing), np.cos(facing), np.zeros_like(facing)
    return {
        "up": np.stack([zero, zero + 1.0, zero], -1),
        "forward": np.stack([sin, zero, cos], -1),
        "left": np.stack([cos, zero, -sin], -1),
    }


def direction_vectors(direction: str, joint: str, facing: np.ndarray) -> np.ndarray:
    """(len(facing), 3) world unit vectors of a translate direction at each facing angle."""
    axes = body_directions(facing)
    opposite = {"down": "up", "backward": "forward", "right": "left"}
    if direction in axes:
        return axes[direction]
    if direction in opposite:
        return -axes[opposite[direction]]
    side = side_of(joint)  # the graph refuses outward / inward for a midline joint
    return axes["left"] * (side if direction == "outward" else -side)


def _timing_frames(
    timing: GraphTiming, joint: str, node: Constraint, context: _Context,
) -> tuple[str, tuple[int, ...], tuple[int, ...], Reached | None]:
    """(timing kind, its frames, the frames the target holds at, the look-ahead record)."""
    if isinstance(timing, AtTiming):
        frame = context.frame(timing.moment)
        return "at", (frame,), (frame,), None
    if isinstance(timing, StartingTiming):
        start = context.frame(timing.moment)
        reached = reached_frame(context.positions, joint, start, context.fps)
        return "starting", (start, reached.frame), (reached.frame,), reached
    first, last = _range_frames(timing, node, context)
    return "range", (first, last), tuple(range(first, last + 1)), None


def _range_frames(timing: RangeTiming, node: Constraint, context: _Context) -> tuple[int, int]:
    first, last = context.frame(timing.first), context.frame(timing.last)
    if first > last:
        raise EditError(
            f"line {node.line} ({node.statement}): the range from "
            f"{anchor_text(timing.first, first)} to {anchor_text(timing.last, last)} has no "
            "frames: it ends before it starts; name the earlier moment first"
        )
    return first, last


def _when(timing: str, frames: tuple[int, ...], reached: Reached | None) -> str:
    if timing == "at":
        return f"at frame {frames[0]}"
    if timing == "starting":
        return (f"starting at frame {frames[0]} and reaching the pose at frame {frames[1]}\n"
                f"(reached: {reached.explanation})")
    return f"on every frame {frames[0]}-{frames[1]}"


def _xyz(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.2f}" for v in p) + ")"


def _spread(values: np.ndarray, unit: str = "m") -> str:
    low, high = float(values.min()), float(values.max())
    if abs(high - low) < 0.005:
        return f"{low:.2f} {unit}"
    return f"{low:.2f} to {high:.2f} {unit}"


def _resolve_constraint(node: Constraint, context: _Context) -> ResolvedConstraint:
    return _RESOLVERS[type(node)](node, context)


def _rotate(node: RotateNode, context: _Context) -> ResolvedConstraint:
    timing, frames, _, reached = _timing_frames(node.timing, node.joint, node, context)
    limit = JOINT_LIMITS[(node.joint, node.direction)]
    verb = _ROTATE_VERBS[node.direction]
    of_limit = f"{limit.limit_deg:g} deg of {node.direction} from the rest pose"
    if node.fraction is not None:
        how = (f"{node.joint} {verb} {node.fraction:g} of the way from its current angle to its "
               f"limit ({of_limit})")
    else:
        how = f"{node.joint} {verb} by {node.degrees:g} deg (its limit is {of_limit})"
    target = RotateTarget(direction=node.direction, fraction=node.fraction, degrees=node.degrees,
                          limit_deg=limit.limit_deg, axis=limit.axis)
    return ResolvedConstraint(
        node=node, timing=timing, frames=frames, joints=(node.joint,), target=target,
        description=f"{how}, {_when(timing, frames, reached)}", reached=reached,
    )


def _translate(node: TranslateNode, context: _Context) -> ResolvedConstraint:
    timing, frames, holds, reached = _timing_frames(node.timing, node.joint, node, context)
    held = np.asarray(holds)
    unit = direction_vectors(node.direction, node.joint, context.facing[held])
    current = context.positions[held, JOINT_INDEX[node.joint]]
    goal = current + node.metres * unit
    target = TranslateTarget(direction=node.direction, metres=node.metres, frames=holds,
                             unit=_frozen(unit), current=_frozen(current), target=_frozen(goal))
    text = [f"{node.joint} moves {node.metres:.2f} m {node.direction}, "
            f"{_when(timing, frames, reached)}",
            _translate_numbers(node, holds, unit, current, goal)]
    if node.joint == "pelvis" and node.direction == "down":
        text.append("feet that touch the ground stay where they are (a crouch)")
    elif node.joint == "pelvis" and node.direction == "up":
        text.append("the whole body lifts (a jump)")
    return ResolvedConstraint(node=node, timing=timing, frames=frames, joints=(node.joint,),
                              target=target, description="\n".join(text), reached=reached)


def _place(node: PlaceNode, context: _Context) -> ResolvedConstraint:
    timing, frames, holds, reached = _timing_frames(node.timing, node.joint, node, context)
    held = np.asarray(holds)
    joint_position = context.positions[held, JOINT_INDEX[node.joint]]
    target_position = (None if node.target == "ground"
                       else context.positions[held, JOINT_INDEX[node.target]])
    target = PlaceTarget(
        relation=node.relation, target=node.target, clearance_m=node.clearance_m, frames=holds,
        joint_position=_frozen(joint_position),
        target_position=None if target_position is None else _frozen(target_position),
    )
    now = _relation_now(node, joint_position, target_position, context.facing[held])
    when = _when(timing, frames, reached)
    text = f"{node.joint} goes {_relation_words(node)}, {when}\nnow: {now}"
    return ResolvedConstraint(node=node, timing=timing, frames=frames, joints=(node.joint,),
                              target=target, description=text, reached=reached)


def _fix(node: FixNode, context: _Context) -> ResolvedConstraint:
    first, last = _range_frames(node.range, node, context)
    track = context.positions[first:last + 1, JOINT_INDEX[node.joint]]
    drift = float(np.linalg.norm(track - track[0], axis=-1).max())
    target = FixTarget(position=_frozen(track[0]), drift_m=drift)
    whole = " (the whole foot, heel and toe, at its angle there)" if node.joint.endswith(("ankle", "foot")) else ""
    text = (f"{node.joint} stays where it is at frame {first}, {_xyz(track[0])}{whole}, on every frame "
            f"{first}-{last}; the input moves it up to {drift:.2f} m from there")
    return ResolvedConstraint(node=node, timing="range", frames=(first, last), joints=(node.joint,),
                              target=target, description=text)


def _retime(node: RetimeNode, context: _Context) -> ResolvedConstraint:
    first, last = _range_frames(node.range, node, context)
    old = last - first
    if old == 0:
        raise EditError(
            f"line {node.line} ({node.statement}): the segment is the single frame {first}, which "
            "has no duration to retime; give a range of two frames or more"
        )
    new = max(math.floor(old * node.duration_scale + 0.5), 1)
    target = RetimeTarget(tempo=node.tempo, factor=node.factor, old_frames=old, new_frames=new)
    fps, change = context.fps, new - old
    text = (f"frames {first}-{last} play {node.factor:g}x {node.tempo}: they last {old} frames "
            f"({old / fps:.2f} s) and will last {new} ({new / fps:.2f} s)\n"
            f"the motion gets {abs(change)} frames {'shorter' if change < 0 else 'longer'}: the "
            f"frames after {last} come {abs(change)} frames {'earlier' if change < 0 else 'later'}")
    return ResolvedConstraint(node=node, timing="range", frames=(first, last), joints=JOINTS,
                              target=target, description=text)


def _pause(node: PauseNode, context: _Context) -> ResolvedConstraint:
    frame = context.frame(node.moment)
    frames = node.frames if node.seconds is None else max(1, round(node.seconds * context.fps))
    text = (f"the pose of frame {frame} holds for {frames} more frames "
            f"({frames / context.fps:.2f} s): a hold of 0 frames becomes {frames}\n"
            f"the motion gets {frames} frames longer: the frames after {frame} come "
            f"{frames} frames later")
    return ResolvedConstraint(node=node, timing="at", frames=(frame,), joints=JOINTS,
                              target=PauseTarget(frames=frames), description=text)


# turn / lean direction -> (axis of the character's frame, sign of the angle about it)
_TURN_AXES = {
    ("turn", "left"): ("up", 1.0), ("turn", "right"): ("up", -1.0),
    ("turn", "up"): ("left", -1.0), ("turn", "down"): ("left", 1.0),
    ("lean", "forward"): ("left", 1.0), ("lean", "backward"): ("left", -1.0),
    ("lean", "left"): ("forward", -1.0), ("lean", "right"): ("forward", 1.0),
}


def _turn(node: TurnNode, context: _Context) -> ResolvedConstraint:
    timing, frames, holds, reached = _timing_frames(node.timing, node.joints[-1], node, context)
    axis, sign = _TURN_AXES[(node.kind, node.direction)]
    held = np.asarray(holds)
    local = node.kind == "turn" and axis == "left"
    if local:  # a nod is about the joint's own left-right axis (its parent's x), wherever the hips face
        axes = np.tile([sign, 0.0, 0.0], (len(held), 1))
    else:
        axes = body_directions(context.facing[held])[axis] * sign
    who = node.joints[0] if node.kind == "turn" else f"the upper body ({', '.join(node.joints)} sharing it)"
    how = {"up": "about the vertical", "left": "about the character's left-right axis",
           "forward": "about the character's forward axis"}[axis]
    if local:
        how = "about its own left-right axis"
    text = (f"{who} turns {node.degrees:g} deg {node.direction} of the character ({how}), and what hangs "
            f"from it turns along, {_when(timing, frames, reached)}")
    return ResolvedConstraint(node=node, timing=timing, frames=frames, joints=node.joints,
                              target=TurnTarget(degrees=node.degrees, axes=_frozen(axes), frames=holds, local=local),
                              description=text, reached=reached)


def _scale(node: ScaleNode, context: _Context) -> ResolvedConstraint:
    first, last = _range_frames(node.range, node, context)
    P = context.positions
    planted = np.stack([foot_contacts(P, f"{side}_ankle", context.fps)[first:last + 1] for side in ("left", "right")], 1)
    target = ScaleTarget(factor=node.factor, joints=node.joints, root=node.root, path=node.path,
                         smooth_frames=SCALE_SMOOTH_SECONDS * context.fps, planted=_frozen(planted, bool))
    if node.path:
        pelvis = context.positions[first:last + 1, JOINT_INDEX["pelvis"]][:, [0, 2]]
        travelled = float(np.linalg.norm(np.diff(pelvis, axis=0), axis=-1).sum())
        text = (f"the path travelled on frames {first}-{last} ({travelled:.2f} m) is {node.factor:g}x as long "
                f"({travelled * node.factor:.2f} m), measured from frame {first}; the feet step with it")
        joints = ("pelvis",) + LEG_JOINTS
    else:
        whose = "every joint" if node.part == "body" else ", ".join(node.joints)
        bounce = ", and the pelvis's height," if node.root else ""
        text = (f"the movement of {node.part} ({whose}){bounce} about its own path smoothed over "
                f"{SCALE_SMOOTH_SECONDS:g} s is {node.factor:g}x as large on every frame {first}-{last}; "
                "feet the input plants stay planted")
        joints = node.joints
    return ResolvedConstraint(node=node, timing="range", frames=(first, last), joints=joints,
                              target=target, description=text)


LEG_JOINTS = LIMBS["left_leg"] + LIMBS["right_leg"]
"""The joints of both legs: a path's scale moves them all."""


def _mirror(node: MirrorNode, context: _Context) -> ResolvedConstraint:
    first, last = _range_frames(node.range, node, context)
    if node.limb == "body":
        origin = context.positions[first, JOINT_INDEX["pelvis"]] * [1.0, 0.0, 1.0]
        plane = _frozen(np.r_[origin, context.facing[first]])
        target = MirrorTarget(limb="body", source="body", source_joints=tuple(JOINTS[m] for m in _MIRROR_INDEX), plane=plane)
        text = (f"the whole motion is mirrored, left for right, on every frame {first}-{last}: each joint takes its "
                f"opposite's movement and the path is reflected about the vertical plane the character faces along "
                f"at frame {first}")
        return ResolvedConstraint(node=node, timing="range", frames=(first, last), joints=JOINTS, target=target,
                                  description=text)
    side, other = node.limb.split("_")[0], node.source.split("_")[0]
    source_joints = tuple(name.replace(side, other, 1) for name in node.joints)
    target = MirrorTarget(limb=node.limb, source=node.source, source_joints=source_joints)
    text = (f"{node.limb} ({', '.join(node.joints)}) takes the mirrored movement of {node.source} "
            f"on every frame {first}-{last}")
    return ResolvedConstraint(node=node, timing="range", frames=(first, last), joints=node.joints,
                              target=target, description=text)


_RESOLVERS = {
    RotateNode: _rotate, TranslateNode: _translate, PlaceNode: _place, FixNode: _fix,
    RetimeNode: _retime, PauseNode: _pause, MirrorNode: _mirror, TurnNode: _turn, ScaleNode: _scale,
}


_ROTATE_VERBS = {
    "flex": "flexes", "extend": "extends", "abduct": "abducts", "adduct": "adducts",
    "twist_in": "twists in", "twist_out": "twists out",
}


def _frozen(a: np.ndarray, dtype=np.float64) -> np.ndarray:
    a = np.array(a, dtype)
    a.setflags(write=False)
    return a


def _translate_numbers(
    node: TranslateNode, frames: tuple[int, ...], unit: np.ndarray, current: np.ndarray,
    goal: np.ndarray,
) -> str:
    if len(frames) == 1:
        return (f"world position {_xyz(current[0])} -> {_xyz(goal[0])} "
                f"(direction {_xyz(unit[0])} in the world)")
    if node.direction in ("up", "down"):
        return (f"its height {_spread(current[:, 1])} -> {_spread(goal[:, 1])} over the range "
                f"(the {node.direction} direction is the same on every frame)")
    return (f"frame {frames[0]}: {_xyz(current[0])} -> {_xyz(goal[0])}; frame {frames[-1]}: "
            f"{_xyz(current[-1])} -> {_xyz(goal[-1])} (the direction follows the facing on each "
            "frame)")


_RELATION_WORDS = {
    "above": "at least {c} above {t} and within {h} of it horizontally",
    "below": "at least {c} below {t} and within {h} of it horizontally",
    "in_front_of": "at least {c} in front of {t} along the facing direction",
    "behind": "at least {c} behind {t} along the facing direction",
    "beside": "at least {c} beside {t}, to the side across the facing direction",
    "towards": "towards {t}, to {c} from it",
    "away_from": "away from {t}, to at least {c} from it",
    "on": "onto {t} (contact: within {contact})",
}


def _relation_words(node: PlaceNode) -> str:
    target = "the ground" if node.target == "ground" else node.target
    return _RELATION_WORDS[node.relation].format(
        c=f"{node.clearance_m:.2f} m", t=target, h=f"{PLACE_HORIZONTAL_TOLERANCE_M * 100:.0f} cm",
        contact=f"{CONTACT_TOLERANCE_M * 100:.0f} cm",
    )


def _relation_now(
    node: PlaceNode, joint: np.ndarray, target: np.ndarray | None, facing: np.ndarray,
) -> str:
    """The measure the relation is judged by, in the input motion."""
    name = "the ground" if target is None else node.target
    if target is None:  # the ground is the plane y = 0
        target = joint * np.array([1.0, 0.0, 1.0])
    offset = joint - target
    axes = body_directions(facing)
    if node.relation in ("above", "below"):
        height = offset[:, 1]
        horizontal = np.linalg.norm(offset[:, [0, 2]], axis=-1)
        if node.target == "ground":
            return f"{node.joint} is {_spread(height)} above the ground"
        return (f"{node.joint} is {_spread(height)} above {name} (negative: below) and "
                f"{_spread(horizontal)} from it horizontally")
    if node.relation in ("in_front_of", "behind"):
        ahead = np.sum(offset * axes["forward"], -1)
        return f"{node.joint} is {_spread(ahead)} in front of {name} (negative: behind)"
    if node.relation == "beside":
        across = np.abs(np.sum(offset * axes["left"], -1))
        return f"{node.joint} is {_spread(across)} to the side of {name}"
    distance = np.linalg.norm(offset, axis=-1)
    return f"{node.joint} is {_spread(distance)} from {name}"


def _check_retimes(constraints: tuple[ResolvedConstraint, ...]) -> None:
    """Two retimed segments may meet at a frame but not overlap: their factors would compose
    ambiguously."""
    retimes = [c for c in constraints if isinstance(c.target, RetimeTarget)]
    for i, a in enumerate(retimes):
        for b in retimes[i + 1:]:
            if max(a.span[0], b.span[0]) < min(a.span[1], b.span[1]):
                raise EditError(
                    f"line {b.line} ({b.statement}): its segment, frames {b.span[0]}-{b.span[1]}, "
                    f"overlaps the segment of line {a.line}, frames {a.span[0]}-{a.span[1]}; "
                    "retime segments that do not overlap"
                )

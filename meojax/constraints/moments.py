"""Moments as frames: each `MomentNode` of a constraint graph resolved against joint positions.

Everything here reads world joint positions `P` of shape (num_frames, 22, 3) in metres, y up
(`meojax.joint_positions`), at the loaded motion's own frame rate. It runs once per edit, so it is
NumPy, vectorised over frames.

What the searches measure (docs/language.md, "Moments"):

- `highest` / `lowest`: the joint's world height y.
- `furthest_from_body` / `closest_to_body`: the horizontal (x, z) distance from the joint to the
  pelvis.
- `fastest`: the joint's speed in m/s, by central finite differences (one-sided at the two ends).

Ties go to the earliest frame; values within `TIE_TOLERANCE` of the best count as ties, so that the
rounding noise of float32 positions does not decide between two frames of a plateau.

`before M` keeps frames < M, `after M` frames > M, `between M1 and M2` frames M1..M2 inclusive
(M1 after M2 leaves no frames: the program should name the earlier moment first). `M + k` and
`M - k` are clamped to the motion; a `frame N` outside it, or a search over no frames, is an
EditError that names the statement's line and the frames.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from meojax.errors import EditError
from meojax.language.ast import (
    After, Before, Between, Contact, End, Extremum, FrameAt, Middle, NamedMoment, Shifted, Start,
)
from meojax.skeleton import FOOT_CONTACT_HEIGHT, JOINT_INDEX, foot_planted

from .graph import MomentNode, StanceEdge, moment_key

TIE_TOLERANCE = 1e-6
"""Values this close to the best (metres, or m/s) are ties, which go to the earliest frame."""

PELVIS = JOINT_INDEX["pelvis"]

_QUERIES: dict[str, tuple[str, bool]] = {
    # query -> (what is measured, whether the largest value wins)
    "highest": ("height", True),
    "lowest": ("height", False),
    "furthest_from_body": ("distance from the pelvis", True),
    "closest_to_body": ("distance from the pelvis", False),
    "fastest": ("speed", True),
}


@dataclass(frozen=True, kw_only=True)
class ResolvedMoment:
    """A moment of the program as a frame of the loaded motion, with how it was found."""

    name: str
    """The moment node's name (a `let` name, or the inline moment's text)."""
    frame: int
    """The 0-based frame, inside the motion."""
    line: int
    """Source line of the statement that binds or first uses the moment."""
    searched: tuple[int, int] | None
    """For a `when` search: the first and last frame searched (inclusive); None otherwise."""
    value: float | None
    """For a search: the measured value at the chosen frame (m or m/s); None otherwise."""
    explanation: str
    """One line saying how the frame was found, e.g. "right_ankle highest over frames 0-46:
    frame 37 (height 1.12 m)"."""


# Measures ------------------------------------------------------------------------------------


def horizontal_distance_to_pelvis(positions: np.ndarray, joint: int) -> np.ndarray:
    """(T,) horizontal (x, z) distance from `joint` to the pelvis, per frame."""
    d = positions[:, joint, [0, 2]] - positions[:, PELVIS, [0, 2]]
    return np.linalg.norm(d, axis=-1)


def joint_speed(positions: np.ndarray, joint: int, fps: float) -> np.ndarray:
    """(T,) speed of `joint` in m/s: central differences inside, one-sided at the two ends."""
    if len(positions) < 2:
        return np.zeros(len(positions))
    velocity = np.gradient(positions[:, joint], axis=0) * fps
    return np.linalg.norm(velocity, axis=-1)


def measure(positions: np.ndarray, joint: str, query: str, fps: float) -> np.ndarray:
    """(T,) the quantity a `when joint query` search compares (see the module docstring)."""
    j = JOINT_INDEX[joint]
    quantity, _ = _QUERIES[query]
    if quantity == "height":
        return positions[:, j, 1].astype(np.float64)
    if quantity == "speed":
        return joint_speed(positions.astype(np.float64), j, fps)
    return horizontal_distance_to_pelvis(positions.astype(np.float64), j)


CONTACT_MIN_SECONDS = 0.1
"""A foot's stretch on or off the floor shorter than this is noise in its contacts (3 frames at 30
fps): it takes the state of the frames around it."""


def foot_contacts(positions: np.ndarray, joint: str, fps: float) -> np.ndarray:
    """(T,) bool: the frames on which the foot of `joint` (an ankle or toe base) is planted, by the
    planted-foot rule (`skeleton.foot_planted`: its lowest joint on the floor, its ankle slow), with
    stretches shorter than `CONTACT_MIN_SECONDS` taking the state around them. A motion whose feet
    never come down to the planted height (a clip captured over a floor of its own) is read from
    its lowest foot joint instead."""
    side = joint.split("_")[0]
    ankle, toe = JOINT_INDEX[f"{side}_ankle"], JOINT_INDEX[f"{side}_foot"]
    P = positions.astype(np.float64)
    lowest = np.minimum(P[:, ankle, 1], P[:, toe, 1])
    feet = [JOINT_INDEX[n] for n in ("left_ankle", "left_foot", "right_ankle", "right_foot")]
    raised = max(float(P[:, feet, 1].min()) - FOOT_CONTACT_HEIGHT, 0.0) if len(P) else 0.0
    planted = np.asarray(foot_planted(lowest - raised, joint_speed(P, ankle, fps)))
    shortest = max(1, round(CONTACT_MIN_SECONDS * fps))
    for state in (False, True):  # fill short gaps in a plant, then drop short plants
        runs = _runs(planted)
        for first, last, value in runs[1:-1] if len(runs) > 2 else []:
            if value == state and last - first + 1 < shortest:
                planted[first:last + 1] = not state
    return planted


def _runs(values: np.ndarray) -> list[tuple[int, int, bool]]:
    """(first, last, value) of each stretch of equal values, in order."""
    edges = np.flatnonzero(np.diff(values.astype(np.int8))) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges - 1, [len(values) - 1]])
    return [(int(a), int(b), bool(values[a])) for a, b in zip(starts, ends)] if len(values) else []


def stretches(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) of each stretch of True frames, in order (a foot's plants)."""
    return [(a, b) for a, b, v in _runs(np.asarray(mask, bool)) if v]


def best_frame(values: np.ndarray, largest: bool) -> int:
    """Index of the largest (smallest) value; ties, within TIE_TOLERANCE, to the earliest."""
    best = values.max() if largest else values.min()
    return int(np.argmax(np.abs(values - best) <= TIE_TOLERANCE))


def describe_value(query: str, value: float) -> str:
    quantity, _ = _QUERIES[query]
    unit = "m/s" if quantity == "speed" else "m"
    return f"{quantity} {value:.2f} {unit}"


# Resolution ----------------------------------------------------------------------------------


def resolve_moments(
    nodes: Mapping[str, MomentNode], positions: np.ndarray, fps: float,
) -> dict[str, ResolvedMoment]:
    """Every node as a frame, in the order given (which must be dependency order, as
    `ConstraintGraph.moments` is)."""
    positions = np.asarray(positions)
    if positions.ndim != 3 or positions.shape[1:] != (len(JOINT_INDEX), 3):
        raise ValueError(f"joint positions must be (frames, 22, 3), got {positions.shape}")
    resolved: dict[str, ResolvedMoment] = {}
    for name, node in nodes.items():
        resolved[name] = resolve_moment(node, positions, fps, resolved)
    return resolved


def resolve_moment(
    node: MomentNode, positions: np.ndarray, fps: float, resolved: Mapping[str, ResolvedMoment],
) -> ResolvedMoment:
    """One node as a frame; `resolved` holds the nodes it depends on."""
    T = len(positions)
    last = T - 1
    if T == 0:
        raise EditError(f"line {node.line}: the motion has no frames, so {node.name} has none")
    moment = node.moment
    where = f"line {node.line} ({node.name})" if node.bound_by_let else f"line {node.line}"

    def done(frame: int, explanation: str, searched=None, value=None) -> ResolvedMoment:
        return ResolvedMoment(
            name=node.name, frame=int(frame), line=node.line, searched=searched, value=value,
            explanation=explanation,
        )

    if isinstance(moment, Start):
        return done(0, "the first frame")
    if isinstance(moment, Middle):
        return done(T // 2, f"the middle of {T} frames, {T} // 2")
    if isinstance(moment, End):
        return done(last, f"the last frame of {T}")
    if isinstance(moment, FrameAt):
        if not 0 <= moment.frame <= last:
            raise EditError(
                f"{where}: frame {moment.frame} is outside the motion, which has frames 0-{last}"
            )
        return done(moment.frame, "as written")
    if isinstance(moment, NamedMoment):
        other = resolved[moment.name]
        return done(other.frame, f"the same as {moment.name}")
    if isinstance(moment, Shifted):
        base = resolved[moment_key(moment.moment)]
        offset = moment.offset if moment.seconds is None else round(moment.seconds * fps)
        shifted = base.frame + offset
        frame = min(max(shifted, 0), last)
        sign = "+" if offset >= 0 else "-"
        text = f"{anchor_text(moment_key(moment.moment), base.frame)} {sign} {abs(offset)}"
        if moment.seconds is not None:
            text += f" ({abs(moment.seconds):g} s at {fps:g} fps)"
        if frame != shifted:
            text += f" = {shifted}, clamped to the motion (frames 0-{last})"
        return done(frame, text)
    if isinstance(moment, Contact):
        return _contact(node, moment, positions, fps, resolved, where)
    if isinstance(moment, StanceEdge):
        return _stance_edge(node, moment, positions, fps, resolved, where)
    assert isinstance(moment, Extremum), moment
    return _search(node, moment, positions, fps, resolved, where)


def anchor_text(key: str, frame: int) -> str:
    """A moment with its frame, for messages: `kick (frame 37)`, or just `frame 40` where the
    moment is written as that frame."""
    return key if key == f"frame {frame}" else f"{key} (frame {frame})"


def _bounds(restriction, resolved: Mapping[str, ResolvedMoment], last: int) -> tuple[int, int, str]:
    """(first, last, words) of the frames a restriction keeps."""
    if isinstance(restriction, Before):
        key = moment_key(restriction.moment)
        bound = resolved[key].frame
        return 0, bound - 1, f"before {anchor_text(key, bound)}"
    if isinstance(restriction, After):
        key = moment_key(restriction.moment)
        bound = resolved[key].frame
        return bound + 1, last, f"after {anchor_text(key, bound)}"
    if isinstance(restriction, Between):
        start_key, end_key = moment_key(restriction.start), moment_key(restriction.end)
        first_frame, last_frame = resolved[start_key].frame, resolved[end_key].frame
        return first_frame, last_frame, (f"between {anchor_text(start_key, first_frame)} and "
                                         f"{anchor_text(end_key, last_frame)}")
    return 0, last, ""


def _searched(restriction, resolved, last: int, search: str, where: str) -> tuple[int, int, str]:
    """The frames a search keeps, or the EditError that says why there are none."""
    first_frame, last_frame, bounds = _bounds(restriction, resolved, last)
    if first_frame > last_frame:
        if isinstance(restriction, Between):
            why = (f"frame {first_frame} comes after frame {last_frame}; name the earlier moment "
                   "first")
        elif isinstance(restriction, Before):
            why = f"no frame of the motion comes before frame {first_frame}"
        else:
            why = f"no frame of the motion (frames 0-{last}) comes after frame {last_frame}"
        raise EditError(f"{where}: `{search}` searches no frames: {why}")
    return first_frame, last_frame, bounds


def _over(first_frame: int, last_frame: int, bounds: str) -> str:
    over = f"frames {first_frame}-{last_frame}" if first_frame < last_frame else f"frame {first_frame}"
    return over + (f" ({bounds})" if bounds else "")


def _search(
    node: MomentNode, moment: Extremum, positions: np.ndarray, fps: float,
    resolved: Mapping[str, ResolvedMoment], where: str,
) -> ResolvedMoment:
    last = len(positions) - 1
    first_frame, last_frame, bounds = _searched(moment.restriction, resolved, last, moment.to_text(), where)
    values = measure(positions, moment.joint.name, moment.query, fps)[first_frame:last_frame + 1]
    _, largest = _QUERIES[moment.query]
    frame = first_frame + best_frame(values, largest)
    value = float(values[frame - first_frame])
    text = (f"{moment.joint.name} {moment.query} over {_over(first_frame, last_frame, bounds)}: frame {frame} "
            f"({describe_value(moment.query, value)})")
    return ResolvedMoment(
        name=node.name, frame=frame, line=node.line, searched=(first_frame, last_frame),
        value=value, explanation=text,
    )


def _contact(
    node: MomentNode, moment: Contact, positions: np.ndarray, fps: float,
    resolved: Mapping[str, ResolvedMoment], where: str,
) -> ResolvedMoment:
    """The first frame of the searched ones on which the foot lands (planted, after a frame that is
    not) or lifts (off the floor, after a planted frame)."""
    last = len(positions) - 1
    first_frame, last_frame, bounds = _searched(moment.restriction, resolved, last, moment.to_text(), where)
    planted = foot_contacts(positions, moment.joint.name, fps)
    t = np.arange(max(first_frame, 1), last_frame + 1)
    hits = t[planted[t] & ~planted[t - 1]] if moment.event == "lands" else t[~planted[t] & planted[t - 1]]
    foot = moment.joint.name.split("_")[0] + " foot"
    if not len(hits):
        runs = [f"{a}-{b}" if a < b else f"{a}" for a, b in stretches(planted)]
        on = f"it is planted on frames {', '.join(runs)}" if runs else "it is never planted"
        raise EditError(f"{where}: the {foot} never {moment.event[:-1]}s over {_over(first_frame, last_frame, bounds)} "
                        f"({on}): search other frames, or name the frame")
    frame = int(hits[0])
    text = f"the {foot} {moment.event} over {_over(first_frame, last_frame, bounds)}: first at frame {frame}"
    return ResolvedMoment(name=node.name, frame=frame, line=node.line, searched=(first_frame, last_frame),
                          value=None, explanation=text)


def _stance_edge(
    node: MomentNode, moment: StanceEdge, positions: np.ndarray, fps: float,
    resolved: Mapping[str, ResolvedMoment], where: str,
) -> ResolvedMoment:
    """The first or last frame of the first stretch of the searched frames on which the foot is
    planted."""
    timing = moment.timing
    last = len(positions) - 1
    first_frame, last_frame, bounds = _searched(timing.restriction, resolved, last, timing.to_text(), where)
    planted = foot_contacts(positions, timing.joint.name, fps)[first_frame:last_frame + 1]
    plants = [(first_frame + a, first_frame + b) for a, b in stretches(planted)]
    foot = timing.joint.name.split("_")[0] + " foot"
    if not plants:
        raise EditError(f"{where}: the {foot} is never planted over {_over(first_frame, last_frame, bounds)}: "
                        "search other frames, or name the range")
    a, b = plants[0]
    frame = a if moment.edge == "first" else b
    text = f"the {foot} is planted over frames {a}-{b}, the first such stretch of {_over(first_frame, last_frame, bounds)}"
    return ResolvedMoment(name=node.name, frame=frame, line=node.line, searched=(first_frame, last_frame),
                          value=None, explanation=text)


# The look-ahead of `starting M` ---------------------------------------------------------------

LOOKAHEAD_FRAMES_AT_30FPS = (5, 30)
"""An extremum counts from 5 to 30 frames after M (docs/language.md), at 30 fps."""
DEFAULT_REACH_AT_30FPS = 10
"""Where the pose is reached when no frame of the window qualifies: M + 10, at 30 fps."""
LOOKAHEAD_MIN_CHANGE_M = 0.10
"""An extremum counts only if it differs from the joint's value at M by more than this."""


def lookahead_frames(fps: float) -> tuple[int, int, int]:
    """(first, last, default) frame offsets after M of the `starting` look-ahead at this frame
    rate. The reference numbers (5, 30, 10) are frames of a 30 fps motion; at another rate they
    scale by fps / 30 and round, so that they stand for the same time (1/6 s, 1 s, 1/3 s)."""
    scale = fps / 30.0
    low, high = LOOKAHEAD_FRAMES_AT_30FPS
    return (max(1, round(low * scale)), max(1, round(high * scale)),
            max(1, round(DEFAULT_REACH_AT_30FPS * scale)))


@dataclass(frozen=True, kw_only=True)
class Reached:
    """Where a `starting M` sub-movement reaches its pose, and why there."""

    start: int
    """M: the frame the sub-movement begins at."""
    frame: int
    """The frame the edited pose is reached at (clamped to the motion)."""
    rule: str
    """`extremum` (the first qualifying extremum), `largest` (no extremum: the frame that moved
    most, by more than the threshold) or `default` (neither: M + 10 at 30 fps)."""
    signal: str | None
    """`height` or `distance from the pelvis`: the signal that decided; None for `default`."""
    value: float | None
    """That signal at `frame` (m); None for `default`."""
    start_value: float | None
    """That signal at M (m); None for `default`."""
    window: tuple[int, int] | None
    """The frames looked at (inclusive), clipped to the motion; None when the motion ends first."""
    explanation: str
    """One line saying how `frame` was found."""


def reached_frame(positions: np.ndarray, joint: str, start: int, fps: float) -> Reached:
    """The frame at which `starting M` reaches its pose (docs/language.md, "Timing of an edit").

    The joint's two signals are its height and its horizontal distance from the pelvis (the
    pelvis itself has only its height). The pose is reached at the first local extremum of either
    signal in frames M + 5 .. M + 30 whose value differs from that signal's value at M by more than
    10 cm; else at the frame of that window that differs most, if by more than 10 cm; else at
    M + 10. Frame numbers scale with the frame rate (`lookahead_frames`); everything is clamped to
    the motion. A local extremum needs a frame on each side: a plateau counts at its first frame.
    """
    positions = np.asarray(positions, np.float64)
    T = len(positions)
    j = JOINT_INDEX[joint]
    low, high, default = lookahead_frames(fps)
    first, last = start + low, min(start + high, T - 1)
    signals = np.stack([positions[:, j, 1], horizontal_distance_to_pelvis(positions, j)])
    names = ("height", "distance from the pelvis")
    if first <= last:
        t = np.arange(first, last + 1)
        current, before = signals[:, t], signals[:, t - 1]
        after = signals[:, np.minimum(t + 1, T - 1)]
        change = np.abs(current - signals[:, [start]])
        moved = change > LOOKAHEAD_MIN_CHANGE_M
        peak = (current > before) & (current >= after)
        trough = (current < before) & (current <= after)
        extremum = (peak | trough) & (t < T - 1) & moved
        window = f"frames {first}-{last}" if first < last else f"frame {first}"
        if extremum.any():
            column = int(np.argmax(extremum.any(axis=0)))
            s = int(np.argmax(extremum[:, column]))
            kind = "peaks" if peak[s, column] else "bottoms out"
            rule, detail = "extremum", f"its {names[s]} {kind}"
        elif moved.any():
            largest = np.where(moved, change, -np.inf).max(axis=0)
            column = best_frame(largest, largest=True)
            s = int(np.argmax(np.where(moved[:, column], change[:, column], -np.inf)))
            rule, detail = "largest", f"no extremum; its {names[s]} has changed most"
        else:
            column = s = None
        if column is not None:
            frame = first + column
            value, start_value = float(signals[s, frame]), float(signals[s, start])
            text = (f"{joint}'s next natural extremum after frame {start}, looking at {window}: "
                    f"{detail} at frame {frame} ({names[s]} {value:.2f} m, "
                    f"{value - start_value:+.2f} m from frame {start})")
            return Reached(start=start, frame=frame, rule=rule, signal=names[s], value=value,
                           start_value=start_value, window=(first, last), explanation=text)
        why = f"{joint} changes by at most {LOOKAHEAD_MIN_CHANGE_M * 100:.0f} cm in {window}"
        span = (first, last)
    else:
        why = f"the motion ends before frame {first}"
        span = None
    frame = min(start + default, T - 1)
    text = f"{why}, so the pose is reached {default} frames after frame {start}"
    if frame != start + default:
        text += f", clamped to the last frame {frame}"
    else:
        text += f", at frame {frame}"
    return Reached(start=start, frame=frame, rule="default", signal=None, value=None,
                   start_value=None, window=span, explanation=text)

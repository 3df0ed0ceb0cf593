"""Retiming, last: a plan's `speed` and `pause` statements as time warps (`edits.timewarp`), the
frame each input frame becomes, and the edit's trace (its warps and world goals) for writing it
back onto a source's own skeleton."""

from __future__ import annotations

import numpy as np

from ..constraints.plan import FixTarget, PauseTarget, PlaceTarget, Plan, RetimeTarget
from ..edits import apply_warp, frame_map, pause, retime
from ..io.trace import EditTrace, Goal
from ..motion import Motion
from .keyframes import GOAL_TARGETS, frames_of


def warps(plan: Plan):
    """The plan's `speed` and `pause` statements as time warps, last segment first so that earlier
    frame numbers stay valid: (warp, frames before it)."""
    n = plan.num_frames
    for c in sorted((c for c in plan.constraints if isinstance(c.target, (RetimeTarget, PauseTarget))), key=lambda c: -c.frames[0]):
        if isinstance(c.target, RetimeTarget):
            first, last = c.frames
            factor = c.target.factor if c.target.tempo == "faster" else 1.0 / c.target.factor
            warp = retime(n, first, last, factor)
        else:
            warp = pause(n, c.frames[0], c.target.frames)
        yield warp, n
        n = int(warp.shape[0])


def retime_motion(motion: Motion, plan: Plan, keyframes: np.ndarray):
    """Apply the plan's `speed` and `pause` statements; returns the motion, its keyframes and the
    input -> output frame map."""
    to_output = np.arange(plan.num_frames)
    for warp, n in warps(plan):
        motion = apply_warp(motion, warp)
        mapping = np.asarray(frame_map(warp, n))
        to_output = mapping[to_output]
        # a retime sets no pose: the keyframes stay the frames whose poses statements set (a
        # session keeps those in later edits; pinning a whole retimed segment would stiffen them)
        keyframes = mapping[keyframes]
    return motion, keyframes, to_output


def output_frames(plan: Plan) -> np.ndarray:
    """(input frames,) the frame of the edited motion that each input frame becomes, from the plan
    alone: what `ApplyResult.frame_map` holds."""
    to_output = np.arange(plan.num_frames)
    for warp, n in warps(plan):
        to_output = np.asarray(frame_map(warp, n))[to_output]
    return to_output


def edit_trace(plan: Plan, to_output: np.ndarray) -> EditTrace:
    """The plan's time warps and world goals (their frames in the edited motion)."""
    goals = []
    for c in plan.constraints:
        t = c.target
        if not isinstance(t, GOAL_TARGETS):
            continue
        frames = tuple(sorted({int(to_output[f]) for f in frames_of(c)}))
        if isinstance(t, PlaceTarget) and t.target_position is not None:
            goals.append(Goal(c.joints[0], frames, "place", t.target))
        else:
            goals.append(Goal(c.joints[0], frames, "fix" if isinstance(t, FixTarget) else "move"))
    return EditTrace(tuple(np.asarray(w) for w, _ in warps(plan)), tuple(goals))

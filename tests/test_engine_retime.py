"""The retiming stage (`meojax.engine.retime`): a plan's speed and pause statements as warps, the
frame map they give, and the edit's trace."""

from __future__ import annotations

import numpy as np
import pytest

from meojax.constraints import compile_program, resolve
from meojax.edits import apply_warp
from meojax.engine import retime
from meojax.language import parse

from _clips import clip


def _plan(body: str, name: str = "deepmimic:kick"):
    return resolve(compile_program(parse(f"load motion_0\n{body}\nsave motion_1\n")), clip(name))


PROGRAMS = [
    "translate right_wrist up at frame 10",
    "speed faster from frame 5 to frame 30",
    "speed slower by 1.5x from frame 10 to frame 30\npause at frame 40 for 6 frames",
    "pause at frame 3 for 2 frames\nspeed faster by 2x from frame 20 to frame 40\ntranslate left_wrist up at frame 25",
]


@pytest.mark.parametrize("body", PROGRAMS)
def test_the_motion_gets_the_length_the_plan_says_and_the_map_is_the_plans(body):
    plan = _plan(body)
    motion = clip("deepmimic:kick")
    keys = np.array([10, 25])
    out, moved, to_output = retime.retime_motion(motion, plan, keys)
    assert out.num_frames == plan.result_num_frames
    np.testing.assert_array_equal(to_output, retime.output_frames(plan))
    np.testing.assert_array_equal(moved, to_output[keys])
    assert (np.diff(to_output) >= 0).all() and to_output[0] == 0 and to_output[-1] == plan.result_num_frames - 1


def test_without_speed_or_pause_nothing_is_retimed():
    plan = _plan(PROGRAMS[0])
    motion = clip("deepmimic:kick")
    out, moved, to_output = retime.retime_motion(motion, plan, np.array([10]))
    assert out is motion and list(moved) == [10]
    np.testing.assert_array_equal(to_output, np.arange(motion.num_frames))
    assert list(retime.warps(plan)) == [] and retime.edit_trace(plan, to_output).warps == ()


def test_warps_run_last_segment_first_and_each_fits_the_motion_before_it():
    plan = _plan(PROGRAMS[3])
    warps = list(retime.warps(plan))
    assert [n for _, n in warps] == [47, 47 - 10] and len(warps) == 2
    for (warp, n), (_, after) in zip(warps, warps[1:]):
        assert int(warp.shape[0]) == after
    motion = clip("deepmimic:kick")
    for warp, n in warps:
        assert motion.num_frames == n
        motion = apply_warp(motion, warp)
    assert motion.num_frames == plan.result_num_frames


def test_the_trace_holds_the_warps_and_each_world_goal_at_its_output_frames():
    plan = _plan("speed faster from frame 0 to frame 20\ntranslate right_wrist up at frame 30\nfix left_ankle from frame 35 to frame 40\n"
                 "place left_wrist above head at frame 25\nplace right_ankle on ground at frame 44\nrotate left_knee flex at frame 30")
    to_output = retime.output_frames(plan)
    trace = retime.edit_trace(plan, to_output)
    assert len(trace.warps) == 1
    assert [(g.joint, g.kind, g.target) for g in trace.goals] == [
        ("right_wrist", "move", None), ("left_ankle", "fix", None), ("left_wrist", "place", "head"), ("right_ankle", "move", None)]
    assert trace.goals[0].frames == (int(to_output[30]),)
    assert trace.goals[1].frames == tuple(sorted({int(to_output[f]) for f in range(35, 41)}))

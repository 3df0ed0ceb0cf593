"""The constraint graph and its plan (meojax.constraints): moments on hand-made trajectories with
known answers, the `starting` look-ahead, errors that name lines and frames, amounts and body-frame
directions, the plan's windows and lengths, and every example of docs/language.md on real clips."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _shared import need_data

import meojax as mj
from meojax.constraints import (
    AtTiming, FixNode, MirrorNode, PauseNode, PlaceNode, RangeTiming, RetimeNode, RotateNode,
    StartingTiming, TranslateNode, compile_program, reached_frame, resolve, resolve_positions,
)
from meojax.constraints.moments import lookahead_frames
from meojax.constraints.plan import facing_from_positions
from meojax.kinematics import motion_positions
from meojax.errors import EditError
from meojax.motion import facing_angle
from meojax.skeleton import JOINT_INDEX, JOINT_LIMITS

J = JOINT_INDEX


def graph_of(*statements: str):
    text = "\n".join(("load motion_0", *statements, "save motion_1")) + "\n"
    return compile_program(mj.parse(text))


def plan_of(P, *statements: str, fps: float = 30.0, facing=None):
    facing = np.zeros(len(P)) if facing is None else facing
    return resolve_positions(graph_of(*statements), P, fps, facing)


def frames_of(P, *lets: str, fps: float = 30.0) -> dict[str, int]:
    """The frame of every moment, for `let` statements followed by a do-nothing-much edit."""
    plan = plan_of(P, *lets, "pause at start for 1 frames", fps=fps)
    return {name: m.frame for name, m in plan.moments.items()}


def still(T: int) -> np.ndarray:
    """(T, 22, 3) a body standing still: every joint at its own fixed place, pelvis at the origin."""
    rng = np.random.default_rng(0)
    P = np.broadcast_to(rng.uniform(-0.3, 0.3, (22, 3)) + [0, 1, 0], (T, 22, 3)).copy()
    P[:, J["pelvis"]] = [0.0, 1.0, 0.0]
    return P


# Moments ------------------------------------------------------------------------------------


def test_highest_and_lowest_go_to_the_earliest_tie():
    P = still(6)
    P[:, J["right_ankle"], 1] = [0.1, 0.5, 0.9, 0.4, 0.9, 0.1]
    frames = frames_of(P, "let top = when right_ankle highest", "let low = when right_ankle lowest")
    assert frames["top"] == 2 and frames["low"] == 0


def test_ties_within_float_noise_go_to_the_earliest_frame():
    P = still(5)
    P[:, J["head"], 1] = [1.0, 1.7, 1.7 + 1e-8, 1.7 - 1e-8, 1.0]
    assert frames_of(P, "let top = when head highest")["top"] == 1


def test_fastest_uses_central_differences_and_reports_metres_per_second():
    P = still(8)
    P[:, J["left_wrist"], 0] = [0, 0, 0, 0.1, 0.5, 0.6, 0.6, 0.6]
    plan = plan_of(P, "let fast = when left_wrist fastest", "pause at start for 1 frames", fps=30)
    fast = plan.moments["fast"]
    # central differences: frame 3 (0.5 - 0) / 2, frame 4 (0.6 - 0.1) / 2: a tie, to the earlier
    assert fast.frame == 3
    assert fast.value == pytest.approx(0.25 * 30)
    assert "7.50 m/s" in fast.explanation


def test_fastest_at_the_ends_uses_one_sided_differences():
    P = still(5)
    P[:, J["right_wrist"], 2] = np.arange(5) ** 2 * 0.01
    assert frames_of(P, "let fast = when right_wrist fastest")["fast"] == 4


def test_furthest_and_closest_measure_horizontal_distance_to_the_pelvis():
    P = still(5)
    P[:, J["pelvis"]] = [[0.0, 1.0, z] for z in (0.0, 0.1, 0.2, 0.3, 0.4)]  # walking forward
    wrist = P[:, J["pelvis"]] + [[0.2, 0, 0], [0.5, 0, 0], [0.3, 0.9, 0], [0.0, -0.5, 0.1],
                                 [0.0, 0.0, 0.3]]
    P[:, J["right_wrist"]] = wrist  # height changes are ignored: only x and z count
    frames = frames_of(P, "let far = when right_wrist furthest_from_body",
                       "let near = when right_wrist closest_to_body")
    assert (frames["far"], frames["near"]) == (1, 3)


def test_restrictions_before_after_between():
    P = still(10)
    P[:, J["right_ankle"], 1] = [0.9, 0.2, 0.3, 0.8, 0.1, 0.5, 0.7, 0.2, 0.75, 0.1]
    frames = frames_of(
        P,
        "let mid = frame 5",
        "let early = when right_ankle highest before mid",
        "let late = when right_ankle highest after mid",
        "let inner = when right_ankle highest between frame 4 and frame 6",
        "let edge = when right_ankle lowest between frame 7 and frame 9",
        "let strict = when right_ankle highest before frame 1",
    )
    assert frames["early"] == 0  # frames 0-4
    assert frames["late"] == 8  # frames 6-9
    assert frames["inner"] == 6  # 4, 5, 6 inclusive
    assert frames["edge"] == 9  # both ends included
    assert frames["strict"] == 0  # before 1: frame 0 only


def test_after_excludes_the_bound_and_before_too():
    P = still(4)
    P[:, J["head"], 1] = [1.0, 2.0, 1.5, 1.2]
    frames = frames_of(P, "let a = when head highest after frame 1",
                       "let b = when head highest before frame 1")
    assert (frames["frame 1"], frames["a"], frames["b"]) == (1, 2, 0)


def test_shifts_are_clamped_to_the_motion():
    P = still(10)
    P[:, J["head"], 1] = np.arange(10) * 0.1
    frames = frames_of(P, "let top = when head highest", "let late = top + 5", "let early = start - 3",
                       "let back = top - 4", "let mid = middle + 1")
    assert frames["top"] == 9 and frames["late"] == 9 and frames["early"] == 0
    assert frames["back"] == 5 and frames["mid"] == 6


def test_named_moments_chain_and_rename():
    P = still(12)
    P[:, J["left_ankle"], 1] = [0, 1, 0, 0, 0, 0, 2, 0, 0, 3, 0, 0]
    plan = plan_of(
        P, "let first = when left_ankle highest before frame 5",
        "let second = when left_ankle highest between first + 1 and frame 8",
        "let again = second", "translate left_ankle up at again",
    )
    frames = {name: m.frame for name, m in plan.moments.items()}
    assert frames["first"] == 1 and frames["first + 1"] == 2 and frames["second"] == 6
    assert frames["again"] == 6
    assert plan.constraints[0].frames == (6,)
    assert "between first + 1 (frame 2) and frame 8" in plan.moments["second"].explanation


def test_search_explanation_names_the_frames_and_the_value():
    P = still(90)
    P[:, J["right_ankle"], 1] = 0.1 + np.exp(-((np.arange(90) - 37) / 6.0) ** 2)
    plan = plan_of(P, "let kick = when right_ankle highest", "translate right_ankle up at kick")
    kick = plan.moments["kick"]
    assert kick.searched == (0, 89) and kick.frame == 37
    assert kick.explanation == "right_ankle highest over frames 0-89: frame 37 (height 1.10 m)"


# Errors -------------------------------------------------------------------------------------


def error_of(P, *statements: str) -> str:
    with pytest.raises(EditError) as info:
        plan_of(P, *statements)
    return str(info.value)


def test_a_frame_outside_the_motion_names_line_and_frames():
    message = error_of(still(10), "translate head up at frame 100")
    assert "line 2" in message and "frame 100" in message and "0-9" in message
    message = error_of(still(10), "let late = frame 10", "translate head up at late")
    assert "line 2" in message and "frame 10" in message and "0-9" in message


@pytest.mark.parametrize("search, frames", [
    ("when head highest before start", ["frame 0"]),
    ("when head highest after end", ["frame 9", "0-9"]),
    ("when head highest between frame 7 and frame 3", ["frame 7", "frame 3"]),
])
def test_an_empty_search_names_line_and_frames(search, frames):
    message = error_of(still(10), f"let m = {search}", "translate head up at m")
    assert "line 2" in message and "no frames" in message
    for frame in frames:
        assert frame in message


def test_an_empty_range_names_line_and_frames():
    message = error_of(still(10), "let a = frame 8", "fix left_ankle from a to frame 2")
    assert "line 3" in message and "frame 8" in message and "frame 2" in message


def test_a_single_frame_retime_and_overlapping_retimes_are_refused():
    message = error_of(still(20), "speed faster from frame 4 to frame 4")
    assert "line 2" in message and "frame 4" in message
    message = error_of(still(20), "speed faster from frame 0 to frame 10",
                       "speed slower from frame 5 to frame 15")
    assert "line 3" in message and "line 2" in message and "5-15" in message and "0-10" in message


def test_outward_on_the_midline_is_refused():
    with pytest.raises(EditError, match="line 2.*midline"):
        graph_of("translate head outward at start")


# The `starting` look-ahead -------------------------------------------------------------------


def bump(T: int, centre: float, width: float, height: float) -> np.ndarray:
    return height * np.exp(-((np.arange(T) - centre) / width) ** 2)


def test_starting_reaches_the_first_large_extremum():
    P = still(80)
    y = 0.1 + bump(80, 16, 1.5, 0.05) + bump(80, 32, 4.0, 0.3)  # a 5 cm wiggle, then a lift
    P[:, J["right_ankle"], 1] = y
    reached = reached_frame(P, "right_ankle", 10, 30.0)
    assert reached.rule == "extremum" and reached.frame == 32 and reached.signal == "height"
    assert reached.window == (15, 40)
    plan = plan_of(P, "translate right_ankle up starting frame 10")
    assert plan.constraints[0].frames == (10, 32) and plan.constraints[0].timing == "starting"
    assert plan.constraints[0].target.frames == (32,)


def test_starting_counts_troughs_and_horizontal_extrema():
    P = still(60)
    P[:, J["left_wrist"], 1] = 1.0 - bump(60, 20, 3.0, 0.3)  # drops
    assert reached_frame(P, "left_wrist", 5, 30.0).frame == 20
    P = still(60)
    P[:, J["left_wrist"]] = [0.1, 1.0, 0.0]
    P[:, J["left_wrist"], 0] += bump(60, 25, 4.0, 0.4)  # reaches out sideways
    reached = reached_frame(P, "left_wrist", 5, 30.0)
    assert reached.frame == 25 and reached.signal == "distance from the pelvis"


def test_starting_without_an_extremum_takes_the_largest_change():
    P = still(80)
    P[:, J["right_wrist"], 1] = 1.0 + 0.01 * np.arange(80)  # a steady rise: no extremum
    reached = reached_frame(P, "right_wrist", 10, 30.0)
    assert reached.rule == "largest" and reached.frame == 40  # the end of the 5-30 frame window


def test_starting_without_a_large_change_takes_ten_frames():
    P = still(80)
    P[:, J["right_wrist"], 1] = 1.0 + bump(80, 20, 3.0, 0.08)  # an extremum, but only 8 cm
    reached = reached_frame(P, "right_wrist", 10, 30.0)
    assert reached.rule == "default" and reached.frame == 20
    assert reached_frame(P, "right_wrist", 75, 30.0).frame == 79  # clamped; no window left
    assert reached_frame(P, "right_wrist", 75, 30.0).window is None


def test_starting_scales_its_frames_with_the_frame_rate():
    assert lookahead_frames(30.0) == (5, 30, 10)
    assert lookahead_frames(60.0) == (10, 60, 20)
    assert lookahead_frames(30.0012) == (5, 30, 10)
    P = still(200)
    assert reached_frame(P, "head", 10, 60.0).frame == 30
    P[:, J["head"], 1] = 1.5 + bump(200, 15, 1.0, 0.3)  # 5 frames after M: inside at 30, not at 60
    assert reached_frame(P, "head", 10, 30.0).frame == 15
    assert reached_frame(P, "head", 10, 60.0).rule == "default"


# The graph ----------------------------------------------------------------------------------


def test_amounts_take_the_documented_defaults():
    graph = graph_of(
        "rotate right_knee flex slightly at start", "rotate right_knee flex at start",
        "rotate right_hip flex a_lot at start", "rotate left_elbow flex by 40deg at end",
        "translate head up slightly at start", "translate head up at start",
        "translate head up a_lot at start", "translate head up by 12cm at start",
        "place left_wrist above head at start", "place left_wrist on right_wrist at start",
        "place left_foot above ground by 5cm at end",
        "speed faster from start to end", "speed slower a_lot from start to end",
    )
    c = graph.constraints
    assert [n.fraction for n in c[:3]] == [0.25, 0.5, 0.85] and c[3].degrees == 40.0
    assert c[3].fraction is None and c[0].degrees is None
    assert [n.metres for n in c[4:8]] == pytest.approx([0.10, 0.25, 0.40, 0.12])
    assert [n.clearance_m for n in c[8:11]] == pytest.approx([0.25, 0.0, 0.05])
    assert c[10].target == "ground"
    assert (c[11].factor, c[11].duration_scale) == pytest.approx((1.5, 1 / 1.5))
    assert (c[12].factor, c[12].duration_scale) == (2.0, 2.0)
    assert [type(n) for n in c] == [RotateNode] * 4 + [TranslateNode] * 4 + [PlaceNode] * 3 + [RetimeNode] * 2


def test_nodes_record_their_line_statement_and_dependencies():
    graph = graph_of(
        "let kick = when right_ankle highest",
        "let guard = when left_wrist highest after kick + 5",
        "place left_wrist in_front_of head from kick + 5 to end",
        "fix left_ankle throughout", "pause at guard for 10 frames", "mirror left_arm",
        "translate right_ankle up starting kick",
    )
    place, fix, pause, mirror, translate = graph.constraints
    assert place.line == 4 and place.depends_on == ("kick + 5", "end")
    assert place.timing == RangeTiming(first="kick + 5", last="end")
    assert place.statement == "place left_wrist in_front_of head from kick + 5 to end"
    assert isinstance(fix, FixNode) and fix.range == RangeTiming(first="start", last="end")
    assert isinstance(pause, PauseNode) and pause.moment == "guard" and pause.frames == 10
    assert isinstance(mirror, MirrorNode) and mirror.source == "right_arm"
    assert mirror.range == RangeTiming(first="start", last="end") and mirror.joints[-1] == "left_wrist"
    assert translate.timing == StartingTiming(moment="kick")
    moments = graph.moments
    assert moments["guard"].depends_on == ("kick + 5",) and moments["kick + 5"].depends_on == ("kick",)
    assert moments["kick + 5"].line == 3  # first used by the let on line 3
    order = graph.dependency_order()
    assert order.index("kick") < order.index("kick + 5") < order.index("guard")
    assert moments["kick"].bound_by_let and not moments["kick + 5"].bound_by_let


def test_at_timing_names_its_moment_node():
    (node,) = graph_of("rotate left_shoulder abduct at middle").constraints
    assert node.timing == AtTiming(moment="middle") and node.depends_on == ("middle",)


# The plan -----------------------------------------------------------------------------------


@pytest.mark.parametrize("direction, facing, expected", [
    ("up", 0.0, (0, 1, 0)), ("down", 1.0, (0, -1, 0)),
    ("forward", 0.0, (0, 0, 1)), ("forward", math.pi / 2, (1, 0, 0)),
    ("backward", math.pi / 2, (-1, 0, 0)),
    ("left", 0.0, (1, 0, 0)), ("left", math.pi / 2, (0, 0, -1)), ("right", 0.0, (-1, 0, 0)),
])
def test_translate_directions_are_in_the_body_frame(direction, facing, expected):
    P = still(3)
    plan = plan_of(P, f"translate head {direction} by 10cm at frame 1", facing=np.full(3, facing))
    target = plan.constraints[0].target
    np.testing.assert_allclose(target.unit[0], expected, atol=1e-12)
    np.testing.assert_allclose(target.current[0], P[1, J["head"]])
    np.testing.assert_allclose(target.target[0], P[1, J["head"]] + 0.1 * np.array(expected), atol=1e-12)


@pytest.mark.parametrize("joint, direction, x", [
    ("left_wrist", "outward", 1), ("left_wrist", "inward", -1),
    ("right_ankle", "outward", -1), ("right_ankle", "inward", 1),
])
def test_outward_points_away_from_the_midline(joint, direction, x):
    plan = plan_of(still(3), f"translate {joint} {direction} at start")
    np.testing.assert_allclose(plan.constraints[0].target.unit[0], (x, 0, 0), atol=1e-12)


def test_a_translated_range_has_a_target_on_every_frame():
    P = still(6)
    facing = np.linspace(0, math.pi / 2, 6)
    plan = plan_of(P, "translate pelvis forward from frame 1 to frame 4", facing=facing)
    target = plan.constraints[0].target
    assert target.frames == (1, 2, 3, 4) and target.target.shape == (4, 3)
    np.testing.assert_allclose(target.unit[-1], (math.sin(facing[4]), 0, math.cos(facing[4])))


def test_rotate_reports_fraction_and_limit():
    plan = plan_of(still(3), "rotate right_knee flex a_lot at frame 2")
    target = plan.constraints[0].target
    assert target.fraction == 0.85 and target.limit_deg == JOINT_LIMITS[("right_knee", "flex")].limit_deg
    assert "0.85 of the way" in plan.constraints[0].description


def test_place_reports_relation_and_current_offsets():
    P = still(3)
    P[:, J["right_wrist"]] = [0.05, 1.2, 0.0]
    P[:, J["head"]] = [0.0, 1.6, 0.0]
    plan = plan_of(P, "place right_wrist above head at end")
    c = plan.constraints[0]
    assert c.target.relation == "above" and c.target.target == "head" and c.target.clearance_m == 0.25
    np.testing.assert_allclose(c.target.target_position[0], (0, 1.6, 0))
    assert "-0.40 m above head" in c.description


def test_windows_merge_and_clip_and_lengths_add_up():
    plan = plan_of(
        still(100), "translate head up at frame 5", "fix left_ankle from frame 20 to frame 30",
        "speed slower by 1.5x from frame 60 to frame 80", "pause at frame 95 for 12 frames",
    )
    assert plan.transition_frames == 15
    assert plan.window() == ((0, 99),)
    assert plan.window(0) == ((5, 5), (20, 30), (60, 80), (95, 95))
    assert plan.window(3) == ((2, 8), (17, 33), (57, 83), (92, 98))
    assert plan.edited_frames() == (5, *range(20, 31), *range(60, 81), 95)
    retime = plan.constraints[2]
    assert (retime.target.old_frames, retime.target.new_frames) == (20, 30)
    assert plan.result_num_frames == 100 + 10 + 12
    mask = plan.window_mask(3)
    assert mask.sum() == 7 + 17 + 27 + 7 and mask[2] and not mask[1]


def test_faster_shortens_by_one_over_the_factor():
    plan = plan_of(still(50), "speed faster a_lot from frame 10 to frame 40")
    target = plan.constraints[0].target
    assert (target.old_frames, target.new_frames) == (30, 15) and plan.result_num_frames == 35
    assert "Result: 35 frames" in plan.explain()


def test_explain_names_the_frames_the_joints_and_the_amounts():
    P = still(90)
    P[:, J["right_ankle"], 1] = 0.1 + bump(90, 37, 6.0, 1.0)
    text = plan_of(P, "let kick = when right_ankle highest",
                   "translate right_ankle up a_lot at kick").explain()
    assert "right_ankle highest over frames 0-89: frame 37" in text
    assert "right_ankle moves 0.40 m up, at frame 37" in text
    assert "frames 22-52" in text and "90 frames" in text


# Every example of docs/language.md on a real clip --------------------------------------------

DOC_EXAMPLES = {  # name -> (clip, program): load / save rewritten to a program outside a session
    "kick higher": ("kick", """\
let kick = when right_ankle highest
translate right_ankle up a_lot at kick"""),
    "kick faster": ("kick", """\
let kick = when right_ankle highest
speed faster from start to kick"""),
    "guard after the kick": ("kick", """\
let kick = when right_ankle highest
place left_wrist in_front_of head from kick + 5 to end
place right_wrist in_front_of head from kick + 5 to end"""),
    "knee to chest": ("jump", """\
let top = when pelvis highest
rotate right_hip flex a_lot at top
rotate right_knee flex a_lot at top"""),
    "arms out": ("jump", """\
let top = when pelvis highest
rotate left_shoulder abduct a_lot at top
rotate right_shoulder abduct a_lot at top"""),
    "hand above head": ("punch", "place right_wrist above head at end"),
    "cover before the punch": ("punch", """\
let punch = when right_wrist furthest_from_body
place left_wrist in_front_of head from punch - 20 to punch"""),
    "foot planted": ("walk", "fix left_ankle throughout"),
    "get lower": ("walk", "translate pelvis down throughout"),
    "stop at frame 50": ("punch", "pause at frame 50 for 30 frames"),
    "lift right here": ("kick", "translate right_ankle up starting frame 42"),
    "mirror the punch": ("punch", "mirror left_arm throughout"),
    "exact amounts": ("kick", """\
translate right_wrist up by 12cm at frame 30
rotate left_elbow flex by 40deg at end
speed slower by 1.5x from frame 10 to frame 40"""),
}


@pytest.fixture(scope="module")
def clips():
    need_data("deepmimic")
    return {name: mj.load(f"deepmimic:{name}") for name in ("kick", "jump", "punch", "walk")}


@pytest.mark.parametrize("name", DOC_EXAMPLES)
def test_doc_examples_resolve_on_real_clips(name, clips):
    clip, body = DOC_EXAMPLES[name]
    motion = clips[clip]
    plan = resolve(graph_of(*body.splitlines()), motion)
    assert plan.num_frames == motion.num_frames and plan.fps == motion.fps
    assert len(plan.constraints) == len(body.splitlines()) - body.count("let ")
    text = plan.explain()
    for constraint in plan.constraints:
        assert f"line {constraint.line}: {constraint.statement}" in text
        first, last = constraint.span
        assert 0 <= first <= last < motion.num_frames
        assert (f"frame {first}" in text) or (f"frames {first}-" in text)
    for moment in plan.moments.values():
        assert 0 <= moment.frame < motion.num_frames
        assert f"frame {moment.frame}" in text


def test_positions_and_facing_agree_with_the_jax_kernels(clips):
    motion = clips["kick"]
    positions = motion_positions(motion)
    np.testing.assert_allclose(positions, mj.joint_positions(motion), atol=1e-5)
    facing = np.asarray(facing_angle(motion))
    np.testing.assert_allclose(np.angle(np.exp(1j * (facing_from_positions(positions) - facing))), 0,
                               atol=1e-4)


def test_the_kick_is_found_where_the_foot_is_highest(clips):
    motion = clips["kick"]
    plan = resolve(graph_of(*DOC_EXAMPLES["kick higher"][1].splitlines()), motion)
    P = motion_positions(motion)
    kick = plan.moments["kick"].frame
    assert kick == int(np.argmax(P[:, J["right_ankle"], 1]))
    target = plan.constraints[0].target
    np.testing.assert_allclose(target.target[0] - target.current[0], (0, 0.4, 0), atol=1e-9)
    assert f"right_ankle highest over frames 0-{motion.num_frames - 1}: frame {kick}" in plan.explain()

"""The statements of MEO version 2 on real clips: `turn` and `lean` act in the character's frame by
the angle asked, `scale` scales a movement about its own smooth path (laws: by 1x changes nothing,
twice by a is once by a², the joints not named keep their poses, planted feet stay planted), `scale
path` lengthens the walk with its steps, and the moments read from foot contacts and seconds."""

from __future__ import annotations

import numpy as np
import pytest

import meojax as mj
from meojax.constraints import compile_program, resolve
from meojax.constraints.moments import foot_contacts
from meojax.errors import EditError
from meojax.kinematics import forward_kinematics, motion_positions
from meojax.language import parse
from meojax.skeleton import JOINT_INDEX as J, SMPL22

from _clips import clip


def edit(motion: mj.Motion, *statements: str) -> mj.Motion:
    program = "load motion_0\n" + "\n".join(statements) + "\nsave motion_1\n"
    return mj.apply(program, motion, infill="spline").motion


def plan(motion: mj.Motion, *statements: str):
    program = "load motion_0\n" + "\n".join(statements) + "\nsave motion_1\n"
    return resolve(compile_program(parse(program)), motion)


def world_rotations(m: mj.Motion) -> np.ndarray:
    return np.asarray(forward_kinematics(SMPL22, m.rotations, m.root)[0], np.float64)


def facing(P: np.ndarray) -> np.ndarray:
    """(T, 3) the character's horizontal forward axis, from the hips (left hip to right hip x up)."""
    across = P[:, J["left_hip"]] - P[:, J["right_hip"]]
    forward = np.cross(across, [0.0, 1.0, 0.0])
    forward[:, 1] = 0
    return forward / np.linalg.norm(forward, axis=-1, keepdims=True)


def planted_drift(source: mj.Motion, edited: mj.Motion, P_goal: np.ndarray | None = None) -> float:
    """The farthest an ankle of `edited` is from where it should be (the source's, or `P_goal`'s)
    on the frames where the source plants that foot."""
    P0, P = motion_positions(source), motion_positions(edited)
    goal = P0 if P_goal is None else P_goal
    worst = 0.0
    for side in ("left", "right"):
        planted = foot_contacts(P0, f"{side}_ankle", source.fps)
        a = J[f"{side}_ankle"]
        if planted.any():
            worst = max(worst, float(np.linalg.norm(P[planted, a] - goal[planted, a], axis=-1).max()))
    return worst


# --------------------------------------------------------------------------- turn, lean


@pytest.mark.parametrize("direction, axis, sign", [("left", "up", 1), ("right", "up", -1), ("up", "left", -1), ("down", "left", 1)])
def test_a_head_turn_turns_the_head_about_the_characters_axis_by_the_angle(direction, axis, sign):
    """`turn head left by 35deg`: the head's world rotation is the source's turned 35 degrees about
    the vertical, toward the character's own left (+ about up); up / down about its left axis."""
    src = clip("deepmimic:walk")
    out = edit(src, f"turn head {direction} by 35deg throughout")
    R0, R = world_rotations(src)[:, J["head"]], world_rotations(out)[:, J["head"]]
    fwd = facing(motion_positions(src))
    ax = {"up": np.tile([0.0, 1.0, 0.0], (len(fwd), 1)), "left": np.cross([0.0, 1.0, 0.0], fwd)}[axis]
    delta = R @ np.swapaxes(R0, -1, -2)
    # the turn's axis and angle, from the rotation matrix
    angle = np.degrees(np.arccos(np.clip((np.trace(delta, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    w = np.stack([delta[:, 2, 1] - delta[:, 1, 2], delta[:, 0, 2] - delta[:, 2, 0], delta[:, 1, 0] - delta[:, 0, 1]], -1)
    w /= np.linalg.norm(w, axis=-1, keepdims=True)
    np.testing.assert_allclose(angle, 35.0, atol=0.5)
    assert (np.sum(w * ax, -1) * sign > 0.95).all()  # the body's axis within about 18 degrees
    P0, P = motion_positions(src), motion_positions(out)
    assert np.abs(P[:, : J["head"]] - P0[:, : J["head"]]).max() < 1e-5  # the rest of the body stays


def test_a_lean_forward_tips_the_chest_toward_the_facing_and_leaves_the_legs():
    src = clip("deepmimic:walk")
    out = edit(src, "lean forward by 20deg throughout")
    P0, P = motion_positions(src), motion_positions(out)
    up0, up = P0[:, J["neck"]] - P0[:, J["spine3"]], P[:, J["neck"]] - P[:, J["spine3"]]
    fwd = facing(P0)
    tilt0 = np.degrees(np.arctan2(np.sum(up0 * fwd, -1), up0[:, 1]))
    tilt = np.degrees(np.arctan2(np.sum(up * fwd, -1), up[:, 1]))
    np.testing.assert_allclose(tilt - tilt0, 20.0, atol=1.0)  # the chest's top bone turns the whole lean
    legs = [J[n] for n in ("pelvis", "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle")]
    assert np.abs(P[:, legs] - P0[:, legs]).max() < 1e-5


def test_turning_left_then_right_by_the_same_angle_gives_the_source_back():
    src = clip("deepmimic:kick")
    out = edit(src, "turn neck left by 40deg throughout", "turn neck right by 40deg throughout")
    assert np.abs(motion_positions(out) - motion_positions(src)).max() < 1e-4


# --------------------------------------------------------------------------- scale


def test_scale_by_1x_changes_nothing():
    src = clip("deepmimic:walk")
    for part in ("arms", "body", "path", "pelvis"):
        out = edit(src, f"scale {part} by 1x throughout")
        assert np.array_equal(np.asarray(out.rotations), np.asarray(src.rotations)), part
        assert np.array_equal(np.asarray(out.root), np.asarray(src.root)), part


def test_scaling_twice_by_a_is_scaling_once_by_a_squared():
    src = clip("deepmimic:walk")
    twice = edit(edit(src, "scale arms by 1.3x throughout"), "scale arms by 1.3x throughout")
    once = edit(src, "scale arms by 1.69x throughout")
    assert np.abs(motion_positions(twice) - motion_positions(once)).max() < 0.008  # within millimetres


def test_a_bigger_arm_swing_swings_the_arms_more_and_leaves_the_rest():
    src = clip("deepmimic:walk")
    out = edit(src, "scale arms by 1.5x throughout")
    P0, P = motion_positions(src), motion_positions(out)
    for wrist in ("left_wrist", "right_wrist"):
        swing0 = np.ptp(np.sum((P0[:, J[wrist]] - P0[:, 0]) * facing(P0), -1))
        swing = np.ptp(np.sum((P[:, J[wrist]] - P[:, 0]) * facing(P), -1))
        assert 1.2 < swing / swing0 < 1.7, wrist  # the shoulder, elbow and wrist scale; the spine does not
    rest = [j for j in range(22) if SMPL22.names[j] not in
            ("left_collar", "left_shoulder", "left_elbow", "left_wrist", "right_collar", "right_shoulder", "right_elbow", "right_wrist")]
    assert np.array_equal(np.asarray(out.rotations)[:, rest], np.asarray(src.rotations)[:, rest])


@pytest.mark.parametrize("part, factor", [("body", 1.6), ("pelvis", 2.0), ("legs", 1.5), ("body", 0.5)])
def test_planted_feet_stay_planted_when_a_movement_scales(part, factor):
    src = clip("deepmimic:walk")
    out = edit(src, f"scale {part} by {factor}x throughout")
    assert planted_drift(src, out) < 0.01  # within a centimetre of the source's plant
    if part == "pelvis":
        h0, h = motion_positions(src)[:, 0, 1], motion_positions(out)[:, 0, 1]
        assert 1.5 < np.std(h) / np.std(h0) < 2.1  # more bounce


def test_a_longer_path_covers_more_ground_with_its_steps_planted():
    """`scale path by 1.3x`: the pelvis travels 1.3 times as far, and each foot's plant is where the
    scaled floor puts it (the source's plant, 1.3 times as far from the start): no foot slides."""
    src = clip("deepmimic:walk")
    out = edit(src, "scale path by 1.3x throughout")
    P0, P = motion_positions(src), motion_positions(out)
    travel0, travel = (np.linalg.norm(Q[-1, 0, [0, 2]] - Q[0, 0, [0, 2]]) for Q in (P0, P))
    np.testing.assert_allclose(travel / travel0, 1.3, rtol=0.02)
    anchor = P0[0, 0] * [1, 0, 1]
    goal = anchor + (P0 - anchor) * [1.3, 1.0, 1.3]
    assert planted_drift(src, out, goal) < 0.01
    lowered = P0[:, 0, 1] - P[:, 0, 1]
    assert (lowered > -1e-5).all() and lowered.max() < 0.05  # a longer stride sits a little lower, never higher


# --------------------------------------------------------------------------- contacts, seconds, groups


def test_contacts_and_seconds_resolve_on_the_walk():
    src = clip("deepmimic:walk")
    planted = foot_contacts(motion_positions(src), "left_ankle", src.fps)
    landing = int(np.flatnonzero(planted[1:] & ~planted[:-1])[0]) + 1
    p = plan(src, "let l = when left_ankle lands", "let off = when right_ankle lifts", "pause at l for 0.5s",
             "fix left_ankle while left_ankle planted", "rotate knees flex at start + 0.2s")
    assert p.moments["l"].frame == landing
    assert not foot_contacts(motion_positions(src), "right_ankle", src.fps)[p.moments["off"].frame]
    pause, fix, left_knee, right_knee = p.constraints
    assert pause.target.frames == 15  # 0.5 s at 30 fps
    assert fix.frames == (landing, int(np.flatnonzero(planted)[-1]))
    assert left_knee.joints == ("left_knee",) and right_knee.joints == ("right_knee",)
    assert left_knee.frames == right_knee.frames == (6,)


def test_a_foot_that_never_lands_where_searched_is_an_error_that_says_where_it_is_planted():
    src = clip("deepmimic:walk")
    with pytest.raises(EditError, match=r"line 2 \(l\): the right foot never lands over frames 26-38 .*\(it is planted on frames 0-18\)"):
        plan(src, "let l = when right_ankle lands after frame 25", "pause at l for 3 frames")


def test_hands_on_hips_place_each_hand_on_its_own_hip():
    p = plan(clip("deepmimic:walk"), "place hands on hips at middle")
    assert [(c.joints[0], c.target.target) for c in p.constraints] == [("left_wrist", "left_hip"), ("right_wrist", "right_hip")]


# --------------------------------------------------------------------------- mirror body, two mirrors, a held head


def test_mirror_body_kicks_with_the_other_leg_and_twice_gives_the_motion_back():
    src = clip("deepmimic:kick")
    out = edit(src, "mirror body throughout")
    P0, P = motion_positions(src), motion_positions(out)
    kick = int(np.argmax(P0[:, J["right_ankle"], 1]))
    np.testing.assert_allclose(P[kick, J["left_ankle"], 1], P0[kick, J["right_ankle"], 1], atol=0.01)
    np.testing.assert_allclose(P[kick, J["right_ankle"], 1], P0[kick, J["left_ankle"], 1], atol=0.01)
    back = motion_positions(edit(out, "mirror body throughout"))
    assert np.abs(back - P0).max() < 0.02


def test_two_mirrors_swap_the_limbs():
    src = clip("deepmimic:punch")
    out = edit(src, "mirror left_arm throughout", "mirror right_arm throughout")
    once_left = edit(src, "mirror left_arm throughout")
    once_right = edit(src, "mirror right_arm throughout")
    q, ql, qr = (np.asarray(m.rotations) for m in (out, once_left, once_right))
    left = [J[n] for n in ("left_collar", "left_shoulder", "left_elbow", "left_wrist")]
    right = [J[n] for n in ("right_collar", "right_shoulder", "right_elbow", "right_wrist")]
    np.testing.assert_allclose(q[:, left], ql[:, left], atol=1e-6)
    np.testing.assert_allclose(q[:, right], qr[:, right], atol=1e-6)


def test_a_held_head_stays_where_it_was_though_the_body_travels():
    src = clip("deepmimic:walk")
    P = motion_positions(edit(src, "fix head throughout"))
    assert np.linalg.norm(P[:, J["head"]] - P[0, J["head"]], axis=-1).max() < 0.02

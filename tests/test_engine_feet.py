"""The engine's foot cleanup (`meojax.engine.feet`): which feet it locks, and its two laws on
real clips: a planted foot stays planted however the infill moved the leg, and a foot below the
floor comes up by just its depth."""

from __future__ import annotations

import numpy as np
import pytest

import meojax as mj
from meojax import rotations as rot
from meojax.constraints import compile_program, resolve
from meojax.kinematics import motion_positions
from meojax.engine import feet
from meojax.language import parse
from meojax.skeleton import FOOT_CONTACT_HEIGHT, JOINT_INDEX as J

from _clips import clip

CONTACT = FOOT_CONTACT_HEIGHT + 0.03
"""The contact height the rule is written with: 3 cm above the planted height."""


def _batch(m: mj.Motion) -> mj.Motion:
    return mj.Motion(m.root[None], m.rotations[None], m.fps)


def _ankle_speed(P: np.ndarray, fps: float, ankle: int) -> np.ndarray:
    return np.r_[0.0, np.linalg.norm(np.diff(P[:, ankle], axis=0), axis=-1) * fps]


def test_a_planted_foot_stays_planted_however_the_infill_moved_the_leg():
    """The foot cleanup's law: wherever the source plants a foot inside the infilled frames (the
    engine's rule: lowest foot joint on the floor, ankle slower than 0.5 m/s), the cleaned motion
    has that foot's ankle and toe joint where the source has them, though the infill turned every
    joint of both legs by 25 degrees there."""
    src = clip("deepmimic:walk")
    P, n = motion_positions(src), src.num_frames
    free = np.zeros(n, bool)
    free[8 : n - 8] = True
    q = np.asarray(src.rotations).copy()
    axis = np.array([0.3, 0.2, -0.2])
    turn = rot.axis_angle_to_quat(np.deg2rad(25.0) * axis / np.linalg.norm(axis))
    legs = [J[f"{s}_{n}"] for s in ("left", "right") for n in ("hip", "knee", "ankle")]
    q[np.ix_(free, legs)] = np.asarray(rot.quat_multiply(turn, q[np.ix_(free, legs)]))
    locks = feet.planted_feet(P, src.fps, np.ones(n, bool))[None]
    out = feet.clean_feet(_batch(src), _batch(src.replace(rotations=q)), locks, free[None])
    P_out = motion_positions(mj.Motion(out.root[0], out.rotations[0], src.fps))
    checked = 0
    for side in ("left", "right"):
        ankle, toe = J[f"{side}_ankle"], J[f"{side}_foot"]
        planted = free & (P[:, [ankle, toe], 1].min(1) < CONTACT) & (_ankle_speed(P, src.fps, ankle) < 0.5)
        checked += planted.sum()
        for j in (ankle, toe):
            miss = np.linalg.norm(P_out[planted, j] - P[planted, j], axis=-1)
            assert miss.max() < 1e-3, f"{side} joint {j} off its plant by {miss.max() * 100:.1f} cm"
    assert checked > 20


def test_a_foot_below_the_floor_is_lifted_by_just_its_depth():
    """The floor rule is continuous: inside the infilled frames, a foot whose lowest joint sinks
    d below the contact height comes up by d (no more, and from the first millimetre: a
    threshold would pop it), and a foot above it is left where it is. The pelvis sinks steadily
    by up to 4 cm, with no foot locked."""
    src = clip("deepmimic:walk")
    n = src.num_frames
    free = np.zeros(n, bool)
    free[2 : n - 2] = True
    sink = 0.04 * np.clip((np.arange(n) - 2) / (n - 5), 0, 1)
    root = np.asarray(src.root) - sink[:, None] * [0.0, 1.0, 0.0]
    sunk = src.replace(root=np.asarray(root, np.float32))
    out = feet.clean_feet(_batch(src), _batch(sunk), np.zeros((1, n, 2), bool), free[None])
    P_in, P_out = motion_positions(sunk), motion_positions(mj.Motion(out.root[0], out.rotations[0], src.fps))
    shallow = 0
    for side in ("left", "right"):
        joints = [J[f"{side}_ankle"], J[f"{side}_foot"]]
        low_in, low_out = P_in[:, joints, 1].min(1), P_out[:, joints, 1].min(1)
        depth = np.maximum(FOOT_CONTACT_HEIGHT - low_in, 0.0) * free
        shallow += ((depth > 0.004) & (depth < 0.01)).sum()
        np.testing.assert_allclose(low_out - low_in, depth, atol=2e-3)
    assert shallow >= 3, "the sweep must cover shallow depths"


def test_the_locked_feet_are_the_sources_planted_feet_on_free_frames_of_legs_left_alone():
    """`planted_feet` is the rule written out by hand (the oracle): lowest joint of the foot below
    the contact height, ankle slower than 0.5 m/s, on free frames only, never on an edited leg."""
    src = clip("deepmimic:walk")
    P = motion_positions(src)
    free = np.ones(src.num_frames, bool)
    free[:5] = False
    for legs in ((False, False), (True, False), (False, True)):
        got = feet.planted_feet(P, src.fps, free, legs)
        for k, side in enumerate(("left", "right")):
            ankle, toe = J[f"{side}_ankle"], J[f"{side}_foot"]
            want = free & (P[:, [ankle, toe], 1].min(1) < CONTACT) & (_ankle_speed(P, src.fps, ankle) < 0.5) & (not legs[k])
            np.testing.assert_array_equal(got[:, k], want)
    assert feet.planted_feet(P, src.fps, free, (False, False)).any(axis=0).all(), "the walk plants both feet"


@pytest.mark.parametrize("body, released, bent", [
    ("translate right_wrist up at frame 10", (), ()),
    ("translate pelvis left at frame 10", (), ()),
    ("translate left_ankle up at frame 10", ((10, 0),), ()),
    ("rotate right_knee flex at frame 10", (), ((10, 1),)),
    ("rotate right_hip flex at frame 10", ((10, 1),), ()),
    ("mirror right_leg from frame 3 to frame 20", tuple((f, 1) for f in range(3, 21)), ()),
    ("fix left_foot from frame 3 to frame 20\nspeed faster from frame 2 to frame 9", tuple((f, 0) for f in range(3, 21)), ()),
    ("speed faster from frame 2 to frame 9\npause at frame 12 for 3 frames", (), ()),
])
def test_the_frames_where_a_statement_moves_a_leg_or_bends_its_knee(body, released, bent):
    src = clip("deepmimic:walk")
    plan = resolve(compile_program(parse(f"load motion_0\n{body}\nsave motion_1\n")), src)
    for got, want in ((feet.released_frames(plan, src.num_frames), released), (feet.bent_knees(plan, src.num_frames), bent)):
        expected = np.zeros((src.num_frames, 2), bool)
        for f, k in want:
            expected[f, k] = True
        np.testing.assert_array_equal(got, expected)


def test_a_plant_holding_a_frame_where_the_program_moves_that_leg_is_not_locked():
    """`foot_locks`: the source's plants, less the runs in which the program moves the leg; the
    other foot's plants and the same foot's other plants stay locked."""
    src = clip("deepmimic:walk")
    P = motion_positions(src)
    planted = feet.held_plants(P, src.fps, feet.planted_feet(P, src.fps, np.ones(src.num_frames, bool)))
    f = int(np.flatnonzero(planted[:, 0])[len(np.flatnonzero(planted[:, 0])) // 2])
    plan = resolve(compile_program(parse(f"load motion_0\nrotate left_hip flex at frame {f}\nsave motion_1\n")), src)
    locks = feet.foot_locks(plan, P, src.fps)
    np.testing.assert_array_equal(locks[:, 1], planted[:, 1])
    assert not locks[f, 0] and locks[:, 0].any() and (locks[:, 0] <= planted[:, 0]).all()


def test_a_plant_the_program_touches_only_at_its_first_frame_stays_locked_on_the_rest():
    """A leg turned up to the frame its foot lands (a tuck that ends on the touchdown) does not
    free that foot for the whole plant after it: the plant is locked from the next frame on, and
    still free where the turn reaches into its middle or a statement moves the foot itself."""
    src = clip("deepmimic:walk")
    P = motion_positions(src)
    planted = feet.held_plants(P, src.fps, feet.planted_feet(P, src.fps, np.ones(src.num_frames, bool)))
    a = int(np.flatnonzero(planted[1:, 0] & ~planted[:-1, 0])[0]) + 1  # the left foot's landing, and the plant after it
    b = a + int(np.argmin(planted[a:, 0])) - 1 if not planted[a:, 0].all() else src.num_frames - 1
    assert a > 5 and b - a > 4 * feet.EDGE_SECONDS * src.fps, "the walk's left foot lands and stays a while"
    for last, locked in ((a, np.arange(a + 1, b + 1)), ((a + b) // 2, np.array([], int))):
        plan = resolve(compile_program(parse(f"load motion_0\nrotate left_hip flex from frame {a - 5} to frame {last}\nsave motion_1\n")), src)
        locks = feet.foot_locks(plan, P, src.fps)
        np.testing.assert_array_equal(np.flatnonzero(locks[a: b + 1, 0]) + a, locked)
        np.testing.assert_array_equal(locks[b + 1:], planted[b + 1:])
        np.testing.assert_array_equal(locks[:, 1], planted[:, 1])
    # a statement that says where the foot lands moves the plant itself: all of it is free
    plan = resolve(compile_program(parse(f"load motion_0\ntranslate left_ankle outward at frame {a}\nsave motion_1\n")), src)
    assert not feet.foot_locks(plan, P, src.fps)[a: b + 1, 0].any()


def test_nothing_free_is_nothing_changed():
    src = _batch(clip("deepmimic:walk"))
    assert feet.clean_feet(src, src, np.ones((1, src.num_frames, 2), bool), np.zeros((1, src.num_frames), bool)) is src


# --------------------------------------------------------------------------- laws of whole edits


def _planted(m: mj.Motion) -> np.ndarray:
    P = motion_positions(m)
    return feet.planted_feet(P, m.fps, np.ones(m.num_frames, bool))


def _edit(body: str, m: mj.Motion, infill: str = "spline"):
    return mj.apply(f"load motion_0\nlet top = when pelvis highest\nlet land = when pelvis lowest after top\n{body}\nsave motion_1", m, infill=infill)


@pytest.mark.parametrize("name", ["deepmimic:walk", "deepmimic:kick"])
@pytest.mark.parametrize("timing", ["throughout", "at middle", "from start + 10 to middle"])
def test_moving_the_pelvis_sideways_keeps_every_planted_foot(name, timing):
    """After `translate pelvis left`, every frame where the source plants a foot has that foot's
    ankle and toe within 1 cm of the source's (the legs bend to keep them; before, they slid
    with the pelvis, 20 cm), while the pelvis went 20 cm to the character's left at the keyframes."""
    src = clip(name)
    res = _edit(f"translate pelvis left by 20cm {timing}", src)
    P0, P1 = motion_positions(src), motion_positions(res.motion)
    planted = _planted(src)
    for k, joints in enumerate(feet.FEET):
        miss = np.linalg.norm(P1[planted[:, k]][:, list(joints)] - P0[planted[:, k]][:, list(joints)], axis=-1)
        assert miss.max() < 0.01, f"foot {k} slid {miss.max() * 100:.1f} cm"
    _, left = mj.motion.body_axes_from_positions(P0[res.keyframes])
    moved = np.sum((P1[res.keyframes, 0] - P0[res.keyframes, 0]) * left, axis=-1)
    np.testing.assert_allclose(moved, 0.20, atol=0.01)


@pytest.mark.parametrize("body", ["rotate left_knee flex at land", "rotate left_knee flex at land\nrotate right_knee flex at land"])
def test_a_knee_bend_at_the_landing_lowers_the_body_and_keeps_the_feet(body):
    """A knee bent on a planted foot (the landing of the jump) keeps that foot where it was, within
    1 cm, and brings the pelvis down instead (before: the feet came 12 cm off the floor)."""
    src = clip("deepmimic:jump")
    res = _edit(body, src)
    land = res.keyframes[0]
    P0, P1 = motion_positions(src), motion_positions(res.motion)
    for joints in feet.FEET:
        np.testing.assert_allclose(P1[land, list(joints)], P0[land, list(joints)], atol=0.01)
    assert P1[land, 0, 1] < P0[land, 0, 1] - 0.05
    knee = J["left_knee"]
    assert not np.allclose(res.motion.rotations[land, knee], src.rotations[land, knee], atol=1e-3), "the knee bends"


def _tuck_is_grounded(infill: str):
    src = clip("deepmimic:jump")
    body = "\n".join(f"rotate {s}_{j} flex a_lot at top" for s in ("left", "right") for j in ("hip", "knee"))
    res = _edit(body, src, infill)
    P0, P1 = motion_positions(src), motion_positions(res.motion)
    planted = _planted(src)
    window = res.plan.window_mask()
    assert (planted.any(1) & window).any(), "the window holds the take-off or the touchdown"
    for k, joints in enumerate(feet.FEET):
        rise = P1[planted[:, k]][:, list(joints), 1].min(1) - P0[planted[:, k]][:, list(joints), 1].min(1)
        assert np.abs(rise).max() < 0.01, f"foot {k} {rise.max() * 100:.1f} cm off the floor where the source plants it"
    top = res.keyframes[0]
    assert P1[top, J["left_ankle"], 1] - P1[top, 0, 1] > P0[top, J["left_ankle"], 1] - P0[top, 0, 1] + 0.1, "the legs tuck"


def test_the_feet_are_on_the_floor_at_touchdown_after_a_tuck():
    """A tuck at the top of the jump (both hips and knees flexed a lot): wherever the source plants
    a foot, the edited foot is within 1 cm of the source's height (before: up to 29 cm up, the
    locks skipped the edited legs everywhere)."""
    _tuck_is_grounded("spline")


def test_the_feet_are_on_the_floor_at_touchdown_after_a_tuck_with_the_diffusion_infill():
    _tuck_is_grounded("diffusion")


def test_a_statement_that_moves_a_planted_foot_still_moves_it():
    """The locks give way where the program moves the leg: `translate left_ankle up` at a frame
    the source plants the left foot lifts it, and `translate pelvis up` lifts both feet."""
    src = clip("deepmimic:walk")
    P0 = motion_positions(src)
    f = int(np.flatnonzero(_planted(src)[:, 0])[len(np.flatnonzero(_planted(src)[:, 0])) // 2])
    up = motion_positions(_edit(f"translate left_ankle up by 15cm at frame {f}", src).motion)
    assert up[f, J["left_ankle"], 1] > P0[f, J["left_ankle"], 1] + 0.12
    jump = motion_positions(_edit(f"translate pelvis up by 15cm at frame {f}", src).motion)
    assert jump[f, J["left_ankle"], 1] > P0[f, J["left_ankle"], 1] + 0.12

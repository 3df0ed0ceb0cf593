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
    out = feet.clean_feet(_batch(src), _batch(src.replace(rotations=q)), [P], free[None], (False, False))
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
    by up to 4 cm, with both legs marked edited so that no foot is planted."""
    src = clip("deepmimic:walk")
    n = src.num_frames
    free = np.zeros(n, bool)
    free[2 : n - 2] = True
    sink = 0.04 * np.clip((np.arange(n) - 2) / (n - 5), 0, 1)
    root = np.asarray(src.root) - sink[:, None] * [0.0, 1.0, 0.0]
    sunk = src.replace(root=np.asarray(root, np.float32))
    out = feet.clean_feet(_batch(src), _batch(sunk), [motion_positions(src)], free[None], (True, True))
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


@pytest.mark.parametrize("body, legs", [
    ("translate right_wrist up at frame 10", (False, False)),
    ("translate left_ankle up at frame 10", (True, False)),
    ("rotate right_knee flex at frame 10", (False, True)),
    ("mirror right_leg from frame 3 to frame 20", (False, True)),
    ("fix left_foot from frame 3 to frame 20\nspeed faster from frame 2 to frame 9", (True, False)),
    ("speed faster from frame 2 to frame 9\npause at frame 12 for 3 frames", (False, False)),
])
def test_a_statement_on_a_leg_leaves_that_foot_unlocked(body, legs):
    plan = resolve(compile_program(parse(f"load motion_0\n{body}\nsave motion_1\n")), clip("deepmimic:walk"))
    assert feet.edited_legs(plan) == legs


def test_nothing_free_is_nothing_changed():
    src = _batch(clip("deepmimic:walk"))
    assert feet.clean_feet(src, src, [motion_positions(clip("deepmimic:walk"))], np.zeros((1, src.num_frames), bool), (False, False)) is src

"""The engine end to end: properties of IK, retimes, pauses and the frames an edit leaves alone; bad
input; and the `edit` / `explain` commands. (The example programs of the language reference on
real clips: test_engine_examples.py.)
"""

from __future__ import annotations

import functools

import jax
import numpy as np
import pytest

import meojax as mj
from meojax import engine
from meojax.constraints.plan import TranslateTarget
from meojax.kinematics import motion_positions
from meojax.engine import apply
from meojax.metrics.fidelity import fidelity_checks
from meojax.motion import concatenate
from meojax.skeleton import JOINT_INDEX as J

from _clips import BANDAI, assert_finite, clip, positions
from _shared import need_data


def _limb(joint: str) -> tuple[str, str, str]:
    side, part = joint.split("_")
    return tuple(f"{side}_{n}" for n in (("shoulder", "elbow", "wrist") if part == "wrist" else ("hip", "knee", "ankle")))


# Kernels the matrix compiles already: one-frame IK on right_wrist and right_ankle, buckets 64 and 128.
IK_CASES = [
    ("deepmimic:kick", "right_wrist", ("up", "forward", "left")),
    ("deepmimic:kick", "right_ankle", ("forward", "up", "outward")),
    ("bandai:punch_normal_001", "right_wrist", ("up", "forward", "outward")),
    ("bandai:walk_normal_001", "right_ankle", ("up", "backward", "right")),
]


@pytest.mark.parametrize("clip_name, joint, directions", IK_CASES, ids=[f"{c}-{j}" for c, j, _ in IK_CASES])
def test_fk_after_an_edit_reaches_the_ik_target(clip_name, joint, directions):
    """FK of the edited motion puts the joint within 1 cm of the plan's target at the keyframe,
    wherever the target is within the limb's reach from its source pose."""
    motion = clip(clip_name)
    P = positions(clip_name)
    root_j, mid_j, end_j = (J[n] for n in _limb(joint))
    length = np.linalg.norm(P[0, mid_j] - P[0, root_j]) + np.linalg.norm(P[0, end_j] - P[0, mid_j])
    reached = 0
    for k, direction in enumerate(directions):
        frame = (k + 1) * motion.num_frames // (len(directions) + 1)
        result = apply(f"load motion_0\ntranslate {joint} {direction} by 8cm at frame {frame}\nsave motion_1\n", motion,
                       infill="spline")  # the keyframe is the engine's, whatever infills around it
        (c,) = result.plan.constraints
        assert isinstance(c.target, TranslateTarget) and c.target.frames == (frame,)
        target = c.target.target[0]
        assert result.keyframes == [frame]
        fk = np.asarray(mj.joint_positions(result.motion[frame]))[0, J[joint]]  # the JAX FK
        if np.linalg.norm(target - P[frame, root_j]) < length - 0.005:
            reached += 1
            assert np.linalg.norm(fk - target) < 0.01, (direction, frame, np.linalg.norm(fk - target))
    assert reached >= 2, "the cases should hold reachable targets"


RETIMES = [("deepmimic:punch", 10, 41), ("bandai:walk_normal_001", 20, 60)]


@pytest.mark.parametrize("clip_name, first, last", RETIMES)
def test_faster_then_slower_is_a_round_trip(clip_name, first, last):
    motion = clip(clip_name)
    T = motion.num_frames
    fast = apply(f"load motion_0\nspeed faster by 2x from frame {first} to frame {last}\nsave motion_1\n", motion)
    fm1 = fast.frame_map
    a, b = int(fm1[first]), int(fm1[last])
    assert abs((b - a) - (last - first) / 2) <= 1
    slow = apply(f"load motion_0\nspeed slower by 2x from frame {a} to frame {b}\nsave motion_1\n", fast.motion)
    assert abs(slow.motion.num_frames - T) <= 1
    for r, src in ((fast, motion), (slow, fast.motion)):
        assert all(c.passed for c in fidelity_checks(r, src))
    fm = slow.frame_map[fm1]  # input frame -> frame of the round trip
    outside = np.r_[0:first, last + 1:T]
    assert np.array_equal(fm[:first], np.arange(first))
    assert np.array_equal(fm[last + 1:], np.arange(last + 1, T) + slow.motion.num_frames - T)
    for field in ("root", "rotations"):
        back, orig = np.asarray(getattr(slow.motion, field)), np.asarray(getattr(motion, field))
        assert np.array_equal(back[fm[outside]], orig[outside]), field


PAUSES = [("deepmimic:kick", 10, 5), ("deepmimic:kick", 0, 12), ("deepmimic:kick", 46, 7), ("bandai:walk_normal_001", 50, 30)]


@pytest.mark.parametrize("clip_name, frame, hold", PAUSES)
def test_pause_adds_exactly_its_frames(clip_name, frame, hold):
    motion = clip(clip_name)
    T = motion.num_frames
    result = apply(f"load motion_0\npause at frame {frame} for {hold} frames\nsave motion_1\n", motion)
    assert result.motion.num_frames == T + hold
    q, q0 = np.asarray(result.motion.rotations), np.asarray(motion.rotations)
    root, root0 = np.asarray(result.motion.root), np.asarray(motion.root)
    assert np.array_equal(q[frame:frame + hold + 1], np.broadcast_to(q0[frame], (hold + 1, *q0.shape[1:])))
    assert np.array_equal(root[frame:frame + hold + 1], np.broadcast_to(root0[frame], (hold + 1, 3)))
    ease = 4  # timewarp.pause's default ease
    before, after = np.arange(0, max(frame - ease, 0)), np.arange(frame + ease + 1, T)
    assert np.array_equal(q[before], q0[before]) and np.array_equal(q[after + hold], q0[after])
    assert np.array_equal(root[before], root0[before]) and np.array_equal(root[after + hold], root0[after])
    assert all(c.passed for c in fidelity_checks(result, motion))


@functools.lru_cache(maxsize=None)
def _long_motion() -> mj.Motion:
    parts = [clip(f"bandai:{n}") for n in BANDAI] + [clip("deepmimic:kick"), clip("deepmimic:walk")]
    motion = concatenate(parts * (1000 // sum(m.num_frames for m in parts) + 1))[:1000]
    assert motion.num_frames == 1000
    return motion


@pytest.mark.parametrize("statement", ["translate right_wrist up at frame 500", "rotate right_knee flex a_lot at frame 620"])
def test_frames_far_from_the_edit_are_bit_identical(statement):
    motion = _long_motion()
    # the engine's select, whatever the infiller (the diffusion infiller's own: tests/test_diffusion.py)
    result = apply(f"load motion_0\n{statement}\nsave motion_1\n", motion, infill="spline")
    assert result.motion.num_frames == 1000
    (first, last), = result.plan.window()
    assert last - first < 40
    q, q0 = np.asarray(result.motion.rotations), np.asarray(motion.rotations)
    root, root0 = np.asarray(result.motion.root), np.asarray(motion.root)
    far = ~result.plan.window_mask()
    assert np.array_equal(q[far], q0[far]) and np.array_equal(root[far], root0[far])
    changed = np.flatnonzero((q != q0).any(axis=(1, 2)) | (root != root0).any(axis=1))
    assert changed.size and first <= changed.min() and changed.max() <= last


def test_the_infiller_is_told_which_frames_are_padding():
    """Clips are padded to a length bucket with their last frame repeated; the problem says which
    frames those are (`InfillProblem.padding`), so the infiller need not take them for motion."""
    need_data("deepmimic")
    motion = mj.load("deepmimic:kick")
    seen = []

    @jax.tree_util.register_static
    class Record:
        def __call__(self, problem, key):
            jax.debug.callback(lambda p: seen.append(np.asarray(p)), problem.padding)
            return problem.source

    result = apply("load motion_0\ntranslate right_wrist up at frame 10\nsave motion_1\n", motion, infill=Record())
    n = engine.length_bucket(motion.num_frames)
    assert n > motion.num_frames and result.motion.num_frames == motion.num_frames
    np.testing.assert_array_equal(np.concatenate(seen).reshape(-1, n)[0], np.arange(n) >= motion.num_frames)


@pytest.mark.parametrize("infill", ["spline", "diffusion"])
def test_an_edit_at_the_clips_end_holds_to_its_last_frame(infill):
    """A clip padded to its length bucket does not snap back to its source pose after an edit
    two frames before its end: the padding is the clip's last frame as edited."""
    need_data("deepmimic")
    motion = mj.load("deepmimic:kick")
    T = motion.num_frames
    assert engine.length_bucket(T) > T
    result = apply(f"load motion_0\ntranslate right_wrist up by 20cm at frame {T - 3}\nsave motion_1\n", motion, infill=infill)
    moved = np.linalg.norm(np.asarray(motion_positions(result.motion)) - np.asarray(motion_positions(motion)), axis=-1)[:, J["right_wrist"]]
    assert moved[T - 3] == pytest.approx(0.2, abs=0.01)
    assert moved[T - 1] > 0.9 * moved[T - 3]


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("bad, line", [
    ("load motion_0\ntranslat right_wrist up at frame 3\nsave motion_1\n", 2),
    ("load motion_0\nrotate right_wrist up at frame 3\nsave motion_1\n", 2),
    ("load motion_0\ntranslate right_wrist up at frame 3\n", 0),
    ("load motion_0\ntranslate right_wrist up at kick\nsave motion_1\n", 2),
    ("load motion_0\ntranslate right_wrist up at frame\nsave motion_1\n", 2),
])
def test_a_program_that_does_not_parse_runs_nothing(monkeypatch, bad, line):
    ran = []
    for name in ("compile_program", "resolve", "solve_keyframes", "run_infill"):
        monkeypatch.setattr(engine, name, lambda *a, _n=name, **k: ran.append(_n))
    with pytest.raises(mj.DSLError) as e:
        apply(bad, clip("deepmimic:kick"))
    assert ran == []
    if line:
        assert e.value.line == line and str(e.value).startswith(f"line {line}, column ")
    with pytest.raises(Exception):  # the control: a good program does reach the spies (which break it)
        apply("load motion_0\ntranslate right_wrist up at frame 3\nsave motion_1\n", clip("deepmimic:kick"))
    assert ran and ran[0] == "compile_program"


@pytest.mark.parametrize("statement, frames", [
    ("translate right_wrist up at frame 47", ["frame 47", "0-46"]),
    ("pause at frame 99 for 3 frames", ["frame 99", "0-46"]),
    ("fix left_ankle from frame 3 to frame 60", ["frame 60", "0-46"]),
    ("speed faster from frame 40 to frame 10", ["frame 40", "frame 10"]),
])
def test_a_moment_outside_the_motion_is_an_edit_error(statement, frames):
    with pytest.raises(mj.EditError) as e:
        apply(f"load motion_0\n{statement}\nsave motion_1\n", clip("deepmimic:kick"))
    for text in frames:
        assert text in str(e.value)
    assert str(e.value).startswith("line 2")


def test_a_one_frame_motion_is_an_edit_error():
    with pytest.raises(mj.EditError, match=r"1 frame"):
        apply("load motion_0\ntranslate right_wrist up at start\nsave motion_1\n", clip("deepmimic:kick")[:1])


# --------------------------------------------------------------------------- the command line

KICK_HIGHER = """# "Can you get that kick higher?"
load motion_0
let kick = when right_ankle highest
translate right_ankle up a_lot at kick
save motion_1
"""


def test_cli_edit_and_explain(tmp_path, capsys):
    from meojax.cli.main import main

    need_data("deepmimic")
    program = tmp_path / "kick.meo"
    program.write_text(KICK_HIGHER)
    out = tmp_path / "edited.npz"
    assert main(["edit", "deepmimic:kick", "-p", str(program), "-o", str(out)]) == 0
    assert out.exists()
    edited = mj.load(out)
    assert edited.num_frames == 47
    assert_finite(edited)
    assert main(["explain", "deepmimic:kick", "-p", str(program)]) == 0
    text = capsys.readouterr().out
    assert "wrote" in text and "Motion: 47 frames" in text and "line 4: translate right_ankle up a_lot at kick" in text


def test_cli_malformed_program(tmp_path, capsys):
    from meojax.cli.main import main

    program = tmp_path / "bad.meo"
    program.write_text("load motion_0\ntranslate right_ankle upp at start\nsave motion_1\n")
    out = tmp_path / "edited.npz"
    for argv in (["edit", "deepmimic:kick", "-p", str(program), "-o", str(out)], ["explain", "deepmimic:kick", "-p", str(program)]):
        assert main(argv) == 2
        captured = capsys.readouterr()
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("meojax: error: ") and "line 2" in lines[0], captured.err
        assert captured.out == ""
    assert not out.exists() and list(tmp_path.iterdir()) == [program]


@pytest.mark.parametrize("statement", ["speed faster by 2x from frame 10 to frame 30", "pause at frame 10 for 5 frames"])
def test_a_retime_alone_runs_no_infill(statement):
    """A program that only retimes or pauses has no frame to infill: no infill kernel runs (nor
    compiles, which cold took longer than the edit), and the result is the one the infill's select
    would give, the source's frames warped."""
    need_data("deepmimic")
    motion = mj.load("deepmimic:punch")

    def never(problem, key):
        raise AssertionError("the infiller ran")

    program = f"load motion_0\n{statement}\nsave motion_1\n"
    alone = apply(program, motion, infill=never)
    spline = apply(program, motion, infill="spline")
    np.testing.assert_array_equal(np.asarray(alone.motion.rotations), np.asarray(spline.motion.rotations))
    np.testing.assert_array_equal(np.asarray(alone.motion.root), np.asarray(spline.motion.root))

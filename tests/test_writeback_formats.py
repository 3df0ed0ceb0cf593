"""Edits written back onto their source's own format: AMASS .npz (io.amass.save_amass_onto) and
DeepMimic clips (io.deepmimic.save_deepmimic_onto). A no-op gives the file back; an edit loads
again as the edited motion, and the frames it left alone keep the file's numbers."""

import functools

import numpy as np
import pytest

import meojax as mj
from meojax.errors import MotionFormatError
from meojax.io.amass import _axis_angle_to_quat_np, save_amass_onto
from meojax.io.deepmimic import clip_path, load_deepmimic_file, read_frames, save_deepmimic_onto
from meojax.io.trace import EditTrace, resample_quaternions, source_rows, unchanged_frames, warp_motion
from meojax.skeleton import JOINTS

from _shared import need_data

WRIST_UP = "translate right_wrist up by 20cm at frame 40"


@functools.lru_cache(maxsize=None)
def edit(source: str, statements: str):
    """The source's motion and `statements` applied to it (spline infill), cached over the module."""
    motion = mj.load(source)
    return motion, mj.apply(f"load motion_0\n{statements}\nsave motion_1", motion, infill="spline")


def amass_source() -> str:
    return str(need_data("fixtures", "amass_sample.npz"))


def positions_error(a, b) -> np.ndarray:
    """(frames, 22) distances in metres between the joints of two motions."""
    return np.linalg.norm(mj.joint_positions(a) - mj.joint_positions(b), axis=-1)


# ---------------------------------------------------------------------------------------------
# AMASS


def test_amass_no_op_gives_the_file_back(tmp_path):
    src = amass_source()
    out = tmp_path / "same.npz"
    save_amass_onto(src, mj.load(src), EditTrace(), out)
    a, b = np.load(src), np.load(out)
    assert list(a.keys()) == list(b.keys())
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k
    m, back = mj.load(src), mj.load(out)
    assert np.array_equal(np.asarray(m.root), np.asarray(back.root))
    assert np.array_equal(np.asarray(m.rotations), np.asarray(back.rotations))


def test_amass_edit_loads_as_the_edit(tmp_path):
    src = amass_source()
    motion, res = edit(src, WRIST_UP)
    out = tmp_path / "edit.npz"
    save_amass_onto(src, res.motion, res.trace, out)
    back = mj.load(out)
    # the canonical skeleton is SMPL's: the reader's inverse is exact to float32 rounding
    assert positions_error(back, res.motion).max() < 1e-4
    a, b = np.load(src), np.load(out)
    same = unchanged_frames(warp_motion(motion, res.trace), res.motion)
    assert 0 < (~same).sum() < len(same)
    assert np.array_equal(b["poses"][same], a["poses"][same]) and np.array_equal(b["trans"][same], a["trans"][same])
    assert not np.array_equal(b["poses"][~same, :66], a["poses"][~same, :66])
    assert np.array_equal(b["poses"][:, 66:], a["poses"][:, 66:])  # the hands are the source's
    for k in ("betas", "gender", "mocap_framerate", "dmpls", "markers", "labels", "vids"):
        assert np.array_equal(a[k], b[k]), k


def test_amass_retimed_edit_follows_the_warp(tmp_path):
    src = amass_source()
    motion, res = edit(src, "speed faster by 2x from frame 100 to frame 300")
    assert res.trace.retimed and res.motion.num_frames < motion.num_frames
    out = tmp_path / "fast.npz"
    save_amass_onto(src, res.motion, res.trace, out)
    a, b = np.load(src), np.load(out)
    T = res.motion.num_frames
    assert b["poses"].shape == (T, a["poses"].shape[1]) and b["trans"].shape == (T, 3)
    assert b["dmpls"].shape == (T, 8) and b["markers"].shape == (T,) + a["markers"].shape[1:]
    assert float(b["mocap_framerate"]) == float(a["mocap_framerate"]) and np.array_equal(a["betas"], b["betas"])
    # the hands through the same warp as the body: slerp of the source's hand joints
    hands = resample_quaternions(_axis_angle_to_quat_np(a["poses"][:, 66:].reshape(len(a["poses"]), -1, 3)), res.trace)
    written = _axis_angle_to_quat_np(b["poses"][:, 66:].reshape(T, -1, 3))
    assert np.abs(np.abs((hands * written).sum(-1)) - 1).max() < 1e-12
    rows = source_rows(len(a["poses"]), res.trace)
    assert (rows >= 0).sum() > 100 and (rows < 0).any()
    assert np.array_equal(b["poses"][rows >= 0], a["poses"][rows[rows >= 0]])  # whole frames: the file's rows
    # loaded again: the edit, but for the reader's floor (the 5th percentile of the feet over fewer frames)
    d = mj.joint_positions(mj.load(out)) - mj.joint_positions(res.motion)
    assert np.abs(d - d[:1, :1]).max() < 1e-4 and abs(d[0, 0, 1]) < 2e-3


def test_amass_split_pose_arrays_take_the_edit(tmp_path):
    """AMASS's SMPL-X files repeat columns of `poses` as root_orient, pose_body, pose_hand: the first
    two take the edit with `poses`, and all stay in float32 where the file has them so."""
    a = dict(np.load(amass_source()))
    a["root_orient"], a["pose_body"] = a["poses"][:, :3].astype(np.float32), a["poses"][:, 3:66].astype(np.float32)
    a["pose_hand"] = a["poses"][:, 66:].copy()
    src = tmp_path / "split.npz"
    np.savez_compressed(src, **a)
    _, res = edit(amass_source(), WRIST_UP)  # the same poses and trans: the same motion
    save_amass_onto(src, res.motion, res.trace, tmp_path / "out.npz")
    b = np.load(tmp_path / "out.npz")
    assert b["root_orient"].dtype == np.float32 and np.array_equal(b["root_orient"], b["poses"][:, :3].astype(np.float32))
    assert np.array_equal(b["pose_body"], b["poses"][:, 3:66].astype(np.float32))
    assert np.array_equal(b["pose_hand"], a["pose_hand"]) and not np.array_equal(b["pose_body"], a["pose_body"])


def test_amass_bad_calls(tmp_path):
    src = amass_source()
    motion = mj.load(src)
    with pytest.raises(MotionFormatError, match=r"\.npz"):
        save_amass_onto(src, motion, EditTrace(), tmp_path / "x.bvh")
    with pytest.raises(ValueError, match="not this source's edit"):
        save_amass_onto(src, motion[:100], EditTrace(), tmp_path / "x.npz")
    ours = tmp_path / "ours.npz"
    mj.save(motion[:10], ours)
    with pytest.raises(MotionFormatError, match="not an AMASS"):
        save_amass_onto(ours, motion[:10], EditTrace(), tmp_path / "x.npz")
    assert not (tmp_path / "x.npz").exists()


# ---------------------------------------------------------------------------------------------
# DeepMimic

CLIPS = ["kick", "punch"]


@pytest.mark.parametrize("name", CLIPS)
def test_deepmimic_no_op_gives_the_file_back(tmp_path, name):
    out = tmp_path / f"{name}.txt"
    save_deepmimic_onto(f"deepmimic:{name}", mj.load(f"deepmimic:{name}"), EditTrace(), out)
    assert out.read_bytes() == clip_path(name).read_bytes()
    m, (back, _) = mj.load(f"deepmimic:{name}"), load_deepmimic_file(out)  # humanoid.urdf: the package's
    assert np.array_equal(np.asarray(m.root), np.asarray(back.root))
    assert np.array_equal(np.asarray(m.rotations), np.asarray(back.rotations))


# edits whose canonical pose the DeepMimic body can take: loading the file gives it back to rounding
FITTING = [("kick", WRIST_UP), ("kick", "translate right_ankle up by 20cm at frame 30"),
           ("punch", "translate left_wrist forward by 20cm at frame 30"),
           ("punch", "rotate right_knee flex by 30deg at frame 20")]  # SMPL's flexion axis is not the URDF's


@pytest.mark.parametrize("name,statements", FITTING)
def test_deepmimic_edit_loads_as_the_edit(tmp_path, name, statements):
    source = f"deepmimic:{name}"
    motion, res = edit(source, statements)
    out = tmp_path / f"{name}.txt"
    save_deepmimic_onto(source, res.motion, res.trace, out)
    back, _ = load_deepmimic_file(out)
    err = positions_error(back, res.motion)
    moved = positions_error(res.motion, warp_motion(motion, res.trace)).max()
    assert moved > 0.1 and err.max() < 1e-5  # a 10 cm edit back to 10 micrometres
    F, _ = read_frames(clip_path(name))
    E, _ = read_frames(out)
    same = unchanged_frames(warp_motion(motion, res.trace), res.motion)
    assert 0 < (~same).sum() < len(same)
    assert np.array_equal(E[same], F[same]) and not np.array_equal(E[~same], F[~same])


def test_deepmimic_edit_that_bends_the_spine(tmp_path):
    """The punch's wrist raised 20 cm bends SMPL's spine1 and spine2, which DeepMimic lacks (its chest
    joint sits on the root): loading the file gives the bent frames back within a few centimetres,
    the feet within a millimetre, and every other frame exactly."""
    motion, res = edit("deepmimic:punch", WRIST_UP)
    out = tmp_path / "punch.txt"
    save_deepmimic_onto("deepmimic:punch", res.motion, res.trace, out)
    err = positions_error(load_deepmimic_file(out)[0], res.motion)
    same = unchanged_frames(warp_motion(motion, res.trace), res.motion)
    feet = [JOINTS.index(f"{s}_{b}") for s in ("left", "right") for b in ("ankle", "foot")]
    assert err.max() < 0.04 and err[~same].mean() < 0.008 and err[:, feet].max() < 0.002
    assert err[same].max() < 1e-5


@pytest.mark.parametrize("statements", ["speed faster by 2x from frame 10 to frame 30", "pause at frame 20 for 10 frames"])
def test_deepmimic_retimed_edit(tmp_path, statements):
    motion, res = edit("deepmimic:kick", statements)
    out = tmp_path / "kick.txt"
    save_deepmimic_onto("deepmimic:kick", res.motion, res.trace, out)
    F, fps = read_frames(clip_path("kick"))
    E, fps_out = read_frames(out)
    assert len(E) == res.motion.num_frames != len(F) and fps_out == fps
    assert (E[:-1, 0] == F[0, 0]).all() and E[-1, 0] == F[-1, 0]  # durations: the source's
    rows = source_rows(len(F), res.trace)
    assert np.array_equal(E[rows >= 0, 1:], F[rows[rows >= 0], 1:])  # whole frames: the file's numbers
    # frames between two of the source's load as the edit's blend too
    assert positions_error(load_deepmimic_file(out)[0], res.motion).max() < 1e-5


def test_deepmimic_bad_calls(tmp_path):
    motion = mj.load("deepmimic:kick")
    with pytest.raises(MotionFormatError, match="unknown DeepMimic clip"):
        save_deepmimic_onto("deepmimic:nosuch", motion, EditTrace(), tmp_path / "x.txt")
    with pytest.raises(ValueError, match="not this source's edit"):
        save_deepmimic_onto("deepmimic:kick", motion[:20], EditTrace(), tmp_path / "x.txt")
    assert not (tmp_path / "x.txt").exists()

"""Your rig in, your rig out: an edit written back onto the source's own skeleton (`io.rig`).

Laws: a no-op returns the file's numbers; frames outside the edit keep their lines; joints the
map does not know keep their channels; a retime resamples every channel through the same warp.
Oracle: on a rig built from the canonical skeleton (other names, rotation order, units, a twist
bone and fingers) the mapped joints land where the canonical result puts them. On real rigs
(CMU, ReActIdle, Bandai): world goals and planted feet hold on the rig's own bones.
"""

from __future__ import annotations

import subprocess
import sys
import tarfile

import numpy as np
import pytest

import meojax as mj
from meojax.kinematics import motion_positions
from meojax.io.bvh import bvh_local_transforms, bvh_world_transforms, read_bvh, write_bvh
from meojax.io import load_with_report
from meojax.io.rig import save_edit, save_onto
from meojax.io.trace import resample_quaternions
from meojax.kinematics.reference import matrix_to_quat_np, quat_to_matrix_np
from meojax.skeleton import JOINTS, SMPL22

from _shared import need_data

FRAMES = 120


def _numbers(path) -> list[str]:
    return open(path).read().split("MOTION")[1].split()[5:]


def _motion_lines(path) -> list[str]:
    return [ln.strip() for ln in open(path).read().split("MOTION")[1].splitlines()[3:] if ln.strip()]


def _cut(text: str, frames: int) -> str:
    """A BVH's first `frames` frames, written as its own file would be."""
    head, motion = text.split("MOTION", 1)
    lines = [ln for ln in motion.splitlines() if ln.strip()]
    return head + "MOTION\n" + f"Frames: {frames}\n" + lines[1] + "\n" + "\n".join(lines[2:2 + frames]) + "\n"


@pytest.fixture(scope="module")
def rigs(tmp_path_factory) -> dict[str, str]:
    """The real test rigs as files, cut to `FRAMES` frames (CMU at 120 fps: 240)."""
    d = tmp_path_factory.mktemp("rigs")
    out = {}
    cmu = need_data("fixtures", "cmu_01_01.bvh").read_text()
    (d / "cmu.bvh").write_text(_cut(cmu, 2 * FRAMES))
    out["cmu"] = str(d / "cmu.bvh")
    react = need_data("fixtures", "reactidle_003.bvh").read_text()
    (d / "reactidle.bvh").write_text(_cut(react, FRAMES))
    out["reactidle"] = str(d / "reactidle.bvh")
    with tarfile.open(need_data("bandai", "dataset-1.tar.gz")) as tf:
        member = next(m for m in tf if m.name.endswith("dataset-1_punch_normal_001.bvh"))
        (d / "bandai.bvh").write_text(_cut(tf.extractfile(member).read().decode(), FRAMES))
    out["bandai"] = str(d / "bandai.bvh")
    out["built"] = _built_rig(d / "built.bvh")
    return out


# Mixamo names (auto-detected), a twist bone under each upper arm, two finger joints under each
# hand, XYZ rotation order, centimetres, 30 fps
_MIXAMO = {"pelvis": "Hips", "spine1": "Spine", "spine2": "Spine1", "spine3": "Spine2", "neck": "Neck", "head": "Head"}
for _side, _s in (("left", "Left"), ("right", "Right")):
    _MIXAMO.update({f"{_side}_hip": f"{_s}UpLeg", f"{_side}_knee": f"{_s}Leg", f"{_side}_ankle": f"{_s}Foot",
                    f"{_side}_foot": f"{_s}ToeBase", f"{_side}_collar": f"{_s}Shoulder", f"{_side}_shoulder": f"{_s}Arm",
                    f"{_side}_elbow": f"{_s}ForeArm", f"{_side}_wrist": f"{_s}Hand"})


def _built_rig(path) -> str:
    motion = mj.load("deepmimic:punch")
    q = np.asarray(motion.rotations, np.float64)
    L = list(np.moveaxis(quat_to_matrix_np(q / np.linalg.norm(q, axis=-1, keepdims=True)), 1, 0))
    names = ["mixamorig:" + _MIXAMO[j] for j in JOINTS]
    parents = list(SMPL22.parents)
    offsets = [o * 100.0 for o in SMPL22.offsets_array]
    offsets[0] = np.zeros(3)
    T = motion.num_frames
    t = np.linspace(0, 1, T)
    for side in ("left", "right"):
        shoulder, elbow, wrist = (JOINTS.index(f"{side}_{b}") for b in ("shoulder", "elbow", "wrist"))
        # the twist bone takes half the upper arm and a turn about it; the forearm undoes the turn
        twist = 40.0 * np.sin(2 * np.pi * t)
        R_tw = np.stack([_about(offsets[elbow], a) for a in np.deg2rad(twist)])
        k = len(names)
        names.append(f"mixamorig:{side.title()}ArmTwist")
        parents.append(shoulder)
        offsets.append(offsets[elbow] / 2)
        L.append(R_tw)
        offsets[elbow] = offsets[elbow] / 2
        parents[elbow] = k
        L[elbow] = np.swapaxes(R_tw, -1, -2) @ L[elbow]
        curl = np.stack([_about(np.array([0.0, 0.0, 1.0]), a) for a in np.deg2rad(30 + 20 * np.cos(3 * np.pi * t))])
        for n in (1, 2):
            names.append(f"mixamorig:{side.title()}HandIndex{n}")
            parents.append(wrist if n == 1 else len(names) - 2)
            offsets.append(offsets[wrist] * 0.35)
            L.append(curl)
    # parents must come before children in a BVH: write_bvh walks the tree from the root
    write_bvh(path, names, parents, np.array(offsets), np.asarray(motion.root) * 100.0, np.stack(L, 1), motion.fps,
              order="XYZ")
    return str(path)


def _about(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis / np.linalg.norm(axis)
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


# --------------------------------------------------------------------------- laws


@pytest.mark.parametrize("rig", ["cmu", "reactidle", "bandai", "built"])
def test_a_no_op_returns_the_files_numbers(rigs, rig, tmp_path):
    src = rigs[rig]
    out = tmp_path / "out.bvh"
    report = save_onto(src, mj.load(src), out)
    assert report.changed_frames == 0
    assert open(out).read().split("MOTION")[0] == open(src).read().split("MOTION")[0]  # the hierarchy as written
    assert _numbers(out) == _numbers(src)


def test_the_built_rig_reads_as_the_motion_it_was_built_from(rigs):
    built, original = mj.load(rigs["built"]), mj.load("deepmimic:punch")
    P, P0 = motion_positions(built), motion_positions(original)
    offset = (P - P0).mean((0, 1))
    assert np.abs(offset[[0, 2]]).max() < 1e-3  # the floor may move; nothing else
    assert np.abs(P - P0 - offset).max() < 1e-3


_PROGRAM = """load motion_0
translate right_wrist up by 20cm at frame {f}
rotate spine3 flex by 20deg from frame {a} to frame {b}
save motion_1"""


def test_on_the_built_rig_mapped_joints_land_where_the_canonical_edit_puts_them(rigs, tmp_path):
    src = rigs["built"]
    motion = mj.load(src)
    res = mj.apply(_PROGRAM.format(f=30, a=30, b=40), motion, infill="spline")
    out = tmp_path / "out.bvh"
    report = save_onto(src, res, out)
    a, b = read_bvh(src), read_bvh(out)
    assert a.names == b.names and a.channels == b.channels and np.array_equal(a.offsets, b.offsets)
    _, P_a = bvh_world_transforms(a)
    _, P_b = bvh_world_transforms(b)
    mapped = [a.names.index("mixamorig:" + _MIXAMO[j]) for j in JOINTS]
    # displacements on the rig (cm -> m) against the canonical edit's
    d_rig = (P_b[:, mapped] - P_a[:, mapped]) / 100.0
    d_can = motion_positions(res.motion) - motion_positions(motion)
    assert np.abs(d_can).max() > 0.15
    assert np.abs(d_rig - d_can).max() < 1e-3  # 1 mm
    assert report.goal_error_m["right_wrist"] < 1e-3
    # unmapped joints keep their channels: they move rigidly with their parents
    col, cols = 0, []
    for j, chans in enumerate(a.channels):
        if "Twist" in a.names[j] or "Index" in a.names[j]:
            cols += list(range(col, col + len(chans)))
        col += len(chans)
    assert np.array_equal(a.frames[:, cols], b.frames[:, cols])
    # frames outside the transition windows keep their lines
    la, lb = _motion_lines(src), _motion_lines(out)
    untouched = [f for f in range(len(la)) if la[f] != lb[f]]
    assert min(untouched) > 0 and max(untouched) < len(la) - 1 and len(untouched) == report.changed_frames


@pytest.mark.parametrize("rig", ["cmu", "reactidle", "bandai"])
def test_world_goals_hold_on_the_rigs_own_bones(rigs, rig, tmp_path):
    src = rigs[rig]
    motion = mj.load(src)
    T = motion.num_frames
    f, a, b = T // 2, T // 4, T // 4 + T // 8
    program = f"""load motion_0
translate right_wrist up by 20cm at frame {f}
place left_wrist on head at frame {f}
fix left_ankle from frame {a} to frame {b}
save motion_1"""
    res = mj.apply(program, motion, infill="spline")
    out = tmp_path / "out.bvh"
    report = save_onto(src, res, out)
    scale = load_with_report(src)[1].scale
    bvh_a, bvh_b = read_bvh(src), read_bvh(out)
    _, P_a = bvh_world_transforms(bvh_a)
    _, P_b = bvh_world_transforms(bvh_b)
    names = dict(zip(JOINTS, _joint_map(src)))
    i = bvh_b.names.index
    up = (P_b[f, i(names["right_wrist"])] - P_a[f, i(names["right_wrist"])]) * scale
    assert np.abs(up - [0.0, 0.2, 0.0]).max() < 2e-3, up  # 20 cm up on the rig, within 2 mm
    touch = np.linalg.norm(P_b[f, i(names["left_wrist"])] - P_b[f, i(names["head"])]) * scale
    reach_can = np.linalg.norm(motion_positions(res.motion)[f, JOINTS.index("left_wrist")] - motion_positions(res.motion)[f, JOINTS.index("head")])
    assert touch < reach_can + 5e-3, (touch, reach_can)  # as close as on SMPL-22, within 5 mm
    ankle = P_b[a:b + 1, i(names["left_ankle"])] * scale
    assert np.linalg.norm(ankle - ankle[0], axis=-1).max() < 0.02  # the language's promise: within 2 cm
    assert report.held_drift_m < 2e-3


def _joints(path) -> set[str]:
    return {n for n in read_bvh(path).names if not n.endswith("End Site")}


def _joint_map(src) -> list[str]:
    from meojax.io.names import detect_map

    _, m = detect_map(src, read_bvh(src).names)
    return [m[j] for j in JOINTS]


def test_a_retimed_edit_resamples_every_channel_through_the_same_warp(rigs, tmp_path):
    src = rigs["cmu"]
    motion = mj.load(src)
    res = mj.apply("load motion_0\nspeed faster by 2x from frame 40 to frame 160\nsave motion_1", motion, infill="spline")
    assert res.trace.retimed and res.motion.num_frames < motion.num_frames
    out = tmp_path / "out.bvh"
    save_onto(src, res, out)
    a, b = read_bvh(src), read_bvh(out)
    assert b.num_frames == res.motion.num_frames and b.frame_time == a.frame_time
    R_a, _ = bvh_local_transforms(a)
    R_b, _ = bvh_local_transforms(b)
    expected = quat_to_matrix_np(resample_quaternions(matrix_to_quat_np(R_a), res.trace))
    unmapped = [j for j, n in enumerate(a.names) if n in ("LHipJoint", "Neck1", "LThumb", "RFingers") ]
    assert len(unmapped) == 4
    assert np.abs(R_b[:, unmapped] - expected[:, unmapped]).max() < 1e-6
    # and the mapped ones too, as the edit changed no pose
    assert np.abs(R_b - expected).max() < 1e-4


# --------------------------------------------------------------------------- where it is used


def test_save_edit_writes_the_source_skeleton_only_in_the_sources_format(rigs, tmp_path):
    src = rigs["cmu"]
    motion = mj.load(src)
    save_edit(motion, tmp_path / "same.bvh", src)
    assert read_bvh(tmp_path / "same.bvh").names == read_bvh(src).names
    save_edit(motion, tmp_path / "canonical.bvh", src, skeleton="canonical")
    assert _joints(tmp_path / "canonical.bvh") == set(JOINTS)
    save_edit(motion, tmp_path / "other.npz", src)  # another format: canonical
    assert mj.load(tmp_path / "other.npz").num_frames == motion.num_frames
    with pytest.raises(mj.MotionFormatError, match="cannot hold the skeleton"):
        save_edit(motion, tmp_path / "x.npz", src, skeleton="source")


def test_a_session_exports_onto_the_source_after_it_is_reopened(rigs, tmp_path):
    src = rigs["bandai"]
    s = mj.Session(mj.load(src), directory=tmp_path / "s", infill="spline", source=src)
    s.run("load motion_0\nspeed slower by 1.5x from frame 10 to frame 40\nsave motion_1")
    s.run("load motion_1\ntranslate right_wrist up by 10cm at frame 70\nsave motion_2")
    s.export("motion_2", tmp_path / "direct.bvh")
    again = mj.Session.open(tmp_path / "s")
    again.export("motion_2", tmp_path / "reopened.bvh")
    assert open(tmp_path / "direct.bvh").read() == open(tmp_path / "reopened.bvh").read()
    b = read_bvh(tmp_path / "direct.bvh")
    assert b.names == read_bvh(src).names and b.num_frames == s["motion_2"].num_frames


def test_meojax_edit_writes_a_bvh_source_on_its_own_skeleton(rigs, tmp_path):
    src = rigs["reactidle"]
    program = tmp_path / "p.meo"
    program.write_text("load motion_0\ntranslate right_wrist up by 10cm at frame 60\nsave motion_1\n")
    done = subprocess.run([sys.executable, "-m", "meojax.cli.main", "edit", src, "-p", str(program), "--infill", "spline",
                           "--quiet", "-o", str(tmp_path / "out.bvh")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert read_bvh(tmp_path / "out.bvh").names == read_bvh(src).names  # (--skeleton canonical: save_edit's test)


def test_save_edit_writes_deepmimic_and_amass_sources_in_their_own_formats(tmp_path):
    kick = mj.load("deepmimic:kick")
    res = mj.apply("load motion_0\ntranslate right_wrist up by 10cm at frame 20\nsave motion_1", kick, infill="spline")
    save_edit(res, tmp_path / "kick.txt", "deepmimic:kick")
    motion = mj.load(f"deepmimic:{tmp_path / 'kick.txt'}")  # a DeepMimic file is read by its path
    assert np.abs(motion_positions(motion) - motion_positions(res.motion)).max() < 1e-3
    amass = need_data("fixtures", "amass_sample.npz")
    m = mj.load(amass)
    res = mj.apply("load motion_0\ntranslate right_wrist up by 10cm at frame 40\nsave motion_1", m, infill="spline")
    save_edit(res, tmp_path / "amass.npz", amass)
    written, source = np.load(tmp_path / "amass.npz"), np.load(amass)
    assert sorted(written.keys()) == sorted(source.keys())
    assert np.array_equal(written["poses"][:, 66:], source["poses"][:, 66:])  # the hands are the source's
    assert np.abs(motion_positions(mj.load(tmp_path / "amass.npz")) - motion_positions(res.motion)).max() < 1e-3

"""Formats: BVH in any rig (retargeted), BVH and npz out and back, AMASS, and every bad input."""

import functools
import tarfile

import numpy as np
import pytest

import meojax as mj
from meojax.io import load_with_report
from meojax.io.bvh import read_bvh
from meojax.io.formats import load_bvh
from meojax.skeleton import FOOT_CONTACT_HEIGHT, JOINTS

from _shared import need_data


@functools.lru_cache(maxsize=None)
def bandai_clips(n: int) -> list[tuple[str, str]]:
    """n clips spread over dataset-1, as (name, text)."""
    with tarfile.open(need_data("bandai", "dataset-1.tar.gz")) as tf:
        members = [m for m in tf.getmembers() if m.name.endswith(".bvh")][:: 152 // n][:n]
        return [(m.name, tf.extractfile(m).read().decode()) for m in members]


@pytest.mark.parametrize("k", range(6))
def test_bandai_retargeting_keeps_bone_directions(k):
    name, text = bandai_clips(6)[k]
    motion, report = load_bvh(name, text=text)
    assert report.bone_angle_mean_deg < 3.0 and report.bone_angle_max_deg < 5.0
    assert abs(report.contact_height_mean_m) < 0.01
    P = mj.joint_positions(motion)
    assert np.isfinite(P).all() and P[:, :, 1].min() > -0.05


def test_cmu_retargeting():
    motion, report = load_with_report(need_data("fixtures", "cmu_01_01.bvh"))
    assert motion.num_frames == 2752 and motion.fps == pytest.approx(120, rel=1e-3)
    assert report.bone_angle_mean_deg < 5.0
    P = mj.joint_positions(motion)
    # a standing person about SMPL's size: head well above the pelvis, feet on the floor
    assert 0.4 < np.median(P[:, JOINTS.index("head"), 1] - P[:, 0, 1]) < 0.7
    assert abs(np.percentile(P[:, [7, 8, 10, 11], 1].min(1), 5) - FOOT_CONTACT_HEIGHT) < 0.005


def test_blender_rig_with_end_site_joints():
    motion, report = load_with_report(need_data("fixtures", "reactidle_003.bvh"))
    assert motion.num_frames == 918 and report.bone_angle_mean_deg < 5.0
    P = mj.joint_positions(motion)
    assert np.median(P[:, JOINTS.index("head"), 1]) > 1.3  # standing idle


def test_left_is_left():
    motion = mj.load(need_data("fixtures", "cmu_01_01.bvh"))
    from meojax.motion import canonicalize

    P = mj.joint_positions(canonicalize(motion))
    assert P[0, JOINTS.index("left_hip"), 0] > P[0, JOINTS.index("right_hip"), 0]


@pytest.mark.parametrize("suffix", [".bvh", ".npz"])
def test_save_then_load_is_exact(tmp_path, suffix):
    motion = mj.load(need_data("fixtures", "cmu_01_01.bvh"))[:300]
    out = tmp_path / f"m{suffix}"
    mj.save(motion, out)
    back = mj.load(out)
    assert back.num_frames == motion.num_frames and back.fps == pytest.approx(motion.fps)
    err = np.abs(mj.joint_positions(back) - mj.joint_positions(motion)).max()
    assert err < 1e-4  # 0.1 mm
    if suffix == ".bvh":
        names = [n for n in read_bvh(out).names if not n.endswith("End Site")]
        assert sorted(names) == sorted(JOINTS)  # one joint per SMPL joint, named as mj.JOINTS


def test_amass():
    motion = mj.load(need_data("fixtures", "amass_sample.npz"))
    assert motion.num_frames == 500 and motion.fps == 120
    P = mj.joint_positions(motion)
    assert P[:, JOINTS.index("head"), 1].mean() > P[:, 0, 1].mean() > P[:, JOINTS.index("left_ankle"), 1].mean()


def test_user_mapping(tmp_path):
    path = need_data("fixtures", "cmu_01_01.bvh")
    text = path.read_text().replace("LeftHand", "Lhand_custom")
    f = tmp_path / "custom.bvh"
    f.write_text(text)
    with pytest.raises(mj.MotionFormatError, match="left_wrist"):
        mj.load(f)
    from meojax.io.names import RIG_MAPS, resolve_map

    mapping = {k: v for k, v in resolve_map(RIG_MAPS["cmu"], read_bvh(path).names).items() if v}
    mapping["left_wrist"] = "Lhand_custom"
    assert mj.load(f, mapping=mapping).num_frames == 2752


GOOD = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  End Site
  {
    OFFSET 0 10 0
  }
}
MOTION
Frames: 2
Frame Time: 0.0333
0 90 0 0 0 0
0 90 0 0 0 1
"""

BAD = {
    "truncated hierarchy": (GOOD[:60], "truncated|MOTION"),
    "truncated frames": (GOOD.replace("Frames: 2", "Frames: 3"), "declares 3 frames"),
    "unknown channel": (GOOD.replace("Yrotation", "Wrotation"), "unknown channel 'Wrotation'"),
    "nan": (GOOD.replace("0 90 0 0 0 1", "0 nan 0 0 0 1"), "NaN"),
    "zero frames": (GOOD.replace("Frames: 2", "Frames: 0"), "zero frames"),
    "bad number": (GOOD.replace("OFFSET 0 10 0", "OFFSET 0 x 0"), "expected a number"),
    "unbalanced": (GOOD.replace("  }\n}", "  }\n"), "not closed|truncated"),
    "cut mid-frame": (GOOD.replace("0 90 0 0 0 1", "0 90 0"), "frame 1 holds 3 values where the hierarchy's 6 channels need one each"),
    "a word in the frames": (GOOD.replace("0 90 0 0 0 1", "0 90 0 0 0 x"), "not a number"),
    "unmappable": (GOOD, "cannot map the skeleton.*left_hip.*mapping"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_bvh_is_a_clear_error(tmp_path, case):
    text, message = BAD[case]
    f = tmp_path / "bad.bvh"
    f.write_text(text)
    with pytest.raises(mj.MotionFormatError, match=message) as e:
        mj.load(f)
    assert str(f) in str(e.value)


def test_bad_npz_and_paths(tmp_path):
    f = tmp_path / "x.npz"
    np.savez(f, something=np.zeros(3))
    with pytest.raises(mj.MotionFormatError, match="poses, trans"):
        mj.load(f)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(mj.MotionFormatError, match="not a readable"):
        mj.load(tmp_path / "junk.npz")
    with pytest.raises(mj.MotionFormatError, match="no such file"):
        mj.load(tmp_path / "missing.bvh")
    with pytest.raises(mj.MotionFormatError, match="unknown format"):
        mj.load(tmp_path / "x.fbx")


def test_failed_save_leaves_no_file(tmp_path):
    motion = mj.load(need_data("fixtures", "cmu_01_01.bvh"))[:10]
    broken = motion.replace(root=motion.root.at[3, 1].set(np.nan))
    for suffix in (".bvh", ".npz"):
        with pytest.raises(mj.MotionFormatError, match="NaN"):
            mj.save(broken, tmp_path / f"out{suffix}")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("source", ["cmu", "bandai"])
def test_knees_and_elbows_bend_about_their_flexion_axis(source):
    """Whatever the rig's local-axis convention, a retargeted knee or elbow flexes about the
    canonical axis of `JOINT_LIMITS[(joint, "flex")]` (positive angles), on both sides."""
    import jax
    import jax.numpy as jnp

    from meojax.edits.spatial import joint_angle, limit_of

    if source == "cmu":
        motion = mj.load(need_data("fixtures", "cmu_01_01.bvh"))
    else:
        name, text = next((n, t) for n, t in bandai_clips(152) if "walk_active" in n)
        motion, _ = load_bvh(name, text=text)
    for joint in ("left_knee", "right_knee", "left_elbow", "right_elbow"):
        axis, _ = limit_of(joint, "flex")
        angle = np.degrees(np.asarray(jax.vmap(lambda q: joint_angle(q, jnp.asarray(axis)))(motion.rotations[:, JOINTS.index(joint)])))
        assert np.percentile(angle, 90) > 20 and np.percentile(angle, 10) > -10, joint


def test_reading_any_format_compiles_nothing(tmp_path):
    """A file is read in NumPy: the first `mj.load` of each format in a fresh process compiles no
    XLA program (eager JAX on the load path compiled one per operation and clip length: 5 s for the
    AMASS fixture). One process: each file's shapes are new to it, as in a fresh one."""
    import subprocess
    import sys

    from _shared import xla_flags

    own = tmp_path / "own.npz"
    mj.save(mj.load("deepmimic:walk"), own)
    sources = [str(need_data("fixtures", n)) for n in ("amass_sample.npz", "cmu_01_01.bvh", "reactidle_003.bvh")]
    sources += ["deepmimic:kick", str(own)]
    code = ("import logging, sys, jax\njax.config.update('jax_log_compiles', True)\n"
            "seen = []\nclass H(logging.Handler):\n    def emit(self, r):\n"
            "        m = r.getMessage()\n        if m.startswith('Finished XLA compilation'): seen.append(m)\n"
            "logging.getLogger('jax').addHandler(H())\nimport meojax as mj\n"
            "for s in sys.argv[1:]:\n    seen.clear(); mj.load(s); print(s, len(seen), seen[:2])\n")
    env = {"PATH": "/usr/bin:/bin", "MEOJAX_COMPILE_CACHE": "0", "JAX_PLATFORMS": "cpu", "XLA_FLAGS": xla_flags()}
    done = subprocess.run([sys.executable, "-c", code, *sources], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    counts = {line.split(" ", 2)[0]: line.split(" ", 2)[1:] for line in done.stdout.splitlines()}
    assert sorted(counts) == sorted(sources)
    assert all(n == "0" for n, _ in counts.values()), counts

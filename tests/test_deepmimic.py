"""DeepMimic clips: every clip loads onto SMPL-22 facing +Z, left on +X, feet on the floor, with the
motion each clip is named for; and broken files fail with a MotionFormatError naming the problem."""

import json
import math
import shutil
import sys
import types

import numpy as np
import pytest

from _shared import DATA

import meojax as mj
from meojax.kinematics.reference import quat_to_matrix_np
from meojax.motion import snap_fps
from meojax.errors import MotionFormatError
from meojax.io import deepmimic as dm
from meojax.kinematics.reference import forward_kinematics_np
from meojax.motion import facing_angle
from meojax.skeleton import FOOT_CONTACT_HEIGHT, JOINTS, SMPL22

J = JOINTS.index
CLIPS = ("walk", "run", "jump", "kick", "spinkick", "punch", "backflip", "cartwheel", "crawl", "dance_a",
         "dance_b", "spin", "roll", "getup_facedown", "getup_faceup")
# clips that start standing upright
UPRIGHT = ("walk", "run", "jump", "kick", "spinkick", "punch", "backflip", "cartwheel", "dance_a", "dance_b",
           "spin", "roll")


@pytest.fixture(scope="module")
def folder():
    return dm._find_data()  # the package's own copy: always there


@pytest.fixture(scope="module")
def urdf(folder):
    try:
        return dm._find_urdf(folder / "humanoid3d_walk.txt")
    except MotionFormatError as e:
        pytest.skip(str(e))


@pytest.fixture(scope="module")
def clips(folder):
    """name -> (motion, report, joint positions (T, 22, 3))."""
    out = {}
    for name in dm.available_clips():
        m, report = dm.load_deepmimic(name)
        out[name] = (m, report, _positions(m))
    return out


def _positions(m):
    """Joint positions (T, 22, 3) in float64 NumPy (no JAX compile per clip length)."""
    R = quat_to_matrix_np(np.asarray(m.rotations, np.float64))
    return forward_kinematics_np(SMPL22, R, np.asarray(m.root, np.float64))[1]


def _facing0_deg(m):
    return math.degrees(float(facing_angle(m[:1])[0]))


FEET = [J("left_ankle"), J("right_ankle"), J("left_foot"), J("right_foot")]


def _frames(folder, name):
    return json.loads((folder / f"humanoid3d_{name}.txt").read_text())["Frames"]


def _angle_deg(q):
    q = np.asarray(q, np.float64)
    return np.degrees(2 * np.arccos(np.clip(np.abs(q[..., 0]), 0, 1)))


# ------------------------------------------------------------------------------------ the clips


def test_every_clip_loads(folder, clips):
    assert set(CLIPS) <= set(clips), f"missing clips: {set(CLIPS) - set(clips)}"
    for name, (m, report, P) in clips.items():
        frames = _frames(folder, name)
        assert m.num_frames == len(frames), name
        durations = [f[0] for f in frames if f[0] > 0]
        assert m.fps == pytest.approx(snap_fps(1 / np.median(durations))), name
        assert 15 < m.fps < 61, name
        assert np.isfinite(np.asarray(m.rotations)).all() and np.isfinite(P).all(), name
        # the limb bones follow the source exactly; what is left is the rigid pelvis and chest,
        # whose hips (18.7 degrees) and neck (2.4 degrees) sit differently on SMPL: a constant
        assert report.bone_angle_mean_deg < 3.5, (name, report)
        assert report.bone_angle_max_deg < 20.0, (name, report)
        assert 0.9 < report.scale < 1.05, (name, report)
        assert abs(report.contact_height_mean_m) < 0.02, (name, report)


def test_the_package_ships_the_clips_with_their_licence(monkeypatch):
    """The fifteen clips and humanoid.urdf are package data (pyproject.toml), with the zlib licence
    beside them, so `deepmimic:NAME` works on any install (test_install checks the wheel)."""
    monkeypatch.delenv("MEOJAX_DATA", raising=False)
    assert dm._find_data() == dm.PACKAGE_DATA
    assert dm._find_urdf(dm.PACKAGE_DATA / "humanoid3d_kick.txt") == dm.PACKAGE_DATA / "humanoid.urdf"
    assert dm._clip_names(dm.PACKAGE_DATA) == sorted(CLIPS)
    assert (dm.PACKAGE_DATA / "humanoid.urdf").is_file()
    licence = (dm.PACKAGE_DATA / "LICENSE").read_text()
    assert "zlib license" in licence and "pybullet" in licence and "This notice may not be removed" in licence


def test_the_packaged_clips_are_pybullets_files_byte_for_byte():
    shared = DATA / "deepmimic"
    if not shared.is_dir():
        pytest.skip(f"needs {shared} to compare with (the shared motion data is not on this machine)")
    names = sorted(p.name for p in shared.iterdir())
    assert sorted(p.name for p in dm.PACKAGE_DATA.iterdir() if p.name not in ("LICENSE", ".gitattributes")) == names
    for name in names:
        assert (dm.PACKAGE_DATA / name).read_bytes() == (shared / name).read_bytes(), name


def test_load_by_format_name(clips):
    m = mj.load("deepmimic:walk")
    assert m.num_frames == clips["walk"][0].num_frames
    _, report = mj.io.load_with_report("deepmimic:kick")
    assert report is not None and report.bone_angle_mean_deg < 3.5


def test_walk_faces_plus_z_with_left_on_plus_x(clips):
    m, _, P = clips["walk"]
    assert abs(_facing0_deg(m)) < 3.0
    assert P[0, J("left_hip"), 0] - P[0, J("right_hip"), 0] > 0.1
    assert P[0, J("left_shoulder"), 0] - P[0, J("right_shoulder"), 0] > 0.15
    # at frame 0 the swinging foot passes the standing one (6 mm apart): the ankles agree on average
    assert np.mean(P[:, J("left_ankle"), 0] - P[:, J("right_ankle"), 0]) > 0.05
    assert P[-1, 0, 2] - P[0, 0, 2] > 1.0  # walks forward, along +Z
    assert abs(P[-1, 0, 0] - P[0, 0, 0]) < 0.3
    # toes point forward
    assert np.median(P[:, J("left_foot"), 2] - P[:, J("left_ankle"), 2]) > 0.03


@pytest.mark.parametrize("name", CLIPS)
def test_frame0_faces_plus_z(clips, name):
    assert abs(_facing0_deg(clips[name][0])) < 5.0


def test_hinges_turn_about_smpl_axes(clips):
    """Knees flex about x, elbows about y (T-pose arms along x): no twist left over from DeepMimic's
    +X-facing frames."""
    q = np.asarray(clips["crawl"][0].rotations, np.float64)
    for joint, axis in (("left_knee", 0), ("right_knee", 0), ("left_elbow", 1), ("right_elbow", 1)):
        qj = q[:, J(joint)]
        bent = _angle_deg(qj) > 30
        assert bent.sum() > 10, joint
        ax = qj[bent, 1:] / np.linalg.norm(qj[bent, 1:], axis=-1, keepdims=True)
        assert np.median(np.abs(ax[:, axis])) > 0.95, joint


def test_kick_raises_the_right_foot(clips):
    P = mj.joint_positions(clips["kick"][0])
    y = P[:, J("right_ankle"), 1]
    assert y.max() - y[0] > 0.8  # 0.06 m -> 1.19 m
    assert P[:, J("left_ankle"), 1].max() < 0.3  # standing on the left


def test_jump_raises_the_pelvis(clips):
    _, _, P = clips["jump"]
    y = P[:, 0, 1]
    assert y.max() - y[0] > 0.15  # 0.86 m -> 1.09 m
    feet = P[:, FEET, 1].min(1)
    assert feet.max() > 0.2  # both feet leave the floor


@pytest.mark.parametrize("name", UPRIGHT)
def test_feet_on_the_floor_when_standing(clips, name):
    """The canonical floor: DeepMimic's is y = 0, where a planted foot's lowest canonical joint
    sits FOOT_CONTACT_HEIGHT up."""
    _, _, P = clips[name]
    feet = P[:, FEET, 1].min(1) - FOOT_CONTACT_HEIGHT
    assert abs(feet[0]) < 0.03, feet[0]
    assert abs(np.median(feet)) < 0.03, np.median(feet)
    assert feet.min() > -0.07  # the source's feet sink a little on some frames (roll: 5 cm)
    # standing height: pelvis around SMPL's 0.9 m
    assert 0.7 < P[0, 0, 1] < 1.0


def test_getups_start_on_the_floor(clips):
    for name in ("getup_facedown", "getup_faceup"):
        _, _, P = clips[name]
        assert P[0, 0, 1] < 0.25 and P[-1, 0, 1] > 0.75, name


# ------------------------------------------------------------------------------ synthetic clips


def _clip(frames) -> str:
    return json.dumps({"Loop": "none", "Frames": frames})


def _rest_frame(x=0.0, y=0.9, duration=1 / 30):
    q = [1.0, 0.0, 0.0, 0.0]
    return [duration, x, y, 0.0, *q, *q, *q, *q, 0.0, *q, *q, 0.0, *q, 0.0, *q, *q, 0.0]


def test_rest_pose_maps_to_smpl_with_arms_down(tmp_path, urdf):
    """DeepMimic's rest pose (every rotation the identity) faces +X; on SMPL it faces +Z, upright,
    legs straight, arms hanging, and a root moving along DeepMimic's forward moves along +Z."""
    shutil.copy(urdf, tmp_path / "humanoid.urdf")
    (tmp_path / "rest.txt").write_text(_clip([_rest_frame(x=0.1 * i) for i in range(4)]))
    m, report = dm.load_deepmimic(str(tmp_path / "rest.txt"))
    assert m.num_frames == 4 and m.fps == pytest.approx(30.0)
    q = np.asarray(m.rotations, np.float64)
    for joint in ("pelvis", "left_hip", "right_hip", "left_knee", "right_knee", "neck", "left_elbow", "right_elbow"):
        # SMPL's rest leg is not quite straight: a straight DeepMimic leg bends its knee ~12 degrees
        assert _angle_deg(q[0, J(joint)]) < 15.0, joint
    for joint in ("left_shoulder", "right_shoulder"):
        assert 60 < _angle_deg(q[0, J(joint)]) < 95, joint
    P = mj.joint_positions(m)
    assert abs(_facing0_deg(m)) < 1.0
    assert P[0, J("left_hip"), 0] > P[0, J("right_hip"), 0]
    assert P[0, J("left_wrist"), 1] < P[0, J("left_shoulder"), 1] - 0.3  # hanging
    np.testing.assert_allclose(np.diff(np.asarray(m.root)[:, 2]), 0.1 * report.scale, atol=1e-5)
    np.testing.assert_allclose(np.diff(np.asarray(m.root)[:, 0]), 0.0, atol=1e-5)
    # DeepMimic's straight leg and foot: 0.88 m from the root down to the sole
    sole = 0.9 - dm.URDF_SCALE * (1.686184 + 1.639480 + 0.2)
    np.testing.assert_allclose(P[:, FEET, 1].min(1), FOOT_CONTACT_HEIGHT + report.scale * sole, atol=1e-4)


def test_turned_start_is_canonicalised(tmp_path, urdf):
    """A clip that starts facing elsewhere is turned about y to face +Z at frame 0."""
    shutil.copy(urdf, tmp_path / "humanoid.urdf")
    frames = []
    for i in range(3):
        f = _rest_frame(x=0.0)
        a = math.radians(70)  # root turned 70 degrees about y
        f[4:8] = [math.cos(a / 2), 0.0, math.sin(a / 2), 0.0]
        frames.append(f)
    (tmp_path / "turned.txt").write_text(_clip(frames))
    m, _ = dm.load_deepmimic(str(tmp_path / "turned.txt"))
    assert abs(_facing0_deg(m)) < 1.0


# ------------------------------------------------------------------------------------- errors


def test_unknown_clip_lists_the_available_ones(folder):
    with pytest.raises(MotionFormatError, match="unknown DeepMimic clip.*walk") as e:
        dm.load_deepmimic("moonwalk")
    assert "deepmimic:moonwalk" in str(e.value) and "kick" in str(e.value)
    with pytest.raises(MotionFormatError, match="available"):
        mj.load("deepmimic:moonwalk")
    with pytest.raises(MotionFormatError, match="available"):
        mj.load("deepmimic:")


@pytest.mark.parametrize("text, problem", [
    ("{ not json", "not valid JSON"),
    ("[1, 2, 3]", "'Frames' list"),
    ('{"Frames": 3}', "must be a list"),
    ('{"Frames": []}', "zero frames"),
    (_clip([[0.033] * 43]), "frame 0 has 43 values, expected 44"),
    (_clip([_rest_frame(), _rest_frame()[:-1]]), "frame 1 has 43 values"),
    (_clip([_rest_frame(), 5]), "frame 1 is '5', not a list"),
    (_clip([_rest_frame()[:10] + ["a"] + _rest_frame()[11:]]), "frame 0, value 10 is 'a'"),
    (_clip([_rest_frame()[:10] + [float("nan")] + _rest_frame()[11:]]), "frame 0, value 10 is nan"),
    (_clip([_rest_frame(), _rest_frame()[:3] + [float("inf")] + _rest_frame()[4:]]), "NaN or infinite"),
    (_clip([_rest_frame()[:8] + [0.0] * 4 + _rest_frame()[12:]]), "chest quaternion is zero"),
    (_clip([_rest_frame(duration=-0.1)]), "negative duration"),
    (_clip([_rest_frame(duration=0.0), _rest_frame(duration=0.0)]), "frame rate is unknown"),
])
def test_broken_files_name_the_file_and_problem(tmp_path, text, problem):
    path = tmp_path / "humanoid3d_broken.txt"
    path.write_text(text)
    with pytest.raises(MotionFormatError) as e:
        dm.load_deepmimic(str(path))
    assert str(path) in str(e.value)
    assert problem in str(e.value)


def test_broken_file_without_urdf_fails_before_needing_it(tmp_path):
    path = tmp_path / "x.txt"
    path.write_text('{"Frames": [[1, 2]]}')
    with pytest.raises(MotionFormatError, match="expected 44"):
        dm.load_deepmimic(str(path))


def test_missing_path(tmp_path):
    with pytest.raises(MotionFormatError, match="no such file"):
        dm.load_deepmimic(str(tmp_path / "nope.txt"))


def test_missing_urdf(tmp_path, monkeypatch):
    monkeypatch.setattr(dm, "_pybullet_root", lambda: None)
    monkeypatch.setattr(dm, "_package_data_dir", lambda: tmp_path / "absent")
    path = tmp_path / "rest.txt"
    path.write_text(_clip([_rest_frame()]))
    with pytest.raises(MotionFormatError, match="humanoid.urdf.*pip install pybullet"):
        dm.load_deepmimic(str(path))


def test_bad_urdf(tmp_path):
    (tmp_path / "humanoid.urdf").write_text("<robot><link name='root'/></robot>")
    (tmp_path / "rest.txt").write_text(_clip([_rest_frame()]))
    with pytest.raises(MotionFormatError, match="not the DeepMimic humanoid"):
        dm.load_deepmimic(str(tmp_path / "rest.txt"))
    (tmp_path / "humanoid.urdf").write_text("<robot><link")
    with pytest.raises(MotionFormatError, match="not a readable URDF"):
        dm.load_deepmimic(str(tmp_path / "rest.txt"))


def test_no_data_anywhere_says_where_it_looked(tmp_path, monkeypatch):
    monkeypatch.setenv("MEOJAX_DATA", str(tmp_path / "data"))
    monkeypatch.setattr(dm, "_package_data_dir", lambda: tmp_path / "package" / "deepmimic")
    monkeypatch.setattr(dm, "_pybullet_root", lambda: None)
    with pytest.raises(MotionFormatError) as e:
        dm.load_deepmimic("walk")
    msg = str(e.value)
    assert str(tmp_path / "data" / "deepmimic") in msg and str(tmp_path / "package" / "deepmimic") in msg
    assert "pip install pybullet" in msg and "pybullet_data" in msg


def test_meojax_data_is_honoured(tmp_path, monkeypatch, folder, urdf):
    (tmp_path / "deepmimic").mkdir()
    shutil.copy(folder / "humanoid3d_walk.txt", tmp_path / "deepmimic" / "humanoid3d_mywalk.txt")
    shutil.copy(urdf, tmp_path / "deepmimic" / "humanoid.urdf")
    monkeypatch.setenv("MEOJAX_DATA", str(tmp_path))
    assert dm.available_clips() == ["mywalk"]
    m, _ = dm.load_deepmimic("mywalk")
    assert m.num_frames == len(_frames(folder, "walk"))
    with pytest.raises(MotionFormatError, match="available: mywalk$"):
        dm.load_deepmimic("walk")


def test_pybullet_data_fallback(tmp_path, monkeypatch, folder, urdf):
    """Without the package's copy the clips come from pybullet_data (here a stand-in module), with
    the URDF from its humanoid/ folder."""
    root = tmp_path / "pybullet_data"
    (root / "data" / "motions").mkdir(parents=True)
    (root / "humanoid").mkdir()
    shutil.copy(folder / "humanoid3d_kick.txt", root / "data" / "motions")
    shutil.copy(urdf, root / "humanoid" / "humanoid.urdf")
    fake = types.ModuleType("pybullet_data")
    fake.getDataPath = lambda: str(root)
    monkeypatch.setitem(sys.modules, "pybullet_data", fake)
    monkeypatch.delenv("MEOJAX_DATA", raising=False)
    monkeypatch.setattr(dm, "_package_data_dir", lambda: tmp_path / "absent")
    assert dm.available_clips() == ["kick"]
    m, report = dm.load_deepmimic("kick")
    assert m.num_frames == len(_frames(folder, "kick")) and report.bone_angle_mean_deg < 3.5

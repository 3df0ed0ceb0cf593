"""DeepMimic clips (``mj.load("deepmimic:walk")``): the humanoid3d reference motions that ship with
pybullet, retargeted onto SMPL-22.

A clip is JSON whose ``Frames`` hold 44 numbers per frame: duration, root position (3), root
quaternion (w, x, y, z), then chest, neck, right hip (quaternions), right knee (one angle), right
ankle, right shoulder (quaternions), right elbow (angle), and the same for the left side. The
quaternions are local rotations; knee and elbow angles turn about the revolute axis that
``humanoid.urdf`` gives. Y is up and the root position is in metres; the URDF's link offsets are in
the units pybullet scales by 0.25 when it loads the DeepMimic humanoid (``globalScaling=0.25``).

The DeepMimic body faces +X in its own frame (its right on +Z, knees bending towards -X), where
SMPL faces +Z with its left on +X. The source skeleton is therefore re-expressed in a frame turned
-90 degrees about Y (rest offsets rotated, joint rotations conjugated) so that its rest pose faces
+Z like SMPL's and the retargeter's rest-pose calibration adds no twist; the whole motion is then
turned about Y so that frame 0 faces +Z.

Virtual points stand in for the SMPL joints DeepMimic lacks: the wrists at the ends of the forearms
(the URDF's fixed wrist joints), a head point above the neck, and toe points at the front of the
foot boxes, on their soles. DeepMimic's floor is y = 0, so a foot flat on it has its lowest point
there; the motion is raised by `FOOT_CONTACT_HEIGHT`, where the canonical skeleton's lowest foot
joint sits when the foot is planted.

Clips are found in ``$MEOJAX_DATA/deepmimic``, then in the package's own copy
(``meojax/io/data/deepmimic``: the fifteen clips and ``humanoid.urdf`` as pybullet ships them, with
their zlib licence beside them), then in the installed ``pybullet_data`` package.
"""

from __future__ import annotations

import json
import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from ..errors import MotionFormatError
from ..limits import MAX_FILE_NUMBER, MAX_FRAMES
from ..kinematics.reference import quat_to_matrix_np
from ..motion import Motion
from ..skeleton import FOOT_CONTACT_HEIGHT
from .retarget import RetargetReport, SourceMotion, retarget

PREFIX = "humanoid3d_"
URDF_SCALE = 0.25
"""URDF units -> metres (pybullet's DeepMimic environment loads the humanoid with globalScaling=0.25)."""
FRAME_WIDTH = 44

# (joint, number of values) in the order a frame lists them after duration and root position.
FRAME_LAYOUT: tuple[tuple[str, int], ...] = (
    ("root", 4), ("chest", 4), ("neck", 4),
    ("right_hip", 4), ("right_knee", 1), ("right_ankle", 4), ("right_shoulder", 4), ("right_elbow", 1),
    ("left_hip", 4), ("left_knee", 1), ("left_ankle", 4), ("left_shoulder", 4), ("left_elbow", 1),
)

JOINT_MAP: dict[str, str | None] = {
    "pelvis": "root", "spine1": None, "spine2": None, "spine3": "chest", "neck": "neck", "head": "head",
    **{f"{s}_{b}": f"{s}_{b}" for s in ("left", "right") for b in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist")},
    "left_foot": "left_toe", "right_foot": "right_toe", "left_collar": None, "right_collar": None,
}
"""SMPL joint -> DeepMimic joint (head, toes and wrists are points fixed to their parent links)."""

# DeepMimic axes -> SMPL axes: a turn of -90 degrees about Y takes forward +X to +Z and right +Z to -X.
_TO_SMPL_AXES = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])

# SMPL's rest neck -> head direction (up and a little forward), in DeepMimic's axes (forward = +X):
# the virtual head point lies this way from the neck, on the head sphere, so that the head's rest
# calibration tilts nothing.
_HEAD_DIRECTION = np.array([0.048, 0.069, 0.0]) / np.linalg.norm([0.048, 0.069])


# ---------------------------------------------------------------------------------------------
# where the files are


PACKAGE_DATA = Path(__file__).resolve().parent / "data" / "deepmimic"
"""The clips and humanoid.urdf that ship inside meojax (package data; LICENSE beside them)."""


def _package_data_dir() -> Path:
    return PACKAGE_DATA


def _pybullet_root() -> Path | None:
    """The installed pybullet_data folder, or None (imported only when it is needed)."""
    try:
        import pybullet_data  # noqa: PLC0415 -- optional: only where the package's copy is absent
    except ImportError:
        return None
    return Path(pybullet_data.getDataPath())


def _clip_names(folder: Path) -> list[str]:
    return sorted(p.name[len(PREFIX):-len(".txt")] for p in folder.glob(f"{PREFIX}*.txt"))


def _find_data() -> Path:
    """The folder holding the humanoid3d_*.txt clips: $MEOJAX_DATA/deepmimic, the package's own
    copy, then pybullet_data's data/motions."""
    looked = []
    env = os.environ.get("MEOJAX_DATA")
    for folder in ([Path(env).expanduser() / "deepmimic"] if env else []) + [_package_data_dir()]:
        looked.append(str(folder))
        if folder.is_dir() and _clip_names(folder):
            return folder
    pyb = _pybullet_root()
    if pyb is not None:
        folder = pyb / "data" / "motions"
        looked.append(str(folder))
        if folder.is_dir() and _clip_names(folder):
            return folder
    else:
        looked.append("the pybullet_data package (not installed)")
    raise MotionFormatError("deepmimic", f"no DeepMimic clips found: looked in {', '.join(looked)}; reinstall meojax "
                                         "(it ships them), set MEOJAX_DATA to a data folder holding deepmimic/, "
                                         "or `pip install pybullet`")


def _find_urdf(clip: Path) -> Path:
    """humanoid.urdf beside the clip, else the package's copy (so that a clip meojax wrote anywhere
    reads back), else pybullet_data's humanoid/humanoid.urdf."""
    candidates = [clip.parent / "humanoid.urdf", _package_data_dir() / "humanoid.urdf"]
    if not any(c.is_file() for c in candidates):
        pyb = _pybullet_root()
        if pyb is not None:
            candidates.append(pyb / "humanoid" / "humanoid.urdf")
    for c in candidates:
        if c.is_file():
            return c
    raise MotionFormatError(clip, f"no humanoid.urdf for the link offsets: looked at {', '.join(map(str, candidates))}; "
                                  "put it beside the clip or `pip install pybullet`")


def available_clips() -> list[str]:
    """Names of the DeepMimic clips that `load_deepmimic` can read here."""
    return _clip_names(_find_data())


# ---------------------------------------------------------------------------------------------
# the humanoid


def _floats(path, text: str | None, n: int, what: str) -> np.ndarray:
    try:
        v = np.array([float(x) for x in (text or " ".join(["0"] * n)).split()])
    except ValueError:
        raise MotionFormatError(path, f"{what}: {text!r} is not {n} numbers") from None
    if v.shape != (n,) or not np.isfinite(v).all():
        raise MotionFormatError(path, f"{what}: {text!r} is not {n} finite numbers")
    return v


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll, pitch, yaw -> R = Rz(yaw) Ry(pitch) Rx(roll)."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _parse_urdf(path: Path) -> ET.Element:
    try:
        # pybullet's humanoid.urdf ends in a NUL byte, which XML does not allow
        return ET.fromstring(Path(path).read_bytes().rstrip(b"\x00 \t\r\n"))
    except ET.ParseError as e:
        raise MotionFormatError(path, f"not a readable URDF ({e})") from None
    except OSError as e:
        raise MotionFormatError(path, f"cannot read the URDF ({e.strerror or e})") from None


def _urdf_joints(path: Path, robot: ET.Element) -> dict[str, dict]:
    """Joints of humanoid.urdf by child link: parent link, origin (metres), rotation, type, axis,
    and the child link's collision geometry (the foot box)."""
    boxes = {}
    for link in robot.iter("link"):
        box = link.find("collision/geometry/box")
        if box is not None:
            origin = link.find("collision/origin")
            boxes[link.get("name")] = (_floats(path, None if origin is None else origin.get("xyz"), 3, "box origin"),
                                       _floats(path, box.get("size"), 3, "box size"))
    joints = {}
    for joint in robot.iter("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            raise MotionFormatError(path, f"joint {joint.get('name')!r} lacks a parent or child link")
        origin = joint.find("origin")
        axis = joint.find("axis")
        xyz = _floats(path, None if origin is None else origin.get("xyz"), 3, f"joint {joint.get('name')} origin")
        rpy = _floats(path, None if origin is None else origin.get("rpy"), 3, f"joint {joint.get('name')} rpy")
        a = _floats(path, "1 0 0" if axis is None else axis.get("xyz"), 3, f"joint {joint.get('name')} axis")
        joints[child.get("link")] = dict(parent=parent.get("link"), offset=xyz * URDF_SCALE, rot=_rpy_matrix(rpy),
                                         type=joint.get("type"), axis=a / max(np.linalg.norm(a), 1e-12),
                                         box=boxes.get(child.get("link")))
    return joints


def _skeleton(urdf: Path):
    """Source joints (names, parents), each one's offset/rotation from its parent, DeepMimic axes."""
    robot = _parse_urdf(urdf)
    joints = _urdf_joints(urdf, robot)
    needed = [j for j, _ in FRAME_LAYOUT[1:]] + ["left_wrist", "right_wrist"]
    missing = [j for j in needed if j not in joints]
    if missing:
        raise MotionFormatError(urdf, f"not the DeepMimic humanoid: no link {', '.join(missing)}")
    names = ["root"]
    parents = [-1]
    offsets = [np.zeros(3)]
    rots = [np.eye(3)]
    kinds = ["root"]
    axes = [np.zeros(3)]
    order = needed  # parents come before children in this order
    for name in order:
        j = joints[name]
        if j["parent"] not in names:
            raise MotionFormatError(urdf, f"link {name}'s parent {j['parent']!r} is not a DeepMimic joint")
        names.append(name)
        parents.append(names.index(j["parent"]))
        offsets.append(j["offset"])
        rots.append(j["rot"])
        kinds.append(j["type"])
        axes.append(j["axis"])
    # virtual points: the head (on the head sphere, see _HEAD_DIRECTION), the toes (front of the
    # foot box, on its sole)
    head = robot.find("link[@name='neck']/collision/origin")
    head_centre = _floats(urdf, None if head is None else head.get("xyz"), 3, "neck sphere origin") * URDF_SCALE
    extra = [("head", "neck", _HEAD_DIRECTION * max(float(np.linalg.norm(head_centre)), 0.1))]
    for side in ("right", "left"):
        box = joints[f"{side}_ankle"]["box"]
        if box is None:
            raise MotionFormatError(urdf, f"link {side}_ankle has no foot box")
        centre, size = box
        extra.append((f"{side}_toe", f"{side}_ankle", np.array([centre[0] + size[0] / 2, centre[1] - size[1] / 2, centre[2]]) * URDF_SCALE))
    for name, parent, off in extra:
        names.append(name)
        parents.append(names.index(parent))
        offsets.append(np.asarray(off, np.float64))
        rots.append(np.eye(3))
        kinds.append("fixed")
        axes.append(np.zeros(3))
    return tuple(names), tuple(parents), np.stack(offsets), np.stack(rots), kinds, np.stack(axes)


# ---------------------------------------------------------------------------------------------
# reading a clip


def _axis_angle_matrix(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations (T, 3, 3) by `angle` (T,) about the unit `axis` (3,)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def read_frames(path: Path) -> tuple[np.ndarray, float]:
    """The (T, 44) frame table of a DeepMimic clip and its frame rate; MotionFormatError if malformed."""
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise MotionFormatError(path, f"not a text file (byte {e.start} is not UTF-8)") from None
    except OSError as e:
        raise MotionFormatError(path, f"cannot read the file ({e.strerror or e})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise MotionFormatError(path, f"not valid JSON (line {e.lineno}, column {e.colno}: {e.msg})") from None
    except RecursionError:
        raise MotionFormatError(path, "nested too deeply to be a DeepMimic clip") from None
    if not isinstance(data, dict) or "Frames" not in data:
        raise MotionFormatError(path, "not a DeepMimic clip: expected a JSON object with a 'Frames' list")
    frames = data["Frames"]
    if not isinstance(frames, list):
        raise MotionFormatError(path, "'Frames' must be a list of frames")
    if not frames:
        raise MotionFormatError(path, "the clip has zero frames")
    for i, f in enumerate(frames):
        if not isinstance(f, list):
            raise MotionFormatError(path, f"frame {i} is {str(f)[:40]!r}, not a list of {FRAME_WIDTH} numbers")
        if len(f) != FRAME_WIDTH:
            raise MotionFormatError(path, f"frame {i} has {len(f)} values, expected {FRAME_WIDTH} (duration, root "
                                          "position, root and 12 joint rotations)")
        bad = next((k for k, v in enumerate(f) if isinstance(v, bool) or not isinstance(v, (int, float))), None)
        if bad is not None:
            raise MotionFormatError(path, f"frame {i}, value {bad} is {f[bad]!r}, not a number")
    F = np.asarray(frames, np.float64)
    if not (np.abs(F) <= MAX_FILE_NUMBER).all():  # also NaN
        i, k = np.argwhere(~(np.abs(F) <= MAX_FILE_NUMBER))[0]
        raise MotionFormatError(path, f"frame {i}, value {k} is {F[i, k]:g}: NaN or infinite, or beyond ±{MAX_FILE_NUMBER:g}")
    if len(F) > MAX_FRAMES:
        raise MotionFormatError(path, f"{len(F)} frames: meojax reads motions of up to {MAX_FRAMES} frames")
    col = 4
    for name, n in FRAME_LAYOUT:
        if n == 4:
            norm = np.linalg.norm(F[:, col:col + 4], axis=-1)
            if (norm < 1e-6).any():
                raise MotionFormatError(path, f"frame {int(np.argmax(norm < 1e-6))}: the {name} quaternion is zero")
        col += n
    d = F[:, 0]
    if (d < 0).any():
        raise MotionFormatError(path, f"frame {int(np.argmax(d < 0))} has a negative duration")
    positive = d[d > 0]
    if positive.size:
        fps = 1.0 / float(np.median(positive))
    elif len(F) == 1:
        fps = 30.0
    else:
        raise MotionFormatError(path, "no frame has a positive duration, so the frame rate is unknown")
    return F, fps


def _forward(F: np.ndarray, skeleton) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The clip's frames (T, 44) through the URDF's forward kinematics, in DeepMimic's axes: local
    rotations (T, J, 3, 3) (each joint's own, after its URDF origin rotation), world rotations
    (T, J, 3, 3), world positions (T, J, 3) (file units), and the rest positions (J, 3)."""
    names, parents, offsets, joint_rots, kinds, axes = skeleton
    T = len(F)
    local = np.broadcast_to(np.eye(3), (T, len(names), 3, 3)).copy()
    col = 4
    for name, n in FRAME_LAYOUT:
        j = names.index(name)
        if n == 4:
            q = F[:, col:col + 4]
            local[:, j] = quat_to_matrix_np(q / np.linalg.norm(q, axis=-1, keepdims=True))
        else:
            local[:, j] = _axis_angle_matrix(axes[j], F[:, col])
        col += n
    assert col == FRAME_WIDTH

    R = np.empty_like(local)
    P = np.empty((T, len(names), 3))
    rest = np.zeros((len(names), 3))
    rest_R = np.broadcast_to(np.eye(3), (len(names), 3, 3)).copy()
    for j, p in enumerate(parents):
        if p < 0:
            R[:, j], P[:, j] = local[:, j], F[:, 1:4]
        else:
            R[:, j] = R[:, p] @ joint_rots[j] @ local[:, j]
            P[:, j] = P[:, p] + R[:, p] @ offsets[j]
            rest_R[j] = rest_R[p] @ joint_rots[j]
            rest[j] = rest[p] + rest_R[p] @ offsets[j]
    return local, R, P, rest


def _facing_turn(names, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The loader's turn about Y (3, 3) that makes frame 0 face +Z, and the point it turns about
    (frame 0's pelvis on the floor), from world positions (T, J, 3) already in SMPL's axes."""
    i = names.index
    across = (P[0, i("left_hip")] - P[0, i("right_hip")]) + (P[0, i("left_shoulder")] - P[0, i("right_shoulder")])
    fwd = np.cross(across, [0.0, 1.0, 0.0])
    yaw = math.atan2(fwd[0], fwd[2]) if np.hypot(fwd[0], fwd[2]) > 1e-9 else 0.0
    c, s = math.cos(-yaw), math.sin(-yaw)
    Y = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return Y, np.array([P[0, 0, 0], 0.0, P[0, 0, 2]])


def _check_hinges(skeleton, urdf) -> None:
    names, kinds = skeleton[0], skeleton[4]
    for name, n in FRAME_LAYOUT:
        if n == 1 and kinds[names.index(name)] not in ("revolute", "continuous"):
            raise MotionFormatError(urdf, f"joint {name} must be revolute (the clip gives it one angle), found {kinds[names.index(name)]}")


def _source_motion(F: np.ndarray, fps: float, urdf: Path, path, turn=None) -> SourceMotion:
    """The clip through the URDF's forward kinematics, in SMPL's axes and turned to face +Z at frame
    0 (or by `turn`, a (Y, origin) pair from `_facing_turn`)."""
    skeleton = _skeleton(urdf)
    _check_hinges(skeleton, urdf)
    names, parents = skeleton[0], skeleton[1]
    _, R, P, rest = _forward(F, skeleton)

    # re-express in SMPL's axes (rest faces +Z), then turn about Y so that frame 0 faces +Z
    C = _TO_SMPL_AXES
    R = C @ R @ C.T
    P = P @ C.T
    rest = rest @ C.T
    Y, origin = _facing_turn(names, P) if turn is None else turn
    P = (P - origin) @ Y.T + origin
    R = Y @ R
    return SourceMotion(names, parents, rest, R, P, fps)


def load_deepmimic_file(path: str | Path, urdf: str | Path | None = None) -> tuple[Motion, RetargetReport]:
    """Read one DeepMimic clip file (``humanoid.urdf`` from beside it unless given) onto SMPL-22."""
    path = Path(path)
    F, fps = read_frames(path)
    urdf = Path(urdf) if urdf is not None else _find_urdf(path)
    return _canonical(F, fps, urdf, path)


def _canonical(F: np.ndarray, fps: float, urdf: Path, path, turn=None) -> tuple[Motion, RetargetReport]:
    """A clip's frames (T, 44) onto SMPL-22, as `load_deepmimic_file` reads them (turned by `turn`
    instead of to face +Z at frame 0, where given)."""
    motion, report = retarget(_source_motion(F, fps, urdf, path, turn), JOINT_MAP, refloor=False)
    # DeepMimic's floor is y = 0 and its toe points lie on the sole: a foot on the floor has its
    # lowest joint there, which on the canonical skeleton sits FOOT_CONTACT_HEIGHT up
    lifted = np.asarray(motion.root) + np.array([0.0, FOOT_CONTACT_HEIGHT, 0.0], np.float32)
    return motion.replace(root=jnp.asarray(lifted)), report


def load_deepmimic(name: str) -> tuple[Motion, RetargetReport]:
    """A DeepMimic clip by name (``"walk"``, ``"kick"``, ...; see `available_clips`) or by path to
    its file, retargeted onto SMPL-22, with the retargeting report."""
    return load_deepmimic_file(clip_path(name))


def clip_path(name: str) -> Path:
    """The file of a DeepMimic clip named as `load_deepmimic` takes it (a name or a path)."""
    if name.endswith((".txt", ".json")) or "/" in name or os.sep in name:
        p = Path(name).expanduser()
        if not p.is_file():
            raise MotionFormatError(p, "no such file")
        return p
    folder = _find_data()
    clip = folder / f"{PREFIX}{name}.txt"
    if not name or not clip.is_file():
        raise MotionFormatError(f"deepmimic:{name}", f"unknown DeepMimic clip; available: {', '.join(_clip_names(folder))}")
    return clip

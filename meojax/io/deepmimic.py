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
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import jax
import numpy as np

from ..errors import MotionFormatError
from ..limits import MAX_FILE_NUMBER, MAX_FRAMES
from ..kinematics.reference import forward_kinematics_np, matrix_to_quat_np, quat_to_matrix_np
from ..motion import Motion
from ..skeleton import FOOT_CONTACT_HEIGHT, JOINTS, SMPL22
from .atomic import atomic_write_bytes
from .retarget import RetargetReport, SourceMotion, retarget
from .trace import EditTrace, changed_joints, resample_linear, resample_quaternions, source_rows, warped_source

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
    return motion.replace(root=jax.device_put(lifted)), report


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


# ---------------------------------------------------------------------------------------------
# writing an edit back


def save_deepmimic_onto(source: str | Path, edited: Motion, trace: EditTrace, out_path: str | Path) -> None:
    """Write `edited`, an edit of the DeepMimic clip `source`, as that clip with only the edit in it.

    source: ``"deepmimic:NAME"``, or the path of a DeepMimic clip (``humanoid.urdf`` beside it or
    from pybullet, as the loader finds it). edited: the edited motion on the canonical skeleton
    (`ApplyResult.motion`), trace: its edit's trace (`ApplyResult.trace`; `EditTrace()` for an edit
    that did not retime). The output is DeepMimic JSON with the source's keys in its order and its
    frame layout (44 numbers: duration, root position (file units), root and joint quaternions
    w, x, y, z, knee and elbow angles (radians)).

    The source's frames go through the trace's warps first (root position and hinge angles linearly,
    quaternions by slerp; output frames that show a source frame exactly take its numbers as they
    are; every frame of a retimed clip lasts the source's frame duration, the last the source's
    last). On frames the edit changed, and on frames between two of the source's (whose blend loads
    a little off the canonical blend), each DeepMimic joint takes the change of its canonical joint's
    world rotation, D_j = W_edit_j W_before_j^T (through the canonical skeleton's forward kinematics;
    before: `warp_motion(load(source), trace)`, or what the blended frame loads as): its new world
    rotation is D_j times its old one, in DeepMimic's axes, and its local rotation follows from its
    parent's new one. Where DeepMimic cannot follow (a knee or elbow turns about one URDF axis only;
    it has one chest joint where SMPL has spine1, spine2, spine3 and the collars) the root, chest and
    limbs are solved for the joint positions instead (`_transfer`). The root moves with the canonical
    root (divided by the loader's scale, metres per file unit), then by what still separates the
    loaded file's root from `edited`'s (the loader sets the height from the feet). A joint whose
    canonical rotations (its own and those of the canonical joints between it and its DeepMimic
    parent) the edit left as `warp_motion(load(source), trace)` has them (within `unchanged_frames`'
    1e-6) keeps the source's numbers. The text is the source's but for the numbers that changed,
    each written as the source writes the number it replaces (as many decimals; right-aligned where
    the source pads its numbers), so a no-op edit gives the file back byte for byte. The file appears
    whole or not at all.

    Loading the file gives `edited`'s joint positions to a micrometre where the edit's canonical
    pose fits the DeepMimic body; edits that bend the canonical spine or collars come back within a
    few centimetres at the bent frames (the DeepMimic body cannot bend there). The loader turns a clip
    to face +Z at frame 0, so an edit that turns frame 0's hips or shoulders loads turned with it."""
    text = str(source)
    path = clip_path(text.split(":", 1)[1] if text.startswith("deepmimic:") else text)
    F, fps = read_frames(path)
    raw = path.read_bytes().decode("utf-8")  # read_frames checked it
    urdf = _find_urdf(path)
    skeleton = _skeleton(urdf)
    _check_hinges(skeleton, urdf)
    src, report = _canonical(F, fps, urdf, path)
    warped = warped_source(src, edited, trace, out_path)
    root_e, q_e = np.asarray(edited.root), np.asarray(edited.rotations)

    out = _warp_frames(F, trace)
    moved, root_moved = changed_joints(warped, edited)  # (T_out, 22) canonical joints the edit turned, (T_out,)
    C = _TO_SMPL_AXES
    turn = _facing_turn(skeleton[0], _forward(F, skeleton)[2] @ C.T)  # the source's, as the edit saw it
    K = turn[0] @ C  # the loader's frame: rotations R -> K R C^T, position changes dp -> dp K^T
    before_root, before_q = np.array(warped.root, np.float64), np.array(warped.rotations, np.float64)
    between = source_rows(len(F), trace) < 0
    if between.any():
        # a frame between two of the source's: its blend of the clip's numbers does not load as the
        # blend of the canonical poses (the retargeting is not linear), so it is written as a change
        # from what it loads as to what the edit has there
        blend = _canonical(out, fps, urdf, path, turn)[0]
        before_root[between] = np.asarray(blend.root)[between]
        before_q[between] = np.asarray(blend.rotations)[between]
        moved[between], root_moved[between] = True, True
    frames = np.flatnonzero(moved.any(1) | root_moved)
    if frames.size:
        before = (before_root[frames], before_q[frames])
        out[frames] = _transfer(out[frames], skeleton, before, (root_e[frames], q_e[frames]), moved[frames],
                                root_moved[frames], K, report.scale)
        # the loader sets the root's height from the feet: move it until the file loads where the edit has it
        back = np.asarray(_canonical(out, fps, urdf, path, turn)[0].root, np.float64)[frames]
        error = root_e[frames].astype(np.float64) - back
        off = np.abs(error).max(1) > 1e-6
        out[frames[off], 1:4] += error[off] @ K / report.scale
    atomic_write_bytes(out_path, _clip_text(raw, F, out, trace).encode("utf-8"))


def _warp_frames(F: np.ndarray, trace: EditTrace) -> np.ndarray:
    """The frame table (T, 44) through the trace's warps, (T_out, 44): root position and hinge
    angles linearly, quaternions by slerp; output frames on a source frame take it as it is. A
    retimed clip's frames last the source's frame duration (its last frame the source's last)."""
    if not trace.retimed:
        return F.copy()
    rows = source_rows(len(F), trace)
    out = F[np.maximum(rows, 0)].copy()
    between = rows < 0
    if between.any():
        col = 4
        linear = [1, 2, 3]
        for _, n in FRAME_LAYOUT:
            if n == 4:
                q = F[:, col:col + 4] / np.linalg.norm(F[:, col:col + 4], axis=-1, keepdims=True)
                out[between, col:col + 4] = resample_quaternions(q, trace)[between]
            else:
                linear.append(col)
            col += n
        out[np.ix_(between, linear)] = resample_linear(F[:, linear], trace)[between]
    positive = F[:, 0][F[:, 0] > 0]
    if positive.size:
        out[:, 0] = positive[np.argmin(np.abs(positive - np.median(positive)))]  # a duration the file holds
    out[-1, 0] = F[-1, 0]
    return out


def _canonical_chains(names, parents) -> dict[str, list[int]]:
    """For each DeepMimic joint with channels: its canonical joint and the canonical joints between
    it and its DeepMimic parent's (their rotations all move it relative to its parent)."""
    to_smpl = {dm: j for j, dm in ((JOINTS.index(k), v) for k, v in JOINT_MAP.items()) if dm is not None}
    chains = {}
    for name, _ in FRAME_LAYOUT:
        p = parents[names.index(name)]
        stop = to_smpl[names[p]] if p >= 0 else -1
        chain, j = [], to_smpl[name]
        while j != stop and j >= 0:
            chain.append(j)
            j = SMPL22.parents[j]
        chains[name] = chain
    return chains


_LACKING = {"root": ("spine1", "spine2"), "chest": ("left_collar", "right_collar")}
"""Canonical joints the DeepMimic body lacks between a DeepMimic joint with several bones and its
children: loading a clip gives them their parent's rotation, so where an edit turns them, the
DeepMimic root or chest cannot follow its canonical joint's own change and takes the rotation that
puts all the canonical joints on it closest to where the edit has them instead."""

_END_WEIGHT = {"knee": 10.0, "elbow": 4.0}
"""How much more a limb re-solved from a moved hip or shoulder weighs its end (ankle: the feet must
not slide; wrist) than its middle joint: a nearly straight limb reaches a moved end only by bending
a lot, so the middle is not given up entirely."""

_LIMBS = {"right_knee": "right_ankle", "left_knee": "left_ankle", "right_elbow": "right_wrist", "left_elbow": "left_wrist"}
"""Each hinge and the joint at the end of its limb (both DeepMimic names)."""


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _turns(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations (n, 3, 3) by angle (n,) about unit axes (n, 3)."""
    K = np.zeros(axis.shape + (3,))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _signed_angle(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Angles (n,) about `axis` (3,) or (n, 3) from a to b (n, 3), both seen in the plane across the axis."""
    a = a - (a * axis).sum(-1, keepdims=True) * axis
    b = b - (b * axis).sum(-1, keepdims=True) * axis
    return np.arctan2((np.cross(a, b) * axis).sum(-1), (a * b).sum(-1))


def _mapped_children(j: int) -> list[int]:
    """Canonical descendants of j that the DeepMimic body has, looking through those it lacks."""
    out = []
    for c in SMPL22.children[j]:
        out.extend([c] if JOINT_MAP.get(JOINTS[c]) is not None else _mapped_children(c))
    return out


def _reload_positions(W: np.ndarray, root: np.ndarray) -> np.ndarray:
    """Canonical joint positions (n, 22, 3) from world rotations W (n, 22, 3, 3) as loading a
    DeepMimic clip gives them: the joints DeepMimic lacks take their parent's rotation (W is
    updated so)."""
    P = np.empty(W.shape[:-2] + (3,))
    for j, p in enumerate(SMPL22.parents):
        if p < 0:
            P[:, j] = root
            continue
        if JOINT_MAP[JOINTS[j]] is None:
            W[:, j] = W[:, p]
        P[:, j] = P[:, p] + W[:, p] @ SMPL22.offsets_array[j]
    return P


def _two_bone(X: np.ndarray, E: np.ndarray, A: np.ndarray, l1: float, l2: float, end_weight: float,
              iterations: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Directions (n, 3) of a limb's two bones (lengths l1, l2) from its root X (n, 3) that put its
    middle joint and its end closest to E and A (n, 3): least squares, the end weighing
    `end_weight` times the middle. Where X, E and A fit the lengths, exactly there."""
    up, down = _unit(E - X), _unit(A - E)
    for _ in range(iterations):  # each step minimises over one bone, so the error never grows
        up = _unit((E - X) + end_weight * (A - X - l2 * down))
        down = _unit(A - X - l1 * up)
    return up, down


def _transfer(F: np.ndarray, skeleton, before: tuple[np.ndarray, np.ndarray], after: tuple[np.ndarray, np.ndarray],
              moved: np.ndarray, root_moved: np.ndarray, K: np.ndarray, scale: float) -> np.ndarray:
    """Frames (n, 44) of the clip (already through the warps) changed as the canonical motion
    changes from `before` (the source, warped) to `after` (the edit) on those frames, each a root
    (n, 3) and rotations (n, 22, 4); moved (n, 22), root_moved (n,): the canonical joints whose
    rotation changed, and whether the root moved (`trace.changed_joints`); K: DeepMimic's axes ->
    the loader's; scale: metres per file unit. Returns the frames.

    Each DeepMimic joint turns in the world as its canonical joint does (D_j = W_edit_j W_source_j^T).
    Loading the file gives each canonical bone its DeepMimic bone's direction and the joints
    DeepMimic lacks (spine1, spine2, the collars) their parent's rotation, so where the edit turned
    those, the root and the chest cannot follow their canonical joints: each takes the rotation that
    puts the canonical joints on it (its children and the joints it lacks) closest to where the edit
    has them, from where loading puts it (least squares), and the neck, where that moved it, points
    at where the edit has the head. A limb whose hinge (knee, elbow) the edit turned, or whose root
    (hip, shoulder) loading puts elsewhere than the edit, is solved again on the canonical skeleton:
    two bones from where loading puts the root that bring the knee or elbow and the ankle or wrist
    closest to where the edit has them (exactly, where the root has not moved; else the end weighing
    `_END_WEIGHT` times the middle); the hip or shoulder then swings onto the first bone and twists
    about it so that the hinge's one axis lies across both bones, and the hinge takes the angle
    between them. Every other joint, the ankles included, keeps the world rotation the change asks."""
    from .retarget import swing, wahba

    names, parents, offsets, joint_rots, kinds, axes = skeleton
    n = len(F)
    local, R, _, _ = _forward(F, skeleton)
    (root_before, q_before), (root_after, q_after) = before, after
    W_before = forward_kinematics_np(SMPL22, quat_to_matrix_np(q_before), root_before)[0]
    W_after, P_after = forward_kinematics_np(SMPL22, quat_to_matrix_np(q_after), root_after)
    rest, lengths = SMPL22.rest_positions, np.linalg.norm(SMPL22.offsets_array, axis=-1)
    to_smpl = {dm: JOINTS.index(k) for k, dm in JOINT_MAP.items() if dm is not None}

    # Where loading the file puts each canonical joint: the retargeter gives each canonical bone its
    # DeepMimic bone's direction, the joints DeepMimic lacks their parent's rotation, and fits a
    # joint with several bones to them. Where the edit bent what DeepMimic lacks, the root, chest and
    # neck point their bones, from where loading puts them, at where the edit has their children.
    W_reload = W_after.copy()  # each canonical joint's world rotation once the file is loaded again
    P_reload = _reload_positions(W_reload, root_after)
    refit = {}
    for dm in ("root", "chest", "neck"):
        j = to_smpl[dm]
        off = np.linalg.norm(P_reload[:, j] - P_after[:, j], axis=-1) > 1e-7
        refit[dm] = off | moved[:, [JOINTS.index(x) for x in _LACKING.get(dm, ())]].any(1)
        f = np.flatnonzero(refit[dm])
        if not f.size:
            continue
        # the canonical joints on this DeepMimic body part: its children, and the joints it lacks
        kids = _mapped_children(j) + [JOINTS.index(x) for x in _LACKING.get(dm, ())]
        bones = rest[kids] - rest[j]
        aims = P_after[f][:, kids] - P_reload[f][:, j, None]
        if len(kids) > 1:  # the rotation that takes them closest to where the edit has them (least squares)
            W_reload[f, j] = wahba(np.broadcast_to(bones, aims.shape), aims, np.ones(len(kids)))
        else:  # the edit's rotation, swung so that the bone points at the aim
            W_reload[f, j] = swing(_unit(W_after[f, j] @ bones[0]), _unit(aims[:, 0])) @ W_after[f, j]
        P_reload = _reload_positions(W_reload, root_after)
    D = K.T @ W_reload @ np.swapaxes(W_before, -1, -2) @ K  # each canonical joint's world change, DeepMimic axes

    chains = _canonical_chains(names, parents)
    out = F.copy()
    R_new, exact, cols = {}, {}, {}
    col = 4
    for name, width in FRAME_LAYOUT:
        cols[name] = slice(col, col + width)
        col += width
    for name, width in FRAME_LAYOUT:
        s, p = names.index(name), parents[names.index(name)]
        chain = chains[name]
        # a joint whose canonical chain did not turn, under a parent that turned exactly as its own
        # canonical joint did, keeps its numbers: its new local rotation is its old one
        keep = ~moved[:, chain].any(1) & (exact[p] if p >= 0 else True) & ~refit.get(name, False)
        if width == 4:
            target = D[:, chain[0]] @ R[:, s]  # the world rotation the change asks of this joint
            L = target if p < 0 else joint_rots[s].T @ np.swapaxes(R_new[p], -1, -2) @ target
            out[:, cols[name]] = np.where(keep[:, None], F[:, cols[name]], _quaternion_like(L, F[:, cols[name]]))
            L = np.where(keep[:, None, None], local[:, s], L)
            exact[s] = ~refit.get(name, np.zeros(n, bool))
        else:
            # a hinge: keep it where nothing of its limb changed and its root stays; else solve the limb
            u, end = p, names.index(_LIMBS[name])
            ju, js, je = to_smpl[names[u]], to_smpl[name], to_smpl[_LIMBS[name]]
            displaced = np.linalg.norm(P_reload[:, ju] - P_after[:, ju], axis=-1) > 1e-7
            keep &= ~displaced
            up, down = _two_bone(P_reload[:, ju], P_after[:, js], P_after[:, je], lengths[js], lengths[je],
                                 _END_WEIGHT[name.split("_")[1]])
            up, down = up @ K, down @ K  # into DeepMimic's axes
            R_u = swing(_unit(R_new[u] @ offsets[s]), up) @ R_new[u]
            axis = R_u @ joint_rots[s] @ axes[s]
            want = np.cross(up, down)
            want = np.where(np.linalg.norm(want, axis=-1, keepdims=True) > 1e-9, _unit(want), axis)
            want = np.where((want * axis).sum(-1, keepdims=True) < 0, -want, want)
            R_u = _turns(up, _signed_angle(axis, want, up)) @ R_u
            frame = R_u @ joint_rots[s]
            theta = _signed_angle(np.broadcast_to(offsets[end], (n, 3)), np.einsum("nji,nj->ni", frame, down), axes[s])
            source = F[:, cols[name].start]
            theta = source + np.mod(theta - source + np.pi, 2 * np.pi) - np.pi  # the turn nearest the source's angle
            pu = parents[u]
            L_u = joint_rots[u].T @ np.swapaxes(R_new[pu], -1, -2) @ R_u
            out[:, cols[names[u]]] = np.where(keep[:, None], out[:, cols[names[u]]], _quaternion_like(L_u, F[:, cols[names[u]]]))
            R_new[u] = np.where(keep[:, None, None], R_new[u], R_u)
            out[:, cols[name]] = np.where(keep, source, theta)[:, None]
            L = _axis_angle_matrix(axes[s], out[:, cols[name].start])
            exact[s] = keep
        R_new[s] = L if p < 0 else R_new[p] @ joint_rots[s] @ L
    delta = root_after.astype(np.float64) - root_before
    out[root_moved, 1:4] += delta[root_moved] @ K / scale
    return out


def _quaternion_like(L: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Rotations (n, 3, 3) as quaternions (n, 4) w, x, y, z on the side of `ref` (n, 4) (the same
    rotations, written as the source writes its neighbours)."""
    q = matrix_to_quat_np(L)
    return np.where((q * ref).sum(-1, keepdims=True) < 0, -q, q)


_NUMBER = re.compile(r"-?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def _clip_text(raw: str, F: np.ndarray, out: np.ndarray, trace: EditTrace) -> str:
    """The clip's text `raw` with its frame table F (T, 44) replaced by `out` (T_out, 44), F through
    the trace's warps and the edit.

    Everything but the frames' numbers is the source's text as it is (keys, spacing, line breaks);
    each output frame is written in the layout of its source frame (between frames: the one
    before), a number equal to the source's number there as the source writes it, a new one with
    as many decimals as the source's (right-aligned where the source pads its numbers). A no-op
    edit gives the file back byte for byte. Where the text cannot be matched number for number
    with F, the frames are written anew (shortest exact decimals)."""
    layout = _frame_layout(raw, F)
    if layout is None:
        data = json.loads(raw)
        frames = ",\n".join("[" + ", ".join(repr(x) for x in row) + "]" for row in out.tolist())
        items = [f'"Frames":\n[\n{frames}\n]' if k == "Frames" else f"{json.dumps(k)}: {json.dumps(v)}" for k, v in data.items()]
        return "{\n" + ",\n".join(items) + "\n}\n"
    head, lines, gaps, tail = layout
    rows = source_rows(len(F), trace)
    before = np.floor(resample_linear(np.arange(len(F), dtype=np.float64), trace)).astype(int)
    at = np.where(rows >= 0, rows, np.clip(before, 0, len(F) - 1))  # the source frame whose layout each takes
    written = []
    for u, row in enumerate(out.tolist()):
        pieces, tokens = lines[at[u]]
        text = [pieces[0]]
        for k, x in enumerate(row):
            token = tokens[k]
            if x != F[at[u], k]:
                frac = token.split(".")[1] if "." in token and "e" not in token.lower() else None
                new = f"{x:.{len(frac)}f}" if frac else repr(float(x))
                pad = len(text[-1]) - len(text[-1].rstrip(" "))  # spaces that right-align the number
                if pad:
                    text[-1] = text[-1].rstrip(" ") + " " * max(pad + len(token) - len(new), 1)
                token = new
            text += [token, pieces[k + 1]]
        written.append("".join(text))
    if trace.retimed:
        gaps = [gaps[0] if gaps else ","] * (len(written) - 1)
    return head + "".join(g + line for g, line in zip([""] + gaps, written)) + tail


def _frame_layout(raw: str, F: np.ndarray):
    """The clip's text split around its frames' numbers: the text before the first frame, for each
    frame the text between its numbers (45 pieces) and its numbers as written (44), the text between
    frames, and the text after the last; None where the numbers found are not F's."""
    m = re.search(r'"Frames"\s*:\s*\[', raw)
    if m is None:
        return None
    lines, spans, pos = [], [], m.end()
    for _ in range(len(F)):
        frame = re.compile(r"\s*\[([^\[\]]*)\]").match(raw, pos)
        if frame is None:
            return None
        inner, offset = frame.group(1), frame.start(1)
        tokens = list(_NUMBER.finditer(inner))
        if len(tokens) != FRAME_WIDTH:
            return None
        pieces = [raw[frame.start():offset + tokens[0].start()]]
        pieces += [inner[a.end():b.start()] for a, b in zip(tokens, tokens[1:])]
        pieces.append(raw[offset + tokens[-1].end():frame.end()])
        lines.append((pieces, [t.group() for t in tokens]))
        spans.append((frame.start(), frame.end()))
        pos = frame.end()
        comma = re.compile(r"\s*,").match(raw, pos)
        if comma is not None and len(lines) < len(F):
            pos = comma.end()
    values = np.array([[float(t) for t in tokens] for _, tokens in lines])
    if not np.array_equal(values, F):
        return None
    gaps = [raw[a[1]:b[0]] for a, b in zip(spans, spans[1:])]
    # the first frame's text starts with its own leading whitespace; keep that with the frame
    return raw[:spans[0][0]], lines, gaps, raw[spans[-1][1]:]

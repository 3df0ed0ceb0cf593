"""AMASS motions (``.npz`` with SMPL, SMPL-H or SMPL-X ``poses`` in axis-angle, ``trans``,
``mocap_framerate``): read onto the canonical skeleton, which is SMPL's, so the body's 22 joints
apply as they are; and an edit written back into the source's own file (`save_amass_onto`).

The reader turns Z up into Y up, moves `trans` (the model's origin) to the pelvis, and shifts the
motion up or down so the feet stand on the floor at y = 0; the writer undoes exactly that."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from ..errors import MotionFormatError
from ..kinematics.reference import forward_kinematics_np, matrix_to_quat_np, quat_to_matrix_np
from ..limits import MAX_FRAMES
from ..motion import Motion, motion_from_arrays
from ..skeleton import FOOT_CONTACT_HEIGHT, SMPL22
from .atomic import atomic_write_bytes
from .formats import check_file, reading
from .npz import checked_fps, float_array, number, read_npz_arrays
from .trace import EditTrace, changed_joints, resample_linear, resample_quaternions, source_rows, warped_source

# AMASS is Z up; meojax is Y up: (x, y, z) -> (x, z, -y)
_Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
# SMPL's neutral pelvis joint in the model's own frame; AMASS `trans` moves the model, so the pelvis
# sits at trans + this offset.
_SMPL_PELVIS_OFFSET = np.array([-0.0018, -0.2233, 0.0282])

BODY_COLUMNS = 66
"""Columns of `poses` that are the canonical skeleton's: the root orientation and 21 body joints,
three axis-angle numbers each (radians). The rest (SMPL-H hands; SMPL-X jaw, eyes, hands) is not."""

_NOT_PER_FRAME = frozenset({"betas", "num_betas", "gender", "mocap_framerate", "mocap_frame_rate", "surface_model_type",
                            "labels", "latent_labels", "vids", "markers_latent", "markers_latent_vids"})
"""Arrays of an AMASS file that describe the subject or the capture, never one row per frame."""

_AXIS_ANGLE_ARRAYS = ("root_orient", "pose_body", "pose_hand", "pose_jaw", "pose_eye")
"""Per-frame arrays of axis-angle triples (AMASS's SMPL-X files split `poses` into these)."""


def load_amass(path, data) -> Motion:
    return _amass_motion(path, data)[0]


def _amass_motion(path, data) -> tuple[Motion, float]:
    """The motion an AMASS file's arrays hold, on the canonical skeleton, and the floor shift (metres,
    added to the root's height) that put its feet on y = 0. In NumPy (float64): eager JAX here
    compiled a dozen small programs per clip length, seconds on the first read of a file."""
    poses, trans = float_array(path, data, "poses"), float_array(path, data, "trans")
    if poses.ndim != 2 or poses.shape[1] < BODY_COLUMNS or trans.shape != (poses.shape[0], 3):
        raise MotionFormatError(path, f"AMASS needs poses (T, >=66) and trans (T, 3), found {poses.shape} and {trans.shape}")
    if poses.shape[0] == 0:
        raise MotionFormatError(path, "the motion has zero frames")
    fps = checked_fps(path, number(path, data, "mocap_framerate", 120.0))
    if poses.shape[0] > MAX_FRAMES:
        raise MotionFormatError(path, f"{poses.shape[0]} frames: meojax reads motions of up to {MAX_FRAMES} frames")
    q = _axis_angle_to_quat_np(poses[:, :BODY_COLUMNS].reshape(-1, 22, 3))
    q[:, 0] = matrix_to_quat_np(_Z_UP_TO_Y_UP @ quat_to_matrix_np(q[:, 0]))
    root = (trans + _SMPL_PELVIS_OFFSET) @ _Z_UP_TO_Y_UP.T
    _, P = forward_kinematics_np(SMPL22, quat_to_matrix_np(q), root)
    feet = [SMPL22.index(n) for n in ("left_ankle", "right_ankle", "left_foot", "right_foot")]
    shift = FOOT_CONTACT_HEIGHT - float(np.percentile(P[:, feet, 1].min(1), 5))
    root[:, 1] += shift
    return motion_from_arrays(root, q, fps), shift


# ---------------------------------------------------------------------------------------------
# writing an edit back


def _axis_angle_to_quat_np(aa: np.ndarray) -> np.ndarray:
    """Axis-angle (..., 3) (radians) -> unit quaternions (..., 4) w, x, y, z, float64. An angle over
    pi gives w < 0, so `_quat_to_axis_angle_np` returns the same triple."""
    aa = np.asarray(aa, np.float64)
    angle = np.linalg.norm(aa, axis=-1, keepdims=True)
    small = angle < 1e-8
    scale = np.where(small, 0.5 - angle**2 / 48.0, np.sin(0.5 * angle) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(0.5 * angle), aa * scale], -1)


def _quat_to_axis_angle_np(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) -> axis-angle (..., 3), angle in [0, 2 pi): a quaternion with w < 0
    gives an angle over pi (q's sign is kept, so a triple of the file comes back as it was, to
    rounding)."""
    q = np.asarray(q, np.float64)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    small = s < 1e-8
    # near the identity angle / sin(angle / 2) -> 2 / w
    scale = np.where(small, 2.0 / np.where(small & (np.abs(q[..., :1]) > 0.5), q[..., :1], 1.0),
                     angle / np.where(small, 1.0, s))
    return q[..., 1:] * scale


def _same_hemisphere(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """q (..., 4) or -q, whichever lies on ref's side (the same rotation, written as ref writes it)."""
    return np.where((q * ref).sum(-1, keepdims=True) < 0, -q, q)


def _resample_axis_angle(aa: np.ndarray, rows: np.ndarray, trace: EditTrace) -> np.ndarray:
    """(T, 3k) axis-angle triples through the trace's warps: each triple as a quaternion, by slerp;
    an output frame that shows a source row exactly (`rows` >= 0) takes that row as it is."""
    out = aa[np.maximum(rows, 0)].copy()
    between = rows < 0
    if between.any():
        q = resample_quaternions(_axis_angle_to_quat_np(aa.reshape(len(aa), -1, 3)), trace)[between]
        out[between] = _quat_to_axis_angle_np(q).reshape(len(q), -1).astype(aa.dtype)
    return out


def _resample_rows(a: np.ndarray, rows: np.ndarray, trace: EditTrace, times: np.ndarray) -> np.ndarray:
    """A per-frame array through the warps: real numbers linearly, anything else (integers, text,
    flags) from the nearest source frame; output frames on a source row take it as it is."""
    if a.dtype.kind != "f":
        return a[np.clip(np.rint(times).astype(int), 0, len(a) - 1)]
    out = a[np.maximum(rows, 0)].copy()
    between = rows < 0
    if between.any():
        out[between] = resample_linear(a, trace)[between].astype(a.dtype)
    return out


def save_amass_onto(source_path: str | Path, edited: Motion, trace: EditTrace, out_path: str | Path) -> None:
    """Write `edited`, an edit of the AMASS file `source_path`, as that file with only the edit in it.

    edited: the edited motion on the canonical skeleton (`ApplyResult.motion`), trace: its edit's
    trace (`ApplyResult.trace`; `EditTrace()` for an edit that did not retime). The output .npz holds
    every array of the source, in its order and dtype: `poses` (T_out, the source's width, axis-angle
    in radians) takes the body columns [0:66] of each joint the edit changed from `edited`, through the
    exact inverse of the reader (Y up -> Z up, SMPL's pelvis offset, the reader's floor shift), and
    everything else (hands, jaw, eyes; joints and frames the edit left alone) from the source through
    the trace's warps (per joint as quaternions, by slerp); `trans` (T_out, 3, metres) the same way
    from the edited root. Arrays with a row per frame (`dmpls`, `markers`, SMPL-X's `root_orient`,
    `pose_body`, ...) follow the warps the same way (`root_orient` and `pose_body` also the edit);
    `betas`, `gender`, `mocap_framerate` and the other per-subject arrays stay as they are. A joint is
    left alone where its rotation (the root: its position) in `edited` is that of
    `warp_motion(load(source_path), trace)` (within `unchanged_frames`' 1e-6), so a no-op edit
    writes the file's numbers exactly, and output frames that show a source frame exactly (a
    whole-number time through every warp) take the source's numbers as they are. Markers are the
    capture's: they follow the warps, not the edit. The file appears whole or not at all.

    Loading the file gives `edited` back to float32 rounding, but for the floor: the reader puts the
    5th percentile of the feet's height on the floor, so an edit that retimes the clip or moves the
    feet on many frames loads shifted up or down by the change of that percentile (1.2 mm for the
    fixture sped up 2x over 200 of its 500 frames)."""
    source_path, out_path = Path(source_path), Path(out_path)
    if out_path.suffix.lower() != ".npz":
        raise MotionFormatError(out_path, "an AMASS motion is written as .npz")
    check_file(source_path)
    data = read_npz_arrays(source_path)
    if "format" in data or not {"poses", "trans"} <= data.keys():
        raise MotionFormatError(source_path, "not an AMASS .npz (it needs the arrays poses and trans)")
    source, shift = reading(source_path, lambda: _amass_motion(source_path, data))
    poses, trans = data["poses"], data["trans"]
    if poses.dtype.kind != "f" or trans.dtype.kind != "f" or poses.shape[1] % 3:
        raise MotionFormatError(source_path, f"poses {poses.dtype} {poses.shape} and trans {trans.dtype}: expected real "
                                             "axis-angle triples")
    warped = warped_source(source, edited, trace, out_path)
    root_e, q_e = np.asarray(edited.root), np.asarray(edited.rotations)

    T = len(poses)
    rows = source_rows(T, trace)
    times = resample_linear(np.arange(T, dtype=np.float64), trace)
    out_poses = _resample_axis_angle(poses, rows, trace)
    out_trans = _resample_rows(trans, rows, trace, times)

    moved, root_moved = changed_joints(warped, edited)  # (T_out, 22), (T_out,)
    if moved.any():
        q = q_e.astype(np.float64)
        q /= np.linalg.norm(q, axis=-1, keepdims=True)
        q[:, 0] = matrix_to_quat_np(_Z_UP_TO_Y_UP.T @ quat_to_matrix_np(q[:, 0]))  # the root back to Z up
        # each joint as the source writes its neighbours: the source's quaternion hemisphere
        reference = _axis_angle_to_quat_np(out_poses[:, :BODY_COLUMNS].reshape(-1, 22, 3))
        aa = _quat_to_axis_angle_np(_same_hemisphere(q, reference))
        body = out_poses[:, :BODY_COLUMNS].reshape(-1, 22, 3)
        body[moved] = aa[moved]
        out_poses[:, :BODY_COLUMNS] = body.reshape(-1, BODY_COLUMNS)
    if root_moved.any():
        pelvis = root_e.astype(np.float64) - np.array([0.0, shift, 0.0])
        out_trans[root_moved] = (pelvis @ _Z_UP_TO_Y_UP - _SMPL_PELVIS_OFFSET)[root_moved]

    arrays = {}
    for name, a in data.items():
        if name == "poses":
            arrays[name] = out_poses
        elif name == "trans":
            arrays[name] = out_trans
        elif name in _NOT_PER_FRAME or a.ndim == 0 or a.shape[0] != T or not trace.retimed:
            arrays[name] = a
        elif name in _AXIS_ANGLE_ARRAYS and a.dtype.kind == "f" and a.ndim == 2 and a.shape[1] % 3 == 0:
            arrays[name] = _resample_axis_angle(a, rows, trace)
        else:
            arrays[name] = _resample_rows(a, rows, trace, times)
    # SMPL-X files repeat the body's columns of `poses` in arrays of their own: they take the edit too
    for name, cols in (("root_orient", slice(0, 3)), ("pose_body", slice(3, BODY_COLUMNS))):
        a = arrays.get(name)
        if a is not None and a.dtype.kind == "f" and a.shape == (len(out_poses), cols.stop - cols.start) and moved.any():
            a = a.copy()
            changed = moved[:, 0] if name == "root_orient" else moved[:, 1:].any(1)
            a[changed] = out_poses[changed, cols].astype(a.dtype)
            arrays[name] = a
    atomic_write_bytes(out_path, _npz_bytes(arrays, _compressed(source_path)))


def _compressed(path: Path) -> bool:
    with zipfile.ZipFile(path) as archive:
        return any(m.compress_type != zipfile.ZIP_STORED for m in archive.infolist())


def _npz_bytes(arrays: dict[str, np.ndarray], compressed: bool) -> bytes:
    """An .npz archive of `arrays` (any names, no pickles), deflated if `compressed`."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED if compressed else zipfile.ZIP_STORED, allowZip64=True) as archive:
        for name, a in arrays.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(a), allow_pickle=False)
    return buf.getvalue()

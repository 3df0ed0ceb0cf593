"""`load` and `save`: every format meojax reads or writes, dispatched by name."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import NUL_IN_PATH, MotionFormatError, shown
from ..limits import MAX_FILE_BYTES, MAX_FRAMES
from ..motion import Motion, motion_from_arrays
from ..skeleton import JOINTS, SMPL22
from .atomic import atomic_write_bytes
from .npz import checked_fps, float_array, number, read_npz_arrays, unit_quaternions
from .bvh import BVHData, bvh_world_transforms, read_bvh, write_bvh
from .names import detect_map
from .retarget import RetargetReport, SkeletonError, SourceMotion, retarget

NPZ_FORMAT = "meojax-motion"
NPZ_VERSION = 1


def load(source: str | Path, *, mapping: Mapping[str, str] | None = None, scale: float | None = None) -> Motion:
    """Read a motion onto the canonical skeleton.

    source: a ``.bvh`` (any humanoid rig, retargeted), an AMASS or meojax ``.npz``, or
    ``"deepmimic:NAME"``. mapping: SMPL joint -> source joint name, for rigs not recognised
    automatically. scale: source units -> metres for the root path (default: from leg lengths).
    """
    return load_with_report(source, mapping=mapping, scale=scale)[0]


def load_with_report(source, *, mapping=None, scale=None) -> tuple[Motion, RetargetReport | None]:
    """`load`, plus the retargeting report for formats that are retargeted (BVH, DeepMimic).

    Whatever the file holds, the result is a motion of at most `MAX_FRAMES` frames at a frame
    rate in [MIN_FPS, MAX_FPS], finite, with unit quaternions; anything else is a
    MotionFormatError that names the file."""
    text = str(source)
    if text.startswith("deepmimic:"):
        from .deepmimic import load_deepmimic

        name = text.split(":", 1)[1]
        motion, report = reading(name, lambda: load_deepmimic(name))
        return checked_motion(text, motion), report
    if "\x00" in text:
        raise MotionFormatError(shown(text, 200), NUL_IN_PATH)
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix not in (".bvh", ".npz"):
        raise MotionFormatError(shown(path, 200), f"unknown format {shown(suffix) or '(no extension)'}: use .bvh, .npz or deepmimic:NAME")
    check_file(path)
    if suffix == ".bvh":
        motion, report = reading(path, lambda: load_bvh(path, mapping=mapping, scale=scale))
    else:
        motion, report = reading(path, lambda: _load_npz(path)), None
    return checked_motion(path, motion), report


def check_file(path: Path) -> None:
    """MotionFormatError unless `path` names a readable file of at most `MAX_FILE_BYTES`."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise MotionFormatError(shown(path, 200), "no such file") from None
    except ValueError:  # a NUL byte in the name
        raise MotionFormatError(shown(path, 200), NUL_IN_PATH) from None
    except OSError as e:  # a name too long, a folder that is a file, no permission
        raise MotionFormatError(shown(path, 200), f"cannot read it ({e.strerror})") from None
    if not path.is_file():
        raise MotionFormatError(path, "not a file")
    if size > MAX_FILE_BYTES:
        raise MotionFormatError(path, f"{size:,} bytes: motion files of more than {MAX_FILE_BYTES:,} bytes are not read")


def reading(path, read):
    """`read()`, with what a damaged file can raise in the libraries beneath named as the file's
    problem (the readers raise MotionFormatError themselves for everything they check)."""
    try:
        return read()
    except MotionFormatError:
        raise
    except SkeletonError as e:
        raise MotionFormatError(path, f"cannot retarget its skeleton: {e}") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError, TypeError, OverflowError,
            np.linalg.LinAlgError) as e:
        raise MotionFormatError(path, f"damaged or not a motion file ({type(e).__name__}: {shown(e, 120)})") from None


MAX_ROOT_DISTANCE = 1e4
"""Metres from the origin a loaded root may be (10 km: further is a unit error, not a take)."""


def checked_motion(path, motion: Motion) -> Motion:
    """`motion` if meojax can work with it; else a MotionFormatError that names the file."""
    root, q = np.asarray(motion.root, np.float64), np.asarray(motion.rotations, np.float64)
    checked_fps(path, motion.fps)
    if not 1 <= motion.num_frames <= MAX_FRAMES:
        raise MotionFormatError(path, f"{motion.num_frames} frames: meojax reads motions of 1 to {MAX_FRAMES} frames")
    if not (np.isfinite(root).all() and np.isfinite(q).all()):
        raise MotionFormatError(path, "the motion holds NaN or infinite values")
    if np.abs(root).max() > MAX_ROOT_DISTANCE:
        raise MotionFormatError(path, f"the root goes {np.abs(root).max():.3g} m from the origin (more than "
                                      f"{MAX_ROOT_DISTANCE:g} m): the units are wrong")
    if not np.allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-3):
        raise MotionFormatError(path, "the rotations are not unit quaternions")
    return motion


def bvh_source(bvh: BVHData) -> SourceMotion:
    R, P = bvh_world_transforms(bvh)
    rest = np.zeros((len(bvh.names), 3))
    for j, p in enumerate(bvh.parents):
        if p >= 0:
            rest[j] = rest[p] + bvh.offsets[j]
    return SourceMotion(bvh.names, bvh.parents, rest, R, P, bvh.fps)


def load_bvh(path, *, mapping=None, scale=None, text: str | None = None) -> tuple[Motion, RetargetReport]:
    bvh = read_bvh(path, text)
    rig, joint_map = detect_map(path, bvh.names, mapping)
    # meojax's own files keep their floor, so that saving and loading again changes nothing
    ours = rig == "smpl" and all(
        n in bvh.names and np.allclose(bvh.offsets[bvh.names.index(n)], SMPL22.offsets_array[j], atol=1e-6)
        for j, n in enumerate(JOINTS) if j > 0)
    return retarget(bvh_source(bvh), joint_map, scale, refloor=not ours)


def _load_npz(path: Path) -> Motion:
    data = read_npz_arrays(path)
    if "format" in data:
        return _load_meojax_npz(path, data)
    if {"poses", "trans"} <= data.keys():
        from .amass import load_amass

        return load_amass(path, data)
    raise MotionFormatError(path, f"an .npz must be a meojax motion (keys format, root, rotations, fps) or AMASS (keys poses, trans, mocap_framerate); found {shown(', '.join(sorted(data)), 120) or 'no arrays'}")


def _load_meojax_npz(path, data) -> Motion:
    if data["format"].dtype.kind != "U" or str(data["format"]) != NPZ_FORMAT:
        raise MotionFormatError(path, f"format is {shown(data['format'])!r}, expected {NPZ_FORMAT!r}")
    version = int(number(path, data, "version", 0))
    if version > NPZ_VERSION:
        raise MotionFormatError(path, f"written by a newer meojax (format version {version}); upgrade meojax to read it")
    missing = [k for k in ("root", "rotations", "fps") if k not in data]
    if missing:
        raise MotionFormatError(path, f"missing arrays: {', '.join(missing)}")
    root, q = float_array(path, data, "root"), float_array(path, data, "rotations")
    if root.ndim != 2 or root.shape[1] != 3 or q.shape != (root.shape[0], len(JOINTS), 4):
        raise MotionFormatError(path, f"expected root (T, 3) and rotations (T, 22, 4), found {root.shape} and {q.shape}")
    if root.shape[0] == 0:
        raise MotionFormatError(path, "the motion has zero frames")
    return motion_from_arrays(root, unit_quaternions(path, "rotations", q), checked_fps(path, number(path, data, "fps")))


def save(motion: Motion, path: str | Path) -> None:
    """Write `motion` as ``.bvh`` (the canonical skeleton, joints named as mj.JOINTS) or meojax ``.npz``.
    The file appears whole or not at all."""
    path = Path(path)
    suffix = path.suffix.lower()
    root = np.asarray(motion.root, np.float64)
    q = np.asarray(motion.rotations, np.float64)
    if not (np.isfinite(root).all() and np.isfinite(q).all()):
        raise MotionFormatError(path, "the motion holds NaN values; nothing was written")
    if suffix == ".npz":
        buf = io.BytesIO()
        np.savez(buf, format=np.array(NPZ_FORMAT), version=np.array(NPZ_VERSION), root=root.astype(np.float32),
                 rotations=q.astype(np.float32), fps=np.array(motion.fps), joints=np.array(JOINTS))
        atomic_write_bytes(path, buf.getvalue())
    elif suffix == ".bvh":
        from ..kinematics.reference import quat_to_matrix_np

        R = quat_to_matrix_np(q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-12))
        offsets = SMPL22.offsets_array.copy()
        offsets[0] = 0.0  # the root's position channels carry the pelvis position
        ends = {SMPL22.index("head"): np.array([0.0, 0.1, 0.0])}
        for side in ("left", "right"):
            w, e, a, f = (SMPL22.index(f"{side}_{b}") for b in ("wrist", "elbow", "ankle", "foot"))
            ends[w] = 0.4 * SMPL22.offsets_array[w]
            ends[f] = np.array([0.0, 0.0, 0.05])
        write_bvh(path, JOINTS, SMPL22.parents, offsets, root, R, motion.fps, end_sites=ends)
    else:
        raise MotionFormatError(path, f"cannot write {suffix or '(no extension)'}: use .bvh or .npz")

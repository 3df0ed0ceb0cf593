"""`load` and `save`: every format meojax reads or writes, dispatched by name."""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import MotionFormatError
from ..motion import Motion, motion_from_arrays
from ..skeleton import FOOT_CONTACT_HEIGHT, JOINTS, SMPL22
from ._atomic import atomic_write_bytes
from .bvh import BVHData, bvh_world_transforms, read_bvh, write_bvh
from .names import detect_map
from .retarget import RetargetReport, SourceMotion, retarget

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
    """`load`, plus the retargeting report for formats that are retargeted (BVH, DeepMimic)."""
    text = str(source)
    if text.startswith("deepmimic:"):
        from .deepmimic import load_deepmimic

        return load_deepmimic(text.split(":", 1)[1])
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix not in (".bvh", ".npz"):
        raise MotionFormatError(path, f"unknown format {suffix or '(no extension)'}: use .bvh, .npz or deepmimic:NAME")
    if not path.exists():
        raise MotionFormatError(path, "no such file")
    if suffix == ".bvh":
        return load_bvh(path, mapping=mapping, scale=scale)
    return _load_npz(path), None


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
    try:
        data = np.load(path, allow_pickle=False)
        keys = set(data.files)
    except Exception as e:  # a zip that is not one, a truncated file
        raise MotionFormatError(path, f"not a readable .npz file ({e})") from None
    if "format" in keys:
        return _load_meojax_npz(path, data)
    if {"poses", "trans"} <= keys:
        return _load_amass(path, data)
    raise MotionFormatError(path, f"an .npz must be a meojax motion (keys format, root, rotations, fps) or AMASS (keys poses, trans, mocap_framerate); found {', '.join(sorted(keys)) or 'no arrays'}")


def _finite(path, name, a: np.ndarray) -> np.ndarray:
    if a.size and not np.isfinite(a).all():
        raise MotionFormatError(path, f"'{name}' holds NaN or infinite values")
    return a


def _load_meojax_npz(path, data) -> Motion:
    if str(data["format"]) != NPZ_FORMAT:
        raise MotionFormatError(path, f"format is {str(data['format'])!r}, expected {NPZ_FORMAT!r}")
    version = int(data["version"]) if "version" in data.files else 0
    if version > NPZ_VERSION:
        raise MotionFormatError(path, f"written by a newer meojax (format version {version}); upgrade meojax to read it")
    missing = [k for k in ("root", "rotations", "fps") if k not in data.files]
    if missing:
        raise MotionFormatError(path, f"missing arrays: {', '.join(missing)}")
    root, q = _finite(path, "root", data["root"]), _finite(path, "rotations", data["rotations"])
    if root.ndim != 2 or root.shape[1] != 3 or q.shape != (root.shape[0], len(JOINTS), 4):
        raise MotionFormatError(path, f"expected root (T, 3) and rotations (T, 22, 4), found {root.shape} and {q.shape}")
    if root.shape[0] == 0:
        raise MotionFormatError(path, "the motion has zero frames")
    return motion_from_arrays(root, q, float(data["fps"]))


# AMASS is Z up; meojax is Y up: (x, y, z) -> (x, z, -y)
_Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
# SMPL's neutral pelvis joint in the model's own frame; AMASS `trans` moves the model, so the pelvis
# sits at trans + this offset.
_SMPL_PELVIS_OFFSET = np.array([-0.0018, -0.2233, 0.0282])


def _load_amass(path, data) -> Motion:
    import jax.numpy as jnp

    from ..kinematics import forward_kinematics
    from ..rotations import axis_angle_to_quat, matrix_to_quat, quat_to_matrix

    poses = _finite(path, "poses", np.asarray(data["poses"], np.float64))
    trans = _finite(path, "trans", np.asarray(data["trans"], np.float64))
    if poses.ndim != 2 or poses.shape[1] < 66 or trans.shape != (poses.shape[0], 3):
        raise MotionFormatError(path, f"AMASS needs poses (T, >=66) and trans (T, 3), found {poses.shape} and {trans.shape}")
    if poses.shape[0] == 0:
        raise MotionFormatError(path, "the motion has zero frames")
    fps = float(data["mocap_framerate"]) if "mocap_framerate" in data.files else 120.0
    q = np.array(axis_angle_to_quat(jnp.asarray(poses[:, :66].reshape(-1, 22, 3))))
    R0 = _Z_UP_TO_Y_UP @ np.asarray(quat_to_matrix(jnp.asarray(q[:, 0])))
    q[:, 0] = np.asarray(matrix_to_quat(jnp.asarray(R0)))
    root = (trans + _SMPL_PELVIS_OFFSET) @ _Z_UP_TO_Y_UP.T
    _, P = forward_kinematics(SMPL22, jnp.asarray(q), jnp.asarray(root))
    feet = [SMPL22.index(n) for n in ("left_ankle", "right_ankle", "left_foot", "right_foot")]
    root[:, 1] += FOOT_CONTACT_HEIGHT - float(np.percentile(np.asarray(P)[:, feet, 1].min(1), 5))
    return motion_from_arrays(root, q, fps)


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

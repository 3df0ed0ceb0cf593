"""Measures read straight off joint positions: errors against a reference, and smoothness.

Everything here is NumPy float64 on positions (frames, joints, 3) in metres, y up, as
`meojax.joint_positions` returns them; the evaluation runs on thousands of clips, outside jit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..skeleton import JOINT_INDEX

if TYPE_CHECKING:  # the arrays' shapes, for readers and type checkers (no import at run time)
    from jaxtyping import Float


def kabsch(source: ArrayLike, target: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """The proper rigid motion (R, t) that best maps `source` points onto `target` points.

    Minimises sum_i |R @ source_i + t - target_i|^2 over rotations R (det +1, never a reflection)
    and translations t; no scale. Both inputs are (..., 3) with the same shape; every point takes
    part (frames x joints are one point cloud). Returns R (3, 3) and t (3,).
    """
    src = np.asarray(source, np.float64).reshape(-1, 3)
    dst = np.asarray(target, np.float64).reshape(-1, 3)
    if src.shape != dst.shape:
        raise ValueError(f"kabsch needs point sets of one shape, got {np.shape(source)} and {np.shape(target)}")
    mu_src, mu_dst = src.mean(0), dst.mean(0)
    H = (src - mu_src).T @ (dst - mu_dst)
    U, _, Vt = np.linalg.svd(H)
    # The SVD's best orthogonal map may be a reflection; flipping the axis of the smallest singular
    # value gives the best proper rotation (Kabsch 1976 / Umeyama 1991).
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return R, mu_dst - R @ mu_src


def g_mpjpe(a: Float[ArrayLike, "frames joints 3"], b: Float[ArrayLike, "frames joints 3"]) -> float:
    """Global mean per-joint position error (m) of `b` against `a`, after one rigid alignment.

    Both are (frames, joints, 3) of the same shape. One rotation and translation (Kabsch, no scale)
    fitted over all frames' joints at once maps `b` onto `a`; the error is the mean Euclidean joint
    distance after it (the VIBE `compute_g_mpjpe` protocol the paper follows). Because the fit is
    rigid, the value is symmetric in `a` and `b`.
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    if a.shape != b.shape or a.ndim != 3 or a.shape[-1] != 3:
        raise ValueError(f"g_mpjpe needs two (frames, joints, 3) arrays of one shape, got {a.shape} and {b.shape}")
    R, t = kabsch(b, a)
    return float(np.linalg.norm(b @ R.T + t - a, axis=-1).mean())


def keyframe_error(
    p: ArrayLike, frames: Sequence[int], joints: Sequence[int | str], targets: ArrayLike
) -> float:
    """Mean distance (m) of joint `joints[k]` at frame `frames[k]` to `targets[k]`, over k.

    `p` is (frames, joints, 3); `frames` and `joints` (indices or SMPL-22 names) have one entry per
    target, and `targets` is (K, 3) in the same world frame as `p` (no alignment).
    """
    p = np.asarray(p, np.float64)
    targets = np.asarray(targets, np.float64).reshape(-1, 3)
    frames = np.asarray(frames, np.int64).reshape(-1)
    joint_ids = np.asarray([JOINT_INDEX[j] if isinstance(j, str) else int(j) for j in np.ravel(joints)], np.int64)
    if not (len(frames) == len(joint_ids) == len(targets)):
        raise ValueError(
            f"keyframe_error needs one frame, joint and target per keyframe, got "
            f"{len(frames)} frames, {len(joint_ids)} joints, {len(targets)} targets"
        )
    if len(targets) == 0:
        return 0.0
    return float(np.linalg.norm(p[frames, joint_ids] - targets, axis=-1).mean())


def jerk(p: Float[ArrayLike, "frames joints 3"], fps: float) -> float:
    """Mean magnitude (m/s^3) of the third time derivative of every joint's position.

    Third finite differences of consecutive frames, times fps^3 (exact for cubic trajectories),
    averaged over the frames - 3 windows and all joints. `p` is (frames, joints, 3); a clip shorter
    than 4 frames has no jerk to measure (0.0).
    """
    p = np.asarray(p, np.float64)
    if p.shape[0] < 4:
        return 0.0
    d3 = np.diff(p, n=3, axis=0) * float(fps) ** 3
    return float(np.linalg.norm(d3, axis=-1).mean())

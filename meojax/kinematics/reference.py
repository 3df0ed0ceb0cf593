"""Float64 NumPy forward kinematics: the oracle the JAX kernels are tested against, and the fast
path for one-off work outside jit (loading and retargeting files, resolving a plan, measuring an
edit): `motion_positions`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..skeleton import SMPL22, Skeleton

if TYPE_CHECKING:  # the arrays' shapes, for readers and type checkers (no import at run time)
    from jaxtyping import Float64


def quat_to_matrix_np(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) w, x, y, z -> rotation matrices (..., 3, 3), float64."""
    w, x, y, z = np.moveaxis(np.asarray(q, np.float64), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def matrix_to_quat_np(R: np.ndarray) -> np.ndarray:
    """Rotation matrices -> unit quaternions (w, x, y, z), w >= 0, float64 (Shepperd's method)."""
    R = np.asarray(R, np.float64)
    t = np.trace(R, axis1=-2, axis2=-1)
    cand = np.stack([
        np.stack([1 + t, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1),
        np.stack([R[..., 2, 1] - R[..., 1, 2], 1 + 2 * R[..., 0, 0] - t, R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0]], -1),
        np.stack([R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], 1 + 2 * R[..., 1, 1] - t, R[..., 1, 2] + R[..., 2, 1]], -1),
        np.stack([R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], 1 + 2 * R[..., 2, 2] - t], -1),
    ], -2)
    best = np.argmax(np.stack([t, R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]], -1), -1)
    q = np.take_along_axis(cand, best[..., None, None], -2)[..., 0, :]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def forward_kinematics_np(skeleton: Skeleton, R_local: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R_local (..., J, 3, 3), root (..., 3) -> (R_world (..., J, 3, 3), positions (..., J, 3))."""
    R_local = np.asarray(R_local, np.float64)
    R_world = np.empty_like(R_local)
    p_world = np.empty(R_local.shape[:-2] + (3,))
    for j, parent in enumerate(skeleton.parents):
        if parent < 0:
            R_world[..., j, :, :] = R_local[..., j, :, :]
            p_world[..., j, :] = root
        else:
            R_world[..., j, :, :] = R_world[..., parent, :, :] @ R_local[..., j, :, :]
            p_world[..., j, :] = p_world[..., parent, :] + R_world[..., parent, :, :] @ skeleton.offsets_array[j]
    return R_world, p_world


def motion_positions(motion) -> Float64[np.ndarray, "frames 22 3"]:
    """(num_frames, 22, 3) world joint positions of a `Motion` in float64, by the NumPy forward
    kinematics: the same as `meojax.joint_positions` to float32 rounding, without a compile per
    clip length (for work done once per clip, on clips of every length)."""
    q = np.asarray(motion.rotations, np.float64)
    R = quat_to_matrix_np(q / np.linalg.norm(q, axis=-1, keepdims=True))
    return forward_kinematics_np(SMPL22, R, np.asarray(motion.root, np.float64))[1]

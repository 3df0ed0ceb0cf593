"""Float64 NumPy forward kinematics: the oracle the JAX kernels are tested against, and the fast
path for one-off work outside jit (loading and retargeting files)."""

from __future__ import annotations

import numpy as np

from ..skeleton import Skeleton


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

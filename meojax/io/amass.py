"""AMASS motions (``.npz`` with SMPL or SMPL-H ``poses`` in axis-angle, ``trans``, ``mocap_framerate``):
read onto the canonical skeleton, which is SMPL's, so the body's 22 joints apply as they are."""

from __future__ import annotations

import numpy as np

from ..errors import MotionFormatError
from ..limits import MAX_FRAMES
from ..motion import Motion, motion_from_arrays
from ..skeleton import FOOT_CONTACT_HEIGHT, SMPL22
from .formats import _float_array, _fps, _number

# AMASS is Z up; meojax is Y up: (x, y, z) -> (x, z, -y)
_Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
# SMPL's neutral pelvis joint in the model's own frame; AMASS `trans` moves the model, so the pelvis
# sits at trans + this offset.
_SMPL_PELVIS_OFFSET = np.array([-0.0018, -0.2233, 0.0282])


def _load_amass(path, data) -> Motion:
    import jax.numpy as jnp

    from ..kinematics import forward_kinematics
    from ..rotations import axis_angle_to_quat, matrix_to_quat, quat_to_matrix

    poses, trans = _float_array(path, data, "poses"), _float_array(path, data, "trans")
    if poses.ndim != 2 or poses.shape[1] < 66 or trans.shape != (poses.shape[0], 3):
        raise MotionFormatError(path, f"AMASS needs poses (T, >=66) and trans (T, 3), found {poses.shape} and {trans.shape}")
    if poses.shape[0] == 0:
        raise MotionFormatError(path, "the motion has zero frames")
    fps = _fps(path, _number(path, data, "mocap_framerate", 120.0))
    if poses.shape[0] > MAX_FRAMES:
        raise MotionFormatError(path, f"{poses.shape[0]} frames: meojax reads motions of up to {MAX_FRAMES} frames")
    q = np.array(axis_angle_to_quat(jnp.asarray(poses[:, :66].reshape(-1, 22, 3))))
    R0 = _Z_UP_TO_Y_UP @ np.asarray(quat_to_matrix(jnp.asarray(q[:, 0])))
    q[:, 0] = np.asarray(matrix_to_quat(jnp.asarray(R0)))
    root = (trans + _SMPL_PELVIS_OFFSET) @ _Z_UP_TO_Y_UP.T
    _, P = forward_kinematics(SMPL22, jnp.asarray(q), jnp.asarray(root))
    feet = [SMPL22.index(n) for n in ("left_ankle", "right_ankle", "left_foot", "right_foot")]
    root[:, 1] += FOOT_CONTACT_HEIGHT - float(np.percentile(np.asarray(P)[:, feet, 1].min(1), 5))
    return motion_from_arrays(root, q, fps)

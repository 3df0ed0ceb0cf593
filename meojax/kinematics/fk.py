"""Forward kinematics: local rotations + root -> world rotations and joint positions."""

from __future__ import annotations

from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import numpy as np

from .. import rotations as rot
from ..skeleton import SMPL22, Skeleton

if TYPE_CHECKING:  # the arrays' shapes, for readers and type checkers (no import at run time)
    from jaxtyping import Array, Float


def forward_kinematics_matrices(skeleton: Skeleton, R_local: jax.Array, root: jax.Array) -> tuple[jax.Array, jax.Array]:
    """R_local (..., J, 3, 3), root (..., 3) -> (R_world (..., J, 3, 3), positions (..., J, 3)).

    The Python loop runs over the static tree only, so it unrolls once per skeleton under jit.
    """
    offsets = jnp.asarray(skeleton.offsets_array, R_local.dtype)
    R_world = [None] * skeleton.num_joints
    p_world = [None] * skeleton.num_joints
    for j, parent in enumerate(skeleton.parents):
        if parent < 0:
            R_world[j] = R_local[..., j, :, :]
            p_world[j] = root
        else:
            R_world[j] = R_world[parent] @ R_local[..., j, :, :]
            p_world[j] = p_world[parent] + jnp.einsum("...ij,j->...i", R_world[parent], offsets[j])
    return jnp.stack(R_world, axis=-3), jnp.stack(p_world, axis=-2)


def forward_kinematics(skeleton: Skeleton, quats: Float[Array, "*frames joints 4"], root: Float[Array, "*frames 3"]
                       ) -> tuple[Float[Array, "*frames joints 3 3"], Float[Array, "*frames joints 3"]]:
    """Quaternion form: quats (..., J, 4), root (..., 3) -> (R_world (..., J, 3, 3), positions (..., J, 3))."""
    return forward_kinematics_matrices(skeleton, rot.quat_to_matrix(quats), root)


@jax.jit
def _positions_smpl(quats, root):
    return forward_kinematics(SMPL22, quats, root)[1]


def joint_positions(motion) -> Float[np.ndarray, "frames 22 3"]:
    """World joint positions (num_frames, 22, 3) in metres, y up, as a NumPy array."""
    return np.asarray(_positions_smpl(motion.rotations, motion.root))

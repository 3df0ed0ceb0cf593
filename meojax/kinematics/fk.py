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
    world = _down_the_tree(skeleton, R_local, root, range(skeleton.num_joints))
    return jnp.stack([world[j][0] for j in world], axis=-3), jnp.stack([world[j][1] for j in world], axis=-2)


def forward_kinematics(skeleton: Skeleton, quats: Float[Array, "*frames joints 4"], root: Float[Array, "*frames 3"],
                       joints=None) -> tuple[Float[Array, "*frames joints 3 3"], Float[Array, "*frames joints 3"]]:
    """Quaternion form: quats (..., J, 4), root (..., 3) -> (R_world (..., J, 3, 3), positions (..., J, 3)).

    joints: a static sequence of joint indices, to have only theirs (..., len(joints), ...),
    computed from their paths to the root alone (a foot needs 5 of SMPL-22's 22 joints): the same
    values as the whole tree's, for a kernel a fraction of the size.
    """
    if joints is None:
        return forward_kinematics_matrices(skeleton, rot.quat_to_matrix(quats), root)
    joints = [int(j) for j in joints]
    needed = path_joints(skeleton, joints)
    world = _down_the_tree(skeleton, rot.quat_to_matrix(quats[..., needed, :]), root, needed)
    return jnp.stack([world[j][0] for j in joints], axis=-3), jnp.stack([world[j][1] for j in joints], axis=-2)


def path_joints(skeleton: Skeleton, joints) -> list[int]:
    """The joints on the paths from the root to each of `joints`, in the skeleton's order."""
    needed = set()
    for j in joints:
        while j >= 0 and j not in needed:
            needed.add(j)
            j = skeleton.parents[j]
    return sorted(needed)


def _down_the_tree(skeleton: Skeleton, R_local, root, order) -> dict:
    """{joint: (R_world, position)} of the joints in `order` (parents first), `R_local` (..., len(order),
    3, 3) theirs in that order."""
    offsets = jnp.asarray(skeleton.offsets_array, R_local.dtype)
    world = {}
    for i, j in enumerate(order):
        parent = skeleton.parents[j]
        if parent < 0:
            world[j] = (R_local[..., i, :, :], root)
        else:
            R_p, p_p = world[parent]
            world[j] = (R_p @ R_local[..., i, :, :], p_p + jnp.einsum("...ij,j->...i", R_p, offsets[j]))
    return world


@jax.jit
def _positions_smpl(quats, root):
    return forward_kinematics(SMPL22, quats, root)[1]


def joint_positions(motion) -> Float[np.ndarray, "frames 22 3"]:
    """World joint positions (num_frames, 22, 3) in metres, y up, as a NumPy array."""
    return np.asarray(_positions_smpl(motion.rotations, motion.root))

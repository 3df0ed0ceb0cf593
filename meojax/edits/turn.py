"""Turns in the character's own frame: joints of a chain turned about a world axis (`turn`, `lean`).

A `turn head left` turns the head about the vertical toward the character's left, whatever the
head's local axes are; a `lean forward` tips the spine toward the character's facing about its
left-right axis. The angle is shared equally by the chain's joints (a lean bends spine1, spine2
and spine3 a third each), and everything that hangs from them turns along. The world axes are the
caller's (`constraints.plan.TurnTarget.axes`, from the character's facing at each frame).
"""

from __future__ import annotations

import jax.numpy as jnp

from .. import rotations as rot
from ..kinematics import forward_kinematics
from ..skeleton import SMPL22


def turn_chain(quats, root, joints: tuple[int, ...], axis, radians, local: bool = False):
    """`quats` (22, 4) with each joint of `joints` (static; each a descendant of the one before)
    turned by `radians / len(joints)` about the unit `axis` (3,): a world axis, or where `local`
    (static) an axis of the first joint's parent's frame. Other joints keep their local rotations,
    so what hangs from the chain turns with it."""
    R, _ = forward_kinematics(SMPL22, quats, root)
    if local:
        axis = R[SMPL22.parents[joints[0]]] @ axis
    turn = rot.axis_angle_to_matrix(axis * (radians / len(joints)))
    done = jnp.eye(3)  # the turn so far of the joints above: the chain's joints nest
    for j in joints:
        parent = done @ R[SMPL22.parents[j]]
        done = turn @ done
        quats = quats.at[j].set(rot.matrix_to_quat(parent.T @ done @ R[j]))
    return quats

"""Foot cleanup inside the infilled frames: a foot planted in the source stays planted, and no
foot goes below the floor.

Which feet are locked is decided here, once (`planted_feet`): on the free frames, a foot the
source plants (`skeleton.foot_planted`: its lowest joint on the floor, its ankle slow), unless the
program edits that leg (`edited_legs`). A locked foot's ankle goes back where the source has it
(two-bone IK) and the foot is turned as it was, so the toe stays too, eased on and off the plant
over `FOOT_EASE_SECONDS` (`infill.contacts.ease_weights`, the ramp the diffusion infiller's own
lock uses). Then, on every free frame, a foot whose lowest joint sinks below the contact height
comes up by exactly its depth. One jitted, vmapped kernel over the batch and its frames.

(The diffusion infiller holds the feet its model predicts planted before this, inside its
windows, horizontally: `infill.contacts.lock_feet`. The two are different fixers, one on the
model's contacts and one on the source's, and both run: folding one into the other would change
what an edit gives.)
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .. import rotations as rot
from ..constraints.plan import Plan
from ..kernels import kernel
from ..kinematics import LEFT_LEG, RIGHT_LEG, forward_kinematics, two_bone_ik
from ..motion import Motion
from ..infill.contacts import ease_weights
from ..skeleton import FOOT_CONTACT_HEIGHT, JOINT_INDEX, SMPL22, foot_planted
from .keyframes import pose_steps

J = JOINT_INDEX
FOOT_EASE_SECONDS = 0.15
"""A foot kept planted is eased onto and off the plant over this long."""
LEG_JOINTS = ({J[n] for n in ("left_hip", "left_knee", "left_ankle", "left_foot")},
              {J[n] for n in ("right_hip", "right_knee", "right_ankle", "right_foot")})
"""The joints of each leg (left, right): a statement on any of them leaves that foot unlocked."""
FEET = ((J["left_ankle"], J["left_foot"]), (J["right_ankle"], J["right_foot"]))
"""(ankle, toe base) of each foot, left then right."""


def edited_legs(plan: Plan) -> tuple[bool, bool]:
    """(left, right): whether some pose statement of the plan edits a joint of that leg."""
    joints = {J[j] for k in pose_steps(plan) for j in plan.constraints[k].joints}
    return bool(joints & LEG_JOINTS[0]), bool(joints & LEG_JOINTS[1])


def planted_feet(P: np.ndarray, fps: float, free: np.ndarray, legs: tuple[bool, bool]) -> np.ndarray:
    """(T, 2) bool: the feet (left, right) to lock on each frame of one motion: free frames where
    the source (joint positions `P`, (T, 22, 3)) plants the foot and the program leaves its leg
    alone (`legs`, `edited_legs`). A foot's speed is its ankle's, from the frame before (0 on the
    first frame)."""
    T = len(P)
    lowest = np.stack([P[:, list(FEET[0]), 1].min(1), P[:, list(FEET[1]), 1].min(1)], 1)
    speed = np.zeros((T, 2))
    for k, (ankle, _) in enumerate(FEET):
        speed[1:, k] = np.linalg.norm(np.diff(P[:, ankle], axis=0), axis=-1) * fps
    return foot_planted(lowest, speed) & free[:, None] & ~np.array(legs)[None, :]


def clean_feet(source: Motion, motion: Motion, P_src: list[np.ndarray], free: np.ndarray, legs, sharding=None) -> Motion:
    """Inside the infilled frames (`free`, (B, n)): feet planted in the source stay where they
    were, the ankle at its place and the foot turned as it was, so the toe stays too (legs the
    program edits are left alone), and no foot goes below the floor. `source` and `motion`: the
    batch before the edit and infilled, (B, n, ...); `P_src`: each source's joint positions."""
    if not free.any():
        return motion
    B, n = free.shape
    planted = np.zeros((B, n, 2), bool)
    for b, P in enumerate(P_src):
        planted[b, : len(P)] = planted_feet(P, source.fps, free[b, : len(P)], legs)
    ease = max(int(round(FOOT_EASE_SECONDS * source.fps)), 1)
    weight = ease_weights(planted, ease, axis=1).astype(np.float32) * free[..., None]
    args = (motion.rotations, motion.root, source.rotations, source.root, weight, free)
    if sharding is not None:
        args = jax.device_put(args, sharding)
    q, root = feet_kernel(*args)
    return motion.replace(rotations=q, root=root)


def empty_args(size: int, n: int):
    """Arguments of `feet_kernel` for a batch of `size` clips of `n` frames (`Kernel.prefetch`)."""
    q, root = np.zeros((size, n, len(SMPL22.names), 4), np.float32), np.zeros((size, n, 3), np.float32)
    return q, root, q, root, np.zeros((size, n, 2), np.float32), np.zeros((size, n), bool)


@kernel("engine.feet", label=lambda q, *rest: f"the foot-contact kernel for {q.shape[1]}-frame clips")
def feet_kernel(q, root, src_q, src_root, weight, free):
    def one(qq, rr, sq, sr, w, is_free):
        R_src, P_src = forward_kinematics(SMPL22, sq, sr)
        for k, chain in enumerate((LEFT_LEG, RIGHT_LEG)):
            # the ankle back where it was (IK), then the foot turned as it was, so that the toe
            # stays planted too: the ankle's local rotation under the knee's new world rotation
            planted = two_bone_ik(SMPL22, qq, rr, chain, P_src[chain[2]])
            R_knee = forward_kinematics(SMPL22, planted, rr)[0][chain[1]]
            planted = planted.at[chain[2]].set(rot.matrix_to_quat(R_knee.T @ R_src[chain[2]]))
            eased = rot.quat_slerp(qq, planted, w[k])
            qq = jnp.where(w[k] > 0, eased, qq)  # frames left alone stay bit-identical
        _, P = forward_kinematics(SMPL22, qq, rr)
        for k, (a, f) in enumerate(FEET):
            deficit = FOOT_CONTACT_HEIGHT - jnp.minimum(P[a, 1], P[f, 1])
            lifted = two_bone_ik(SMPL22, qq, rr, (LEFT_LEG, RIGHT_LEG)[k], P[a] + jnp.array([0.0, 1.0, 0.0]) * deficit)
            # lifted by exactly the deficit, from zero up: a threshold would pop the foot
            qq = jnp.where(is_free & (deficit > 0.0), lifted, qq)
        return qq

    return jax.vmap(jax.vmap(one))(q, root, src_q, src_root, weight, free), root

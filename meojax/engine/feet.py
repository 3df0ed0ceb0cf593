"""Foot contact: a foot planted in the source stays planted, on the keyframes and in the infilled
frames, and no foot goes below the floor.

Which feet are locked is decided here, once per motion (`foot_locks`): a foot the source plants
(`skeleton.foot_planted`: its lowest joint on the floor, its ankle slow; held on while it stays
near the floor, `held_plants`, where the rule flickers at its threshold), except the planted runs in
which the program moves that leg (`released_frames`: a rotation of its hip, ankle or foot, a
goal for its ankle or foot, a mirror of it; a run whose leg is only turned at its first or last
0.1 s stays locked on its other frames, `foot_locks`). A knee bend does not release its foot: the knee
keeps its new bend and the body comes down to it (`plant_keyframes`).

Two passes keep the locks:

- on the keyframes (`plant_keyframes`, before the infill, so that the transitions move toward
  planted keyframes): each locked leg reaches back to the source's ankle by two-bone IK, its foot
  turned as the source has it. A leg whose knee the program bends at that frame sets the pelvis
  height: the pelvis goes straight down (or up, for a knee straightened) until the hip is as far
  from the planted ankle as the bent leg reaches; any other locked leg out of reach (the pelvis
  moved sideways) lowers it just enough to reach; a foot not locked keeps the place the
  statements gave it as the pelvis moves. Frames where the program lifts the body (the
  pelvis above the source's) or holds a joint with `fix` (which lets contacts give way) are left
  as the statements made them.
- on the infilled frames (`clean_feet`): a locked foot's ankle goes back where the source has it
  (two-bone IK) and the foot is turned as it was, so the toe stays too, eased on and off the plant
  over `FOOT_EASE_SECONDS` (`infill.contacts.ease_weights`, the ramp the diffusion infiller's own
  lock uses); a locked leg that cannot reach lowers the pelvis just enough. Then, on every free
  frame, a foot whose lowest joint sinks below the contact height (or below the source's own plant,
  where it is locked to one) comes up by exactly its depth. One jitted, vmapped kernel over the batch and its frames.

(The diffusion infiller holds the feet its model predicts planted before this, inside its
windows, horizontally: `infill.contacts.lock_feet`. The two are different fixers, one on the
model's contacts and one on the source's, and both run: folding one into the other would change
what an edit gives.)
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..constraints.plan import FixTarget, MirrorTarget, Plan, PlaceTarget, RotateTarget, ScaleTarget, TranslateTarget
from ..kernels import kernel
from ..kinematics import LEFT_LEG, RIGHT_LEG, chain_values, forward_kinematics, limb_reach, plant_legs, two_bone_ik_limbs
from ..motion import Motion
from ..infill.contacts import ease_weights
from ..skeleton import FOOT_CONTACT_HEIGHT, FOOT_CONTACT_MARGIN, FOOT_PLANTED_SPEED, JOINT_INDEX, SMPL22, foot_planted
from .keyframes import Keyframes, frames_of, pose_steps

J = JOINT_INDEX
FOOT_EASE_SECONDS = 0.15
"""A foot kept planted is eased onto and off the plant over this long."""
HOLD_MARGIN = 1.5 * FOOT_CONTACT_MARGIN
"""A plant is held on while the foot's lowest joint stays within this of its planted height (and
the foot slow): `held_plants`."""
LEG_JOINTS = ({J[n] for n in ("left_hip", "left_knee", "left_ankle", "left_foot")},
              {J[n] for n in ("right_hip", "right_knee", "right_ankle", "right_foot")})
"""The joints of each leg (left, right)."""
KNEES = (J["left_knee"], J["right_knee"])
FEET = ((J["left_ankle"], J["left_foot"]), (J["right_ankle"], J["right_foot"]))
"""(ankle, toe base) of each foot, left then right."""
LEGS = (LEFT_LEG, RIGHT_LEG)
HIPS, ANKLES, TOES = tuple(c[0] for c in LEGS), tuple(a for a, _ in FEET), tuple(f for _, f in FEET)
"""(left, right) joints of the legs, for `forward_kinematics(..., joints=...)`."""
LIFTED_M = 0.01
"""A keyframe whose pelvis the program put this much above the source's is a lift (a jump): its
feet leave the floor with it."""
MOVED_M = 1e-4
"""A leg whose ankle is this close to its plant, with the pelvis not moving, is left as it is."""


def planted_feet(P: np.ndarray, fps: float, free: np.ndarray, legs: tuple[bool, bool] = (False, False)) -> np.ndarray:
    """(T, 2) bool: the frames (among `free`) where the source (joint positions `P`, (T, 22, 3))
    plants each foot (left, right) by `skeleton.foot_planted`, for the legs not marked in `legs`.
    A foot's speed is its ankle's, from the frame before (0 on the first frame)."""
    T = len(P)
    lowest = np.stack([P[:, list(FEET[0]), 1].min(1), P[:, list(FEET[1]), 1].min(1)], 1)
    speed = np.zeros((T, 2))
    for k, (ankle, _) in enumerate(FEET):
        speed[1:, k] = np.linalg.norm(np.diff(P[:, ankle], axis=0), axis=-1) * fps
    return foot_planted(lowest, speed) & free[:, None] & ~np.array(legs)[None, :]


def held_plants(P: np.ndarray, fps: float, planted: np.ndarray) -> np.ndarray:
    """(T, 2) bool: the plants `planted` (T, 2) held on while the foot stays near the floor and
    slow (lowest joint within `HOLD_MARGIN` of its planted height, ankle under the planted speed):
    a hysteresis, so that a foot standing a hair above the rule's height (it flickers there, as
    at a landing) stays planted between the frames the rule catches."""
    near = planted_feet(P, fps, np.ones(len(P), bool)) | _near_floor(P, fps)
    out = planted.copy()
    for k in range(2):
        run = near[:, k]
        starts = np.flatnonzero(run & ~np.r_[False, run[:-1]])
        ends = np.flatnonzero(run & ~np.r_[run[1:], False])
        for a, b in zip(starts, ends):
            if planted[a: b + 1, k].any():
                out[a: b + 1, k] = True
    return out


def _near_floor(P: np.ndarray, fps: float) -> np.ndarray:
    T = len(P)
    lowest = np.stack([P[:, list(FEET[0]), 1].min(1), P[:, list(FEET[1]), 1].min(1)], 1)
    speed = np.zeros((T, 2))
    for k, (ankle, _) in enumerate(FEET):
        speed[1:, k] = np.linalg.norm(np.diff(P[:, ankle], axis=0), axis=-1) * fps
    return (lowest < FOOT_CONTACT_HEIGHT + HOLD_MARGIN) & (speed < FOOT_PLANTED_SPEED)


def _leg_of(joint: str) -> int | None:
    j = J[joint]
    return 0 if j in LEG_JOINTS[0] else 1 if j in LEG_JOINTS[1] else None


def released_frames(plan: Plan, T: int, *, placed_only: bool = False) -> np.ndarray:
    """(T, 2) bool: the frames at which some statement moves each leg (left, right) itself: a
    rotation of its hip, ankle or foot (not its knee: see `bent_knees`), a translate, place or
    fix of its ankle or foot, a mirror onto it, a `scale path` (whose steps land elsewhere; a
    `scale` of a movement keeps the source's plants). The planted runs holding such a frame are not
    locked: the program lifts that foot. `placed_only`: only the statements that say where the
    foot goes (its goals, a `scale path`), not the turns of the leg."""
    out = np.zeros((T, 2), bool)
    for k in pose_steps(plan):
        c = plan.constraints[k]
        t = c.target
        for name in c.joints:
            leg = _leg_of(name)
            if leg is None:
                continue
            placed = (isinstance(t, ScaleTarget) and t.path) or (isinstance(t, (TranslateTarget, PlaceTarget, FixTarget)) and name.endswith(("ankle", "foot")))
            moves = placed or not placed_only and (isinstance(t, MirrorTarget) or (isinstance(t, RotateTarget) and J[name] not in KNEES))
            if moves:
                out[frames_of(c)[frames_of(c) < T], leg] = True
    return out


def bent_knees(plan: Plan, T: int) -> np.ndarray:
    """(T, 2) bool: the frames at which a `rotate` statement turns each knee (left, right)."""
    out = np.zeros((T, 2), bool)
    for k in pose_steps(plan):
        c = plan.constraints[k]
        if isinstance(c.target, RotateTarget) and J[c.joints[0]] in KNEES:
            fr = frames_of(c)
            out[fr[fr < T], KNEES.index(J[c.joints[0]])] = True
    return out


def held_frames(plan: Plan, T: int) -> np.ndarray:
    """(T,) bool: the frames a `fix` statement holds (its joint is the hard constraint there)."""
    out = np.zeros(T, bool)
    for k in pose_steps(plan):
        c = plan.constraints[k]
        if isinstance(c.target, FixTarget):
            fr = frames_of(c)
            out[fr[fr < T]] = True
    return out


EDGE_SECONDS = 0.1
"""A plant the program moves the leg on only within this long of its first or last frame (a tuck
that ends on the touchdown) stays locked on its other frames."""


def foot_locks(plan: Plan, P: np.ndarray, fps: float) -> np.ndarray:
    """(T, 2) bool: the frames of one motion (source joint positions `P`) where each foot (left,
    right) is kept where the source has it: the source's planted runs (`planted_feet`, held on by
    `held_plants`), less the runs in which the program moves that leg
    (`released_frames`). A run whose leg the program only turns at its edges (within
    `EDGE_SECONDS` of its first or last frame, the run longer than four times that, and no
    statement saying where that foot goes) is locked on the frames the program leaves alone: the
    foot comes down onto its plant, eased, instead of floating over all of it ("land with the feet
    apart" moves the plant itself: released)."""
    T = len(P)
    planted = held_plants(P, fps, planted_feet(P, fps, np.ones(T, bool)))
    released, placed = released_frames(plan, T), released_frames(plan, T, placed_only=True)
    edge = max(1, round(EDGE_SECONDS * fps))
    out = np.zeros((T, 2), bool)
    for k in range(2):
        run = planted[:, k]
        starts = np.flatnonzero(run & ~np.r_[False, run[:-1]])
        ends = np.flatnonzero(run & ~np.r_[run[1:], False])
        for a, b in zip(starts, ends):
            moved = released[a: b + 1, k]
            inner = moved[edge: -edge] if b - a + 1 > 2 * edge else moved
            if not moved.any():
                out[a: b + 1, k] = True
            elif b - a + 1 > 4 * edge and not inner.any() and not placed[a: b + 1, k].any():
                out[a: b + 1, k] = ~moved  # only its edges moved: the rest of the plant holds
    return out


def batch_locks(plans: list[Plan], P_src: list[np.ndarray], fps: float, n: int) -> np.ndarray:
    """(B, n, 2) bool: `foot_locks` of each motion of a padded batch (padding frames unlocked)."""
    out = np.zeros((len(plans), n, 2), bool)
    for b, (plan, P) in enumerate(zip(plans, P_src)):
        out[b, : len(P)] = foot_locks(plan, P, fps)
    return out


# --------------------------------------------------------------------------- keyframes


def plant_keyframes(plans: list[Plan], edited: Keyframes, source: Motion, locks: np.ndarray) -> Keyframes:
    """The keyframes with their locked feet (`locks`, (B, n, 2)) back on the source's plants
    (module docstring): only the (motion, keyframe) pairs with a locked foot are computed, padded
    to a power of two as the keyframe kernels are. `source`: the padded batch before the edit."""
    B, n = edited.known.shape
    bent, held = np.zeros((B, n, 2), bool), np.zeros((B, n), bool)
    for b, plan in enumerate(plans):
        bent[b], held[b] = bent_knees(plan, n), held_frames(plan, n)
    todo = edited.known & locks.any(-1) & ~held
    bi, fi = np.nonzero(todo)
    if not len(bi):
        return edited
    size = 1 << (len(bi) - 1).bit_length()
    bi, fi = np.r_[bi, np.full(size - len(bi), bi[-1])], np.r_[fi, np.full(size - len(fi), fi[-1])]
    src_q, src_root = np.asarray(source.rotations), np.asarray(source.root)
    q, root = plant_kernel(edited.rotations[bi, fi], edited.root[bi, fi], src_q[bi, fi], src_root[bi, fi],
                           locks[bi, fi], bent[bi, fi])
    rotations, roots = edited.rotations.copy(), edited.root.copy()
    rotations[bi, fi], roots[bi, fi] = np.asarray(q), np.asarray(root)
    return Keyframes(roots, rotations, edited.known)


def _drop_to_reach(hip, goal, distance):
    """How far the pelvis goes straight down (negative: up) for `hip` to be `distance` from `goal`;
    where no vertical move gets there, as close as one gets (the hip right above the goal)."""
    v = hip - goal
    b = v[1]
    disc = b * b - v @ v + distance * distance
    return b - jnp.sqrt(jnp.maximum(disc, 0.0))


def plant_pose(q, root, src_q, src_root, lock, bent):
    """One keyframe pose (`q` (22, 4), `root` (3,)) with its locked legs (`lock` (2,)) on the
    source pose's plants; `bent` (2,): the legs whose knee the program bent here (module
    docstring). Returns (q, root)."""
    R_src, P_src = forward_kinematics(SMPL22, src_q, src_root, joints=ANKLES)
    _, P = forward_kinematics(SMPL22, q, root, joints=HIPS + ANKLES)
    hips, ankles = P[:2], P[2:]
    drops, needs, moved = [], [], []
    for k, chain in enumerate(LEGS):
        reach = limb_reach(SMPL22, chain)
        goal = P_src[k]
        bend = jnp.minimum(jnp.linalg.norm(hips[k] - ankles[k]), reach)
        drops.append(jnp.where(lock[k] & bent[k], _drop_to_reach(hips[k], goal, bend), -jnp.inf))
        needs.append(jnp.where(lock[k], _drop_to_reach(hips[k], goal, reach), -jnp.inf))
        moved.append(jnp.linalg.norm(ankles[k] - goal) > MOVED_M)
    any_bent = (lock & bent).any()
    drop = jnp.maximum(jnp.max(jnp.stack(drops)), jnp.max(jnp.stack(needs)))
    drop = jnp.where(any_bent, drop, jnp.maximum(drop, 0.0))
    lifted = root[1] > src_root[1] + LIFTED_M
    drop = jnp.where(lifted | ~jnp.isfinite(drop), 0.0, drop)
    new_root = root - jnp.array([0.0, 1.0, 0.0]) * drop
    planted = two_bone_ik_limbs(SMPL22, q, new_root, LEGS, P_src, R_src)
    kept = two_bone_ik_limbs(SMPL22, q, new_root, LEGS, ankles)  # a free foot stays where the statements put it
    to_plant = chain_values(SMPL22, LEGS, lock & ~lifted & (jnp.stack(moved) | (drop != 0.0)))
    out = jnp.where(to_plant[:, None], planted, jnp.where(drop != 0.0, kept, q))
    return out, new_root


@kernel("engine.plant", label=lambda q, *rest: "the keyframe foot-plant kernel")
def plant_kernel(q, root, src_q, src_root, lock, bent):
    return jax.vmap(plant_pose)(q, root, src_q, src_root, lock, bent)


# --------------------------------------------------------------------------- infilled frames


def clean_feet(source: Motion, motion: Motion, locks: np.ndarray, free: np.ndarray, sharding=None) -> Motion:
    """Inside the infilled frames (`free`, (B, n)): the locked feet (`locks`, (B, n, 2), from
    `batch_locks`) stay where the source has them, the ankle at its place and the foot turned as it
    was, so the toe stays too, and no foot goes below the floor. `source` and `motion`: the batch
    before the edit and infilled, (B, n, ...). The ease ramps run over the locks on every frame
    (keyframes included: `plant_keyframes` planted those), its weights applied on free frames only."""
    if not free.any():
        return motion
    ease = max(int(round(FOOT_EASE_SECONDS * source.fps)), 1)
    weight = ease_weights(locks, ease, axis=1).astype(np.float32) * free[..., None]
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
    reach = [limb_reach(SMPL22, c) for c in LEGS]

    def one(qq, rr, sq, sr, w, is_free):
        R_src, P_src = forward_kinematics(SMPL22, sq, sr, joints=ANKLES + TOES)
        # a locked leg out of reach (the pelvis moved away from the plant) lowers the pelvis just
        # enough, by the lock's weight: nothing moves where no foot is locked
        hips = forward_kinematics(SMPL22, qq, rr, joints=HIPS)[1]
        need = [w[k] * jnp.maximum(_drop_to_reach(hips[k], P_src[k], reach[k]), 0.0) for k in range(2)]
        rr = rr - jnp.array([0.0, 1.0, 0.0]) * jnp.maximum(need[0], need[1])
        # the ankles back where they were, the feet turned as they were: the toes stay planted too
        qq = plant_legs(SMPL22, qq, rr, P_src[:2], R_src[:2], w)
        P = forward_kinematics(SMPL22, qq, rr, joints=ANKLES + TOES)[1]
        # the floor, lowered to the source's plant where the foot is locked to it
        floor = FOOT_CONTACT_HEIGHT - w * jnp.maximum(FOOT_CONTACT_HEIGHT - jnp.minimum(P_src[:2, 1], P_src[2:, 1]), 0.0)
        deficit = floor - jnp.minimum(P[:2, 1], P[2:, 1])
        lifted = two_bone_ik_limbs(SMPL22, qq, rr, LEGS, P[:2] + jnp.array([0.0, 1.0, 0.0]) * deficit[:, None])
        # lifted by exactly the deficit, from zero up: a threshold would pop the foot
        return jnp.where(chain_values(SMPL22, LEGS, is_free & (deficit > 0.0))[:, None], lifted, qq), rr

    return jax.vmap(jax.vmap(one))(q, root, src_q, src_root, weight, free)

"""Planted feet from the model's predicted contacts: held in place inside the transitions.

The body model predicts, per frame, whether each ankle and toe is planted (`features.SLICES
["contacts"]`); on the known frames the labels are the motion's own (`features.foot_contacts`).
An ankle is planted on a frame when its label is above one half. For each run of planted frames
of one ankle, the ankle is held over an anchor (horizontally: the heel may rise at the end of a
step and the foot roll over the toe, as in real walking):

- the nearest known frame of the run, where the run touches the context, so a foot that lands
  or lifts in the context stays where the real motion has it;
- otherwise the run's middle frame, where the model put it.

Inside the free frames the ankle is moved toward its anchor by turning the leg about its hip
(`swing_leg`; the knee's bend and the foot's world orientation kept), with weight 1 on planted
frames falling linearly to 0 over `ease` frames on either side, so the foot is eased onto and off
its plant instead of popping. Known frames and frames with weight 0 are left bit-identical. One
pure function of fixed shapes: jittable and vmappable.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .. import rotations as rot
from ..kinematics import LEFT_LEG, RIGHT_LEG, forward_kinematics
from ..motion import Motion
from ..skeleton import SMPL22

EASE_FRAMES = 2
"""Frames over which a lock is eased on and off (0.07 s at 30 fps; chosen on the in-betweening
benchmark, where 4 frames made the gap's motion jerkier and its error larger, and 1 let the feet
slide more: see the model card)."""


def _anchors(planted: jax.Array, known: jax.Array) -> jax.Array:
    """Int[Array, "T"] the anchor frame of each frame's planted run (module docstring); frames
    not planted get their own index."""
    T = planted.shape[0]
    t = jnp.arange(T)
    start = jax.lax.cummax(jnp.where(planted & ~jnp.concatenate([jnp.array([False]), planted[:-1]]), t, -1))
    end = jax.lax.cummin(jnp.where(planted & ~jnp.concatenate([planted[1:], jnp.array([False])]), t, T), reverse=True)
    anchor_known = planted & known
    prev_known = jax.lax.cummax(jnp.where(anchor_known, t, -1))
    next_known = jax.lax.cummin(jnp.where(anchor_known, t, T), reverse=True)
    has_prev = prev_known >= start  # a known planted frame earlier in the same run
    has_next = next_known <= end
    nearest = jnp.where(has_prev & (~has_next | (t - prev_known <= next_known - t)), prev_known, next_known)
    anchor = jnp.where(has_prev | has_next, nearest, (start + end) // 2)
    return jnp.where(planted, anchor, t)


def _planted_around(planted: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(last, next): each frame's nearest planted frame at or before it, and at or after it
    (far outside the clip where there is none)."""
    T = planted.shape[0]
    t = jnp.arange(T)
    return (jax.lax.cummax(jnp.where(planted, t, -2 * T)),
            jax.lax.cummin(jnp.where(planted, t, 3 * T), reverse=True))


def ease_weights(planted, frames: int, axis: int = 0):
    """The weight of a foot lock on each frame: 1 on planted frames, falling linearly to 0 over
    `frames` frames on either side (along `axis`), so that a foot is eased onto and off its plant
    instead of popping. The one ramp of both foot fixers (`lock_feet` here, the engine's foot
    cleanup): a NumPy array gives float64 weights on the host, a JAX array float32 ones, jittable."""
    host = isinstance(planted, np.ndarray)
    T = planted.shape[axis]
    t = (np if host else jnp).arange(T).reshape([-1 if i == axis % planted.ndim else 1 for i in range(planted.ndim)])
    far = T + frames + 1  # past every ramp: a frame with no plant on one side takes the other's distance
    if host:
        last = np.maximum.accumulate(np.where(planted, t, -far), axis=axis)
        nxt = np.flip(np.minimum.accumulate(np.flip(np.where(planted, t, T + far), axis), axis=axis), axis)
        distance = np.minimum(t - last, nxt - t)
    else:
        last = jax.lax.cummax(jnp.where(planted, t, -far), axis=axis)
        nxt = jax.lax.cummin(jnp.where(planted, t, T + far), axis=axis, reverse=True)
        distance = jnp.minimum(t - last, nxt - t).astype(jnp.float32)
    return (1.0 - distance / (frames + 1)).clip(0.0, 1.0)


def _nearest_planted(planted: jax.Array) -> jax.Array:
    """Int[Array, "T"] the nearest planted frame to each frame (itself when planted; 0 if none)."""
    t = jnp.arange(planted.shape[0])
    last, nxt = _planted_around(planted)
    return jnp.clip(jnp.where(t - last <= nxt - t, last, nxt), 0, planted.shape[0] - 1)


def swing_leg(q: jax.Array, R: jax.Array, P: jax.Array, chain: tuple[int, int, int], goal: jax.Array) -> jax.Array:
    """(T, 22, 4) rotations with each frame's leg turned about its hip so that the ankle points at
    `goal` (T, 3), the knee's bend and the foot's world orientation kept; `R`, `P` are the frames'
    world rotations and positions (`forward_kinematics`). The ankle moves on a sphere about the
    hip: for the few centimetres a lock moves it, sideways to a leg that is nearly straight, it
    lands within d^2 / 2L of the goal (2 mm for 5 cm on a 0.8 m leg), its height changing by about
    d tan(the leg's lean), and the knee cannot flip, where a two-bone solve of a nearly straight
    leg may turn its bend plane over."""
    hip, knee, ankle = chain
    turn = rot.quat_between(P[:, ankle] - P[:, hip], goal - P[:, hip])  # world, (T, 4)
    parent = rot.matrix_to_quat(R[:, SMPL22.parents[hip]])
    local = lambda frame, world: rot.quat_multiply(rot.quat_conjugate(frame), rot.quat_multiply(world, frame))  # noqa: E731
    q = q.at[:, hip].set(rot.quat_normalize(rot.quat_multiply(local(parent, turn), q[:, hip])))
    # the ankle's local rotation under the turned knee, so that the foot keeps its world rotation
    knee_world = rot.quat_multiply(turn, rot.matrix_to_quat(R[:, knee]))
    foot = rot.quat_multiply(rot.quat_conjugate(knee_world), rot.matrix_to_quat(R[:, ankle]))
    return q.at[:, ankle].set(rot.quat_normalize(foot))


def lock_feet(motion: Motion, contacts: jax.Array, known: jax.Array, *, ease: int = EASE_FRAMES) -> Motion:
    """`motion` (T frames) with each planted ankle held over its run's anchor on the free frames
    (not `known`): its horizontal position, by turning the leg about the hip (`swing_leg`), the
    foot's world orientation as it was, so that the heel may lift and the foot roll at the end of
    a step. The legs are solved from one forward-kinematics pass: turning one leg moves nothing of
    the other."""
    q, root = motion.rotations, motion.root
    R, P = forward_kinematics(SMPL22, q, root)
    planted = contacts[:, :2] > 0.5
    out = q
    for k, chain in enumerate((LEFT_LEG, RIGHT_LEG)):
        ankle = chain[2]
        # a frame in a ramp takes the anchor of the run it ramps to
        anchor = _anchors(planted[:, k], known)[_nearest_planted(planted[:, k])]
        weight = jnp.where(known, 0.0, ease_weights(planted[:, k], ease))
        shift = (P[anchor, ankle] - P[:, ankle]) * jnp.array([1.0, 0.0, 1.0])
        solved = swing_leg(q, R, P, chain, P[:, ankle] + weight[:, None] * shift)
        joints = jnp.zeros(SMPL22.num_joints, bool).at[jnp.array([chain[0], ankle])].set(True)
        out = jnp.where((weight > 0)[:, None, None] & joints[None, :, None], solved, out)
    return Motion(root, out, motion.fps)

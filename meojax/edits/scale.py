"""Movements made larger or smaller about their own smooth path (`scale`), and a path made longer.

A movement is what a joint does about its path smoothed over a few tenths of a second: an arm's
swing about where the arm hangs on average, the pelvis's bounce about its gliding height. `scale
by F` makes that deviation F times as large: for rotations in the tangent space of the smoothed
rotation (q = s exp(F log(s⁻¹ q))), for the pelvis's height linearly. The path of a walk scales
about its first frame, the feet's steps with it (each ankle goes where the scaled floor puts it).
Feet the source plants go back to where it plants them (two-bone IK, the foot turned as it was),
so a bigger movement does not make them slide.

Everything works on one clip's range, padded to a length class (`valid` marks the real frames):
the smoothing normalises by the real frames it covers, so padding changes nothing.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from .. import rotations as rot
from ..kinematics import LEFT_LEG, RIGHT_LEG, forward_kinematics, limb_reach, plant_legs
from ..skeleton import SMPL22


def smooth(x, valid, sigma):
    """(n, ...) `x` smoothed along its first axis by a Gaussian of `sigma` frames, over the frames
    `valid` (n,) marks; each frame's weights sum to 1."""
    t = jnp.arange(x.shape[0], dtype=jnp.float32)
    w = jnp.exp(-0.5 * ((t[:, None] - t[None, :]) / sigma) ** 2) * valid[None, :]
    w = w / jnp.maximum(w.sum(1, keepdims=True), 1e-12)
    return jnp.tensordot(w, x, axes=(1, 0))


def continuous(quats):
    """(n, J, 4) rotations with the sign of each flipped where needed so that neighbours agree
    (q and -q are one rotation; averaging needs them on one side)."""
    dots = jnp.sum(quats[1:] * quats[:-1], -1)
    flips = jnp.cumprod(jnp.where(dots < 0, -1.0, 1.0), axis=0)
    signs = jnp.concatenate([jnp.ones_like(flips[:1]), flips], 0)
    return quats * signs[..., None]


def scale_movement(quats, root, valid, joints, bounce, factor, sigma):
    """(quats, root) of a range (n, 22, 4), (n, 3) with the movement of the joints `joints` (22,)
    bool, and the pelvis's height where `bounce`, `factor` times as large about their paths
    smoothed by `sigma` frames. Joints not scaled keep their rotations bit for bit."""
    q = continuous(quats)
    s = rot.quat_normalize(smooth(q, valid, sigma))
    deviation = rot.quat_to_axis_angle(rot.quat_multiply(rot.quat_conjugate(s), q))
    scaled = rot.quat_multiply(s, rot.axis_angle_to_quat(deviation * factor))
    quats = jnp.where(joints[None, :, None], scaled, quats)
    height = root[:, 1]
    glide = smooth(height, valid, sigma)
    root = root.at[:, 1].set(jnp.where(bounce, glide + factor * (height - glide), height))
    return quats, root


def scale_path(quats, root, ankles, valid, factor, anchor, sigma):
    """The root (n, 3) and the ankles' goals (n, 2, 3) of a path `factor` times as long, measured
    from `anchor` (3,) on the floor: horizontal offsets from it scale, heights stay, except that
    the pelvis comes down where a longer step would leave a leg short of its foot (lowered just
    enough, held over the step and smoothed by `sigma` frames, as a longer stride sits lower)."""
    horizontal = jnp.array([factor, 1.0, factor])
    root, ankles = anchor + (root - anchor) * horizontal, anchor + (ankles - anchor) * horizontal
    hips = jax.vmap(lambda q, r: forward_kinematics(SMPL22, q, r, joints=(LEFT_LEG[0], RIGHT_LEG[0]))[1])(quats, root)
    reach = jnp.array([limb_reach(SMPL22, c) for c in (LEFT_LEG, RIGHT_LEG)])
    across = jnp.linalg.norm((hips - ankles)[..., [0, 2]], axis=-1)
    drop = (hips - ankles)[..., 1] - jnp.sqrt(jnp.maximum(reach**2 - across**2, 0.0))
    drop = jnp.maximum(drop.max(-1), 0.0) * valid
    t = jnp.arange(drop.shape[0])
    near = jnp.abs(t[:, None] - t[None, :]) <= sigma
    held = jnp.max(jnp.where(near, drop[None, :], 0.0), axis=1)  # the most any frame near needs ...
    lowered = jnp.maximum(smooth(held, valid, sigma / 2), drop)  # ... smoothed, never less than this one
    return root.at[:, 1].add(-lowered), ankles


plant_feet_frames = jax.vmap(functools.partial(plant_legs, SMPL22))
"""`kinematics.plant_legs` over frames: each leg solved so its ankle reaches its goal and its foot
has its world rotation, blended in by its weight (0 leaves the leg bit for bit); (n, 22, 4), (n, 3),
(n, 2, 3), (n, 2, 3, 3), (n, 2)."""

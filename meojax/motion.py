"""`Motion`: a clip on the canonical skeleton as a frozen pytree (arrays are leaves, fps is static)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import numpy as np

from . import rotations as rot
from .errors import MeojaxError
from .skeleton import FOOT_CONTACT_HEIGHT, MIRROR, SMPL22

if TYPE_CHECKING:  # the arrays' shapes, for readers and type checkers (no import at run time)
    from jaxtyping import Array, Float


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Motion:
    """A motion on SMPL-22: the pelvis trajectory and every joint's local rotation, per frame."""

    root: Float[Array, "frames 3"]
    """(num_frames, 3) world position of the pelvis in metres, y up."""
    rotations: Float[Array, "frames 22 4"]
    """(num_frames, 22, 4) local joint rotations as unit quaternions (w, x, y, z); joint 0 is the
    pelvis's world orientation. Local frames coincide with the world axes in the rest T-pose."""
    fps: float = dataclasses.field(default=30.0, metadata=dict(static=True))
    """Frames per second."""

    @property
    def num_frames(self) -> int:
        return int(self.root.shape[-2])

    @property
    def duration(self) -> float:
        return self.num_frames / self.fps

    def replace(self, **changes) -> "Motion":
        return dataclasses.replace(self, **changes)

    def __getitem__(self, frames) -> "Motion":
        """Frames by index or slice; a step of k keeps every k-th frame, so the rate is fps / k."""
        if isinstance(frames, int):
            frames = slice(frames, frames + 1 if frames != -1 else None)
        step = frames.step or 1
        if step < 1:
            raise ValueError("a motion cannot be sliced backwards")
        return Motion(self.root[frames], self.rotations[frames], self.fps / step)

    def __repr__(self) -> str:
        return f"Motion({self.num_frames} frames at {self.fps:g} fps)"


def motion_from_arrays(root, rotations, fps: float) -> Motion:
    """Build a Motion from array-likes, normalising the quaternions (in NumPy: clips of every
    length pass through here, and eager JAX would compile once per length). `jax.device_put` of a
    fresh copy, not `jnp.asarray`, which compiles a copy program per shape."""
    q = np.asarray(rotations, np.float64)
    q = q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-12)
    return Motion(jax.device_put(np.array(root, np.float32)), jax.device_put(q.astype(np.float32)), snap_fps(fps))


def snap_fps(fps: float) -> float:
    """A frame rate within 0.01% of a whole number is that number: files store frame times with a
    few digits (0.0333333 s is 30.00003 fps), and the rate is a static field, so 30.00003 and
    30.0 would otherwise compile separate kernels."""
    fps = float(fps)
    return float(round(fps)) if abs(fps - round(fps)) < 1e-4 * fps else fps


def resample(motion: Motion, fps: float) -> Motion:
    """The same motion at another frame rate: root by linear interpolation, rotations by slerp."""
    if fps <= 0:
        raise MeojaxError(f"the frame rate must be positive, got {fps}")
    T = motion.num_frames
    if T < 2 or abs(fps - motion.fps) < 1e-9:
        return motion.replace(fps=float(fps))
    n = int(np.floor((T - 1) * fps / motion.fps + 1e-6)) + 1
    t = jnp.arange(n) * (motion.fps / fps)
    i0 = jnp.clip(jnp.floor(t).astype(jnp.int32), 0, T - 2)
    w = (t - i0)[:, None]
    root = motion.root[i0] * (1 - w) + motion.root[i0 + 1] * w
    q = rot.quat_slerp(motion.rotations[i0], motion.rotations[i0 + 1], w)
    return Motion(root, q, float(fps))


def concatenate(motions: list[Motion]) -> Motion:
    """Clips one after another (all at the first clip's frame rate)."""
    fps = motions[0].fps
    motions = [m if m.fps == fps else resample(m, fps) for m in motions]
    return Motion(jnp.concatenate([m.root for m in motions]), jnp.concatenate([m.rotations for m in motions]), fps)


# Reflection x -> -x: a rotation R becomes S R S with S = diag(-1, 1, 1); for a quaternion
# (w, x, y, z) that is (w, x, -y, -z).
_QUAT_REFLECT = np.array([1.0, 1.0, -1.0, -1.0], np.float32)


def mirror(motion: Motion) -> Motion:
    """The left-right mirror image: the character does the same with the other side."""
    q = motion.rotations[:, jnp.array(MIRROR)] * _QUAT_REFLECT
    root = motion.root * jnp.array([-1.0, 1.0, 1.0])
    return Motion(root, q, motion.fps)


def canonicalize(motion: Motion, skeleton=SMPL22) -> Motion:
    """Floor at y = 0 (the lowest foot joint over the clip at `FOOT_CONTACT_HEIGHT`), pelvis over
    the origin at frame 0, facing +Z at frame 0 (a rotation about the vertical only)."""
    from .kinematics import forward_kinematics

    _, P = forward_kinematics(skeleton, motion.rotations, motion.root)
    feet = jnp.array([skeleton.index(n) for n in ("left_ankle", "right_ankle", "left_foot", "right_foot")])
    floor = jnp.min(P[:, feet, 1])
    yaw = facing_angle(motion, skeleton)[0]
    q_turn = rot.axis_angle_to_quat(jnp.array([0.0, -1.0, 0.0]) * yaw)
    root = rot.quat_rotate(q_turn, motion.root - jnp.array([motion.root[0, 0], 0.0, motion.root[0, 2]]))
    root = root - jnp.array([0.0, floor - FOOT_CONTACT_HEIGHT, 0.0])
    pelvis = rot.quat_multiply(jnp.broadcast_to(q_turn, motion.rotations[:, 0].shape), motion.rotations[:, 0])
    return Motion(root, motion.rotations.at[:, 0].set(pelvis), motion.fps)


def body_axes_from_positions(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(forward, left) horizontal unit vectors per frame, from joint positions (..., 22, 3): the
    hips' plus the shoulders' right-to-left axis, crossed with up, gives forward; left is up x
    forward. The one rule meojax uses for the body's frame (facing, body-frame directions)."""
    P = np.asarray(positions, np.float64)
    i = SMPL22.index
    across = P[..., i("left_hip"), :] - P[..., i("right_hip"), :] + P[..., i("left_shoulder"), :] - P[..., i("right_shoulder"), :]
    forward = np.cross(across, [0.0, 1.0, 0.0])
    forward[..., 1] = 0.0
    forward /= np.maximum(np.linalg.norm(forward, axis=-1, keepdims=True), 1e-9)
    return forward, np.cross([0.0, 1.0, 0.0], forward)


def facing_from_positions(positions: np.ndarray) -> np.ndarray:
    """(num_frames,) heading about +y in radians (0 = facing +z), from joint positions."""
    forward, _ = body_axes_from_positions(positions)
    return np.arctan2(forward[..., 0], forward[..., 2])


def facing_angle(motion: Motion, skeleton=SMPL22) -> jax.Array:
    """Per-frame heading about +Y (radians; 0 = facing +Z), from the hips' left-right axis."""
    from .kinematics import forward_kinematics

    _, P = forward_kinematics(skeleton, motion.rotations, motion.root)
    across = P[:, skeleton.index("left_hip")] - P[:, skeleton.index("right_hip")]
    across = across + P[:, skeleton.index("left_shoulder")] - P[:, skeleton.index("right_shoulder")]
    # forward = up x across (left is +X when facing +Z: y x x = -z, so use across x up)
    fwd = jnp.cross(across, jnp.array([0.0, 1.0, 0.0]))
    return jnp.arctan2(fwd[:, 0], fwd[:, 2])

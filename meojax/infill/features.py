"""The diffusion infiller's motion representation: a (frames, FEATURE_DIM) array per window.

A window is `WINDOW` frames at `FEATURE_FPS`. Everything is expressed relative to the window's
first frame (its pelvis over the origin, its heading along +Z), so the model never sees where a
clip happens to be in the world; `decode` puts the window back given where and which way frame 0
stands. Per frame, in this order (see `SLICES`):

- root height (1): the pelvis's y in metres;
- root velocity (2): the pelvis's planar displacement from the previous frame (dx, dz, metres per
  frame) in frame 0's heading frame; frame 0 holds zeros, so decoding is a cumulative sum;
- heading (2): (sin, cos) of the heading relative to frame 0's (absolute within the window rather
  than a per-frame delta, so errors in one frame do not accumulate into every later one);
- pelvis (6): the pelvis's orientation with the heading taken out, 6D;
- joints (126): the 21 non-root local joint rotations, 6D;
- contacts (4): left ankle, right ankle, left toe base, right toe base planted
  (`skeleton.foot_planted`: the leg's lowest of the two on the floor, the joint itself slow; 0 or
  1; not used by `decode`, which reads the pose alone).

Heading is `facing_angle` (hips' and shoulders' left-right axis). `decode` recombines the heading
with the pelvis feature, so the round trip is exact whatever the heading rule, up to float32.
"""

from __future__ import annotations

import dataclasses
from typing import Iterable

import jax
import jax.numpy as jnp
import numpy as np

from .. import rotations as rot
from ..kinematics import forward_kinematics
from ..motion import Motion, facing_angle
from ..skeleton import FOOT_JOINTS, MIRROR, SMPL22, foot_planted
from .spline import hermite_displacement

FEATURE_FPS = 30.0
"""The model's internal frame rate; clips at another rate are resampled (`motion.resample`)."""
WINDOW = 64
"""Frames per window (about 2.1 s at `FEATURE_FPS`)."""

NUM_JOINTS = 22
SLICES = {
    "root_height": slice(0, 1),
    "root_velocity": slice(1, 3),
    "heading": slice(3, 5),
    "pelvis": slice(5, 11),
    "joints": slice(11, 11 + 6 * (NUM_JOINTS - 1)),
    "contacts": slice(11 + 6 * (NUM_JOINTS - 1), 15 + 6 * (NUM_JOINTS - 1)),
}
"""Where each feature group lives along the last axis."""
FEATURE_DIM = 15 + 6 * (NUM_JOINTS - 1)
"""141 features per frame."""
ROOT_FEATURES = np.zeros(FEATURE_DIM, bool)
"""Mask of the root-trajectory features (height, velocity, heading, pelvis): the channels a root
model (paper 4.3.6) infills and the body model then takes as known."""
for _name in ("root_height", "root_velocity", "heading", "pelvis"):
    ROOT_FEATURES[SLICES[_name]] = True

ROOT_POSITION = slice(FEATURE_DIM, FEATURE_DIM + 2)
"""Where a root model's two extra channels live (`ROOT_MODEL_DIM`). The velocities say how the
pelvis moves on each known frame, not where the known frames after a gap are, so a root model
without more would have to guess the distance a gap covers. In its input these channels hold the
pelvis's planar position (x, z) relative to frame 0, in frame 0's heading frame, in
`ROOT_POSITION_SCALE`s (`with_root_position`); in its output, the position's offset from the
smooth path through the known frames' positions (`root_reference`), in `ROOT_OFFSET_SCALE`s:
the change from an interpolation, as the Delta-interpolator (Oreshkin et al. 2023) predicts,
which is zero on the known frames and small on the free ones."""
ROOT_MODEL_DIM = FEATURE_DIM + 2
"""Channels of a root model with the position channels."""
ROOT_POSITION_SCALE = 1.0
"""Metres per unit of the input position channels (a window's pelvis moves a few metres at most)."""
ROOT_OFFSET_SCALE = 0.1
"""Metres per unit of the predicted offset from `root_reference`."""

_UP = np.array([0.0, 1.0, 0.0], np.float32)


def _mirror_map() -> tuple[np.ndarray, np.ndarray]:
    """(perm, sign) with encode(mirror(m)) == encode(m)[:, perm] * sign (`mirror_features`): the
    reflection x -> -x in frame 0's heading frame. Planar velocity and heading's sine flip; a 6D
    rotation (its matrix's first two columns c0, c1) reflected as M R M with M = diag(-1, 1, 1)
    becomes (c0x, -c0y, -c0z, -c1x, c1y, c1z); the left and right joints and contacts swap."""
    sixd = np.array([1.0, -1.0, -1.0, -1.0, 1.0, 1.0])
    perm, sign = np.arange(FEATURE_DIM), np.ones(FEATURE_DIM)
    sign[SLICES["root_velocity"]] = (-1.0, 1.0)
    sign[SLICES["heading"]] = (-1.0, 1.0)
    sign[SLICES["pelvis"]] = sixd
    j0 = SLICES["joints"].start
    for j in range(1, NUM_JOINTS):
        dst = j0 + 6 * (j - 1)
        src = j0 + 6 * (MIRROR[j] - 1)
        perm[dst : dst + 6] = np.arange(src, src + 6)
        sign[dst : dst + 6] = sixd
    c = SLICES["contacts"].start
    perm[c : c + 4] = c + np.array([FOOT_JOINTS.index(MIRROR[j]) for j in FOOT_JOINTS])
    return perm, sign


MIRROR_PERM, MIRROR_SIGN = _mirror_map()
"""The mirror image in feature space (`mirror_features`)."""


def _yaw_quat(yaw: jax.Array) -> jax.Array:
    """Rotation by `yaw` about +Y, (..., 4); maps +Z to (sin yaw, 0, cos yaw)."""
    return rot.axis_angle_to_quat(yaw[..., None] * _UP)


def _rotate_planar(yaw: jax.Array, xz: jax.Array) -> jax.Array:
    """(x, z) rotated by `yaw` about +Y (the same sense as `_yaw_quat`)."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    x, z = xz[..., 0], xz[..., 1]
    return jnp.stack([c * x + s * z, -s * x + c * z], axis=-1)


def foot_contacts(motion: Motion) -> jax.Array:
    """Float[Array, "frames 4"] 1 where an ankle / toe base (`FOOT_JOINTS` order) is planted: its
    leg's lowest joint (ankle or toe base) is on the ground and the joint itself barely moves.
    (The ankle sits about 8 cm up even when the heel is down, so its own height says nothing.)"""
    _, P = forward_kinematics(SMPL22, motion.rotations, motion.root)
    feet = P[:, jnp.array(FOOT_JOINTS)]
    step = jnp.linalg.norm(feet[1:] - feet[:-1], axis=-1) * motion.fps
    speed = jnp.concatenate([step[:1], step], axis=0) if motion.num_frames > 1 else jnp.zeros(feet.shape[:2])
    lowest = jnp.minimum(feet[:, :2, 1], feet[:, 2:, 1])  # per leg (left, right)
    return foot_planted(jnp.tile(lowest, (1, 2)), speed).astype(motion.root.dtype)


def encode(motion: Motion) -> jax.Array:
    """Float[Array, "frames FEATURE_DIM"] features of a window (any length; the model uses
    `WINDOW`). The motion must be at `FEATURE_FPS` (a static check: resample first)."""
    if abs(motion.fps - FEATURE_FPS) > 1e-6:
        raise ValueError(f"features are at {FEATURE_FPS:g} fps, got a motion at {motion.fps:g}: resample it first")
    root, q = motion.root, motion.rotations
    yaw = facing_angle(motion)
    rel_yaw = yaw - yaw[0]
    step_xz = root[1:, jnp.array([0, 2])] - root[:-1, jnp.array([0, 2])]
    step_xz = jnp.concatenate([jnp.zeros_like(step_xz[:1]), step_xz], axis=0)
    velocity = _rotate_planar(-yaw[0], step_xz)
    pelvis = rot.quat_multiply(_yaw_quat(-yaw), q[:, 0])
    T = root.shape[0]
    return jnp.concatenate(
        [
            root[:, 1:2],
            velocity,
            jnp.stack([jnp.sin(rel_yaw), jnp.cos(rel_yaw)], axis=-1),
            rot.quat_to_sixd(pelvis),
            rot.quat_to_sixd(q[:, 1:]).reshape(T, -1),
            foot_contacts(motion),
        ],
        axis=-1,
    )


def start_of(motion: Motion) -> tuple[jax.Array, jax.Array]:
    """(start_root_xz (2,), start_heading ()) of a motion's first frame: what `decode` needs to
    put an encoded window back where it was."""
    return motion.root[0, jnp.array([0, 2])], facing_angle(motion[:1])[0]


def decode(features: jax.Array, start_root_xz: jax.Array, start_heading: jax.Array) -> Motion:
    """The motion (at `FEATURE_FPS`) whose features these are, its first frame's pelvis at
    `start_root_xz` (world x, z) and heading `start_heading` (radians about +Y, 0 = facing +Z).

    Inverts `encode` (contacts are ignored). Features need not be exactly consistent (a model's
    output): headings are read with atan2 and 6D rotations are Gram-Schmidt orthonormalised."""
    T = features.shape[0]
    f = {name: features[:, s] for name, s in SLICES.items()}
    rel_yaw = jnp.arctan2(f["heading"][:, 0], f["heading"][:, 1])
    yaw = start_heading + rel_yaw
    xz = start_root_xz + jnp.cumsum(_rotate_planar(start_heading, f["root_velocity"]), axis=0)
    root = jnp.stack([xz[:, 0], f["root_height"][:, 0], xz[:, 1]], axis=-1)
    pelvis = rot.quat_multiply(_yaw_quat(yaw), rot.sixd_to_quat(f["pelvis"]))
    joints = rot.sixd_to_quat(f["joints"].reshape(T, NUM_JOINTS - 1, 6))
    return Motion(root, jnp.concatenate([pelvis[:, None], joints], axis=1), FEATURE_FPS)


# --------------------------------------------------------------------------- normalisation


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Normalizer:
    """Per-feature mean and standard deviation; the model works on normalised features."""

    mean: jax.Array
    """Float[Array, "FEATURE_DIM"]."""
    std: jax.Array
    """Float[Array, "FEATURE_DIM"], floored at `fit`'s `min_std` so near-constant channels
    (a 6D entry that barely moves, a contact flag never set) do not blow up."""

    def normalize(self, features: jax.Array) -> jax.Array:
        return (features - self.mean) / self.std

    def denormalize(self, features: jax.Array) -> jax.Array:
        return features * self.std + self.mean

    @staticmethod
    def fit(windows: Iterable, *, min_std: float = 1e-2) -> "Normalizer":
        """From an iterator of feature arrays (..., FEATURE_DIM), accumulated in float64 over
        every frame (one pass; the iterator may be a generator over a whole dataset)."""
        n, total, total_sq = 0, 0.0, 0.0
        for w in windows:
            w = np.asarray(w, np.float64).reshape(-1, np.shape(w)[-1])
            n += len(w)
            total = total + w.sum(0)
            total_sq = total_sq + (w * w).sum(0)
        if n == 0:
            raise ValueError("cannot fit a normalizer to no frames")
        mean = total / n
        std = np.sqrt(np.maximum(total_sq / n - mean * mean, 0.0))
        return Normalizer(jnp.asarray(mean, jnp.float32), jnp.asarray(np.maximum(std, min_std), jnp.float32))

    def to_dict(self) -> dict:
        """{"mean", "std"} as float32 NumPy arrays (for a checkpoint)."""
        return {"mean": np.asarray(self.mean, np.float32), "std": np.asarray(self.std, np.float32)}

    @staticmethod
    def from_dict(d: dict) -> "Normalizer":
        return Normalizer(jnp.asarray(d["mean"]), jnp.asarray(d["std"]))


def mirror_permutation(dim: int) -> tuple[np.ndarray, np.ndarray]:
    """(perm, sign) of the mirror image for `dim` channels: `MIRROR_PERM`, `MIRROR_SIGN`, and with
    the position channels (`ROOT_MODEL_DIM`) their x flipped too."""
    if dim == FEATURE_DIM:
        return MIRROR_PERM, MIRROR_SIGN
    if dim == ROOT_MODEL_DIM:
        return np.concatenate([MIRROR_PERM, np.arange(FEATURE_DIM, dim)]), np.concatenate([MIRROR_SIGN, [-1.0, 1.0]])
    raise ValueError(f"features have {FEATURE_DIM} or {ROOT_MODEL_DIM} channels, not {dim}")


def mirror_features(features: jax.Array) -> jax.Array:
    """(..., FEATURE_DIM or ROOT_MODEL_DIM) features of the motion's left-right mirror image
    (`motion.mirror`). An involution."""
    perm, sign = mirror_permutation(features.shape[-1])
    return features[..., perm] * sign.astype(np.float32)


def with_root_position(x: jax.Array, normalizer: Normalizer) -> jax.Array:
    """(T, ROOT_MODEL_DIM) a window of normalised features (T, FEATURE_DIM) with the pelvis's planar
    position appended (`ROOT_POSITION`): the running sum of its velocity, frame 0 at the origin."""
    velocity = normalizer.denormalize(x)[:, SLICES["root_velocity"]]
    return jnp.concatenate([x, jnp.cumsum(velocity, axis=0) / ROOT_POSITION_SCALE], axis=-1)


def root_reference(position: jax.Array, known_frames: jax.Array) -> jax.Array:
    """(T, 2) the path the root model's offsets are from: the cubic Hermite spline through the
    `position` (T, 2) of the `known_frames` (T,), as the spline infill interpolates (its tangents
    the slopes between the neighbouring known frames); on known frames, the position itself."""
    return hermite_displacement(position, known_frames, known_frames)


def root_offset_target(x: jax.Array, known_frames: jax.Array) -> jax.Array:
    """What a root model should predict for a window `with_root_position` (T, ROOT_MODEL_DIM):
    the position channels replaced by the offset of the position from `root_reference`."""
    position = x[:, ROOT_POSITION] * ROOT_POSITION_SCALE
    return x.at[:, ROOT_POSITION].set((position - root_reference(position, known_frames)) / ROOT_OFFSET_SCALE)


def root_path(pred: jax.Array, x: jax.Array, known_frames: jax.Array) -> jax.Array:
    """A root model's prediction (T, ROOT_MODEL_DIM) for the window `x` (`with_root_position`, its
    positions read on `known_frames`) with the offsets turned back into positions, as in `x`."""
    reference = root_reference(x[:, ROOT_POSITION] * ROOT_POSITION_SCALE, known_frames)
    return pred.at[:, ROOT_POSITION].set((reference + pred[:, ROOT_POSITION] * ROOT_OFFSET_SCALE) / ROOT_POSITION_SCALE)


def velocity_from_position(x: jax.Array, normalizer: Normalizer) -> jax.Array:
    """(T, FEATURE_DIM) the inverse of `with_root_position`: the velocity channels rewritten as the
    frame-to-frame steps of the position channels (frame 0's kept), which are dropped."""
    step = jnp.diff(x[:, ROOT_POSITION] * ROOT_POSITION_SCALE, axis=0)
    sl = SLICES["root_velocity"]
    return x[:, :FEATURE_DIM].at[1:, sl].set((step - normalizer.mean[sl]) / normalizer.std[sl])


_encode_batch = jax.jit(jax.vmap(lambda root, q: encode(Motion(root, q, FEATURE_FPS))))


def dataset_windows(dataset, *, window: int = WINDOW, stride: int = WINDOW, validation: bool = False, batch: int = 256):
    """Yield (n, window, FEATURE_DIM) encoded windows of a `MotionDataset` (training or validation
    clips), cut every `stride` frames from clips at least `window` long; for `Normalizer.fit` and
    for building a training set. The dataset must be at `FEATURE_FPS`."""
    if abs(dataset.fps - FEATURE_FPS) > 1e-6:
        raise ValueError(f"features are at {FEATURE_FPS:g} fps, the dataset is at {dataset.fps:g}")
    starts = []
    for c in range(dataset.num_clips):
        if bool(dataset.validation[c]) != validation:
            continue
        a, b = int(dataset.offsets[c]), int(dataset.offsets[c + 1])
        starts.extend(range(a, b - window + 1, stride))
    idx = np.asarray(starts, np.int64)[:, None] + np.arange(window)
    for i in range(0, len(idx), batch):
        rows = idx[i : i + batch]
        # pad the last batch to a fixed size so the encoder compiles once
        pad = batch - len(rows)
        rows = np.concatenate([rows, np.repeat(rows[:1], pad, 0)]) if pad else rows
        out = _encode_batch(jnp.asarray(dataset.root[rows]), jnp.asarray(dataset.rotations[rows]))
        yield np.asarray(out[: batch - pad])

"""Training the two infill models: random keyframe masks, the masked losses, one pure step.

Per sample (paper 4.3.3, the prototype's `keyframe_dataset`): 1 to `max_keyframes` keyframes,
each with a transition window of `min_margin`..`max_margin` frames on either side that is masked
(unknown); everything else, the keyframes themselves and `edge_context` frames at each end of the
window, is known context. With probability `important_prob` a window also keeps one random frame
of its own known, as the engine keeps a source's important frames (large hand and foot extrema)
inside transition windows. With probability `gap_prob` a window is instead an in-betweening
problem: one run of 1..`max_gap` unknown frames between known past and future frames (LaFAN1's
task, which the keyframe masks rarely draw: their gaps are 6..20 frames either side of a known
keyframe). Half the windows are mirrored left-right (`mirror_prob`).

The two models (paper 4.3.6):

- the body denoiser G (`denoising_loss`): the x_0 MSE of paper eq. 2. With probability
  `root_known_prob` the root-trajectory channels (`features.ROOT_FEATURES`) are known on every
  frame, as G gets them from the root model at inference;
- the root model R (`root_loss`): one regression pass, x_t = 0 and t = 0, predicting the root
  channels of every frame from the same masked window; the loss is over the root channels only.

Known entries are weighted by `known_weight` and unknown ones by 1, normalised by the total
weight: known entries are replaced by their clean values at inference, so a small weight spends
the capacity on the infilled ones.

Both models also pay for errors in the prediction's first and second differences along time
(`velocity_weight`, `acceleration_weight`; the velocity loss of Tevet et al. 2023, MDM, taken on
the features; not on the foot contacts, which are labels that switch between 0 and 1). A
difference is weighted as an unknown entry when any frame it spans is unknown. Frame-to-frame
jitter of variance s^2 costs s^2 in the x_0 loss but 2 s^2 in the velocity term and 6 s^2 in the
acceleration term, while a slowly varying error costs little more than before. Every term is
least at the same prediction, the conditional mean of x_0, so a model that could reach it would
lose nothing; one that cannot trades x_0 accuracy for smoothness (the model card measures how
much). The metrics report the x_0 loss and the derivative terms apart (`*_loss`, `*_smooth`), so
the x_0 losses stay comparable with runs without them. Both weights are 0 by default.

A body model that reads the seed (`ModelConfig.seed_input`) is trained on both kinds of seed it
meets (`seed_motion`): with probability `displaced_prob` the truth displaced by a smooth field that
is zero on the known frames (an edit's seed: the source displaced toward its keyframes, real
motion whose path is slightly wrong), otherwise the interpolation across the free frames (an
in-betweening seed: the root's straight line and the joints' SLERP, nothing real in the gap). The
target is the truth either way, so the model learns to keep a seed's real detail and to correct
its path, and to write the motion anew where the seed has none.

The geometric terms (`geometric_loss`, weights `position_weight` and `foot_weight`, 0 by
default) decode the prediction and measure it in metres through forward kinematics: the joint
positions (TST's position loss), and the ankles' and toes' velocities on the truth's planted
frames (MDM's foot-contact loss). The body model's are taken under the true root path, the root
model's on its pelvis path alone; the metrics report them as `*_geometry`.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax

from .. import rotations as rot
from ..kinematics.fk import forward_kinematics_matrices
from ..motion import Motion, mirror
from ..skeleton import FOOT_JOINTS, SMPL22
from .config import TrainConfig as TrainConfig
from .features import FEATURE_DIM, FEATURE_FPS, ROOT_FEATURES, ROOT_MODEL_DIM, SLICES, Normalizer, encode, root_offset_target, with_root_position
from .model import Denoiser, ModelConfig, cosine_schedule, impute, init_params, q_sample, root_prediction
from .spline import hermite_displacement


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class TrainState:
    step: jax.Array
    """Int[Array, ""] optimiser steps taken."""
    params: dict
    """{"body": ..., "root": ...}."""
    ema_params: dict
    opt_state: dict

    def replace(self, **changes) -> "TrainState":
        return dataclasses.replace(self, **changes)


MODELS = ("body", "root")

SMOOTH_FEATURES = np.ones(FEATURE_DIM, bool)
"""The channels the smoothness terms see: all but the foot contacts."""
SMOOTH_FEATURES[SLICES["contacts"]] = False


def make_optimizer(config: TrainConfig) -> optax.GradientTransformation:
    schedule = optax.warmup_cosine_decay_schedule(
        init_value=0.0,
        peak_value=config.learning_rate,
        warmup_steps=config.warmup_steps,
        decay_steps=max(config.total_steps, config.warmup_steps + 1),
        end_value=config.learning_rate * config.end_learning_rate_fraction,
    )
    return optax.chain(optax.clip_by_global_norm(config.clip_norm), optax.adamw(schedule, weight_decay=config.weight_decay))


def init_state(config: TrainConfig, body: ModelConfig, root: ModelConfig, key: jax.Array) -> TrainState:
    kb, kr = jax.random.split(key)
    params = {"body": init_params(body, kb), "root": init_params(root, kr)}
    optimizer = make_optimizer(config)
    ema = jax.tree.map(jnp.copy, params)  # its own buffers, so a jitted step may donate the state
    return TrainState(jnp.zeros((), jnp.int32), params, ema, {m: optimizer.init(params[m]) for m in MODELS})


def random_known_frames(key: jax.Array, config: TrainConfig, num_frames: int) -> jax.Array:
    """Bool[Array, "num_frames"] True on the known frames of one training window: keyframes with
    their transition windows, or with probability `gap_prob` one in-betweening gap."""
    keyframes = _keyframe_known_frames(key, config, num_frames)
    if not config.gap_prob:
        return keyframes
    k_kind, k_gap = jax.random.split(jax.random.fold_in(key, 1))
    return jnp.where(jax.random.bernoulli(k_kind, config.gap_prob), _gap_known_frames(k_gap, config, num_frames), keyframes)


def _gap_known_frames(key: jax.Array, config: TrainConfig, num_frames: int) -> jax.Array:
    """One run of 1..`max_gap` unknown frames, at least `edge_context` known frames on each side."""
    k_len, k_pos = jax.random.split(key)
    room = num_frames - 2 * config.edge_context
    gap = jnp.minimum(jax.random.randint(k_len, (), 1, config.max_gap + 1), room)
    start = jax.random.randint(k_pos, (), config.edge_context, config.edge_context + room - gap + 1)
    t = jnp.arange(num_frames)
    return (t < start) | (t >= start + gap)


def _keyframe_known_frames(key: jax.Array, config: TrainConfig, num_frames: int) -> jax.Array:
    k_num, k_pos, k_margin, k_imp, k_imp_pos = jax.random.split(key, 5)
    K = config.max_keyframes
    num = jax.random.randint(k_num, (), 1, K + 1)
    lo, hi = config.edge_context, max(num_frames - config.edge_context, config.edge_context + 1)
    pos = jax.random.randint(k_pos, (K,), lo, hi)
    margin = jax.random.randint(k_margin, (K,), config.min_margin, config.max_margin + 1)
    t = jnp.arange(num_frames)
    active = jnp.arange(K) < num
    in_window = active[:, None] & (jnp.abs(t[None, :] - pos[:, None]) <= margin[:, None])
    is_key = active[:, None] & (t[None, :] == pos[:, None])
    important = pos + jnp.round(jax.random.uniform(k_imp_pos, (K,), minval=-1, maxval=1) * margin).astype(pos.dtype)
    keep_important = active & jax.random.bernoulli(k_imp, config.important_prob, (K,))
    is_important = keep_important[:, None] & (t[None, :] == important[:, None])
    edge = (t < config.edge_context) | (t >= num_frames - config.edge_context)
    return ~in_window.any(0) | is_key.any(0) | is_important.any(0) | edge


def random_mask(key: jax.Array, config: TrainConfig, num_frames: int, feature_dim: int) -> jax.Array:
    """Bool[Array, "num_frames feature_dim"] True where known, for one body-model window: the
    known frames, and with probability `root_known_prob` the root channels everywhere."""
    k_frames, k_root = jax.random.split(key)
    known_frame = random_known_frames(k_frames, config, num_frames)
    root_known = jax.random.bernoulli(k_root, config.root_known_prob)
    channels = jnp.asarray(ROOT_FEATURES) if feature_dim == ROOT_FEATURES.shape[0] else jnp.zeros(feature_dim, bool)
    return known_frame[:, None] | (root_known & channels)[None, :]


def _weighted_mse(pred, x0, mask, weight_known, channels=None):
    w = jnp.where(mask, weight_known, 1.0)
    if channels is not None:
        w = w * channels
    return jnp.sum(w * (pred - x0) ** 2) / jnp.sum(w)


def _derivative_mse(pred, x0, mask, weight_known, order, channels=None):
    """`_weighted_mse` of the `order`-th differences along time (axis 0); a difference counts as
    known only when every frame it spans is known."""
    d_pred, d_x0, known = pred, x0, mask
    for _ in range(order):
        d_pred, d_x0 = jnp.diff(d_pred, axis=0), jnp.diff(d_x0, axis=0)
        known = known[1:] & known[:-1]
    return _weighted_mse(d_pred, d_x0, known, weight_known, channels)


def smoothness_loss(pred, x0, mask, config: TrainConfig, channels=None):
    """The velocity and acceleration terms of one window (zero when both weights are)."""
    mask = jnp.broadcast_to(mask, pred.shape)
    total = jnp.zeros((), pred.dtype)
    for order, weight in ((1, config.velocity_weight), (2, config.acceleration_weight)):
        if weight:
            total = total + weight * _derivative_mse(pred, x0, mask, config.known_weight, order, channels)
    return total


POSITION_UNIT = 0.1
"""Metres per unit of the geometric losses: errors in decimetres put a 5 cm error at 0.25, on the
scale of the x_0 loss, so weights near 1 balance the two."""


def _root_path(f: dict) -> jax.Array:
    """(T, 3) pelvis positions of decoded feature groups, frame 0 over the origin facing +Z."""
    xz = jnp.cumsum(f["root_velocity"], axis=0)
    return jnp.stack([xz[:, 0], f["root_height"][:, 0], xz[:, 1]], axis=-1)


def window_positions(x: jax.Array, normalizer: Normalizer, *, root_only: bool = False) -> jax.Array:
    """(T, 22, 3) joint positions of a window of normalised features, its first frame's pelvis
    over the origin facing +Z, in `POSITION_UNIT`s: `features.decode` then forward kinematics, on
    rotation matrices (no quaternions), which is cheaper to differentiate. `root_only`: the
    pelvis alone, (T, 1, 3)."""
    features = normalizer.denormalize(x)
    f = {name: features[:, sl] for name, sl in SLICES.items()}
    root = _root_path(f)
    if root_only:
        return root[:, None] / POSITION_UNIT
    yaw = jnp.arctan2(f["heading"][:, 0], f["heading"][:, 1])
    c, s, zero, one = jnp.cos(yaw), jnp.sin(yaw), jnp.zeros_like(yaw), jnp.ones_like(yaw)
    heading = jnp.stack([jnp.stack([c, zero, s], -1), jnp.stack([zero, one, zero], -1), jnp.stack([-s, zero, c], -1)], -2)
    T = x.shape[0]
    R = jnp.concatenate([(heading @ rot.sixd_to_matrix(f["pelvis"]))[:, None],
                         rot.sixd_to_matrix(f["joints"].reshape(T, -1, 6))], axis=1)
    return forward_kinematics_matrices(SMPL22, R, root)[1] / POSITION_UNIT


def geometric_loss(pred: jax.Array, x0: jax.Array, normalizer: Normalizer, config: TrainConfig, *,
                   root_only: bool = False) -> jax.Array:
    """The geometric terms of one window (zero when both weights are): `position_weight` times the
    mean squared joint position error through forward kinematics (Qin et al. 2022, TST), and
    `foot_weight` times the mean squared error of the ankles' and toes' velocities on the frame
    pairs where the truth's contact labels say they are planted (the foot-contact loss of Tevet
    et al. 2023, MDM, against the truth's own small slip, so that it too is least at the truth,
    like every other term). `pred` holds the known entries clean, as the samplers impute them, so
    an error in the root's velocity costs on every later frame, known ones included: the drift a
    transition must not have. `root_only` (the root model's): the pelvis's path alone."""
    if not (config.position_weight or config.foot_weight):
        return jnp.zeros((), pred.dtype)
    P = window_positions(pred, normalizer, root_only=root_only)
    truth = jax.lax.stop_gradient(window_positions(x0, normalizer, root_only=root_only))
    total = jnp.zeros((), pred.dtype)
    if config.position_weight:
        total = total + config.position_weight * jnp.mean(jnp.sum((P - truth) ** 2, axis=-1))
    if config.foot_weight and not root_only:
        planted = normalizer.denormalize(x0)[:, SLICES["contacts"]] > 0.5
        planted = planted[1:] & planted[:-1]
        feet = jnp.array(FOOT_JOINTS)
        step = lambda p: p[1:, feet] - p[:-1, feet]  # noqa: E731
        slip = jnp.sum((step(P) - step(truth)) ** 2, axis=-1)
        total = total + config.foot_weight * jnp.sum(planted * slip) / jnp.maximum(jnp.sum(planted), 1)
    return total


DISPLACEMENT_ANCHORS = 3
"""Bumps in a displaced seed's field, each peaking at a free frame of the window (`displaced`)."""
DISPLACEMENT_ROOT = (0.10, 0.05, 0.10)
"""Standard deviation (metres, x y z) of the pelvis's offset at each bump's peak."""
DISPLACEMENT_ANGLE = 0.3
"""Standard deviation (radians, per axis-angle component) of a displaced joint's offset..."""
DISPLACED_JOINT_PROB = 0.3
"""...and the chance that a joint is displaced by a bump (the pelvis's rotation included)."""


def interpolated(motion: Motion, known_frames: jax.Array) -> Motion:
    """`motion` on its `known_frames` (T,) and across every run of other frames the interpolation
    between the known frames either side, the root's straight line and each joint's SLERP (the
    frames before the first known frame and after the last hold it): an in-betweening seed, as
    `inbetween.interpolate` builds the engine's."""
    T = known_frames.shape[0]
    t = jnp.arange(T)
    prev = jax.lax.cummax(jnp.where(known_frames, t, -1), axis=0)
    next_ = jax.lax.cummin(jnp.where(known_frames, t, T), axis=0, reverse=True)
    a = jnp.where(prev >= 0, prev, next_).clip(0, T - 1)
    b = jnp.where(next_ < T, next_, prev).clip(0, T - 1)
    w = jnp.where(b > a, (t - a) / jnp.maximum(b - a, 1), 0.0).astype(motion.root.dtype)
    root = motion.root[a] * (1 - w[:, None]) + motion.root[b] * w[:, None]
    q = rot.quat_slerp(motion.rotations[a], motion.rotations[b], w[:, None])
    return Motion(root, q, motion.fps)


def displaced(motion: Motion, known_frames: jax.Array, key: jax.Array) -> Motion:
    """`motion` displaced by a smooth random field that is zero, with zero slope, on its
    `known_frames` (T,): the sum of `DISPLACEMENT_ANCHORS` bumps, each the cubic Hermite spline of
    `spline` from zero at the known frames to an offset at one free frame (the pelvis moved and
    some joints turned, `DISPLACEMENT_*`), as an edit's displacement is carried from its keyframe,
    so the motion keeps its own detail and its path is off."""
    k_pos, k_root, k_rot, k_joints = jax.random.split(key, 4)
    T, J = motion.rotations.shape[:2]
    K = DISPLACEMENT_ANCHORS
    t = jnp.arange(T)
    prev = jax.lax.cummax(jnp.where(known_frames, t, -T), axis=0)
    next_ = jax.lax.cummin(jnp.where(known_frames, t, 2 * T), axis=0, reverse=True)
    room = jnp.minimum(t - prev, next_ - t)  # frames to the nearest known frame: 0 on one
    # anchors at least 3 frames from a known frame where a run has such frames (an edit's field
    # takes its margin to rise), the nearest frames only by a small chance left for short runs
    weight = jnp.where(room >= 3, room, 1e-3 * room).astype(jnp.float32)
    pos = jax.random.choice(k_pos, T, (K,), p=weight / jnp.maximum(weight.sum(), 1e-6))
    d_root = jax.random.normal(k_root, (K, 3)) * jnp.asarray(DISPLACEMENT_ROOT)
    d_rot = jax.random.normal(k_rot, (K, J, 3)) * DISPLACEMENT_ANGLE * jax.random.bernoulli(k_joints, DISPLACED_JOINT_PROB, (K, J, 1))
    values = jnp.concatenate([d_root, d_rot.reshape(K, -1)], axis=-1)

    def bump(p, v):
        at = (t == p) & ~known_frames[p]
        return hermite_displacement(jnp.where(at[:, None], v, 0.0), known_frames | at, jnp.zeros(T, bool))

    d = jax.vmap(bump)(pos, values).sum(0)
    offsets = rot.axis_angle_to_quat(d[:, 3:].reshape(T, J, 3))
    return Motion(motion.root + d[:, :3], rot.quat_multiply(offsets, motion.rotations), motion.fps)


def seed_motion(motion: Motion, known_frames: jax.Array, key: jax.Array, config: TrainConfig) -> Motion:
    """The seed of one training window (the module docstring): `displaced` with probability
    `displaced_prob`, else `interpolated`."""
    k_kind, k_field = jax.random.split(key)
    moved, line = displaced(motion, known_frames, k_field), interpolated(motion, known_frames)
    pick = jax.random.bernoulli(k_kind, config.displaced_prob)
    return jax.tree.map(lambda a, b: jnp.where(pick, a, b), moved, line)


def widen_seed(params: dict, feature_dim: int = FEATURE_DIM) -> dict:
    """A body model's parameters without the seed input made into one with it
    (`ModelConfig.seed_input`): the seed's input weights are zero, so it starts as the model it
    was (as `widen_root` does for the root's positions)."""
    kernel = params["input_projection"]["kernel"]  # rows: [x_t, cond, mask]
    return {**params, "input_projection": {**params["input_projection"],
                                           "kernel": jnp.concatenate([kernel, jnp.zeros((feature_dim, kernel.shape[1]), kernel.dtype)])}}


def denoising_loss(params, model: Denoiser, x0: jax.Array, key: jax.Array, alphas_cumprod: jax.Array, config: TrainConfig,
                   train: bool = True, normalizer: Normalizer | None = None, motion: Motion | None = None):
    """The body model's losses for one window x0 (T, D) of normalised features: (masked x_0 MSE,
    smoothness terms, geometric terms; the last needs the `normalizer`). A model that reads the
    seed needs the window as a `motion` too (its seed is made from it, `seed_motion`) and the
    `normalizer`."""
    k_mask, k_t, k_noise, k_drop = jax.random.split(key, 4)
    T, D = x0.shape
    mask = random_mask(k_mask, config, T, D)
    t = jax.random.randint(k_t, (), 0, alphas_cumprod.shape[0])
    x_t = q_sample(x0, t, jax.random.normal(k_noise, x0.shape), alphas_cumprod)
    x_in, cond = impute(x_t, x0, mask)
    seed = None
    if model.config.seed_input:  # (mask.all: the known frames, whether or not the root channels are known everywhere)
        seed = normalizer.normalize(encode(seed_motion(motion, mask.all(-1), jax.random.fold_in(key, 7), config)))
    pred = model.apply({"params": params}, x_in, t, cond, mask, seed, train=train, rngs={"dropout": k_drop})
    # under the true root path: the body's own error (the root model's term covers the path)
    body_only = mask | jnp.asarray(ROOT_FEATURES)[None, :]
    geometry = jnp.zeros((), x0.dtype) if normalizer is None else geometric_loss(jnp.where(body_only, x0, pred), x0, normalizer, config)
    return (_weighted_mse(pred, x0, mask, config.known_weight),
            smoothness_loss(pred, x0, mask, config, jnp.asarray(SMOOTH_FEATURES, x0.dtype)), geometry)


def root_channels(config: ModelConfig) -> np.ndarray:
    """Bool mask of the channels a root model of `config` predicts: `ROOT_FEATURES`, and the
    position channels when it has them (`features.ROOT_MODEL_DIM`)."""
    if config.feature_dim not in (FEATURE_DIM, ROOT_MODEL_DIM):
        raise ValueError(f"a root model has {FEATURE_DIM} or {ROOT_MODEL_DIM} channels, not {config.feature_dim}")
    return np.concatenate([ROOT_FEATURES, np.ones(config.feature_dim - FEATURE_DIM, bool)])


def widen_root(params: dict) -> dict:
    """A root model's parameters without the position channels (`FEATURE_DIM`) made into one with
    them (`ROOT_MODEL_DIM`): the new inputs' weights are zero, so the old channels come out as
    they did (Net2Net's function-preserving widening, Chen et al. 2016), and the new outputs, the
    offsets from `features.root_reference`, start at zero; a fine-tune starts from the model as it
    was, its path the spline through the known positions."""
    extra = ROOT_MODEL_DIM - FEATURE_DIM
    kernel = params["input_projection"]["kernel"].reshape(3, FEATURE_DIM, -1)  # rows: [x_t, cond, mask]
    kernel = jnp.pad(kernel, ((0, 0), (0, extra), (0, 0))).reshape(3 * ROOT_MODEL_DIM, -1)
    out = params["output_projection"]
    return {**params,
            "input_projection": {**params["input_projection"], "kernel": kernel},
            "output_projection": {"kernel": jnp.pad(out["kernel"], ((0, 0), (0, extra))), "bias": jnp.pad(out["bias"], (0, extra))}}


def root_loss(params, model: Denoiser, x0: jax.Array, key: jax.Array, config: TrainConfig, train: bool = True,
              normalizer: Normalizer | None = None):
    """The root model's losses on the root channels of one window x0 (T, FEATURE_DIM): (regression
    MSE, smoothness terms, geometric terms of its pelvis path). A model with the position channels
    (`features.ROOT_MODEL_DIM`) reads the positions on the known frames and pays for its offsets
    from `features.root_reference` like any root channel; it and the geometric terms need the
    `normalizer`. (The geometric terms see the velocity channels' path.)"""
    k_mask, k_drop = jax.random.split(key)
    known_frames = random_known_frames(k_mask, config, x0.shape[0])
    x_in = x0
    if model.config.feature_dim == ROOT_MODEL_DIM:  # it reads positions and predicts offsets
        x_in = with_root_position(x0, normalizer)
        x0 = root_offset_target(x_in, known_frames)
    pred = root_prediction(params, model, x_in, known_frames, train=train, rngs={"dropout": k_drop})
    mask = root_channels(model.config)
    channels = jnp.asarray(mask, x0.dtype)
    free_root = ~known_frames[:, None] & jnp.asarray(mask)[None, :]
    geometry = (jnp.zeros((), x0.dtype) if normalizer is None
                else geometric_loss(jnp.where(free_root, pred, x0)[:, :FEATURE_DIM], x0[:, :FEATURE_DIM], normalizer, config, root_only=True))
    return (_weighted_mse(pred, x0, known_frames[:, None], config.known_weight, channels),
            smoothness_loss(pred, x0, known_frames[:, None], config, channels), geometry)


def window_motion(root: jax.Array, rotations: jax.Array, flip: jax.Array) -> Motion:
    """One raw window (T, 3), (T, 22, 4) at `FEATURE_FPS` as a motion, mirrored when `flip` (a
    traced bool)."""
    m = Motion(root, rotations, FEATURE_FPS)
    return jax.tree.map(lambda a, b: jnp.where(flip, b, a), m, mirror(m))


def raw_features(root: jax.Array, rotations: jax.Array, flip: jax.Array) -> jax.Array:
    """Features of one raw window (`window_motion`)."""
    return encode(window_motion(root, rotations, flip))


def window_features(root: jax.Array, rotations: jax.Array, flip: jax.Array, normalizer: Normalizer) -> jax.Array:
    """`raw_features`, normalised."""
    return normalizer.normalize(raw_features(root, rotations, flip))


def make_train_step(config: TrainConfig, body: ModelConfig, root: ModelConfig, normalizer: Normalizer) -> Callable:
    """`train_step(state, root, rotations, key) -> (state, metrics)`: pure and jittable; root and
    rotations are a batch of raw windows (batch, T, 3), (batch, T, 22, 4) at `FEATURE_FPS`, encoded
    (and half of them mirrored) inside the step."""
    models = {"body": Denoiser(body), "root": Denoiser(root)}
    optimizer = make_optimizer(config)
    alphas_cumprod = cosine_schedule(body.num_steps)

    def losses(params, windows, key, train=True, which=MODELS):
        """{"body_loss", "root_loss"}: x_0 losses; {"body_smooth", "root_smooth"}: the derivative
        terms; {"body_geometry", "root_geometry"}: the geometric terms; of the models in `which`,
        on a batch of `windows` (`encode_batch`)."""
        x0, motions = windows
        keys = jax.random.split(key, (x0.shape[0], 2))
        one = {"body": lambda x, m, k: denoising_loss(params["body"], models["body"], x, k, alphas_cumprod, config, train, normalizer, m),
               "root": lambda x, m, k: root_loss(params["root"], models["root"], x, k, config, train, normalizer)}
        out = {}
        for i, m in enumerate(MODELS):
            if m in which:
                parts = jax.vmap(one[m])(x0, motions, keys[:, i])
                out |= {f"{m}_{name}": jnp.mean(part) for name, part in zip(("loss", "smooth", "geometry"), parts)}
        return out

    def total(params, windows, key):
        l = losses(params, windows, key, which=config.train_models)
        return sum(l.values()), l

    def encode_batch(root_w, rot_w, flip):
        """(normalised features, motions) of a batch of raw windows, mirrored where `flip`."""
        motions = jax.vmap(window_motion)(root_w, rot_w, flip)
        return jax.vmap(lambda m: normalizer.normalize(encode(m)))(motions), motions

    def train_step(state: TrainState, root_w: jax.Array, rot_w: jax.Array, key: jax.Array):
        k_flip, k_loss = jax.random.split(key)
        windows = encode_batch(root_w, rot_w, jax.random.bernoulli(k_flip, config.mirror_prob, (root_w.shape[0],)))
        grads, l = jax.grad(total, has_aux=True)(state.params, windows, k_loss)
        params, ema, opt_state, metrics = dict(state.params), dict(state.ema_params), dict(state.opt_state), dict(l)
        for m in config.train_models:
            updates, opt_state[m] = optimizer.update(grads[m], state.opt_state[m], state.params[m])
            params[m] = optax.apply_updates(state.params[m], updates)
            ema[m] = optax.incremental_update(params[m], state.ema_params[m], 1.0 - config.ema_decay)
            metrics[f"{m}_grad_norm"] = optax.tree.norm(grads[m])
        return TrainState(state.step + 1, params, ema, opt_state), metrics

    def eval_losses(params, root_w, rot_w, key):
        """The losses of `params` on a batch of raw windows, unmirrored, with the masks, steps and
        noise drawn from `key` (fix it to compare checkpoints)."""
        return losses(params, encode_batch(root_w, rot_w, jnp.zeros(root_w.shape[0], bool)), key, train=False)

    train_step.eval_losses = eval_losses
    return train_step

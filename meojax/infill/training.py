"""Training the infill denoiser: random keyframe masks, the masked x_0 loss, one pure step.

Per sample (paper 4.3.3, the prototype's `keyframe_dataset`): 1 to `max_keyframes` keyframes,
each with a transition window of `min_margin`..`max_margin` frames on either side that is masked
(unknown); everything else, the keyframes themselves and `edge_context` frames at each end of the
window, is known context. With probability `root_known_prob` the root-trajectory channels
(`features.ROOT_FEATURES`) are known everywhere, as the body model gets them from the root model
at inference (paper 4.3.6).

The loss is the x_0 MSE of paper eq. 2 over every frame and feature, with known entries weighted
by `known_weight` and unknown ones by 1, normalised by the total weight. `known_weight = 1`
(the default) is the prototype's plain MSE over all frames; the known entries are replaced by
their clean values at inference, so a smaller weight spends the capacity on the infilled ones.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import jax
import jax.numpy as jnp
import optax

from .features import ROOT_FEATURES
from .model import Denoiser, ModelConfig, cosine_schedule, impute, init_params, q_sample


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Optimisation and masking settings (the model's shape is `ModelConfig`)."""

    batch_size: int = 64
    learning_rate: float = 2e-4
    """Peak learning rate, after warm-up."""
    warmup_steps: int = 1_000
    total_steps: int = 100_000
    """Length of the cosine decay (warm-up included)."""
    end_learning_rate_fraction: float = 0.05
    """Learning rate at `total_steps`, as a fraction of the peak."""
    weight_decay: float = 0.01
    clip_norm: float = 1.0
    """Global gradient-norm clip."""
    ema_decay: float = 0.999
    """EMA of the parameters (the ones to sample with)."""
    max_keyframes: int = 3
    min_margin: int = 6
    """Frames masked on each side of a keyframe, at least..."""
    max_margin: int = 20
    """...and at most (inclusive)."""
    edge_context: int = 4
    """Frames kept known at each end of the window."""
    root_known_prob: float = 0.5
    known_weight: float = 1.0
    """Loss weight of known entries relative to unknown ones (see the module docstring)."""


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class TrainState:
    step: jax.Array
    """Int[Array, ""] optimiser steps taken."""
    params: dict
    ema_params: dict
    opt_state: optax.OptState

    def replace(self, **changes) -> "TrainState":
        return dataclasses.replace(self, **changes)


def make_optimizer(config: TrainConfig) -> optax.GradientTransformation:
    schedule = optax.warmup_cosine_decay_schedule(
        init_value=0.0,
        peak_value=config.learning_rate,
        warmup_steps=config.warmup_steps,
        decay_steps=max(config.total_steps, config.warmup_steps + 1),
        end_value=config.learning_rate * config.end_learning_rate_fraction,
    )
    return optax.chain(optax.clip_by_global_norm(config.clip_norm), optax.adamw(schedule, weight_decay=config.weight_decay))


def init_state(config: TrainConfig, model_config: ModelConfig, key: jax.Array) -> TrainState:
    params = init_params(model_config, key)
    return TrainState(jnp.zeros((), jnp.int32), params, params, make_optimizer(config).init(params))


def random_mask(key: jax.Array, config: TrainConfig, num_frames: int, feature_dim: int) -> jax.Array:
    """Bool[Array, "num_frames feature_dim"] True where known, for one training window."""
    k_num, k_pos, k_margin, k_root = jax.random.split(key, 4)
    K = config.max_keyframes
    num = jax.random.randint(k_num, (), 1, K + 1)
    lo, hi = config.edge_context, max(num_frames - config.edge_context, config.edge_context + 1)
    pos = jax.random.randint(k_pos, (K,), lo, hi)
    margin = jax.random.randint(k_margin, (K,), config.min_margin, config.max_margin + 1)
    t = jnp.arange(num_frames)
    active = jnp.arange(K) < num
    in_window = active[:, None] & (jnp.abs(t[None, :] - pos[:, None]) <= margin[:, None])
    is_key = active[:, None] & (t[None, :] == pos[:, None])
    edge = (t < config.edge_context) | (t >= num_frames - config.edge_context)
    known_frame = ~in_window.any(0) | is_key.any(0) | edge
    root_known = jax.random.bernoulli(k_root, config.root_known_prob)
    channels = jnp.asarray(ROOT_FEATURES[:feature_dim]) if feature_dim == ROOT_FEATURES.shape[0] else jnp.zeros(feature_dim, bool)
    return known_frame[:, None] | (root_known & channels)[None, :]


def denoising_loss(params, model: Denoiser, x0: jax.Array, key: jax.Array, alphas_cumprod: jax.Array, config: TrainConfig):
    """The masked x_0 loss for one window x0 (T, D) of normalised features."""
    k_mask, k_t, k_noise, k_drop = jax.random.split(key, 4)
    T, D = x0.shape
    mask = random_mask(k_mask, config, T, D)
    t = jax.random.randint(k_t, (), 0, alphas_cumprod.shape[0])
    x_t = q_sample(x0, t, jax.random.normal(k_noise, x0.shape), alphas_cumprod)
    x_in, cond = impute(x_t, x0, mask)
    pred = model.apply({"params": params}, x_in, t, cond, mask, train=True, rngs={"dropout": k_drop})
    w = jnp.where(mask, config.known_weight, 1.0)
    return jnp.sum(w * (pred - x0) ** 2) / jnp.sum(w)


def make_train_step(config: TrainConfig, model_config: ModelConfig) -> Callable:
    """`train_step(state, batch, key) -> (state, metrics)`: pure and jittable; batch is
    (batch, T, D) normalised clean windows."""
    model = Denoiser(model_config)
    optimizer = make_optimizer(config)
    alphas_cumprod = cosine_schedule(model_config.num_steps)

    def batch_loss(params, batch, key):
        keys = jax.random.split(key, batch.shape[0])
        losses = jax.vmap(lambda x0, k: denoising_loss(params, model, x0, k, alphas_cumprod, config))(batch, keys)
        return jnp.mean(losses)

    def train_step(state: TrainState, batch: jax.Array, key: jax.Array):
        loss, grads = jax.value_and_grad(batch_loss)(state.params, batch, key)
        updates, opt_state = optimizer.update(grads, state.opt_state, state.params)
        params = optax.apply_updates(state.params, updates)
        ema = optax.incremental_update(params, state.ema_params, 1.0 - config.ema_decay)
        metrics = {"loss": loss, "grad_norm": optax.tree.norm(grads)}
        return TrainState(state.step + 1, params, ema, opt_state), metrics

    return train_step

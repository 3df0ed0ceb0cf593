"""Sampling one window: the root model's regression pass, then DDIM on the body (paper 4.3.4-4.3.6).

Everything here works on normalised features of one `WINDOW` (see `features`) with a mask of the
known entries, and is a pure function of its inputs and a PRNG key: jittable, `vmap`-able.

DDIM (Song et al. 2021) on the x_0-predicting denoiser: with `steps` timesteps spaced evenly from
the last to the first, each step predicts x_0 from x_t (the known entries imputed clean into the
input, paper eq. 3), then moves to the previous timestep

    eps = (x_t - sqrt(a_t) x0) / sqrt(1 - a_t)
    x_prev = sqrt(a_prev) x0 + sqrt(1 - a_prev - sigma^2) eps + sigma z,
    sigma = eta sqrt((1 - a_prev) / (1 - a_t) (1 - a_t / a_prev)).

`eta = 0` is deterministic DDIM; `eta = 1` with all 1000 steps is the paper's ancestral DDPM
sampler (the same posterior, for a fixed-small variance).

Spline-seeded blending (paper 4.3.5): after each step the unknown entries are pulled toward the
seed (the spline infill) noised to the new level, x_prev <- (1 - w) x_prev + w q(seed, t_prev),
with w = blend * t / (num_steps - 1) falling to zero; the prototype's weight (0.1 t / 999).

Both stages end by warping the model's prediction through the known frames (`warp_to_known`).
With `smooth` > 0 the warped window is then filtered along time by a Gaussian (`smooth_in_time`,
sigma `smooth` frames), the known frames included, and warped again (`_meet_context`): the
model's per-frame output jitters (its unfiltered samples are about twice as jerky as real motion,
and the mean of several samples is as jerky, so the jitter is the network's, not the noise's).
The filter takes it out; the known frames come back exact, and since the filtered window already
runs into them, with their own curvature, the seams stay smooth. (Filtering only the change from
the seed, as an earlier release did, kept the seed's kinks at the seams: the seed is an
interpolation.)

Mirror averaging (`mirror`): each model prediction, the root model's pass
and every DDIM step's x_0, is the mean of the prediction for the window and the mirror image of
the prediction for the window's mirror image (`mirror_normalised`). The models were trained on
windows and their mirror images alike, so the two are equally good guesses, and their errors
partly cancel: on the in-betweening benchmark it lowers the error at every gap, and the jerk and
foot sliding with it, for twice the model's work. The sampler is then exactly mirror-equivariant.

The settings of all of it are one `Sampler`; its defaults are the shipped infiller's.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from .features import (FEATURE_DIM, ROOT_FEATURES, ROOT_MODEL_DIM, SLICES, Normalizer, mirror_features, mirror_permutation, root_path,
                       velocity_from_position, with_root_position)
from .model import Denoiser, ModelConfig, cosine_schedule, impute, root_prediction
from .spline import hermite_displacement

DEFAULT_STEPS = 10
"""DDIM steps by default (chosen by measurement: see the model card)."""

DEFAULT_SMOOTH = 1.0
"""Sigma (frames at `FEATURE_FPS`) of the filter on each stage's window, by default (chosen on the
in-betweening benchmark: see the model card)."""


@dataclasses.dataclass(frozen=True)
class Sampler:
    """How a window is sampled (the module docstring); the defaults are the shipped infiller's."""

    steps: int = DEFAULT_STEPS
    """DDIM steps (1000 with eta = 1 is the paper's sampler)."""
    eta: float = 0.0
    """The noise of each DDIM step: 0 deterministic, 1 ancestral."""
    blend: float = 0.1
    """Weight of the spline seed at the first step (falls linearly to 0)."""
    two_stage: bool = True
    """Root model first, then the body (paper 4.3.6); False samples both with the body model."""
    smooth: float = DEFAULT_SMOOTH
    """Sigma (frames at `FEATURE_FPS`) of a Gaussian filter along time on each stage's window, the
    known frames holding their values, before the warp (`smooth_in_time`); 0: none, the models'
    own samples."""
    mirror: bool = True
    """Average each model prediction with the mirror image of its prediction for the mirrored
    window (`mirror_normalised`; it needs the features' normalizer); False: one prediction, half
    the model's work."""


def ddim_timesteps(num_steps: int, steps: int) -> jax.Array:
    """Int[Array, "steps"] the timesteps visited, from num_steps - 1 down to 0."""
    if not 1 <= steps <= num_steps:
        raise ValueError(f"steps must be in 1..{num_steps}, got {steps}")
    return jnp.round(jnp.linspace(num_steps - 1, 0, steps)).astype(jnp.int32)


def smooth_in_time(x: jax.Array, sigma: float) -> jax.Array:
    """(T, D) filtered along time by a Gaussian of `sigma` frames (truncated at 3 sigma; the first
    and last frames repeated past the ends). `sigma` 0 returns `x`."""
    if sigma <= 0:
        return x
    r = int(math.ceil(3 * sigma))
    w = jnp.exp(-0.5 * (jnp.arange(-r, r + 1) / sigma) ** 2)
    w = w / w.sum()
    T = x.shape[0]
    padded = jnp.concatenate([jnp.repeat(x[:1], r, 0), x, jnp.repeat(x[-1:], r, 0)])
    return sum(w[i] * padded[i : i + T] for i in range(2 * r + 1))


def mirror_normalised(x: jax.Array, normalizer: Normalizer) -> jax.Array:
    """(T, D) normalised features (D = FEATURE_DIM, or ROOT_MODEL_DIM with the position channels,
    whose scale has no mean) of the mirror image (`features.mirror_features`)."""
    d = FEATURE_DIM
    y = mirror_features(x.at[:, :d].set(normalizer.denormalize(x[:, :d])))
    return y.at[:, :d].set(normalizer.normalize(y[:, :d]))


def _predict(model_fn, features: tuple[jax.Array, ...], mask: jax.Array, mirror: Normalizer | None) -> jax.Array:
    """`model_fn(*features, mask)`; with `mirror` (the features' normalizer), its mean with the
    mirror image of its prediction for the mirrored window: the models were trained on windows
    and their mirror images alike, so the two predictions are equally good guesses whose errors
    partly cancel. `mask` is (T, 1) or (T, D)."""
    pred = model_fn(*features, mask)
    if mirror is None:
        return pred
    mirrored_mask = mask if mask.shape[-1] == 1 else mask[:, mirror_permutation(mask.shape[-1])[0]]
    mirrored = model_fn(*(mirror_normalised(f, mirror) for f in features), mirrored_mask)
    return 0.5 * (pred + mirror_normalised(mirrored, mirror))


def infill_root(params, config: ModelConfig, known: jax.Array, known_frames: jax.Array, *, sampler: Sampler,
                normalizer: Normalizer | None = None) -> jax.Array:
    """Stage 1: `known` (T, D) with its root channels filled in on the unknown frames by the root
    model's one regression pass; known frames, and every body channel, are kept. A root model with
    the position channels (`features.ROOT_MODEL_DIM`; it needs the `normalizer`) reads where the
    known frames are and predicts where the free ones go (its offsets from the spline through the
    known positions, `features.root_path`): the position is warped through the known frames
    like any channel, and the velocities on the free frames, and on each known frame just after
    them, are the path's steps, so it arrives where the known frames after a gap are, without
    drift. (A known frame's velocity is its step from the frame before; after a free frame the
    window holds the seed's step there, not the motion's.)"""
    with_position = config.feature_dim == ROOT_MODEL_DIM
    x = with_root_position(known, normalizer) if with_position else known
    root_fn = lambda cond, mask: root_prediction(params, Denoiser(config), cond, mask[:, 0])  # noqa: E731
    pred = _predict(root_fn, (x,), known_frames[:, None], normalizer if sampler.mirror else None)
    if with_position:
        pred = root_path(pred, x, known_frames)
    pred = _meet_context(pred, x, known_frames[:, None], sampler.smooth)
    fill = ~known_frames[:, None] & jnp.asarray(ROOT_FEATURES)[None, :]
    if with_position:
        pred = velocity_from_position(pred, normalizer)
        # a known frame after a free one: its velocity is the step from that free frame, which
        # the window holds the seed's value of; the step from the path is the one that lands on it
        entering = known_frames & ~jnp.concatenate([jnp.ones(1, bool), known_frames[:-1]])
        sl = SLICES["root_velocity"]
        fill = fill.at[:, sl].set(fill[:, sl] | entering[:, None])
    return jnp.where(fill, pred, known)


def _meet_context(pred: jax.Array, known: jax.Array, mask: jax.Array, smooth: float) -> jax.Array:
    """A stage's prediction (T, D) warped through its context (`known` where `mask` (T, D) or
    (T, 1) is set, imputed exactly); with `smooth`, then filtered along time and warped again:
    the filter sees a window that already runs into its context, so it smears no step there."""
    known_frames = jnp.broadcast_to(mask, pred.shape).all(axis=-1)
    x = jnp.where(mask, known, warp_to_known(pred, known, known_frames))
    if smooth > 0:
        x = jnp.where(mask, known, warp_to_known(smooth_in_time(x, smooth), known, known_frames))
    return x


def warp_to_known(pred: jax.Array, known: jax.Array, known_frames: jax.Array) -> jax.Array:
    """A model's prediction (T, D), displaced so that its free frames run into the known frames
    (`known` on `known_frames` (T,)) without a step or a kink.

    At each known frame next to a free one, the window (the prediction on the free frames, the
    known values elsewhere) implies a value: for a keyframe between free frames, the cubic
    interpolation (-x[-2] + 4 x[-1] + 4 x[1] - x[2]) / 6 of its neighbours; at the edge of a known
    run, the free neighbour continued with the slope averaged over both sides,
    x[-1] + ((x[-1] - x[-2]) + (x[1] - x[0])) / 2 (and its mirror image). Both are exact to second
    order for a smooth motion, so a prediction that meets its context barely moves. The miss,
    known minus implied, is spread over the free runs by the spline's cubic Hermite
    (`spline.hermite_displacement`). A prediction that does not meet its context (a model that
    drifts toward its training mean where a window is unlike its data, or approaches a keyframe
    off course) keeps the shape it predicts and meets the context in value and slope.
    """
    T = pred.shape[0]
    t = jnp.arange(T)
    cur = jnp.where(known_frames[:, None], known, pred)

    def x(d):
        return cur[jnp.clip(t + d, 0, T - 1)]

    def free(d):
        i = t + d
        return (i >= 0) & (i < T) & ~known_frames[jnp.clip(i, 0, T - 1)]

    before, after = free(-1), free(1)
    between = (-x(-2) + 4 * x(-1) + 4 * x(1) - x(2)) / 6
    from_before = x(-1) + ((x(-1) - x(-2)) + (x(1) - x(0))) / 2
    from_after = x(1) - ((x(2) - x(1)) + (x(0) - x(-1))) / 2
    value = jnp.where((before & after)[:, None], between, jnp.where(before[:, None], from_before, from_after))
    miss = jnp.where((known_frames & (before | after))[:, None], known - value, 0.0)
    return pred + hermite_displacement(miss, known_frames, known_frames)


def sample_body(params, config: ModelConfig, known: jax.Array, mask: jax.Array, seed: jax.Array, key: jax.Array,
                *, sampler: Sampler, normalizer: Normalizer | None = None) -> jax.Array:
    """Stage 2: a window (T, D) that equals `known` where `mask` (T, D) is set and is sampled by
    DDIM elsewhere, blended toward `seed` (T, D; the spline infill) as in the module docstring; a
    model with `seed_input` also reads the seed at every step."""
    steps, eta, blend = sampler.steps, sampler.eta, sampler.blend
    model = Denoiser(config)
    alphas = cosine_schedule(config.num_steps)
    ts = ddim_timesteps(config.num_steps, steps)
    t_prev = jnp.concatenate([ts[1:], jnp.array([-1], jnp.int32)])
    k_init, k_steps = jax.random.split(key)
    mask = mask.astype(bool)

    def step(x, inputs):
        t, tp, k = inputs
        k_z, k_seed = jax.random.split(k)
        x_in, cond = impute(x, known, mask)
        if config.seed_input:  # the seed is a condition of its own (`model`'s docstring)
            predict, inputs = (lambda x, c, s, m: model.apply({"params": params}, x, t, c, m, s)), (x_in, cond, seed)
        else:
            predict, inputs = (lambda x, c, m: model.apply({"params": params}, x, t, c, m)), (x_in, cond)
        x0 = jnp.where(mask, known, _predict(predict, inputs, mask, normalizer if sampler.mirror else None))
        a_t = alphas[t]
        a_p = jnp.where(tp >= 0, alphas[jnp.maximum(tp, 0)], 1.0)
        eps = (x - jnp.sqrt(a_t) * x0) / jnp.sqrt(1.0 - a_t)
        sigma = eta * jnp.sqrt((1.0 - a_p) / (1.0 - a_t) * (1.0 - a_t / a_p))
        x_p = jnp.sqrt(a_p) * x0 + jnp.sqrt(jnp.maximum(1.0 - a_p - sigma**2, 0.0)) * eps
        x_p = x_p + sigma * jax.random.normal(k_z, x.shape)
        seed_t = jnp.sqrt(a_p) * seed + jnp.sqrt(1.0 - a_p) * jax.random.normal(k_seed, x.shape)
        w = blend * t.astype(x.dtype) / (config.num_steps - 1)
        return jnp.where(mask, x_p, (1.0 - w) * x_p + w * seed_t), None

    x_T = jax.random.normal(k_init, known.shape)
    x, _ = jax.lax.scan(step, x_T, (ts, t_prev, jax.random.split(k_steps, steps)))
    return _meet_context(x, known, mask, sampler.smooth)


def infill_window(params: dict, body: ModelConfig, root: ModelConfig, known: jax.Array, root_given: jax.Array,
                  body_given: jax.Array, key: jax.Array, *, sampler: Sampler, normalizer: Normalizer | None = None) -> jax.Array:
    """One window, both stages: `known` (T, D) normalised features whose rows on the given frames
    are given and whose other rows hold the seed (the spline infill). Two-stage: the root model
    fills the root channels, given the frames `root_given` (T,), then the body is sampled given
    the frames `body_given` (T,) and the root channels of every frame. Single-stage (the
    ablation): the body model samples root and body together, given `body_given`. Which frames
    each stage is given is the caller's to say (`diffusion.Frames`). `normalizer`: the
    features', for mirror averaging and a root model with the position channels."""
    mask = jnp.broadcast_to(body_given[:, None], known.shape)
    x = known
    if sampler.two_stage:
        x = infill_root(params["root"], root, known, root_given, sampler=sampler, normalizer=normalizer)
        mask = mask | jnp.asarray(ROOT_FEATURES)[None, :]
    return sample_body(params["body"], body, x, mask, known, key, sampler=sampler, normalizer=normalizer)

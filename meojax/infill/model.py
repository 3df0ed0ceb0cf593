"""The infill denoiser G(x_t, t, C, M) -> x_0 (paper 4.3.4) and its noise schedule.

A pre-norm transformer encoder over the window's frames. Each frame's token is a linear
projection of [input, C, M] where, as in paper eq. 3, the input already has the known entries
imputed clean (`impute`): input = M * x_0 + (1 - M) * x_t, and C = M * x_0. The diffusion step
enters as a sinusoidal embedding through a small MLP, added to every token (with a sinusoidal
position code). The output is the predicted clean window x_0 (normalised features), the "simple"
x_0 objective of the paper's eq. 2. Written with `flax.linen`.

With `ModelConfig.precondition` the network's output F is not x_0 itself but the part the noisy
input does not already say: on the unknown entries x_0 = sqrt(a_t) x_t + sqrt(1 - a_t) F (the
c_skip, c_out of Karras et al. 2022, "Elucidating the design space of diffusion-based generative
models", for unit-variance data, written for the variance-preserving x_t of paper eq. 1), and on the
known entries x_0 is the clean input. As t goes to 0 the prediction becomes the input whatever F
is, so the model cannot ignore x_t there, and F's target keeps unit scale at every step. The
root model, one regression pass from x_t = 0 (`root_prediction`, as the training and the sampler
both call it), is never preconditioned.

With `ModelConfig.seed_input` the token also reads the seed S, the spline infill the sampler
starts from and blends toward (paper 4.3.5): [input, C, M, S]. Through x_t alone the seed reaches
the model noised and with a blend weight that falls to zero; as a condition it is there clean at
every step, so a model trained on seeds that are real motion slightly off its path (an edit's
seed, `training.seed_motion`) can keep the seed's own swing and bounce and change its path only.
"""

from __future__ import annotations

import functools
import math

import flax.linen as nn
import jax
import jax.numpy as jnp

from .config import ModelConfig as ModelConfig


def sinusoidal_embedding(x: jax.Array, dim: int, max_period: float = 10_000.0) -> jax.Array:
    """(...,) positions or steps -> (..., dim) sin/cos features at geometric frequencies."""
    half = dim // 2
    freqs = jnp.exp(-math.log(max_period) * jnp.arange(half) / half)
    angles = jnp.asarray(x, jnp.float32)[..., None] * freqs
    return jnp.concatenate([jnp.sin(angles), jnp.cos(angles)], axis=-1)


def cosine_schedule(num_steps: int, s: float = 0.008, max_beta: float = 0.999) -> jax.Array:
    """Float[Array, "num_steps"] alphas_cumprod of the cosine schedule (Nichol & Dhariwal), the
    alpha_t of paper eq. 1: index t is the signal fraction after step t + 1 (decreasing)."""
    f = lambda u: jnp.cos((u / num_steps + s) / (1 + s) * jnp.pi / 2) ** 2
    t = jnp.arange(num_steps + 1, dtype=jnp.float32)
    betas = jnp.clip(1.0 - f(t[1:]) / f(t[:-1]), 0.0, max_beta)
    return jnp.cumprod(1.0 - betas)


def q_sample(x0: jax.Array, t: jax.Array, noise: jax.Array, alphas_cumprod: jax.Array) -> jax.Array:
    """x_t ~ q(x_t | x_0) (paper eq. 1) for one window, t an integer step."""
    a = alphas_cumprod[t]
    return jnp.sqrt(a) * x0 + jnp.sqrt(1.0 - a) * noise


def impute(x_t: jax.Array, x0_known: jax.Array, mask: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(input, cond) of paper eq. 3: the known entries (mask 1) clean in both, the rest of the
    input noised and of the condition zero. `mask` broadcasts against the features ((T, D) or
    (T, 1))."""
    mask = mask.astype(x_t.dtype)
    return mask * x0_known + (1 - mask) * x_t, mask * x0_known


class _Block(nn.Module):
    config: ModelConfig

    @nn.compact
    def __call__(self, h: jax.Array, train: bool) -> jax.Array:
        c = self.config
        y = nn.LayerNorm()(h)
        y = nn.MultiHeadDotProductAttention(num_heads=c.heads, dropout_rate=c.dropout, deterministic=not train)(y, y)
        h = h + nn.Dropout(c.dropout, deterministic=not train)(y)
        y = nn.LayerNorm()(h)
        y = nn.Dense(c.width * c.mlp_ratio)(y)
        y = nn.Dense(c.width)(nn.gelu(y))
        return h + nn.Dropout(c.dropout, deterministic=not train)(y)


class Denoiser(nn.Module):
    """G(x_t, t, C, M): one window -> predicted clean window. Batch it with `jax.vmap` over
    `apply` (or call it on a leading batch axis: every layer broadcasts)."""

    config: ModelConfig = ModelConfig()

    @nn.compact
    def __call__(self, x_t: jax.Array, t: jax.Array, cond: jax.Array, mask: jax.Array, seed: jax.Array | None = None, *,
                 train: bool = False) -> jax.Array:
        """x_t, cond (..., T, D) with the known entries imputed (`impute`); t integer step (...);
        mask (..., T, D) or (..., T, 1), 1 where known; seed (..., T, D), the spline infill, for a
        model with `seed_input` (and only for one). Returns (..., T, D) predicted x_0."""
        c = self.config
        if (seed is None) == c.seed_input:
            raise ValueError("a denoiser with seed_input takes the seed, and only such a denoiser does")
        mask = jnp.broadcast_to(mask, x_t.shape).astype(x_t.dtype)
        tokens = [x_t, cond, mask] + ([seed] if c.seed_input else [])
        h = nn.Dense(c.width, name="input_projection")(jnp.concatenate(tokens, axis=-1))
        T = x_t.shape[-2]
        h = h + sinusoidal_embedding(jnp.arange(T), c.width)
        e = sinusoidal_embedding(t, c.width)
        e = nn.Dense(c.width, name="step_mlp_1")(e)
        e = nn.Dense(c.width, name="step_mlp_2")(nn.silu(e))
        h = nn.Dropout(c.dropout, deterministic=not train)(h + e[..., None, :])
        for i in range(c.depth):
            h = _Block(c, name=f"block_{i}")(h, train)
        h = nn.LayerNorm(name="final_norm")(h)
        out = nn.Dense(c.feature_dim, name="output_projection")(h)
        if not c.precondition:
            return out
        a = cosine_schedule(c.num_steps)[t][..., None, None]
        return jnp.where(mask > 0, x_t, jnp.sqrt(a) * x_t + jnp.sqrt(1.0 - a) * out)


def root_prediction(params, model: Denoiser, cond: jax.Array, known_frames: jax.Array, *, train: bool = False, rngs=None):
    """The root model's one regression pass, x_t = 0 and t = 0, as trained and as sampled: (T, D)
    features whose root channels are predicted (the others are whatever the network wrote; use
    only `features.ROOT_FEATURES`). `cond` holds the known frames' features (zero elsewhere),
    `known_frames` (T,) marks them."""
    mask = known_frames[:, None].astype(cond.dtype)
    return model.apply({"params": params}, jnp.zeros_like(cond), jnp.zeros((), jnp.int32), cond * mask, mask, train=train, rngs=rngs)


@functools.partial(jax.jit, static_argnums=0)  # one program, not an eager call per layer
def init_params(config: ModelConfig, key: jax.Array):
    """The denoiser's initial parameters for one window of `config.window` frames."""
    T, D = config.window, config.feature_dim
    x = jnp.zeros((T, D))
    return Denoiser(config).init(key, x, jnp.zeros((), jnp.int32), x, jnp.ones((T, D)), x if config.seed_input else None)["params"]


def parameter_count(params) -> int:
    return int(sum(p.size for p in jax.tree_util.tree_leaves(params)))

"""What the body denoiser does with its noisy input, and where its samples are rough.

    python experiments/denoiser_diagnostics.py [--weights DIR] [--windows 256] [--steps 10 50]

On validation windows of the dataset cache, with training-style masks:

1. per diffusion step t, the x_0 error on the unknown entries of one denoiser pass, next to the
   error of the noisy input itself (what copying it would score): a denoiser that uses x_t
   approaches the second as t goes to 0;
2. per feature group, the energy of third differences along time (roughness) of sampled windows
   (the shipped sampler, at each of `--steps` DDIM step counts, default the engine's) against the
   real windows', on the unknown frames.

Prints JSON rows.
"""

from __future__ import annotations

import argparse
import json

import jax
import jax.numpy as jnp
import numpy as np

from meojax.infill import checkpoint
from meojax.infill.features import SLICES
from meojax.infill.model import Denoiser, cosine_schedule, impute, q_sample
from meojax.infill.sampling import DEFAULT_STEPS, Sampler, infill_window
from meojax.infill.trainer import _gather, _window_starts
from meojax.infill.training import TrainConfig, random_known_frames, random_mask, window_features
from meojax.io.dataset import MotionDataset


def main(weights, count: int, step_counts: list[int]) -> None:
    w = checkpoint.load(weights) if weights else checkpoint.load()
    ds = MotionDataset.open("cache/bandai.npz")
    starts = np.sort(np.random.default_rng(0).choice(_window_starts(ds, True), count, replace=False))
    root, rotations = _gather(ds, starts)
    x0 = jax.vmap(lambda r, q: window_features(r, q, jnp.bool_(False), w.normalizer))(root, rotations)
    cfg, model, alphas = TrainConfig(), Denoiser(w.body), cosine_schedule(w.body.num_steps)
    keys = jax.random.split(jax.random.key(1), count)

    @jax.jit
    def one_pass(t):
        def f(x, k):
            k_mask, k_noise = jax.random.split(k)
            mask = random_mask(k_mask, cfg, x.shape[0], x.shape[1])
            x_t = q_sample(x, t, jax.random.normal(k_noise, x.shape), alphas)
            x_in, cond = impute(x_t, x, mask)
            return model.apply({"params": w.params["body"]}, x_in, t, cond, mask), x_t, mask
        return jax.vmap(f)(x0, keys)

    for t in (0, 10, 100, 300, 500, 600, 900):
        pred, x_t, mask = one_pass(jnp.int32(t))
        u = ~mask
        err = lambda a: float(jnp.sum(u * (a - x0) ** 2) / jnp.sum(u))
        print(json.dumps({"t": t, "x0_mse_of_denoiser": round(err(pred), 5), "x0_mse_of_noisy_input": round(err(x_t / jnp.sqrt(alphas[t])), 5)}))

    known_frames = jax.vmap(lambda k: random_known_frames(k, cfg, x0.shape[1]))(jax.random.split(jax.random.key(5), count))
    free = ~known_frames
    free4 = (free[:, 3:] & free[:, 2:-1] & free[:, 1:-2] & free[:, :-3])[..., None]
    d3 = lambda a: a[:, 3:] - 3 * a[:, 2:-1] + 3 * a[:, 1:-2] - a[:, :-3]
    for steps in step_counts:
        sampler = Sampler(steps=steps, smooth=0.0, mirror=False)  # the models' own samples
        sample = jax.jit(jax.vmap(lambda x, f, k: infill_window(w.params, w.body, w.root, jnp.where(f[:, None], x, 0.0), f, f, k,
                                                                sampler=sampler, normalizer=w.normalizer)))
        s = sample(x0, known_frames, jax.random.split(jax.random.key(2), count))
        for name, sl in SLICES.items():
            energy = lambda a: float(jnp.sum(free4 * d3(a)[..., sl] ** 2) / (jnp.sum(free4) * (sl.stop - sl.start)))
            print(json.dumps({"steps": steps, "group": name, "roughness_sampled": round(energy(s), 5), "roughness_real": round(energy(x0), 5)}))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", default=None, help="a weights directory (default: the shipped ones)")
    ap.add_argument("--windows", type=int, default=256)
    ap.add_argument("--steps", type=int, nargs="+", default=[DEFAULT_STEPS], help="DDIM step counts of the sampled windows")
    a = ap.parse_args()
    main(a.weights, a.windows, a.steps)

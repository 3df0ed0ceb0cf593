"""`meojax bench`: speed figures as JSON rows (one per figure), compilation timed apart from the
steady state. Each row names the device, the versions and the dtype, so figures from different
machines are never mixed up."""

from __future__ import annotations

import dataclasses
import json
import platform
import time
from collections.abc import Callable
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class BenchConfig:
    """How each figure is measured."""

    warmup: int = 3
    """Untimed runs after the first (compiling) call."""
    repeats: int = 10
    """Timed runs; the row gives their median and 95th percentile."""


def environment() -> dict:
    dev = jax.devices()[0]
    return {
        "device": f"{dev.platform}:{getattr(dev, 'device_kind', '')}",
        "num_devices": jax.device_count(),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "jax": jax.__version__,
        "python": platform.python_version(),
    }


def time_call(fn: Callable, args: tuple, cfg: BenchConfig) -> dict:
    """Compile time (first call, includes tracing) and steady-state seconds of `fn(*args)`."""
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    compile_s = time.perf_counter() - t0
    for _ in range(cfg.warmup):
        jax.block_until_ready(fn(*args))
    times = []
    for _ in range(cfg.repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
    return {"compile_s": compile_s, "median_s": float(np.median(times)), "p95_s": float(np.percentile(times, 95)), "repeats": cfg.repeats}


def _random_poses(shape: tuple[int, ...], seed: int = 0):
    from .rotations import axis_angle_to_quat

    rng = np.random.default_rng(seed)
    q = axis_angle_to_quat(jnp.asarray(rng.normal(scale=0.4, size=shape + (22, 3)), jnp.float32))
    root = jnp.asarray(rng.normal(size=shape + (3,)), jnp.float32)
    return q, root


def bench_fk(cfg: BenchConfig, frames: int = 120, clips: tuple[int, ...] = (1, 64, 1024)) -> list[dict]:
    from .kinematics import forward_kinematics
    from .skeleton import SMPL22

    fk = jax.jit(jax.vmap(jax.vmap(lambda q, t: forward_kinematics(SMPL22, q, t)[1])))
    rows = []
    for n in clips:
        q, root = _random_poses((n, frames))
        t = time_call(fk, (q, root), cfg)
        poses = n * frames
        rows.append({"bench": "fk", "clips": n, "frames": frames, "dtype": "float32", **t,
                     "poses_per_s": poses / t["median_s"]})
    return rows


def bench_io(cfg: BenchConfig, frames: int = 2000) -> list[dict]:
    """Load time of a BVH of `frames` frames (the CMU fixture cut to length, retargeted), and the
    error of saving it as BVH and loading it back."""
    import tempfile

    from .io import load, save
    from .kinematics import joint_positions

    src = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "fixtures" / "cmu_01_01.bvh"
    if not src.exists():
        return [{"bench": "io", "skipped": f"needs {src}"}]
    head, _, body = src.read_text().partition("MOTION")
    lines = body.strip().splitlines()
    text = f"{head}MOTION\nFrames: {frames}\n{lines[1]}\n" + "\n".join(lines[2 : 2 + frames]) + "\n"
    with tempfile.TemporaryDirectory() as tmp:
        cut = Path(tmp) / "cut.bvh"
        cut.write_text(text)
        load(cut)  # imports and first-call costs, not part of the figure
        times = []
        for _ in range(cfg.repeats):
            t0 = time.perf_counter()
            motion = load(cut)
            times.append(time.perf_counter() - t0)
        out = Path(tmp) / "round_trip.bvh"
        save(motion, out)
        err = float(np.abs(joint_positions(load(out)) - joint_positions(motion)).max())
    return [{"bench": "bvh_load", "frames": frames, "joints": 31, "median_s": float(np.median(times)),
             "p95_s": float(np.percentile(times, 95)), "repeats": cfg.repeats},
            {"bench": "bvh_round_trip", "frames": frames, "max_joint_error_mm": err * 1000}]


BENCHES: dict[str, Callable[[BenchConfig], list[dict]]] = {"fk": bench_fk, "io": bench_io}


def register(name: str, fn: Callable[[BenchConfig], list[dict]]) -> None:
    BENCHES[name] = fn


def run_bench(args) -> None:
    from .errors import MeojaxError

    cfg = BenchConfig(warmup=max(args.warmup, 0), repeats=max(args.repeats, 1))
    unknown = [w for w in args.what if w not in BENCHES]
    if unknown:
        raise MeojaxError(f"unknown benchmark {', '.join(unknown)}; choose from {', '.join(BENCHES)}")
    env = environment()
    out = Path(args.output) if args.output else None
    for name in args.what:
        for row in BENCHES[name](cfg):
            line = json.dumps({**row, **env})
            print(line, flush=True)
            if out is not None:
                with out.open("a") as f:
                    f.write(line + "\n")

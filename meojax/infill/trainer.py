"""The training run of the infill models: data windows, the normaliser, the loop, checkpoints.

    meojax train [--steps 12000] [--out cache/infill]      (or python experiments/train_infill.py)

Resumes from `<out>/checkpoint.msgpack` when it exists, so it can run in several parts:
`--stop-after N` trains N steps of the `--steps` schedule, checkpoints, exports and stops, and the
same command goes on from there (or stop it with Ctrl-C; the last checkpoint is at most
`eval_every` steps old). The step count may be raised between parts (the decay then spans the new
count). `--init-from OTHER/checkpoint.msgpack` starts a new run (a fine-tune, e.g. with
the smoothness or geometric terms of `training`) from another run's weights, normaliser, step
count and history, with a fresh optimiser whose warm-up and decay span the steps from there to
`--steps`; `--init-from meojax/infill/weights` (any folder of exported weights) starts one from
exported EMA weights. Every `eval_every` steps it measures the EMA weights on a fixed set of
validation windows and writes the checkpoint, `history.json` and `loss_curves.png`. When the
last step is reached (or with `--export-only`) it exports the EMA weights: into the package
(`meojax/infill/weights/`, the shipped ones) for the run in the default `--out`, into
`<out>/weights` for a run elsewhere, or into `--export-to DIR`.

The run is data-parallel over every device JAX sees: the state is replicated, each batch split
across the devices, and the random draws do not depend on the split, so a run's figures are the
same on one CPU or eight GPUs. Over several processes or hosts, start one process per host with
`--coordinator HOST:PORT --num-processes N --process-id I` (`jax.distributed`; with
`--num-processes 0` JAX asks a cluster manager such as SLURM); each process reads the dataset,
and process 0 alone writes checkpoints and exports.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization

from ..errors import MeojaxError
from ..io.atomic import atomic_write_bytes
from ..io.dataset import MotionDataset
from . import checkpoint as W
from .features import FEATURE_DIM, FEATURE_FPS, ROOT_MODEL_DIM, WINDOW, Normalizer
from .model import ModelConfig, parameter_count
from .config import RunConfig as RunConfig
from .config import add_arguments as add_arguments
from .config import config_from_args as config_from_args
from .training import MODELS, TrainConfig, init_state, make_train_step, raw_features, widen_root, widen_seed


LOSSES = ("body_loss", "root_loss", "body_smooth", "root_smooth", "body_geometry", "root_geometry")
"""The figures each history row holds for training and validation (`training.make_train_step`)."""


def _window_starts(ds: MotionDataset, validation: bool) -> np.ndarray:
    starts = [np.arange(ds.offsets[c], ds.offsets[c + 1] - WINDOW + 1) for c in range(ds.num_clips)
              if bool(ds.validation[c]) == validation and ds.offsets[c + 1] - ds.offsets[c] >= WINDOW]
    return np.concatenate(starts)


def _gather(ds: MotionDataset, starts: np.ndarray):
    idx = starts[:, None] + np.arange(WINDOW)
    return ds.root[idx], ds.rotations[idx]


def fit_normalizer(ds: MotionDataset, starts: np.ndarray) -> Normalizer:
    """Statistics over non-overlapping training windows and their mirror images."""
    encode = jax.jit(jax.vmap(raw_features))
    chosen = starts[:: WINDOW // 2]

    def batches():
        for i in range(0, len(chosen), 256):
            r, q = _gather(ds, chosen[i : i + 256])
            for flip in (False, True):
                yield np.asarray(encode(r, q, jnp.full(len(r), flip)))

    return Normalizer.fit(batches())


def plot_curves(history: list[dict], path: Path, fine_tune_from: int = 0) -> None:
    """Train and validation losses of both models, with a dotted line where a fine-tune began."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    steps = [h["step"] for h in history]
    for ax, model in zip(axes, ("body", "root")):
        ax.plot(steps, [h[f"train_{model}_loss"] for h in history], label="train (mean since last point)")
        ax.plot(steps, [h[f"val_{model}_loss"] for h in history], label="validation (EMA weights)")
        if fine_tune_from:
            ax.axvline(fine_tune_from, color="grey", linestyle=":", label=f"fine-tune from step {fine_tune_from}")
        ax.set_yscale("log")
        ax.set_xlabel("step")
        ax.set_title(f"{model} model loss")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def _settings_match(saved: dict, current: dict) -> bool:
    """Whether a checkpoint's settings are this run's. A training or model setting the checkpoint
    predates matches when this run leaves it at its default, so older runs still resume."""
    def with_defaults(part: str, defaults: dict) -> dict:
        return {**{k: v for k, v in defaults.items() if k in current[part]}, **saved[part]}

    model = dataclasses.asdict(ModelConfig())
    saved = {**saved, "train": with_defaults("train", dataclasses.asdict(TrainConfig())),
             "body": with_defaults("body", model), "root": with_defaults("root", model)}
    saved.setdefault("init_from", "")
    return json.dumps(saved, sort_keys=True) == json.dumps(current, sort_keys=True)


def _restore(path: Path, template):
    """(state, normaliser, settings, blob) of a checkpoint, its state restored into `template`'s
    structure."""
    saved = serialization.msgpack_restore(path.read_bytes())
    if len(saved["state"]) != len(jax.tree.leaves(template)):
        raise MeojaxError(f"{path}: its models have other shapes than this run's")
    leaves = [jnp.asarray(saved["state"][str(i)]) for i in range(len(saved["state"]))]
    return jax.tree.unflatten(jax.tree.structure(template), leaves), Normalizer.from_dict(saved["normalizer"]), json.loads(saved["settings"]), saved


class _Devices:
    """Where the run's arrays live: every local device of every process on one data axis. The
    state is replicated, each batch is split along it, and the step is the same program however
    many devices there are (the random draws do not depend on the split:
    `jax_threefry_partitionable`), so one run's figures do not depend on where it ran."""

    def __init__(self, cfg: RunConfig):
        from jax.sharding import Mesh, NamedSharding, PartitionSpec

        if cfg.coordinator or cfg.num_processes != 1:
            kwargs = {"coordinator_address": cfg.coordinator or None, "num_processes": cfg.num_processes or None,
                      "process_id": cfg.process_id if cfg.num_processes else None}
            jax.distributed.initialize(**kwargs)
        mesh = Mesh(np.array(jax.devices()), ("data",))
        self.count = mesh.size
        self.main = jax.process_index() == 0
        self.batch = NamedSharding(mesh, PartitionSpec("data"))
        self.replicated = NamedSharding(mesh, PartitionSpec())
        for name, n in (("--batch-size", cfg.batch_size), ("--validation-windows", cfg.validation_windows)):
            if n % self.count:
                raise MeojaxError(f"{name} {n} must be a multiple of the run's {self.count} devices")

    def put(self, tree, sharding):
        """Every process holds the same host values; each device gets its part."""
        def one(a):
            a = np.asarray(a)
            return jax.make_array_from_callback(a.shape, sharding, lambda index: a[index])
        return jax.tree.map(one, tree)

    @staticmethod
    def get(tree):
        """Host copies of replicated arrays (this process's own copy: no communication)."""
        return jax.tree.map(lambda a: np.asarray(a.addressable_data(0)), tree)


def _from_weights(directory: Path):
    """(params, normaliser, step) of exported weights, to start a fine-tune from."""
    w = W.load(directory)
    return w.params, w.normalizer, int(w.meta.get("steps", 0))


logger = logging.getLogger(__name__)


_PROGRAMS: dict = {}
"""The jitted step and evaluation of each run's settings in this process (`_programs`)."""

_STEP_ONLY = ("learning_rate", "warmup_steps", "total_steps", "end_learning_rate_fraction", "weight_decay", "clip_norm",
              "ema_decay", "train_models", "mirror_prob")
"""The `TrainConfig` fields that only the train step reads (its optimiser, EMA and mirroring): the
evaluation of a run resumed with more steps, or another learning rate, is the same program."""


def _programs(train_cfg: TrainConfig, body: ModelConfig, root: ModelConfig, normalizer, seed: int, replicated):
    """(train_step, eval_fn) for these settings: jitted once per process, so that a run resumed or
    repeated in the same process (a fine-tune after its base, a test's second part) compiles nothing
    again, and the evaluation not even when only the optimiser's settings changed. The normaliser is
    a constant of the programs: its values are part of the key."""
    values = hashlib.sha256(np.asarray(normalizer.mean).tobytes() + np.asarray(normalizer.std).tobytes()).hexdigest()
    key = (train_cfg, body, root, values, seed, replicated)
    eval_cfg = dataclasses.replace(train_cfg, **{f: getattr(TrainConfig(), f) for f in _STEP_ONLY})
    eval_key = ("eval", eval_cfg, body, root, values, seed, replicated)
    if key not in _PROGRAMS:
        step_fn = make_train_step(train_cfg, body, root, normalizer)
        # the keys are drawn inside the programs, from the step and the batch's place, so that every
        # process passes only arrays it holds the same values of
        _PROGRAMS[key] = jax.jit(lambda state, r, q: step_fn(state, r, q, jax.random.fold_in(jax.random.key(seed), state.step)),
                                 donate_argnums=0, out_shardings=replicated)
    if eval_key not in _PROGRAMS:
        eval_step = make_train_step(eval_cfg, body, root, normalizer)
        _PROGRAMS[eval_key] = jax.jit(lambda params, r, q, i: eval_step.eval_losses(params, r, q, jax.random.fold_in(jax.random.key(seed + 2), i)),
                                      out_shardings=replicated)
    return _PROGRAMS[key], _PROGRAMS[eval_key]


def run(cfg: RunConfig, *, progress=None, bar: bool = False) -> None:
    """Train (or resume, or export) as `cfg` says. What it does is logged (logger
    "meojax.infill.trainer", INFO; `meojax train` shows it on stdout), never printed; `progress`,
    if given, is called with each history row (step, seconds, losses) as it is written, and `bar`
    shows a tqdm bar of the steps on stderr (the command line's)."""
    devices = _Devices(cfg)
    ds = MotionDataset.open(cfg.dataset)
    if abs(ds.fps - FEATURE_FPS) > 1e-6:
        raise MeojaxError(f"the dataset is at {ds.fps:g} fps; the infiller trains at {FEATURE_FPS:g}")
    body = ModelConfig(width=cfg.body_width, depth=cfg.body_depth, precondition=cfg.body_precondition, seed_input=cfg.body_seed_input)
    root = ModelConfig(width=cfg.root_width, depth=cfg.root_depth, feature_dim=ROOT_MODEL_DIM)
    if cfg.train_only not in ("", *MODELS):
        raise MeojaxError(f"--train-only {cfg.train_only!r}: use one of {', '.join(MODELS)}")
    train_starts, val_starts = _window_starts(ds, False), _window_starts(ds, True)
    ckpt, hist_path = cfg.out / "checkpoint.msgpack", cfg.out / "history.json"
    if cfg.export_only and not ckpt.exists():
        raise MeojaxError(f"nothing to export: no checkpoint at {ckpt} (train first, or pass --out)")
    base_path = Path(cfg.init_from) if cfg.init_from else None
    if base_path is not None and not ckpt.exists() and not base_path.exists():
        raise MeojaxError(f"--init-from {base_path}: no such checkpoint or weights folder")

    def make_config(base_step: int) -> TrainConfig:
        if cfg.steps <= base_step and not cfg.export_only:
            raise MeojaxError(f"--steps {cfg.steps} is not past the starting checkpoint's step {base_step}")
        return TrainConfig(batch_size=cfg.batch_size, learning_rate=cfg.learning_rate, warmup_steps=cfg.warmup_steps,
                           total_steps=max(cfg.steps - base_step, 1), velocity_weight=cfg.velocity_weight,
                           acceleration_weight=cfg.acceleration_weight, gap_prob=cfg.gap_prob,
                           position_weight=cfg.position_weight, foot_weight=cfg.foot_weight, displaced_prob=cfg.displaced_prob,
                           train_models=(cfg.train_only,) if cfg.train_only else MODELS)

    log = logger.info if devices.main else (lambda *_: None)

    def settings_of(train_cfg):
        """What a checkpoint must match to resume (the step count may grow between parts)."""
        return {"train": {k: v for k, v in dataclasses.asdict(train_cfg).items() if k != "total_steps"}, "body": dataclasses.asdict(body),
                "root": dataclasses.asdict(root), "seed": cfg.seed, "dataset": str(cfg.dataset.name), "init_from": cfg.init_from}

    train_cfg = make_config(0)
    state = init_state(train_cfg, body, root, jax.random.key(cfg.seed))
    base_step = 0

    if ckpt.exists():
        state, normalizer, saved_settings, saved = _restore(ckpt, state)
        base_step = int(saved.get("base_step", 0))
        train_cfg = make_config(base_step)
        if not _settings_match(saved_settings, settings_of(train_cfg)):
            raise MeojaxError(f"{ckpt} was trained with other settings; use another --out or delete it")
        history = json.loads(hist_path.read_text()) if hist_path.exists() else []
        if cfg.export_only:  # report the schedule the run had, not this command's default
            train_cfg = dataclasses.replace(train_cfg, total_steps=int(saved.get("planned_steps", cfg.steps)))
        log(f"resumed at step {int(state.step)}")
    elif base_path is not None:
        shapes = lambda tree: jax.tree.map(jnp.shape, tree)  # noqa: E731
        if base_path.is_dir():  # exported weights: their EMA parameters start both trees
            params, normalizer, base_step = _from_weights(base_path)
            ema, base_history = params, None
        else:
            base_state, normalizer, _, _ = _restore(base_path, state)
            params, ema, base_step = base_state.params, base_state.ema_params, int(base_state.step)
            base_history = base_path.with_name("history.json")
        if params["root"]["output_projection"]["bias"].shape[0] == FEATURE_DIM:  # a root model without positions
            params, ema = ({**p, "root": widen_root(p["root"])} for p in (params, ema))
            log(f"{base_path}: its root model is widened to read and predict the root's position (training.widen_root)")
        if body.seed_input and params["body"]["input_projection"]["kernel"].shape[0] == 3 * FEATURE_DIM:  # a body model without the seed
            params, ema = ({**p, "body": widen_seed(p["body"])} for p in (params, ema))
            log(f"{base_path}: its body model is widened to read the seed (training.widen_seed)")
        if shapes(params) != shapes(state.params):
            raise MeojaxError(f"--init-from {base_path}: its models have other shapes than this run's")
        train_cfg = make_config(base_step)
        fresh = init_state(train_cfg, body, root, jax.random.key(cfg.seed))
        state = fresh.replace(step=jnp.asarray(base_step, jnp.int32), params=params, ema_params=jax.tree.map(jnp.copy, ema))
        history = json.loads(base_history.read_text()) if base_history is not None and base_history.exists() else []
        log(f"starting from {base_path} at step {base_step}")
    else:
        t0 = time.perf_counter()
        normalizer = fit_normalizer(ds, train_starts)
        history = []
        log(f"normaliser fitted in {time.perf_counter() - t0:.1f} s")

    if devices.main:
        cfg.out.mkdir(parents=True, exist_ok=True)
    settings = settings_of(train_cfg)

    def save():
        """The checkpoint, history and curves (process 0 writes; the state is replicated)."""
        if not devices.main:
            return
        blob = serialization.msgpack_serialize({
            "settings": json.dumps(settings, sort_keys=True),
            "planned_steps": train_cfg.total_steps,
            "base_step": base_step,
            "state": {str(i): a for i, a in enumerate(jax.tree.leaves(devices.get(state)))},
            "normalizer": normalizer.to_dict(),
        })
        atomic_write_bytes(ckpt, blob)
        atomic_write_bytes(hist_path, json.dumps(history, indent=1).encode())
        if history:
            plot_curves(history, cfg.out / "loss_curves.png", base_step)

    def export():
        if not devices.main:
            return
        W.save(cfg.export_dir, devices.get(state.ema_params), normalizer, body, root, {
            "steps": int(devices.get(state.step)), "batch_size": train_cfg.batch_size, "train": dataclasses.asdict(train_cfg),
            "fine_tuned_from_step": base_step,
            "train_windows": int(len(train_starts)), "validation_windows": cfg.validation_windows,
            "last": history[-1] if history else None,
        })
        if history:
            plot_curves(history, cfg.export_dir / "loss_curves.png", base_step)
        log(f"exported step {int(devices.get(state.step))} to {cfg.export_dir}")

    if cfg.export_only:
        export()
        return

    train_step, eval_fn = _programs(train_cfg, body, root, normalizer, cfg.seed, devices.replicated)
    val_rng = np.random.default_rng(cfg.seed + 1)
    val_windows = np.sort(val_rng.choice(val_starts, cfg.validation_windows, replace=False))
    state = devices.put(state, devices.replicated)

    def validate():
        out = dict.fromkeys(LOSSES, 0.0)
        for i in range(0, len(val_windows), cfg.batch_size):
            r, q = devices.put(_gather(ds, val_windows[i : i + cfg.batch_size]), devices.batch)
            l = devices.get(eval_fn(state.ema_params, r, q, i))
            for k in out:
                out[k] += float(l[k]) * len(r) / len(val_windows)
        return out

    log(json.dumps({"body_parameters": parameter_count(state.params["body"]),
                    "root_parameters": parameter_count(state.params["root"]),
                    "train_windows": int(len(train_starts)), "validation_windows": int(len(val_starts)),
                    "devices": devices.count, "processes": jax.process_count()}))
    running: dict[str, list[float]] = {k: [] for k in LOSSES}
    start = int(devices.get(state.step))
    t_start = time.perf_counter()
    t_before = history[-1]["seconds"] if history else 0.0  # training time of earlier parts
    end = min(cfg.steps, start + cfg.stop_after) if cfg.stop_after > 0 else cfg.steps
    from tqdm import tqdm

    bar = tqdm(total=cfg.steps, initial=start, desc="training", unit="step", mininterval=5.0, disable=not (bar and devices.main))
    try:
        for step in range(start, end):
            rng = np.random.default_rng([cfg.seed, step])
            r, q = devices.put(_gather(ds, rng.choice(train_starts, cfg.batch_size)), devices.batch)
            state, metrics = train_step(state, r, q)
            for k in running:
                if k in metrics:  # (a model kept as it is has no training figures)
                    running[k].append(metrics[k])
            bar.update(1)
            done = step + 1
            if done % cfg.eval_every == 0 or done == end:
                val = validate()
                row = {"step": done, "seconds": round(t_before + time.perf_counter() - t_start, 1)}
                row.update({f"train_{k}": float(np.mean(devices.get(v))) if v else None for k, v in running.items()})
                row.update({f"val_{k}": v for k, v in val.items()})
                history.append(row)
                running = {k: [] for k in running}
                bar.set_postfix(body=f"{row['val_body_loss']:.4f}", root=f"{row['val_root_loss']:.4f}")
                if progress is not None and devices.main:
                    progress(dict(row))
                save()
    except KeyboardInterrupt:
        save()  # keep the steps since the last checkpoint
        raise
    finally:
        bar.close()
    export()

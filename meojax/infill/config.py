"""The typed configs of the infill models and their training, with no JAX (nor Flax, nor Optax):
the denoiser's shape (`ModelConfig`), the optimisation and masking settings of a train step
(`TrainConfig`), and a training run (`RunConfig`, `meojax train`'s options, whose defaults are the
other two's), so that loading the weights, running exported kernels (`meojax.kernels`) and
`meojax --help` need none of them; and which engine edits use by default (`EDIT_INFILL`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path


EDIT_INFILL = "spline"
"""The infill engine an edit uses unless told otherwise (`apply`, sessions, the command line), chosen
by measurement: on edits of real motion the spline displacement is closer to real motion of the
same event than the learned infill (window FID_k 7.6 against 9.8, 1.29 [1.01, 1.82] x in paired
bootstrap ranges; median window jerk 125 against 137 m/s^3; planted-foot skate 3.4 against 5.5
cm/s; `meojax eval --task transitions`), and nearer the truth where the answer is known. An edit's
window always holds the source's real motion, which the displacement keeps and the model rewrites.
The learned infill is better where a gap has no real motion in it (in-betweening: 0.34-0.50 x
SLERP's error, `meojax eval --task inbetween`), and any edit can ask for it (`infill="diffusion"`,
`--infill diffusion`)."""


def _features():
    from . import features  # JAX: only when a config is made, not when this module is imported

    return features


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """The denoiser's shape. The defaults are small enough to train on a CPU."""

    feature_dim: int = dataclasses.field(default_factory=lambda: _features().FEATURE_DIM)
    """Features per frame (input and output; default `features.FEATURE_DIM`)."""
    window: int = dataclasses.field(default_factory=lambda: _features().WINDOW)
    """Frames per window (default `features.WINDOW`; the position code is sinusoidal, so other
    lengths also run)."""
    width: int = 128
    """Token width."""
    depth: int = 4
    """Transformer layers."""
    heads: int = 4
    """Attention heads per layer (must divide `width`)."""
    mlp_ratio: int = 4
    """Feed-forward hidden width / `width`."""
    dropout: float = 0.1
    """Dropout on attention weights and residual branches (training only)."""
    num_steps: int = 1000
    """Diffusion steps of the schedule the model is trained with (t in [0, num_steps))."""
    precondition: bool = False
    """Predict x_0 through the skip connection of `model`'s docstring (False: directly)."""
    seed_input: bool = False
    """Read the seed (the spline infill: an interpolation across a gap, the source displaced in
    an edit) as a condition of its own, beside x_t, C and M (`model`'s docstring)."""


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Optimisation and masking settings (the models' shapes are `ModelConfig`s)."""

    batch_size: int = 64
    learning_rate: float = 5e-4
    """Peak learning rate, after warm-up."""
    warmup_steps: int = 500
    total_steps: int = 12_000
    """Length of the cosine decay (warm-up included)."""
    end_learning_rate_fraction: float = 0.05
    """Learning rate at `total_steps`, as a fraction of the peak."""
    weight_decay: float = 0.01
    clip_norm: float = 1.0
    """Global gradient-norm clip (per model)."""
    ema_decay: float = 0.999
    """EMA of the parameters (the ones to sample with)."""
    max_keyframes: int = 3
    min_margin: int = 6
    """Frames masked on each side of a keyframe, at least..."""
    max_margin: int = 20
    """...and at most (inclusive)."""
    edge_context: int = 4
    """Frames kept known at each end of the window."""
    important_prob: float = 0.3
    """Chance that a keyframe's window keeps one more frame known (an important frame)."""
    root_known_prob: float = 0.5
    """Chance that the body model sees the root channels known everywhere."""
    known_weight: float = 0.25
    """Loss weight of known entries relative to unknown ones (see `training`)."""
    mirror_prob: float = 0.5
    velocity_weight: float = 0.0
    """Weight of the first-difference loss (see `training`)."""
    acceleration_weight: float = 0.0
    """Weight of the second-difference loss."""
    gap_prob: float = 0.0
    """Chance that a window's mask is one in-betweening gap instead of keyframes: a single run of
    1..`max_gap` unknown frames between known past and future (LaFAN1's task)."""
    max_gap: int = 45
    displaced_prob: float = 0.0
    """For a body model that reads the seed (`ModelConfig.seed_input`): the chance that a window's
    seed is the truth displaced by a smooth field that meets the known frames (what an edit's
    seed is: real motion, its path slightly wrong); otherwise it is the interpolation across the
    free frames (what an in-betweening seed is). See `training.seed_motion`."""
    position_weight: float = 0.0
    """Weight of the joint-position loss through forward kinematics (`geometric_loss`)."""
    foot_weight: float = 0.0
    """Weight of the foot-velocity loss on the frames where the truth's feet are planted."""
    train_models: tuple[str, ...] = ("body", "root")
    """The models the steps update; the others keep their weights (and cost nothing to train)."""


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """A training run (`meojax train`, `experiments/train_infill.py`); paths are relative to the
    working directory."""

    dataset: Path = Path("cache/bandai.npz")
    """Built by `experiments/build_dataset.py`."""
    out: Path = Path("cache/infill")
    """Checkpoint, history and curves go here."""
    export_to: Path | None = None
    """Where the weights are written at the end (`export_dir`); None: the package's for the run in
    the default `out`, `<out>/weights` for a run anywhere else."""
    export_only: bool = False
    """Export the weights of the last checkpoint (to `export_dir`) and stop."""
    steps: int = TrainConfig.total_steps
    """Optimiser steps in all (also the learning-rate decay length)."""
    stop_after: int = 0
    """Train at most this many steps in this call, then checkpoint, export and stop; the next call
    resumes on the same schedule (a run of `steps` split over sessions); 0: run to `steps`."""
    batch_size: int = TrainConfig.batch_size
    learning_rate: float = TrainConfig.learning_rate
    warmup_steps: int = TrainConfig.warmup_steps
    velocity_weight: float = TrainConfig.velocity_weight
    """Weight of the first-difference loss (`TrainConfig`)."""
    acceleration_weight: float = TrainConfig.acceleration_weight
    """Weight of the second-difference loss."""
    gap_prob: float = TrainConfig.gap_prob
    """Chance of an in-betweening gap mask instead of keyframes (`TrainConfig`)."""
    position_weight: float = TrainConfig.position_weight
    """Weight of the joint-position loss through forward kinematics."""
    foot_weight: float = TrainConfig.foot_weight
    """Weight of the planted-foot velocity loss."""
    init_from: str = ""
    """Where a fine-tune starts: another run's checkpoint file, or a folder of exported weights
    (`meojax/infill/weights` for the shipped ones); empty: from scratch."""
    train_only: str = ""
    """"body" or "root": train that model alone, the other kept as it starts (`--init-from`);
    empty: both."""
    body_width: int = ModelConfig.width
    body_depth: int = ModelConfig.depth
    body_precondition: bool = ModelConfig.precondition
    """Train the body model to predict through the skip connection (`ModelConfig.precondition`)."""
    body_seed_input: bool = ModelConfig.seed_input
    """Give the body model the seed as a condition of its own (`ModelConfig.seed_input`); a
    fine-tune from a body model without it starts as that model (`training.widen_seed`)."""
    displaced_prob: float = TrainConfig.displaced_prob
    """Chance of a displaced-truth seed instead of an interpolated one (`TrainConfig`)."""
    root_width: int = ModelConfig.width
    root_depth: int = 2
    """The root model is shallower than the body model (`ModelConfig.depth`)."""
    eval_every: int = 250
    """Validation, checkpoint and curves every this many steps."""
    validation_windows: int = 512
    seed: int = 0
    coordinator: str = ""
    """host:port of process 0 for a run over several processes or hosts (`jax.distributed`);
    empty: one process, or whatever a cluster manager (SLURM, Open MPI) tells JAX when
    `num_processes` is 0."""
    num_processes: int = 1
    """Processes in the run (0: ask the cluster manager)."""
    process_id: int = 0

    @property
    def export_dir(self) -> Path:
        """Where the weights go: `export_to` if given; else the package's (`meojax/infill/weights/`,
        what `mj.apply` uses) for the run in the default `out`, the shipped run, and `<out>/weights`
        for any other, so that an experiment replaces the shipped weights only when asked to."""
        if self.export_to is not None:
            return Path(self.export_to)
        from .checkpoint import WEIGHTS_DIR

        return WEIGHTS_DIR if Path(self.out) == RunConfig.out else Path(self.out) / "weights"


def add_arguments(parser) -> None:
    """One command-line option per `RunConfig` field."""
    for f in dataclasses.fields(RunConfig):
        flag = f"--{f.name.replace('_', '-')}"
        if isinstance(f.default, bool):
            parser.add_argument(flag, action="store_true")
        else:
            kind = Path if f.default is None or isinstance(f.default, Path) else type(f.default)
            parser.add_argument(flag, type=kind, default=f.default)


def config_from_args(args) -> RunConfig:
    return RunConfig(**{f.name: getattr(args, f.name) for f in dataclasses.fields(RunConfig)})

"""The typed config of a training run (`RunConfig`) and its command-line options, apart from the
training stack itself (`trainer`), so that `meojax --help` needs neither JAX nor Optax."""

from __future__ import annotations

import dataclasses
from pathlib import Path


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
    steps: int = 12_000
    """Optimiser steps in all (also the learning-rate decay length)."""
    stop_after: int = 0
    """Train at most this many steps in this call, then checkpoint, export and stop; the next call
    resumes on the same schedule (a run of `steps` split over sessions); 0: run to `steps`."""
    batch_size: int = 64
    learning_rate: float = 5e-4
    warmup_steps: int = 500
    velocity_weight: float = 0.0
    """Weight of the first-difference loss (`training.TrainConfig`)."""
    acceleration_weight: float = 0.0
    """Weight of the second-difference loss."""
    gap_prob: float = 0.0
    """Chance of an in-betweening gap mask instead of keyframes (`training.TrainConfig`)."""
    position_weight: float = 0.0
    """Weight of the joint-position loss through forward kinematics."""
    foot_weight: float = 0.0
    """Weight of the planted-foot velocity loss."""
    init_from: str = ""
    """Where a fine-tune starts: another run's checkpoint file, or a folder of exported weights
    (`meojax/infill/weights` for the shipped ones); empty: from scratch."""
    train_only: str = ""
    """"body" or "root": train that model alone, the other kept as it starts (`--init-from`);
    empty: both."""
    body_width: int = 128
    body_depth: int = 4
    body_precondition: bool = False
    """Train the body model to predict through the skip connection (`model.ModelConfig.precondition`)."""
    root_width: int = 128
    root_depth: int = 2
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

"""The denoiser's typed config, apart from the Flax model (`model`), so that loading the weights
and running exported kernels (`meojax.kernels`) need not import Flax."""

from __future__ import annotations

import dataclasses

from .features import FEATURE_DIM, WINDOW


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """The denoiser's shape. The defaults are small enough to train on a CPU."""

    feature_dim: int = FEATURE_DIM
    """Features per frame (input and output)."""
    window: int = WINDOW
    """Frames per window (the position code is sinusoidal, so other lengths also run)."""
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
    """Predict x_0 through the skip connection of the module docstring (False: directly)."""

"""Infilling: rewrite the transition windows around edited keyframes so the motion passes through
them. Two `Infiller`s: the spline (`spline.SplineInfill`: the source displaced through the edit, edits'
default, `config.EDIT_INFILL`; also the models' seed) and the diffusion models
(`diffusion.DiffusionInfill`, the in-betweener; trained by `trainer`, shipped in `weights/`);
`rate.AtFrameRate` runs any of them at another frame rate.

The names below are imported on first use, so that `infill.config` (the models' and the training
run's configs and options, for `meojax --help`) loads without JAX."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_attributes

_LAZY = {
    "InfillProblem": ".base", "Infiller": ".base", "enforce_constraints": ".base",
    "transition_windows": ".base", "window_margin": ".base", "TRANSITION_SECONDS": ".base",
    "SplineInfill": ".spline", "spline_infill": ".spline",
    "DiffusionInfill": ".diffusion",
    "AtFrameRate": ".rate",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_attributes(__name__, _LAZY)


if TYPE_CHECKING:
    from .base import InfillProblem as InfillProblem, Infiller as Infiller, enforce_constraints as enforce_constraints, transition_windows as transition_windows, window_margin as window_margin
    from .base import TRANSITION_SECONDS as TRANSITION_SECONDS
    from .diffusion import DiffusionInfill as DiffusionInfill
    from .rate import AtFrameRate as AtFrameRate
    from .spline import SplineInfill as SplineInfill, spline_infill as spline_infill

"""Infilling: rewrite the transition windows around edited keyframes so the motion passes through
them. Two `Infiller`s: the diffusion models (`diffusion.DiffusionInfill`, the default; trained by
`trainer`, shipped in `weights/`) and the spline (`spline.SplineInfill`, also their seed)."""

from .base import InfillProblem as InfillProblem
from .base import Infiller as Infiller
from .base import enforce_constraints as enforce_constraints
from .base import transition_windows as transition_windows
from .base import window_margin as window_margin
from .spline import SplineInfill as SplineInfill
from .spline import spline_infill as spline_infill
from .diffusion import DiffusionInfill as DiffusionInfill

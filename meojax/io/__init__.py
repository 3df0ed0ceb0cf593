"""Motion I/O: BVH (any humanoid rig, retargeted), AMASS and meojax .npz, DeepMimic clips.

The names below are imported on first use, so that naming sources (`sources`: files, folders and
globs) loads no JAX: the command line answers a bad argument before the readers load."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_attributes

_LAZY = {
    "load": ".formats", "load_with_report": ".formats", "save": ".formats",
    "save_onto": ".rig",
    "RetargetReport": ".retarget",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_attributes(__name__, _LAZY)


if TYPE_CHECKING:
    from .formats import load as load, load_with_report as load_with_report, save as save
    from .retarget import RetargetReport as RetargetReport
    from .rig import save_onto as save_onto

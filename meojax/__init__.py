"""meojax: iterative motion editing with natural language, in JAX.

The public names are imported on first use (PEP 562), so that `import meojax` and the command
line's `--help` do not load JAX, Flax or the Anthropic SDK before they are needed.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from .errors import DSLError as DSLError
from .errors import EditError as EditError
from .errors import MeojaxError as MeojaxError
from .errors import MotionFormatError as MotionFormatError
from .errors import TranslationError as TranslationError

__version__ = "0.1.0"

_LAZY = {
    "ApplyResult": ".engine", "apply": ".engine",
    "load": ".io", "save": ".io",
    "joint_positions": ".kinematics",
    "Program": ".language", "parse": ".language",
    "Motion": ".motion",
    "render": ".render",
    "EditResult": ".session", "Session": ".session",
    "AnthropicTranslator": ".translate", "OfflineTranslator": ".translate",
    "JOINTS": ".skeleton", "SMPL22": ".skeleton",
}

__all__ = sorted([*_LAZY, "DSLError", "EditError", "MeojaxError", "MotionFormatError", "TranslationError"])


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # the next lookup is a plain attribute
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:  # for type checkers and editors: the names as plain imports
    from .engine import ApplyResult, apply
    from .io import load, save
    from .kinematics import joint_positions
    from .language import Program, parse
    from .motion import Motion
    from .render import render
    from .session import EditResult, Session
    from .skeleton import JOINTS, SMPL22
    from .translate import AnthropicTranslator, OfflineTranslator

"""meojax: iterative motion editing with natural language, in JAX.

The public names are imported on first use (PEP 562), so that `import meojax` and the command
line's `--help` do not load JAX, Flax or the Anthropic SDK before they are needed.
"""

from __future__ import annotations

import sys
import types
from typing import TYPE_CHECKING

from ._lazy import lazy_attributes
from .errors import DSLError as DSLError
from .errors import EditError as EditError
from .errors import MeojaxError as MeojaxError
from .errors import MotionFormatError as MotionFormatError
from .errors import SessionError as SessionError
from .errors import TranslationError as TranslationError

__version__ = "0.1.0"

_LAZY = {
    "ApplyResult": ".engine", "apply": ".engine",
    "load": ".io", "save": ".io", "save_onto": ".io",
    "joint_positions": ".kinematics",
    "Program": ".language", "parse": ".language",
    "Motion": ".motion",
    "render": ".render",
    "EditResult": ".session", "Session": ".session",
    "AnthropicTranslator": ".translate", "OfflineTranslator": ".translate",
    "JOINTS": ".skeleton", "SMPL22": ".skeleton",
}

__all__ = sorted([*_LAZY, "DSLError", "EditError", "MeojaxError", "MotionFormatError", "SessionError", "TranslationError"])


__getattr__, __dir__ = lazy_attributes(__name__, _LAZY)


class _Package(types.ModuleType):
    def __setattr__(self, name: str, value) -> None:
        # importing the submodule meojax.render sets the package's `render` to that module; the
        # public name is the function (as it was when this package imported everything at once)
        if name in _LAZY and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


if TYPE_CHECKING:  # for type checkers and editors: the names as plain imports
    from .engine import ApplyResult as ApplyResult, apply as apply
    from .io import load as load, save as save, save_onto as save_onto
    from .kinematics import joint_positions as joint_positions
    from .language import Program as Program, parse as parse
    from .motion import Motion as Motion
    from .render import render as render
    from .session import EditResult as EditResult, Session as Session
    from .skeleton import JOINTS as JOINTS, SMPL22 as SMPL22
    from .translate import AnthropicTranslator as AnthropicTranslator, OfflineTranslator as OfflineTranslator

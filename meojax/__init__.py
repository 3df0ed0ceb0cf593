"""meojax: iterative motion editing with natural language, in JAX."""

from .engine import ApplyResult as ApplyResult
from .engine import apply as apply
from .errors import DSLError as DSLError
from .errors import EditError as EditError
from .errors import MeojaxError as MeojaxError
from .errors import MotionFormatError as MotionFormatError
from .errors import TranslationError as TranslationError
from .io import load as load
from .io import save as save
from .kinematics import joint_positions as joint_positions
from .language import Program as Program
from .language import parse as parse
from .motion import Motion as Motion
from .render import render as render
from .session import EditResult as EditResult
from .session import Session as Session
from .translate import AnthropicTranslator as AnthropicTranslator
from .translate import OfflineTranslator as OfflineTranslator
from .skeleton import JOINTS as JOINTS
from .skeleton import SMPL22 as SMPL22

__version__ = "0.1.0"

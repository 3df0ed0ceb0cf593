"""Translation: the user's words -> MEO program text (paper sections 4.2.1-4.2.4).

`base` is the interface a session speaks (`Translator`, `TranslationRequest`, `Turn`,
`NavigationRequest`, `describe_motion`); `facts` what a translator is told about the motion, as
data (`MotionFacts`) and as text (its `render()`); `offline` the rule-based translator (the default);
`anthropic` the language-model one, imported on first use so that the rest works without it.
"""

from .base import DeclinedRequest as DeclinedRequest
from .base import Feedback as Feedback
from .base import NavigationRequest as NavigationRequest
from .base import TranslationRequest as TranslationRequest
from .base import Translator as Translator
from .base import Turn as Turn
from .base import describe_motion as describe_motion
from .facts import MotionFacts as MotionFacts
from .offline import OfflineTranslator as OfflineTranslator


def __getattr__(name: str):
    if name == "AnthropicTranslator":
        from .anthropic import AnthropicTranslator

        return AnthropicTranslator
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""The interface between a session and whatever turns words into MEO programs.

A `Translator` receives a `TranslationRequest` (the instruction, the session so far, the loaded
motion's facts as data and as text) and returns program text. The session hands it a `feedback`
callable that checks a candidate program against the real motion, so a translator may repair its
own output before answering.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Protocol, runtime_checkable

from meojax.errors import TranslationError

from .facts import MotionDescription, MotionFacts


@dataclasses.dataclass(frozen=True)
class Turn:
    """One finished step of a session."""

    instruction: str
    """What the user said (or a description such as "undo" / "program typed by hand")."""
    program: str
    """The MEO program that was run; for undo / go back, which run none, comment lines that say
    what happened."""
    loaded: str
    """The session name of the motion the step started from, e.g. "motion_1" (for undo / go back:
    the motion returned to)."""
    saved: str
    """The session name the result was saved as, e.g. "motion_2"."""

    @property
    def navigation(self) -> bool:
        """Whether the step ran no program ("undo", "go back to ..."): its `program` is comments
        only, saying which motion it returned to (`loaded`), now also named `saved`."""
        return not any(line.strip() and not line.lstrip().startswith("#") for line in self.program.splitlines())


@dataclasses.dataclass(frozen=True)
class TranslationRequest:
    """Everything a translator may use to write one program."""

    instruction: str
    """The user's words for this step."""
    context: str
    """The session's description of the motion ("A person kicks with the right leg.")."""
    history: tuple[Turn, ...]
    """Earlier steps, oldest first."""
    names: tuple[str, ...]
    """The motions in the session, "motion_0" ... "motion_N"; the program saves motion_{N+1}."""
    motion_context: str
    """A short description of the loaded motion for a reader of text (the language model):
    frames, fps and its notable moments; `motion_facts.render()` where the session writes it."""
    motion_facts: MotionFacts | None = None
    """The same facts as data, for a translator that reasons in code (the offline one reads these,
    never the text). Taken from `motion_context` when that is a `describe_motion` text and this is
    not given; None when the request has only text."""

    def __post_init__(self):
        if self.motion_facts is None and isinstance(self.motion_context, MotionDescription):
            object.__setattr__(self, "motion_facts", self.motion_context.facts)

    @property
    def latest(self) -> str:
        """The newest motion: what an instruction edits unless it says otherwise."""
        return self.names[-1]

    @property
    def next_name(self) -> str:
        """The name the program must save."""
        return f"motion_{len(self.names)}"


class NavigationRequest(Exception):
    """Raised by `Translator.translate` when the words ask to return to an earlier motion instead of
    editing ("undo that", "go back to the original", "go back to motion_2"). Not an error: the
    session catches it and runs `Session.undo()` / `Session.goto(target)`, which record the step
    without running a program (a MEO program must contain an edit).
    """

    def __init__(self, target: str | None, instruction: str = ""):
        self.target = target
        """A session name ("motion_0"), or None for "undo": the motion before the current one."""
        self.instruction = instruction
        super().__init__(f"go back to {target}" if target else "undo")


class DeclinedRequest(TranslationError):
    """Raised by `Translator.translate` when the instruction, or one clause of it, asks for what MEO
    cannot express (fingers, a facial expression, a prop, playing the motion backwards, a different
    motion altogether). An answer, not a failure to repair: nothing runs and the session stays as
    it was. The message is one line that says what cannot be done and the nearest thing that can.
    """

    def __init__(self, cannot: str, nearest: str = ""):
        self.cannot = " ".join(str(cannot).split())
        """What cannot be done ("MEO has no finger joints; the hand is one joint")."""
        self.nearest = " ".join(str(nearest).split())
        """The nearest thing meojax can do ("rotate the wrist ..."); "" when none was given."""
        said = f"meojax cannot do that: {self.cannot or 'the request is beyond MEO'}"
        super().__init__(f"{said}; the nearest it can do: {self.nearest}" if self.nearest else said)


Feedback = Callable[[str], "str | None"]
"""`feedback(program_text)` -> None if the program parses, checks and resolves on the motion it
loads, else the error message (for the translator to repair from)."""


@runtime_checkable
class Translator(Protocol):
    """Turns one instruction into MEO program text (see docs/language.md).

    May raise `meojax.TranslationError` when it cannot (`DeclinedRequest`, one of those, when the
    request is beyond what MEO can express). The offline translator may also raise
    `meojax.translate.NavigationRequest` for "undo" / "go back to ..."; the session handles it.
    """

    def translate(self, request: TranslationRequest, feedback: Feedback) -> str: ...


def describe_motion(motion) -> MotionDescription:
    """A few lines about `motion` for a translator: length, rate and when the limbs peak.

    The text of `MotionFacts.of(motion)` (see meojax/translate/facts.py), carrying those facts: a
    `TranslationRequest` given it as its `motion_context` has them as its `motion_facts`.
    """
    return MotionDescription(MotionFacts.of(motion))

"""The interface between a session and whatever turns words into MEO programs.

A `Translator` receives a `TranslationRequest` (the instruction, the session so far, a short
description of the loaded motion) and returns program text. The session hands it a `feedback`
callable that checks a candidate program against the real motion, so a translator may repair its
own output before answering.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Protocol, runtime_checkable

import numpy as np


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
    """A short description of the loaded motion: frames, fps and its notable moments."""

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


Feedback = Callable[[str], "str | None"]
"""`feedback(program_text)` -> None if the program parses, checks and resolves on the motion it
loads, else the error message (for the translator to repair from)."""


@runtime_checkable
class Translator(Protocol):
    """Turns one instruction into MEO program text (see docs/language.md).

    May raise `meojax.TranslationError` when it cannot. The offline translator may also raise
    `meojax.translate.NavigationRequest` for "undo" / "go back to ..."; the session handles it.
    """

    def translate(self, request: TranslationRequest, feedback: Feedback) -> str: ...


_EXTREMA = ("left_wrist", "right_wrist", "left_ankle", "right_ankle", "head")


def describe_motion(motion) -> str:
    """A few lines about `motion` for a translator: length, rate and when the limbs peak.

    Heights are world y; "furthest from body" is the horizontal distance from the pelvis, the
    measure `when J furthest_from_body` uses.
    """
    from ..constraints.plan import motion_positions  # NumPy FK: no compile per clip length
    from ..skeleton import JOINTS

    P = motion_positions(motion)
    T = int(P.shape[0])
    fps = float(motion.fps)
    lines = [f"{T} frames at {fps:g} fps ({T / fps:.2f} s); frames 0 to {T - 1}."]
    pelvis = P[:, JOINTS.index("pelvis")]
    top = int(np.argmax(pelvis[:, 1]))
    rise = float(pelvis[top, 1] - pelvis[0, 1])
    lines.append(f"pelvis highest at frame {top} ({rise:+.2f} m from frame 0), "
                 f"lowest at frame {int(np.argmin(pelvis[:, 1]))}.")
    for name in _EXTREMA:
        p = P[:, JOINTS.index(name)]
        reach = np.linalg.norm((p - pelvis)[:, [0, 2]], axis=-1)
        hi = int(np.argmax(p[:, 1]))
        far = int(np.argmax(reach))
        lines.append(f"{name} highest at frame {hi} ({p[hi, 1]:.2f} m), furthest from body at "
                     f"frame {far} ({reach[far]:.2f} m).")
    travel = np.linalg.norm((pelvis[-1] - pelvis[0])[[0, 2]])
    lines.append(f"the pelvis travels {travel:.2f} m horizontally.")
    return "\n".join(lines)

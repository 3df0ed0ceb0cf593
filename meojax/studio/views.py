"""What the studio's page is shown, as JSON: the session's undo stack, a motion's joint positions,
and what a program would do (`explain`, or every problem with its line and column).

Everything here is a function of the session; nothing is cached on disk. A motion is named by the
session (`motion_K`), never by a path.
"""

from __future__ import annotations

import functools

import numpy as np

from ..constraints import compile_program, resolve
from ..constraints.plan import PauseTarget, RetimeTarget
from ..engine import output_frames
from ..errors import DSLError, MeojaxError
from ..kinematics.reference import motion_positions
from ..language import parse
from ..session import Session
from ..skeleton import JOINTS, SMPL22


def stack(session: Session, marks: dict) -> list[dict]:
    """One entry per motion, oldest first: how it was made, and the frames the timeline marks
    (keyframes, transition windows and the moments `explain` names, as frames of this motion).
    `marks`: the caller's cache of each motion's marks, by name (a step's never change)."""
    made = {turn.saved: turn for turn in session.history}
    entries = []
    for k, name in enumerate(session.names):
        motion = session[name]
        turn = made.get(name)
        entry = {"name": name, "num_frames": motion.num_frames, "fps": motion.fps, "instruction": "",
                 "program": "", "parent": None, "navigation": False, "keyframes": [], "windows": [],
                 "moments": []}
        if turn is not None:
            entry.update(instruction=turn.instruction, program=turn.program, parent=turn.loaded)
            if name not in marks:
                marks[name] = _marks(session, turn, tuple(session.names[:k]))
            if marks[name] is None:  # undo / go back: no program ran
                entry["navigation"] = True
            else:
                entry.update(marks[name])
        entries.append(entry)
    return entries


def _marks(session: Session, turn, names: tuple[str, ...]) -> dict | None:
    """A step's plan on the motion it loaded, as frames of the motion it made (None: no program
    ran, an undo / go back)."""
    try:
        program = parse(turn.program, session_names=names)
    except DSLError:  # the comment-only text of an undo / go back
        return None
    plan = resolve(compile_program(program), session[turn.loaded])
    to_output = output_frames(plan)
    windows = [[int(to_output[a]), int(to_output[b])] for a, b in plan.window()]
    moments = [{"name": n, "frame": int(to_output[m.frame]), "why": m.explanation}
               for n, m in plan.moments.items() if n != f"frame {m.frame}"]
    posed = [c for c in plan.constraints if not isinstance(c.target, (RetimeTarget, PauseTarget))]
    keyframes = sorted({int(to_output[f]) for c in posed for f in range(c.span[0], c.span[1] + 1)})
    return {"windows": windows, "moments": moments, "keyframes": keyframes}


def motion(session: Session, name: str) -> dict:
    """The world positions of every joint on every frame (metres, y up), with the skeleton."""
    positions = np.round(motion_positions(session[name]).astype(np.float32), 4)
    return {"name": name, "fps": session[name].fps, "num_frames": int(positions.shape[0]),
            "joints": list(JOINTS), "parents": list(SMPL22.parents), "positions": positions.tolist()}


def explain(session: Session, text: str) -> dict:
    """What `text` would do to the motion it loads ({"explain": ...}), or its problems
    ({"errors": [{line, column, message, suggestion}]}; line 0 where the problem has no place)."""
    names = tuple(session.names)
    try:
        program = parse(text, session_names=names)
        plan = resolve(compile_program(program), session[program.loaded])
    except DSLError as error:
        return {"errors": [{"line": e.line, "column": e.column, "message": e.message,
                            "suggestion": e.suggestion or "", "text": e.text} for e in error.errors]}
    except MeojaxError as error:
        return {"errors": [{"line": 0, "column": 0, "message": str(error), "suggestion": "", "text": str(error)}]}
    return {"explain": plan.explain()}


@functools.cache
def skeleton() -> dict:
    """The joints, their parents and sides (for the colours)."""
    side = ["left" if n.startswith("left_") else "right" if n.startswith("right_") else "centre" for n in JOINTS]
    return {"joints": list(JOINTS), "parents": list(SMPL22.parents), "sides": side}

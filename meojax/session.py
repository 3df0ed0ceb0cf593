"""`Session`: edit a motion by conversation, keeping every motion of the session (paper 4.2.4).

A session holds the undo stack `motion_0 ... motion_N`. Each step adds exactly one motion, always
the next index:

- `edit(instruction)`: the translator writes an MEO program (it chooses which motion to load;
  the result is saved as `motion_{N+1}`), the engine runs it;
- `run(program_text)`: the same path for a program typed by hand;
- `undo()` / `goto(name)`: no program runs (a program must edit something); the earlier motion is
  saved again as `motion_{N+1}`, so the newest motion is always the one to continue from and
  the history stays a straight line. `undo` walks back the chain of edits that made the newest
  motion: from a motion made by an edit, to the motion that edit loaded; from a motion that
  `undo`/`goto` brought back, to what came before the motion it brought back. A translator asks
  for these by raising `NavigationRequest` ("undo that", "go back to the original").

Frames edited earlier in a motion's lineage are passed to the engine as `preserve`, so a later
edit keeps them; a retime moves them through the engine's `frame_map`.

With a `directory`, every step is persisted whole or not at all: `motion_K.npz`, `motion_K.meo`,
then `session.json` (the index: context, names, turns, preserved frames), each by temp file and
rename, the index last. A crash mid-step leaves the previous index, which names only finished
motions; `Session.open(directory)` resumes exactly (it checks the index, reads only the
session's own `motion_K` files, and removes what an interrupted step left). Nothing about the
translator is written but its class name (never an API key). A write that fails is a
`SessionError`, and the session stays as it was.
"""

from __future__ import annotations

import dataclasses
import json
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .constraints import compile_program, resolve
from .constraints.plan import Plan
from .engine import ApplyResult, apply
from .errors import MeojaxError, SessionError, TranslationError, shown
from .infill.config import EDIT_INFILL
from .io import load as load_motion
from .io import save as save_motion
from .io.atomic import atomic_write_bytes
from .io.trace import EditTrace, Goal
from .language import Program, parse
from .metrics.fidelity import idle_rotations
from .motion import Motion
from .translate.base import NavigationRequest, TranslationRequest, Translator, Turn
from .translate.facts import MotionFacts

__all__ = ["EditResult", "Session"]

INDEX = "session.json"
INDEX_FORMAT = "meojax-session"
INDEX_VERSION = 1
SOURCE = "source"
"""A persisted session's copy of the file motion_0 was read from: ``source.bvh`` and the like."""


@dataclasses.dataclass(frozen=True)
class EditResult:
    """One finished step of a session."""

    instruction: str
    """What was asked ("" for a program run by hand without a description)."""
    program: str
    """The MEO program that ran; for undo / go back, comment lines saying what came back."""
    loaded: str
    """The motion the step started from (for undo / go back: the motion brought back)."""
    saved: str
    """The name of the new motion: always the next index."""
    motion: Motion
    """The new motion, as the session now holds it."""
    seconds: dict[str, float]
    """Wall-clock seconds: translate, apply, save and total."""
    trace: EditTrace
    """The time warps and world goals that lead from motion_0 to the new motion (for writing it
    onto the source's own skeleton: `Session.export`)."""
    applied: ApplyResult | None = None
    """What the engine gave back (its plan, keyframes, preserved frames, frame map); None for
    undo / go back."""

    @property
    def navigation(self) -> bool:
        """Whether the step was an undo / go back (no program ran)."""
        return self.applied is None

    @property
    def plan(self) -> Plan | None:
        """The engine's resolved plan (`plan.explain()`); None for undo / go back."""
        return None if self.applied is None else self.applied.plan

    @property
    def keyframes(self) -> list[int]:
        """Frames of the new motion that the program set directly."""
        return [] if self.applied is None else list(self.applied.keyframes)

    @property
    def preserved(self) -> list[int]:
        """Frames of the loaded motion kept from it inside the transition windows."""
        return [] if self.applied is None else list(self.applied.preserved)

    @property
    def frame_map(self) -> list[int]:
        """The frame of the new motion that each frame of the loaded motion became (a retime or
        pause moves frames; otherwise the identity)."""
        if self.applied is None:
            return list(range(self.motion.num_frames))
        return [int(f) for f in np.asarray(self.applied.frame_map)]


@dataclasses.dataclass(frozen=True)
class _Step:
    """One motion of the session and how it came to be."""

    motion: Motion
    origin: str | None
    """The motion `undo` goes back to from this one (None for motion_0 and what brings it back)."""
    edited: tuple[int, ...]
    """Frames edits in its lineage set (what later edits preserve)."""
    trace: EditTrace
    """The time warps and world goals from motion_0 to this motion."""
    turn: Turn | None = None
    """The turn that made it (None for motion_0)."""
    record: dict | None = None
    """The turn's figures as persisted: seconds, preserve, keyframes, preserved."""


class Session:
    """An editing session over one motion: the undo stack, the history, and optional persistence."""

    def __init__(self, motion: Motion, context: str = "", translator: Translator | None = None,
                 directory: str | Path | None = None, infill: Any = EDIT_INFILL, *, seed: int = 0,
                 source: str | Path | None = None):
        if translator is None:
            from .translate.offline import OfflineTranslator
            translator = OfflineTranslator()
        self.context = context
        """The description of the motion that every translation request carries."""
        self.translator = translator
        self.infill = infill
        self.seed = seed
        self.directory = Path(directory) if directory is not None else None
        self.source = str(source) if source is not None else None
        """The file (or ``deepmimic:NAME``) motion_0 was read from, if given: `export` writes on
        its skeleton. A persisted session keeps a copy of the file (``source.<suffix>``)."""
        self._steps: dict[str, _Step] = {}
        """motion_0 ... motion_N, oldest first."""
        self._programs: dict[str, Program] = {}
        """Programs the translator's feedback parsed, by text (so `_run` parses each once)."""
        if self.directory is not None:
            if (self.directory / INDEX).exists():
                raise SessionError(f"{self.directory} already holds a session: resume it with "
                                  f"Session.open({str(self.directory)!r}) or choose another directory")
            self.directory.mkdir(parents=True, exist_ok=True)
            if self.source is not None and not self.source.startswith("deepmimic:"):
                copy = self.directory / f"{SOURCE}{Path(self.source).suffix.lower()}"
                try:
                    atomic_write_bytes(copy, Path(self.source).read_bytes())
                except OSError as error:
                    raise SessionError(f"{self.directory}: could not keep a copy of {self.source} "
                                       f"({error.strerror or error})") from None
                self.source = str(copy)
        self._commit("motion_0", _Step(motion, None, (), EditTrace()))

    # ------------------------------------------------------------------ the stack

    @property
    def names(self) -> list[str]:
        """["motion_0", ..., "motion_N"], oldest first."""
        return list(self._steps)

    @property
    def latest(self) -> str:
        """The newest motion's name: what the next instruction edits unless it says otherwise."""
        return next(reversed(self._steps))

    @property
    def history(self) -> tuple[Turn, ...]:
        """The finished steps, oldest first."""
        return tuple(step.turn for step in self._steps.values() if step.turn is not None)

    def __getitem__(self, name: str) -> Motion:
        return self._step(name).motion

    def _step(self, name: str) -> _Step:
        try:
            return self._steps[name]
        except KeyError:
            raise KeyError(f"no motion named {name!r}; the session has {', '.join(self._steps)}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._steps

    def __len__(self) -> int:
        return len(self._steps)

    def trace(self, name: str) -> EditTrace:
        """The time warps and world goals that lead from motion_0 to motion `name`."""
        return self._step(name).trace

    def export(self, name: str, path: str | Path, *, skeleton: str = "auto") -> None:
        """Write motion `name` to `path`: on the source's own skeleton when `path` is in the
        source's format (see `io.rig.save_edit`; skeleton ``canonical`` for SMPL-22)."""
        from .io.rig import save_edit

        save_edit(self[name], path, self.source, trace=self._step(name).trace, skeleton=skeleton)

    def edited_frames(self, name: str) -> tuple[int, ...]:
        """Frames of motion `name` that edits in its lineage set (what later edits preserve)."""
        return self._step(name).edited

    def __repr__(self) -> str:
        where = f", directory={str(self.directory)!r}" if self.directory else ""
        return f"Session({', '.join(self._steps)}{where})"

    # ------------------------------------------------------------------ steps

    def edit(self, instruction: str, progress: Callable[[str], None] | None = None) -> EditResult:
        """Translate `instruction` into a program and run it; the result is the next motion.
        `progress` hears each step as it starts ("translating", "editing").

        Raises TranslationError, DSLError or EditError (and changes nothing) when it cannot.
        """
        started = time.perf_counter()
        if progress:
            progress("translating")
        try:
            text = self.translate(instruction)
        except NavigationRequest as nav:
            return self._navigate(nav.target, instruction, time.perf_counter() - started)
        return self._run(text, instruction, time.perf_counter() - started, progress)

    def translate(self, instruction: str) -> str:
        """The program `edit(instruction)` would run, without running it (nothing changes).
        Raises TranslationError, or `NavigationRequest` for "undo that" and the like."""
        facts = MotionFacts.of(self[self.latest])
        request = TranslationRequest(
            instruction=instruction, context=self.context, history=self.history,
            names=tuple(self._steps), motion_context=facts.render(), motion_facts=facts)
        text = self.translator.translate(request, self._feedback)
        if not isinstance(text, str):
            raise TranslationError(f"the translator returned {type(text).__name__}, not program text")
        return text

    def run(self, program_text: str, instruction: str = "", progress: Callable[[str], None] | None = None) -> EditResult:
        """Run a program typed by hand (it must `load` a motion of the session and `save` the next
        name), exactly as `edit` runs a translated one."""
        return self._run(program_text, instruction, 0.0, progress)

    def undo(self, instruction: str = "undo") -> EditResult:
        """Bring back the motion before the newest one in its chain of edits, as the next motion."""
        return self._navigate(None, instruction, 0.0)

    def goto(self, name: str, instruction: str | None = None) -> EditResult:
        """Bring back motion `name` as the next motion (later edits continue from it)."""
        return self._navigate(name, instruction if instruction is not None else f"go back to {name}", 0.0)

    # ------------------------------------------------------------------ internals

    def _feedback(self, text: str) -> str | None:
        """None if `text` parses, checks and resolves on the motion it loads, and it is not only
        rotations that would leave their joints as they are (`metrics.fidelity.idle_rotations`); else
        the message."""
        try:
            program = parse(text, session_names=tuple(self._steps))
            plan = resolve(compile_program(program), self[program.loaded])
        except MeojaxError as error:
            return str(error)
        idle = idle_rotations(plan, self[program.loaded])
        if idle and len(idle) == len(plan.constraints):  # every statement would leave the motion as it is
            return "; ".join(idle)
        self._programs = {text: program}  # `_run` runs the last program that passed, unparsed again
        return None

    def _run(self, text: str, instruction: str, translated: float, progress=None) -> EditResult:
        started = time.perf_counter()
        program = self._programs.pop(text, None) or parse(text, session_names=tuple(self._steps))
        if progress:
            progress("editing")
        loaded = self._step(program.loaded)
        preserve = loaded.edited
        result = apply(program, loaded.motion, infill=self.infill, seed=self.seed, preserve=preserve)
        applied = time.perf_counter() - started
        moved = np.asarray(result.frame_map)[list(preserve)] if preserve else np.zeros(0, int)
        edited = tuple(int(f) for f in np.union1d(moved, result.keyframes).astype(int))
        turn = Turn(instruction=instruction, program=text, loaded=program.loaded, saved=program.saved)
        record = dict(seconds={"translate": translated, "apply": applied}, preserve=list(preserve),
                      keyframes=list(result.keyframes), preserved=list(result.preserved))
        trace = loaded.trace.then(result.trace, np.asarray(result.frame_map))
        step = self._commit(program.saved, _Step(result.motion, program.loaded, edited, trace, turn, record))
        return EditResult(instruction, text, program.loaded, program.saved, step.motion, record["seconds"], trace, result)

    def _navigate(self, target: str | None, instruction: str, translated: float) -> EditResult:
        current = self.latest
        if target is None:
            target = self._steps[current].origin
            if target is None:
                raise MeojaxError(
                    f"nothing to undo: {current} is the original motion (or brings it back); "
                    f"say 'go back to motion_K' for another of {', '.join(self._steps)}")
            what = f"back to {target}, the motion {current} came from"
        else:
            if target not in self._steps:
                raise MeojaxError(f"no motion named {target!r} to go back to; the session has "
                                  f"{', '.join(self._steps)}")
            what = f"go back to {target}"
        saved = f"motion_{len(self._steps)}"
        said = " ".join(instruction.split())
        program = f"# \"{said}\": {what}\n# no program runs: {saved} is {target} again\n"
        turn = Turn(instruction=instruction, program=program, loaded=target, saved=saved)
        back = self._steps[target]
        record = dict(seconds={"translate": translated, "apply": 0.0}, preserve=[], keyframes=[], preserved=[])
        step = self._commit(saved, dataclasses.replace(back, turn=turn, record=record), copy_of=target)
        return EditResult(instruction, program, target, saved, step.motion, record["seconds"], step.trace)

    def _commit(self, name: str, step: _Step, copy_of: str | None = None) -> _Step:
        """Add motion `name`: on disk first (index last), then in memory, so a failure anywhere
        leaves both as they were. `copy_of`: the motion `name` repeats (undo / go back)."""
        if self.directory is not None:
            step = self._write_step(name, step, copy_of)
        elif step.record is not None:
            _finish_seconds(step.record, 0.0)
        self._steps[name] = step
        return step

    def _write_step(self, name: str, step: _Step, copy_of: str | None) -> _Step:
        d = self.directory
        started = time.perf_counter()
        written: list[Path] = []
        try:
            npz = d / f"{name}.npz"
            if copy_of is not None:
                # The same bytes, so that the copy reads back equal to its original, bit for bit
                # (saving a motion read from disk again can move a quaternion by an ulp).
                atomic_write_bytes(npz, (d / f"{copy_of}.npz").read_bytes())
            else:
                save_motion(step.motion, npz)
            written.append(npz)
            if step.turn is not None:
                meo = d / f"{name}.meo"
                atomic_write_bytes(meo, step.turn.program.encode())
                written.append(meo)
            # The live session continues from exactly what `open` will read back.
            motion = self._steps[copy_of].motion if copy_of is not None else load_motion(npz)
            step = dataclasses.replace(step, motion=motion)
            if step.record is not None:
                _finish_seconds(step.record, time.perf_counter() - started)
            index = self._index({**self._steps, name: step})
            atomic_write_bytes(d / INDEX, (json.dumps(index, indent=1) + "\n").encode())
        except BaseException as error:
            for path in written:  # not named by the index: remove what this step left
                path.unlink(missing_ok=True)
            if isinstance(error, OSError):
                raise SessionError(f"{d}: could not write {name} ({error.strerror or error}); "
                                   "the session is as it was before this step") from None
            raise
        return step

    def _index(self, steps: dict[str, _Step]) -> dict:
        motions = {name: self._motion_entry(name, step) for name, step in steps.items()}
        turns = [self._turn_entry(step.turn, step.record) for step in steps.values() if step.turn is not None]
        return {
            "format": INDEX_FORMAT, "version": INDEX_VERSION, "context": self.context,
            "infill": self.infill if isinstance(self.infill, str) else type(self.infill).__name__,
            "seed": self.seed, "translator": type(self.translator).__name__,
            "source": self._source_entry(), "names": list(steps), "motions": motions, "turns": turns,
        }

    def _source_entry(self) -> str | None:
        if self.source is None or self.source.startswith("deepmimic:"):
            return self.source
        return Path(self.source).name  # the session's own copy

    @staticmethod
    def _motion_entry(name: str, step: _Step) -> dict:
        return {"file": f"{name}.npz", "num_frames": step.motion.num_frames, "fps": step.motion.fps,
                "origin": step.origin, "edited_frames": [int(f) for f in step.edited],
                "trace": {"warps": [[float(t) for t in w] for w in step.trace.warps],
                          "goals": [dataclasses.asdict(g) for g in step.trace.goals]}}

    @staticmethod
    def _turn_entry(turn: Turn, record: dict) -> dict:
        return {"instruction": turn.instruction, "program": turn.program, "loaded": turn.loaded,
                "saved": turn.saved, "program_file": f"{turn.saved}.meo",
                "seconds": {k: float(v) for k, v in record["seconds"].items()},
                "preserve": [int(f) for f in record["preserve"]],
                "keyframes": [int(f) for f in record["keyframes"]],
                "preserved": [int(f) for f in record["preserved"]]}

    # ------------------------------------------------------------------ resume

    @classmethod
    def open(cls, directory: str | Path, translator: Translator | None = None,
             infill: Any = None) -> "Session":
        """Resume the session persisted in `directory`: the same names, history and motions.

        translator: as for `Session` (None: the offline translator; an API key is never stored,
        so pass the translator again to keep using one). infill: None = the one recorded.
        """
        d = Path(directory)
        path = d / INDEX
        try:
            index = json.loads(path.read_bytes().decode("utf-8"))
        except FileNotFoundError:
            raise SessionError(f"{d} holds no session ({INDEX} is missing): start one with "
                               f"Session(motion, directory={str(d)!r})") from None
        except OSError as error:
            raise SessionError(f"{path}: cannot read the session index ({error.strerror})") from None
        except (ValueError, RecursionError) as error:  # not UTF-8, not JSON, nested too deep
            raise SessionError(f"{path}: not a readable session index ({shown(error, 80)})") from None
        _check_index(path, index)
        self = cls.__new__(cls)
        if translator is None:
            from .translate.offline import OfflineTranslator
            translator = OfflineTranslator()
        recorded = index["infill"]
        self.context = index["context"]
        self.translator = translator
        self.infill = infill if infill is not None else (recorded if recorded.startswith(("spline", "diffusion")) else EDIT_INFILL)
        self.seed = index["seed"]
        self.directory = d
        source = index.get("source")
        self.source = source if not isinstance(source, str) or source.startswith("deepmimic:") else str(d / Path(source).name)
        self._steps, self._programs = {}, {}
        made = {t["saved"]: t for t in index["turns"]}
        for name in index["names"]:
            entry = index["motions"][name]
            try:
                motion = load_motion(d / f"{name}.npz")
            except MeojaxError as error:
                raise SessionError(f"{path}: {name} cannot be read back: {error}") from None
            if any(f >= motion.num_frames for f in entry["edited_frames"]):
                raise SessionError(f"{path}: the session index is damaged: {name}'s edited_frames "
                                   f"go past its {motion.num_frames} frames")
            t = made.get(name)
            turn = None if t is None else Turn(t["instruction"], t["program"], t["loaded"], t["saved"])
            record = None if t is None else {"seconds": dict(t["seconds"]), "preserve": list(t["preserve"]),
                                             "keyframes": list(t["keyframes"]), "preserved": list(t["preserved"])}
            self._steps[name] = _Step(motion, entry["origin"], tuple(entry["edited_frames"]),
                                      _read_trace(path, name, entry.get("trace")), turn, record)
        _remove_leftovers(d, index["names"])
        return self


def _read_trace(path: Path, name: str, entry) -> EditTrace:
    """An index entry's trace (sessions written before traces were kept have none: an empty one)."""
    if entry is None:
        return EditTrace()
    try:
        warps = tuple(np.asarray(w, np.float32) for w in entry["warps"])
        goals = tuple(Goal(str(g["joint"]), tuple(int(f) for f in g["frames"]), str(g["kind"]),
                           None if g.get("target") is None else str(g["target"])) for g in entry["goals"])
    except (KeyError, TypeError, ValueError) as error:
        raise SessionError(f"{path}: the session index is damaged: {name}'s trace ({shown(error, 60)})") from None
    return EditTrace(warps, goals)


def _check_index(path: Path, index) -> None:
    """SessionError unless `index` has the shape `Session._index` writes: motion_0 ... motion_N in
    order, an entry for each (its file is always `motion_K.npz` in the session's directory), and
    one turn for each motion after the first, naming motions of the session."""
    def need(ok: bool, what: str) -> None:
        if not ok:
            raise SessionError(f"{path}: the session index is damaged: {what}")

    def frames(value) -> bool:
        return isinstance(value, list) and all(isinstance(f, int) and not isinstance(f, bool) and f >= 0 for f in value)

    need(isinstance(index, dict), f"it holds a {type(index).__name__}, not an object")
    if index.get("format") != INDEX_FORMAT:
        raise SessionError(f"{path}: not a meojax session index")
    version = index.get("version")
    need(isinstance(version, int) and not isinstance(version, bool) and version >= 1, "its version is not a number")
    if version > INDEX_VERSION:
        raise SessionError(f"{path}: written by a newer meojax (session version {version}); upgrade meojax")
    for key, kind in (("context", str), ("infill", str), ("seed", int), ("names", list), ("motions", dict), ("turns", list)):
        need(isinstance(index.get(key), kind), f"'{key}' is missing or not a {kind.__name__}")
    names = index["names"]
    need(bool(names) and names == [f"motion_{k}" for k in range(len(names))],
         "'names' must be motion_0, motion_1, ... in order")
    for k, name in enumerate(names):
        entry = index["motions"].get(name)
        need(isinstance(entry, dict), f"{name} has no entry in 'motions'")
        need(entry.get("origin") is None or entry.get("origin") in names[:k], f"{name}'s origin is not an earlier motion")
        need(frames(entry.get("edited_frames")), f"{name}'s edited_frames is not a list of frame numbers")
    turns = index["turns"]
    need(len(turns) == len(names) - 1, f"{len(turns)} turns for {len(names)} motions (one per motion after motion_0)")
    for k, turn in enumerate(turns, 1):
        need(isinstance(turn, dict), f"turn {k} is not an object")
        for key in ("instruction", "program"):
            need(isinstance(turn.get(key), str), f"turn {k}'s {key} is missing or not text")
        need(turn.get("saved") == names[k], f"turn {k} must save {names[k]}")
        need(turn.get("loaded") in names[:k], f"turn {k} must load an earlier motion")
        seconds = turn.get("seconds")
        need(isinstance(seconds, dict) and all(isinstance(v, (int, float)) for v in seconds.values()),
             f"turn {k}'s seconds is not an object of numbers")
        for key in ("preserve", "keyframes", "preserved"):
            need(frames(turn.get(key)), f"turn {k}'s {key} is not a list of frame numbers")


_LEFTOVER = re.compile(r"\.(motion_\d+\.(npz|meo)|session\.json|source\.\w+)\..*\.tmp|motion_(\d+)\.(npz|meo)")


def _remove_leftovers(d: Path, names: list[str]) -> None:
    """Remove what an interrupted step left: temporary files of the atomic writes, and motion files
    the index does not name (a step that wrote its motion but died before its index)."""
    for path in d.iterdir():
        match = _LEFTOVER.fullmatch(path.name)
        if match and (match.group(3) is None or f"motion_{match.group(3)}" not in names):
            try:
                path.unlink()
            except OSError:
                pass  # leftovers only cost space; a read-only session still opens


def _finish_seconds(record: dict, save: float) -> None:
    seconds = record["seconds"]
    seconds["save"] = save
    seconds["total"] = seconds["translate"] + seconds["apply"] + save

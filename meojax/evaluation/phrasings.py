"""The phrasings benchmark (issue 31, "Say it as an animator would"): instructions as animators type
them, each judged on the edited motion, never on the program text.

The cases are data, `phrasings.toml` beside this module (halves ``dev`` and ``held_out``) and the
`BLIND_HALVES`, each in a file of its own, `phrasings_<half>.toml`, and each run on its own (``half =
"all"`` means dev and held_out): ``fresh`` (written after the translator was tuned on the other two),
``blind`` (written without reading the translator, the other cases or their results), and sixteen more
written blind the same way, ``unseen`` to ``unscripted``, each of 84 cases, 3 plain and 3 hard per kind
(from the sixth on, without sight of their tests either); all read together by `load_cases`. Each
names a DeepMimic clip, optional `context` and earlier instructions of the same conversation
(`before`), the instruction, whether an edit or a refusal is `expect`ed, and `checks` on the motion. A
translator (the offline one, the Anthropic one, any `Translator`) runs each case in a fresh `Session`
(`run_case`); every case comes out as one of `OUTCOMES`:

* ``right``: an edit came out and every check passed; for an ``expect = "decline"`` case, the
  translator raised `TranslationError`;
* ``refused``: `TranslationError` on a case that asks for an edit the language can make (a miss,
  but an honest one);
* ``silent_wrong``: a motion came out, but a check failed, or a motion came out for a request the
  language cannot express. The user got an edit, not what they asked, and no word of warning;
* ``error``: any other exception (its type and message are kept);
* ``setup``: one of the `before` instructions failed, so the case itself never ran.

**Checks.** Each is a TOML table whose ``check`` key names it; all measure joint positions (world,
metres, reported in cm) from forward kinematics, in the character's own frame where they speak of
directions (`motion.body_axes_from_positions`: forward, left; up is +y). A check compares the
edited motion with a reference motion: ``against = "source"`` (motion_0, the clip) or
``"previous"`` (the motion after the `before` instructions; the same as the source without them);
the case's ``reference`` sets the default. Frames are matched through the edits' time warps
(`io.trace.EditTrace`): every frame of the edited motion has a time on the reference's timeline,
so "at the kick" is the same event before and after a retime or a pause.

Moments (``at``, ``from``, ``to``), resolved on the reference:
``"start"`` / ``"middle"`` / ``"end"``; ``{frame = N}``; ``{fraction = 0.5}``; ``{seconds = s}``
(from the start, or from the end when negative); ``{extremum = [JOINT, QUERY]}`` with QUERY one of
``highest lowest furthest_from_body closest_to_body fastest`` (optionally ``after`` / ``before``
another moment); ``{contact = [SIDE, "lands" | "lifts", K]}``: the K-th (1-based; -1 the last) time
that foot lands on / lifts off the floor (the language's contact rule, `constraints.moments.foot_contacts`:
`skeleton.foot_planted` on the foot's lowest joint and the ankle's speed, on the clip's own floor, runs of
at least 0.05 s). Any moment may add ``shift = SECONDS``.

Ranges (``over``): ``"all"`` (the default), ``[MOMENT, MOMENT]`` (both ends included),
``{planted = SIDE}`` (the frames that foot is planted), ``{around = MOMENT, seconds = S}``.

The checks (``min_*`` / ``max_*`` bounds are inclusive; a ``ratio`` is ``[lo, hi]`` on edited over
reference, ``inf`` allowed):

* ``moves``: `joint` at `at` (or averaged `over`) is displaced in `direction` by at least `min_cm`
  (and at most `max_cm`). Directions: ``up down forward backward left right outward inward``
  (outward = away from the midline on the joint's side), ``away_from_body`` / ``toward_body``
  (horizontal distance from the pelvis), or ``toward = JOINT`` / ``away_from = JOINT`` (the distance
  between the two). ``frame = "pelvis"`` measures positions relative to the pelvis. Over a range,
  the mean displacement, or with ``stat = "peak"`` the largest (the edit shows somewhere in it).
* ``faces``: the forward axis of `joint` (head, chest = spine3, pelvis) turns toward ``left right up
  down`` of the body's frame by at least `min_deg` (at most `max_deg`); ``stat`` as for ``moves``.
* ``angle``: the bend of `joint` (knee, elbow: between its two bones; hip: between trunk and thigh;
  0 = straight) changes ``more`` / ``less`` by at least `min_deg`.
* ``relation``: in the edited motion alone, `joint` is ``above`` / ``below`` / ``in_front_of`` /
  ``behind`` `target` (a joint or ``ground``) by at least `min_cm`, or ``near`` it (within
  `max_cm`), averaged over the frames.
* ``amplitude``: the RMS deviation of `joint`'s path from its own straight-line trend over the
  range (``frame = "pelvis"``, the default: relative to the pelvis in the body's axes; or
  ``"world"``), along `axis` (``up forward left``) or in 3D, has `ratio`.
* ``travel``: the pelvis's horizontal distance from the range's first frame to its last has `ratio`.
* ``width``: the distance (horizontal unless ``horizontal = false``) between `joints` = [A, B]
  grows (``more``) or shrinks (``less``) by at least `min_cm`.
* ``duration``: the edited motion's length over the reference's has `ratio`, or grows by
  `added_seconds` = [lo, hi].
* ``segment_duration``: the time from `from` to `to` has `ratio`.
* ``hold``: the edited motion holds still (every joint within 2 cm) for at least `min_seconds`
  over a stretch that meets `at` (within `within` seconds, default 0.25).
* ``fixed``: in the edited motion, `joints` stay within `tol_cm` (default 3) of where they are on the
  range's first frame.
* ``unchanged``: `joints` (joint names or groups: `GROUPS`) keep their positions, relative to the
  pelvis (``frame = "pelvis"``, default) or in the world, within `tol_cm` (default 6) on 90% of
  the frames of the range (a stray frame of infill noise is not a wrong edit).
* ``planted``: where the reference has ``side`` (``left`` / ``right`` / ``both``) planted within
  the range, that foot's joints stay within `tol_cm` (default 3) of where they were, on 90% of
  those frames.
* ``declined``: only for ``expect = "decline"``: the translator must refuse.

`run_phrasings(translator, half, infill)` runs the cases and gives a `PhrasingsReport`
(`table()`, `to_json()`); `meojax eval --task phrasings` prints it.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import logging
import math
import time
import tomllib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io.trace import EditTrace
from ..kinematics.reference import forward_kinematics_np, quat_to_matrix_np
from ..motion import Motion, body_axes_from_positions
from ..constraints.moments import foot_contacts, stretches
from ..infill.config import EDIT_INFILL
from ..skeleton import JOINT_INDEX, SMPL22

log = logging.getLogger(__name__)

CASES_FILE = Path(__file__).with_name("phrasings.toml")
"""The dev and held_out halves."""
BLIND_HALVES = ("fresh", "blind", "unseen", "sealed", "veiled", "hidden", "masked", "unread", "untold", "unsaid",
                "unheard", "unspoken", "unvoiced", "unwritten", "unsung", "unbidden", "unasked", "unprompted",
                "unscripted")
"""The halves written after the rules, in order, each in its file (`half_file`) and run on its own: fresh
after the translator was tuned on dev and held_out, the rest blind, each by a writer who saw neither the
translators, nor the other halves, nor their results (84 cases, 3 plain and 3 hard per kind)."""


def half_file(half: str) -> Path:
    """The file of one of `BLIND_HALVES`: ``phrasings_<half>.toml`` beside this module."""
    return Path(__file__).with_name(f"phrasings_{half}.toml")


KINDS = ("part", "placement", "fix", "timing", "mirror", "size", "travel", "look", "posture", "contact",
         "group", "correction", "compound", "decline")
LEVELS = ("plain", "hard")
ALL_HALVES = ("dev", "held_out")
"""What ``half = "all"`` selects (the `BLIND_HALVES` are each run on their own)."""
HALVES = ALL_HALVES + BLIND_HALVES
OUTCOMES = ("right", "refused", "silent_wrong", "error", "setup")
ALIASES = {"waist": "pelvis", "chest": "spine3", "left_hand": "left_wrist", "right_hand": "right_wrist"}
GROUPS: dict[str, tuple[str, ...]] = {
    "left_arm": ("left_collar", "left_shoulder", "left_elbow", "left_wrist"),
    "right_arm": ("right_collar", "right_shoulder", "right_elbow", "right_wrist"),
    "left_leg": ("left_hip", "left_knee", "left_ankle", "left_foot"),
    "right_leg": ("right_hip", "right_knee", "right_ankle", "right_foot"),
    "spine": ("spine1", "spine2", "spine3", "neck", "head"),
    "root": ("pelvis",),
}
"""Named groups of joints for ``unchanged`` and ``fixed``."""
GROUPS["arms"] = GROUPS["left_arm"] + GROUPS["right_arm"]
GROUPS["legs"] = GROUPS["left_leg"] + GROUPS["right_leg"]
FEET = {"left": ("left_ankle", "left_foot"), "right": ("right_ankle", "right_foot")}
BEND = {"left_knee": ("left_hip", "left_knee", "left_ankle"), "right_knee": ("right_hip", "right_knee", "right_ankle"),
        "left_elbow": ("left_shoulder", "left_elbow", "left_wrist"),
        "right_elbow": ("right_shoulder", "right_elbow", "right_wrist"),
        "left_hip": ("trunk", "left_hip", "left_knee"), "right_hip": ("trunk", "right_hip", "right_knee")}
"""The joints whose bend ``angle`` measures, each as (parent side, joint, child): the bend is 180
degrees less the angle between the two bones ("trunk": pelvis to chest)."""
QUERIES = ("highest", "lowest", "furthest_from_body", "closest_to_body", "fastest")
DIRECTIONS = ("up", "down", "forward", "backward", "left", "right", "outward", "inward", "away_from_body",
              "toward_body")
CHECKS = ("moves", "faces", "angle", "relation", "amplitude", "travel", "width", "duration", "segment_duration",
          "hold", "fixed", "unchanged", "planted", "declined")
SHARE = 0.9
"""`unchanged` and `planted` hold on this share of their frames."""
MIN_CONTACT_SECONDS = 0.05
HOLD_CM = 2.0


class CaseFormatError(ValueError):
    """A case of the data file that does not follow the format (names the case and the problem)."""


# ---------------------------------------------------------------------------------------------- cases


@dataclasses.dataclass(frozen=True)
class Case:
    """One instruction of the benchmark and how its result is judged."""

    id: str
    kind: str
    """One of `KINDS`."""
    level: str
    """``plain`` (one clear request in common words) or ``hard`` (unusual wording, two clauses,
    implicit sides, slang, conversations)."""
    half: str
    """``dev``, ``held_out``, ``fresh``, ``blind``, ``unseen``, ``sealed``, ``veiled``, ``hidden``, ``masked``,
    ``unread``, ``untold``, ``unsaid``, ``unheard``, ``unspoken``, ``unvoiced``, ``unwritten``, ``unsung``,
    ``unbidden``, ``unasked``, ``unprompted`` or ``unscripted``."""
    clip: str
    """The source, as `meojax.load` names it ("deepmimic:kick")."""
    instruction: str
    expect: str
    """``edit`` or ``decline``."""
    checks: tuple[dict[str, Any], ...]
    context: str = ""
    before: tuple[str, ...] = ()
    """Earlier instructions of the same conversation, run first."""
    reference: str = "source"
    """The default reference of the checks: ``source`` (motion_0) or ``previous`` (after `before`)."""
    oracle: tuple[str, ...] = ()
    """Hand-written MEO programs that do what is asked, one per instruction (`before`, then this
    one), for testing the checks themselves; empty where today's language cannot say it."""
    note: str = ""


def load_cases(path: str | Path | None = None) -> tuple[Case, ...]:
    """The cases of `path` (default: the package's `phrasings.toml` and the file of each of
    `BLIND_HALVES`, joined), each checked for its format: known kinds, levels, halves, checks, joints,
    moments, ids used once (CaseFormatError otherwise)."""
    extra = [f for f in map(half_file, BLIND_HALVES) if f.exists()]
    paths = [Path(path)] if path else [CASES_FILE] + extra
    cases, seen = [], set()
    for raw in (raw for p in paths for raw in tomllib.loads(p.read_text("utf-8")).get("case", [])):
        case = _case(raw)
        if case.id in seen:
            raise CaseFormatError(f"case id {case.id!r} is used twice")
        seen.add(case.id)
        cases.append(case)
    return tuple(cases)


def _case(raw: dict) -> Case:
    ident = str(raw.get("id", "?"))

    def need(ok, what):
        if not ok:
            raise CaseFormatError(f"case {ident}: {what}")

    known = {f.name for f in dataclasses.fields(Case)}
    need(not set(raw) - known, f"unknown keys {sorted(set(raw) - known)}")
    for key in ("id", "kind", "level", "half", "clip", "instruction", "expect"):
        need(isinstance(raw.get(key), str) and raw[key], f"'{key}' is missing or not text")
    need(raw["kind"] in KINDS, f"unknown kind {raw['kind']!r}")
    need(raw["level"] in LEVELS, f"unknown level {raw['level']!r}")
    need(raw["half"] in HALVES, f"unknown half {raw['half']!r}")
    need(raw["expect"] in ("edit", "decline"), "expect must be edit or decline")
    need(raw.get("reference", "source") in ("source", "previous"), "reference must be source or previous")
    oracle = raw.get("oracle", ())
    oracle = (oracle,) if isinstance(oracle, str) else tuple(oracle)
    before = tuple(raw.get("before", ()))
    need(not oracle or len(oracle) == len(before) + 1, "oracle needs one program per instruction (before + this)")
    checks = tuple(raw.get("checks", ()))
    need(bool(checks), "no checks")
    if raw["expect"] == "decline":
        need([c.get("check") for c in checks] == ["declined"], "a decline case has the one check `declined`")
    for c in checks:
        try:
            validate_check(c)
        except CaseFormatError as error:
            raise CaseFormatError(f"case {ident}: {error}") from None
    return Case(id=raw["id"], kind=raw["kind"], level=raw["level"], half=raw["half"], clip=raw["clip"],
                instruction=raw["instruction"], expect=raw["expect"], checks=checks,
                context=raw.get("context", ""), before=before, reference=raw.get("reference", "source"),
                oracle=oracle, note=raw.get("note", ""))


def _joint(name) -> str:
    if not isinstance(name, str):
        raise CaseFormatError(f"a joint must be a name, got {name!r}")
    name = ALIASES.get(name, name)
    if name not in JOINT_INDEX:
        raise CaseFormatError(f"unknown joint {name!r}")
    return name


def _joints(names) -> tuple[str, ...]:
    names = [names] if isinstance(names, str) else list(names)
    out: list[str] = []
    for n in names:
        out.extend(GROUPS[n] if n in GROUPS else (_joint(n),))
    return tuple(out)


_CHECK_KEYS = {"check", "against", "at", "over", "joint", "joints", "direction", "toward", "away_from", "min_cm",
               "max_cm", "frame", "min_deg", "max_deg", "relation", "target", "axis", "ratio", "horizontal",
               "added_seconds", "from", "to", "min_seconds", "within", "tol_cm", "side", "stat", "why"}


def validate_check(c: dict) -> None:
    """CaseFormatError unless `c` is a check of the vocabulary with the keys it needs, its joints and
    moments named as the module docstring says (moments are resolved only on a motion)."""
    def need(ok, what):
        if not ok:
            raise CaseFormatError(f"check {c.get('check')!r}: {what}")

    need(isinstance(c, dict), "a check is a table")
    kind = c.get("check")
    need(kind in CHECKS, f"unknown check (known: {', '.join(CHECKS)})")
    need(not set(c) - _CHECK_KEYS, f"unknown keys {sorted(set(c) - _CHECK_KEYS)}")
    need(c.get("against", "source") in ("source", "previous"), "against must be source or previous")
    need(not ("at" in c and "over" in c), "at or over, not both")
    if "at" in c:
        _check_moment(c["at"])
    if "over" in c:
        _check_range(c["over"])
    for key in ("from", "to"):
        if key in c:
            _check_moment(c[key])
    if "ratio" in c:
        r = c["ratio"]
        need(isinstance(r, list) and len(r) == 2 and r[0] <= r[1], "ratio is [lo, hi]")
    if kind in ("moves", "faces", "angle", "relation", "amplitude"):
        _joint(c.get("joint"))
    if kind == "moves":
        n = sum(k in c for k in ("direction", "toward", "away_from"))
        need(n == 1, "one of direction, toward, away_from")
        if "direction" in c:
            need(c["direction"] in DIRECTIONS, f"direction is one of {DIRECTIONS}")
        else:
            _joint(c.get("toward", c.get("away_from")))
        need("min_cm" in c or "max_cm" in c, "min_cm or max_cm")
    elif kind == "faces":
        need(c.get("direction") in ("left", "right", "up", "down"), "direction is left, right, up or down")
        need("min_deg" in c, "min_deg")
    elif kind == "angle":
        need(_joint(c["joint"]) in BEND, f"angle measures {', '.join(BEND)}")
        need(c.get("direction") in ("more", "less") and "min_deg" in c, "direction more/less and min_deg")
    elif kind == "relation":
        need(c.get("relation") in ("above", "below", "in_front_of", "behind", "near"), "unknown relation")
        if c.get("target") != "ground":
            _joint(c.get("target"))
        need(("max_cm" in c) if c["relation"] == "near" else ("min_cm" in c), "near takes max_cm, the rest min_cm")
    elif kind == "amplitude":
        need("ratio" in c, "ratio")
        need(c.get("axis") in (None, "up", "forward", "left"), "axis is up, forward or left")
        need(c.get("frame", "pelvis") in ("pelvis", "world"), "frame is pelvis or world")
    elif kind == "travel":
        need("ratio" in c, "ratio")
    elif kind == "width":
        need(len(_joints(c.get("joints", ()))) == 2, "joints = [A, B]")
        need(c.get("direction") in ("more", "less") and "min_cm" in c, "direction more/less and min_cm")
    elif kind == "duration":
        need(("ratio" in c) != ("added_seconds" in c), "ratio or added_seconds")
    elif kind == "segment_duration":
        need("from" in c and "to" in c and "ratio" in c, "from, to and ratio")
    elif kind == "hold":
        need("at" in c and "min_seconds" in c, "at and min_seconds")
    elif kind in ("fixed", "unchanged"):
        need(bool(_joints(c.get("joints", ()))), "joints")
        need(c.get("frame", "pelvis") in ("pelvis", "world"), "frame is pelvis or world")
    elif kind == "planted":
        need(c.get("side") in ("left", "right", "both"), "side is left, right or both")


def _check_moment(m) -> None:
    if isinstance(m, str):
        if m not in ("start", "middle", "end"):
            raise CaseFormatError(f"unknown moment {m!r}")
        return
    if not isinstance(m, dict):
        raise CaseFormatError(f"a moment is a word or a table, got {m!r}")
    rest = set(m) - {"shift", "after", "before"}
    if len(rest) != 1 or not rest <= {"frame", "fraction", "seconds", "extremum", "contact"}:
        raise CaseFormatError(f"a moment has one of frame, fraction, seconds, extremum, contact: {m!r}")
    if "extremum" in m:
        joint, query = m["extremum"]
        _joint(joint)
        if query not in QUERIES:
            raise CaseFormatError(f"unknown query {query!r}")
    if "contact" in m:
        side, event, k = m["contact"]
        if side not in FEET or event not in ("lands", "lifts") or not isinstance(k, int) or k == 0:
            raise CaseFormatError(f"contact is [left|right, lands|lifts, K]: {m!r}")
    for key in ("after", "before"):
        if key in m:
            _check_moment(m[key])


def _check_range(r) -> None:
    if r == "all":
        return
    if isinstance(r, list) and len(r) == 2:
        _check_moment(r[0])
        _check_moment(r[1])
        return
    if isinstance(r, dict) and set(r) == {"planted"} and r["planted"] in FEET:
        return
    if isinstance(r, dict) and set(r) == {"around", "seconds"}:
        _check_moment(r["around"])
        return
    raise CaseFormatError(f"a range is 'all', [M1, M2], {{planted = SIDE}} or {{around = M, seconds = S}}: {r!r}")


# ---------------------------------------------------------------------------------------------- measuring


@dataclasses.dataclass(frozen=True, eq=False)
class View:
    """A motion as the checks measure it: world joint positions and rotations, the body's axes,
    which feet are planted."""

    motion: Motion
    positions: np.ndarray
    """(frames, 22, 3) metres."""
    rotations: np.ndarray
    """(frames, 22, 3, 3) world rotations."""
    forward: np.ndarray
    """(frames, 3) horizontal unit vectors."""
    left: np.ndarray
    planted: dict[str, np.ndarray]
    """Side -> (frames,) bool."""

    @property
    def num_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def fps(self) -> float:
        return float(self.motion.fps)

    @classmethod
    def of(cls, motion: Motion) -> "View":
        q = np.asarray(motion.rotations, np.float64)
        R, P = forward_kinematics_np(SMPL22, quat_to_matrix_np(q / np.linalg.norm(q, axis=-1, keepdims=True)),
                                     np.asarray(motion.root, np.float64))
        forward, left = body_axes_from_positions(P)
        # the language's own contact rule (`when F lands` reads it): the planted-foot rule, on the
        # clip's own floor where its feet never come down to the standard height (the DeepMimic jump's
        # toes stay 5 cm up: by the standard height alone it would take off in the crouch)
        planted = {}
        for side, (ankle, foot) in FEET.items():
            planted[side] = _drop_short(foot_contacts(P, ankle, float(motion.fps)),
                                        max(1, round(MIN_CONTACT_SECONDS * float(motion.fps))))
        return cls(motion, P, R, forward, left, planted)

    def joint(self, name: str) -> np.ndarray:
        return self.positions[:, JOINT_INDEX[_joint(name)]]


def _drop_short(mask: np.ndarray, n: int) -> np.ndarray:
    out = mask.copy()
    for a, b in stretches(mask):
        if b - a + 1 < n:
            out[a:b + 1] = False
    return out


def source_times(trace: EditTrace, num_frames: int) -> np.ndarray:
    """(num_frames,) the time on motion_0's timeline that each frame of a motion with this trace
    shows (the warps composed, last first, by linear interpolation)."""
    g = np.arange(num_frames, dtype=np.float64)
    for warp in reversed(trace.warps):
        w = np.asarray(warp, np.float64)
        g = np.interp(g, np.arange(len(w)), w)
    return g


@dataclasses.dataclass(frozen=True, eq=False)
class Pairing:
    """A reference motion and the edited motion, with the frames of one matched to the other."""

    ref: View
    edit: View
    tau: np.ndarray
    """(edited frames,) each edited frame's time on the reference's timeline."""

    @classmethod
    def of(cls, ref: View, ref_trace: EditTrace, edit: View, edit_trace: EditTrace) -> "Pairing":
        g_ref = source_times(ref_trace, ref.num_frames)
        g_edit = source_times(edit_trace, edit.num_frames)
        tau = np.interp(g_edit, np.maximum.accumulate(g_ref), np.arange(ref.num_frames, dtype=np.float64))
        return cls(ref, edit, tau)

    def to_edit(self, frames) -> np.ndarray:
        """The edited frame each reference frame became: the first whose time reaches it."""
        f = np.atleast_1d(np.asarray(frames, np.float64))
        return np.minimum(np.searchsorted(self.tau, f - 1e-6, side="left"), self.edit.num_frames - 1)

    def span(self, frames: np.ndarray) -> np.ndarray:
        """The edited frames from the first reference frame's to the last's."""
        u = self.to_edit([frames.min(), frames.max()])
        return np.arange(u[0], u[1] + 1)

    def ref_on_edit(self, values: np.ndarray, frames: np.ndarray) -> np.ndarray:
        """Reference `values` (frames, ...) at the times of edited `frames`, linearly interpolated."""
        t = np.clip(self.tau[frames], 0, len(values) - 1)
        i0 = np.clip(np.floor(t).astype(int), 0, max(len(values) - 2, 0))
        i1 = np.minimum(i0 + 1, len(values) - 1)
        w = (t - i0).reshape((-1,) + (1,) * (values.ndim - 1))
        return values[i0] * (1 - w) + values[i1] * w


def resolve_moment(view: View, m) -> int:
    """The reference frame a moment names (see the module docstring)."""
    T = view.num_frames
    if isinstance(m, str):
        frame = {"start": 0, "middle": T // 2, "end": T - 1}[m]
    elif "frame" in m:
        frame = int(m["frame"])
    elif "fraction" in m:
        frame = round(float(m["fraction"]) * (T - 1))
    elif "seconds" in m:
        s = float(m["seconds"])
        frame = round(s * view.fps) if s >= 0 else T - 1 + round(s * view.fps)
    elif "extremum" in m:
        joint, query = m["extremum"]
        lo = resolve_moment(view, m["after"]) + 1 if "after" in m else 0
        hi = resolve_moment(view, m["before"]) - 1 if "before" in m else T - 1
        if hi < lo:
            raise ValueError(f"no frames for {m}")
        frame = lo + int(np.argmax(_query(view, _joint(joint), query)[lo:hi + 1]))
    else:
        side, event, k = m["contact"]
        runs = stretches(view.planted[side])
        events = [a for a, _ in runs if a > 0] if event == "lands" else [b + 1 for _, b in runs if b < T - 1]
        if "after" in m:
            after = resolve_moment(view, m["after"])
            events = [e for e in events if e > after]
        if len(events) < abs(k):
            raise ValueError(f"the {side} foot {event} {len(events)} times, not {abs(k)}")
        frame = events[k - 1 if k > 0 else k]
    frame += round(float(m.get("shift", 0.0)) * view.fps) if isinstance(m, dict) else 0
    if not 0 <= frame < T:
        raise ValueError(f"moment {m} is frame {frame}, outside 0-{T - 1}")
    return frame


def _query(view: View, joint: str, query: str) -> np.ndarray:
    """A score per frame whose largest value is the frame the query picks (earliest on ties)."""
    P = view.joint(joint)
    if query == "highest":
        return P[:, 1]
    if query == "lowest":
        return -P[:, 1]
    if query == "fastest":
        return np.linalg.norm(np.gradient(P, axis=0), axis=-1)
    d = np.linalg.norm((P - view.joint("pelvis"))[:, [0, 2]], axis=-1)
    return d if query == "furthest_from_body" else -d


def resolve_range(view: View, r) -> np.ndarray:
    """The reference frames a range names, sorted."""
    T = view.num_frames
    if r is None or r == "all":
        return np.arange(T)
    if isinstance(r, list):
        a, b = resolve_moment(view, r[0]), resolve_moment(view, r[1])
        if b < a:
            raise ValueError(f"range {r} runs backwards ({a} to {b})")
        return np.arange(a, b + 1)
    if "planted" in r:
        frames = np.flatnonzero(view.planted[r["planted"]])
        if not len(frames):
            raise ValueError(f"the {r['planted']} foot is never planted")
        return frames
    c, n = resolve_moment(view, r["around"]), round(float(r["seconds"]) * view.fps)
    return np.arange(max(0, c - n), min(T, c + n + 1))


def _frames(view: View, c: dict) -> np.ndarray:
    return np.array([resolve_moment(view, c["at"])]) if "at" in c else resolve_range(view, c.get("over"))


# ---------------------------------------------------------------------------------------------- checks


@dataclasses.dataclass(frozen=True)
class CheckResult:
    """One check on one edited motion."""

    check: str
    """The check as written, compactly."""
    passed: bool
    measured: str
    """What was measured, in words and numbers ("right_wrist up 3.1 cm (at least 5)")."""


def describe(c: dict) -> str:
    """A check as one line of text (its keys, `why` left out)."""
    def text(v):
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k}={text(x)}" for k, x in v.items()) + "}"
        if isinstance(v, list):
            return "[" + ", ".join(text(x) for x in v) + "]"
        return str(v)
    return c["check"] + " " + " ".join(f"{k}={text(v)}" for k, v in c.items() if k not in ("check", "why"))


def _bounds(value: float, lo: float | None, hi: float | None) -> bool:
    return (lo is None or value >= lo - 1e-9) and (hi is None or value <= hi + 1e-9)


def _bound_text(lo, hi, unit) -> str:
    if lo is not None and hi is not None:
        return f"{lo:g}-{hi:g}{unit}"
    return f"at least {lo:g}{unit}" if lo is not None else f"at most {hi:g}{unit}"


def evaluate_check(c: dict, pair: Pairing) -> CheckResult:
    """One check of the vocabulary on a reference/edited pair (not `declined`)."""
    try:
        passed, measured = _MEASURES[c["check"]](c, pair)
    except ValueError as error:  # a moment the reference does not have: the check cannot pass
        passed, measured = False, f"cannot measure: {error}"
    return CheckResult(describe(c), bool(passed), measured)


def _moves(c, p: Pairing):
    R, E = p.ref, p.edit
    frames = _frames(R, c)
    u = p.to_edit(frames)
    j = _joint(c["joint"])
    rel = c.get("frame", "world") == "pelvis"
    a, b = R.joint(j)[frames], E.joint(j)[u]
    if rel:
        a, b = a - R.joint("pelvis")[frames], b - E.joint("pelvis")[u]
    d = b - a
    if "toward" in c or "away_from" in c:
        t = _joint(c.get("toward", c.get("away_from")))
        da = np.linalg.norm(R.joint(j)[frames] - R.joint(t)[frames], axis=-1)
        db = np.linalg.norm(E.joint(j)[u] - E.joint(t)[u], axis=-1)
        value, what = ((da - db) if "toward" in c else (db - da)), ("toward " + t if "toward" in c else "away from " + t)
    else:
        direction = c["direction"]
        what = direction
        up = np.array([0.0, 1.0, 0.0])
        if direction in ("away_from_body", "toward_body"):
            ha = np.linalg.norm((R.joint(j)[frames] - R.joint("pelvis")[frames])[:, [0, 2]], axis=-1)
            hb = np.linalg.norm((E.joint(j)[u] - E.joint("pelvis")[u])[:, [0, 2]], axis=-1)
            value = (hb - ha) if direction == "away_from_body" else (ha - hb)
        else:
            if direction in ("outward", "inward"):
                side = 1.0 if j.startswith("left") else -1.0 if j.startswith("right") else 0.0
                if side == 0.0:
                    raise ValueError(f"{j} has no side for {direction}")
                axis = R.left[frames] * (side if direction == "outward" else -side)
            else:
                axis = {"up": up, "down": -up}.get(direction)
                if axis is None:
                    base = R.forward[frames] if direction in ("forward", "backward") else R.left[frames]
                    axis = base if direction in ("forward", "left") else -base
            value = (d * axis).sum(-1)
    cm = _stat(value, c) * 100
    lo, hi = c.get("min_cm"), c.get("max_cm")
    return _bounds(cm, lo, hi), f"{j} {what} {cm:.1f} cm ({_bound_text(lo, hi, ' cm')})"


def _stat(values: np.ndarray, c: dict) -> float:
    """The mean of per-frame values, or with ``stat = "peak"`` the largest."""
    return float(np.max(values) if c.get("stat", "mean") == "peak" else np.mean(values))


def _facing(view: View, j: str, frames: np.ndarray, axes_view: View, axes_frames: np.ndarray):
    f = view.rotations[frames, JOINT_INDEX[j]] @ np.array([0.0, 0.0, 1.0])
    fwd, left = axes_view.forward[axes_frames], axes_view.left[axes_frames]
    yaw = np.degrees(np.arctan2((f * left).sum(-1), (f * fwd).sum(-1)))
    pitch = np.degrees(np.arcsin(np.clip(f[:, 1], -1, 1)))
    return yaw, pitch


def _faces(c, p: Pairing):
    frames = _frames(p.ref, c)
    u = p.to_edit(frames)
    j = _joint(c["joint"])
    ya, pa = _facing(p.ref, j, frames, p.ref, frames)
    yb, pb = _facing(p.edit, j, u, p.ref, frames)
    dyaw = (yb - ya + 180) % 360 - 180
    value = {"left": dyaw, "right": -dyaw, "up": pb - pa, "down": pa - pb}[c["direction"]]
    deg = _stat(value, c)
    lo, hi = c.get("min_deg"), c.get("max_deg")
    return _bounds(deg, lo, hi), f"{j} turns {c['direction']} {deg:.1f} deg ({_bound_text(lo, hi, ' deg')})"


def bend(view: View, joint: str) -> np.ndarray:
    """(frames,) degrees of bend at `joint` (`BEND`): 0 where its two bones are in line."""
    a, b, c = BEND[_joint(joint)]
    if a == "trunk":
        u = view.joint("spine3") - view.joint("pelvis")
    else:
        u = view.joint(a) - view.joint(b)
    v = view.joint(c) - view.joint(b)
    cos = (u * v).sum(-1) / np.maximum(np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1), 1e-9)
    return 180.0 - np.degrees(np.arccos(np.clip(cos, -1, 1)))


def _angle(c, p: Pairing):
    frames = _frames(p.ref, c)
    u = p.to_edit(frames)
    j = _joint(c["joint"])
    d = float(np.mean(bend(p.edit, j)[u] - bend(p.ref, j)[frames]))
    value = d if c["direction"] == "more" else -d
    lo, hi = c.get("min_deg"), c.get("max_deg")
    return _bounds(value, lo, hi), f"{j} bends {c['direction']} by {value:.1f} deg ({_bound_text(lo, hi, ' deg')})"


def _relation(c, p: Pairing):
    u = p.to_edit(_frames(p.ref, c))
    E = p.edit
    j, rel = _joint(c["joint"]), c["relation"]
    J = E.joint(j)[u]
    T = J * [1.0, 0.0, 1.0] if c["target"] == "ground" else E.joint(_joint(c["target"]))[u]
    d = J - T
    if rel == "near":
        value = np.linalg.norm(d, axis=-1)
    elif rel in ("above", "below"):
        value = d[:, 1] * (1 if rel == "above" else -1)
    else:
        value = (d * E.forward[u]).sum(-1) * (1 if rel == "in_front_of" else -1)
    cm = float(np.mean(value)) * 100
    lo, hi = c.get("min_cm"), c.get("max_cm")
    return _bounds(cm, lo, hi), f"{j} {rel} {c['target']}: {cm:.1f} cm ({_bound_text(lo, hi, ' cm')})"


def _path(view: View, j: str, frames: np.ndarray, frame: str, axis: str | None) -> np.ndarray:
    P = view.joint(j)[frames]
    if frame == "pelvis":
        P = P - view.joint("pelvis")[frames]
        basis = np.stack([view.left[frames], np.broadcast_to([0.0, 1.0, 0.0], P.shape), view.forward[frames]], 1)
        P = np.einsum("tij,tj->ti", basis, P)  # (left, up, forward)
        if axis is not None:
            return P[:, ["left", "up", "forward"].index(axis)][:, None]
        return P
    if axis is None:
        return P
    if axis == "up":
        return P[:, 1:2]
    base = view.forward if axis == "forward" else view.left
    return (P * base[frames]).sum(-1)[:, None]


def amplitude(path: np.ndarray) -> float:
    """RMS distance of a (frames, d) path from its least-squares straight line."""
    n = len(path)
    if n < 3:
        return 0.0
    t = np.arange(n, dtype=np.float64)
    A = np.stack([np.ones(n), t], 1)
    coef, *_ = np.linalg.lstsq(A, path, rcond=None)
    return float(np.sqrt(((path - A @ coef) ** 2).sum(-1).mean()))


def _ratio_ok(value: float, ratio) -> bool:
    return _bounds(value, float(ratio[0]), float(ratio[1]))


def _ratio_text(ratio) -> str:
    lo, hi = float(ratio[0]), float(ratio[1])
    return f"at least {lo:g}x" if math.isinf(hi) else f"at most {hi:g}x" if lo <= 0 else f"{lo:g}-{hi:g}x"


def _amplitude(c, p: Pairing):
    frames = _frames(p.ref, c)
    span = p.span(frames)
    j, frame, axis = _joint(c["joint"]), c.get("frame", "pelvis"), c.get("axis")
    a = amplitude(_path(p.ref, j, frames, frame, axis))
    b = amplitude(_path(p.edit, j, span, frame, axis))
    r = b / max(a, 1e-9)
    return _ratio_ok(r, c["ratio"]), (f"{j} amplitude {a * 100:.1f} -> {b * 100:.1f} cm, {r:.2f}x "
                                      f"({_ratio_text(c['ratio'])})")


def _travel(c, p: Pairing):
    frames = _frames(p.ref, c)
    span = p.span(frames)

    def dist(view, f):
        P = view.joint("pelvis")
        return float(np.linalg.norm((P[f[-1]] - P[f[0]])[[0, 2]]))
    a, b = dist(p.ref, frames), dist(p.edit, span)
    r = b / max(a, 1e-9)
    return _ratio_ok(r, c["ratio"]), f"travel {a:.2f} -> {b:.2f} m, {r:.2f}x ({_ratio_text(c['ratio'])})"


def _width(c, p: Pairing):
    frames = _frames(p.ref, c)
    u = p.to_edit(frames)
    ja, jb = _joints(c["joints"])
    keep = [0, 2] if c.get("horizontal", True) else [0, 1, 2]

    def w(view, f):
        return float(np.mean(np.linalg.norm((view.joint(ja)[f] - view.joint(jb)[f])[:, keep], axis=-1))) * 100
    a, b = w(p.ref, frames), w(p.edit, u)
    d = (b - a) if c["direction"] == "more" else (a - b)
    lo, hi = c.get("min_cm"), c.get("max_cm")
    return _bounds(d, lo, hi), (f"{ja}-{jb} {a:.1f} -> {b:.1f} cm, {c['direction']} by {d:.1f} "
                                f"({_bound_text(lo, hi, ' cm')})")


def _duration(c, p: Pairing):
    a, b = p.ref.num_frames / p.ref.fps, p.edit.num_frames / p.edit.fps
    if "ratio" in c:
        return _ratio_ok(b / a, c["ratio"]), f"length {a:.2f} -> {b:.2f} s, {b / a:.2f}x ({_ratio_text(c['ratio'])})"
    lo, hi = c["added_seconds"]
    return _bounds(b - a, lo, hi), f"length {a:.2f} -> {b:.2f} s, {b - a:+.2f} s ({lo:g} to {hi:g} s)"


def _segment_duration(c, p: Pairing):
    f0, f1 = resolve_moment(p.ref, c["from"]), resolve_moment(p.ref, c["to"])
    if f1 <= f0:
        raise ValueError(f"the segment {f0}-{f1} is empty")
    u0, u1 = p.to_edit([f0, f1])
    r = (u1 - u0) / (f1 - f0)
    return _ratio_ok(r, c["ratio"]), f"frames {f0}-{f1} took {f1 - f0} -> {u1 - u0} frames, {r:.2f}x ({_ratio_text(c['ratio'])})"


def _hold(c, p: Pairing):
    E = p.edit
    at = int(p.to_edit([resolve_moment(p.ref, c["at"])])[0])
    within = round(float(c.get("within", 0.25)) * E.fps)
    P = E.positions
    best = 0
    for s in range(max(0, at - within - round(c["min_seconds"] * E.fps) - 1), min(E.num_frames, at + within + 1)):
        e = s
        while e + 1 < E.num_frames and np.linalg.norm(P[e + 1] - P[s], axis=-1).max() <= HOLD_CM / 100:
            e += 1
        if e >= at - within:
            best = max(best, e - s)
    seconds = best / E.fps
    return seconds >= c["min_seconds"] - 1e-9, f"held {seconds:.2f} s near frame {at} (at least {c['min_seconds']:g} s)"


def _fixed(c, p: Pairing):
    span = p.span(_frames(p.ref, c))
    joints = _joints(c["joints"])
    tol = float(c.get("tol_cm", 3.0))
    P = p.edit.positions[span][:, [JOINT_INDEX[j] for j in joints]]
    drift = float(np.linalg.norm(P - P[:1], axis=-1).max()) * 100
    return drift <= tol, f"{', '.join(joints)} drift up to {drift:.1f} cm (at most {tol:g})"


def _unchanged(c, p: Pairing):
    span = p.span(_frames(p.ref, c))
    joints = _joints(c["joints"])
    idx = [JOINT_INDEX[j] for j in joints]
    tol = float(c.get("tol_cm", 6.0))
    a = p.ref_on_edit(p.ref.positions, span)
    b = p.edit.positions[span]
    if c.get("frame", "pelvis") == "pelvis":
        a, b = a - a[:, :1], b - b[:, :1]
    err = np.linalg.norm(b[:, idx] - a[:, idx], axis=-1)  # (frames, joints)
    per_frame = err.max(-1)
    value = float(np.quantile(per_frame, SHARE)) * 100
    worst = joints[int(np.argmax(err.max(0)))]
    return value <= tol, f"{c['joints']} moved {value:.1f} cm on {SHARE:.0%} of frames (worst {worst}; at most {tol:g})"


def _planted(c, p: Pairing):
    frames = _frames(p.ref, c)
    tol = float(c.get("tol_cm", 3.0))
    sides = ("left", "right") if c["side"] == "both" else (c["side"],)
    errs = []
    for side in sides:
        f = frames[p.ref.planted[side][frames]]
        if not len(f):
            continue
        u = p.to_edit(f)
        idx = [JOINT_INDEX[j] for j in FEET[side]]
        errs.append(np.linalg.norm(p.edit.positions[u][:, idx] - p.ref.positions[f][:, idx], axis=-1).max(-1))
    if not errs:
        raise ValueError(f"no planted {c['side']} foot in the range")
    value = float(np.quantile(np.concatenate(errs), SHARE)) * 100
    return value <= tol, f"planted {c['side']} foot moved {value:.1f} cm on {SHARE:.0%} of its frames (at most {tol:g})"


_MEASURES: dict[str, Callable[[dict, Pairing], tuple[bool, str]]] = {
    "moves": _moves, "faces": _faces, "angle": _angle, "relation": _relation, "amplitude": _amplitude,
    "travel": _travel, "width": _width, "duration": _duration, "segment_duration": _segment_duration,
    "hold": _hold, "fixed": _fixed, "unchanged": _unchanged, "planted": _planted,
}


@dataclasses.dataclass(frozen=True, eq=False)
class Version:
    """A motion of a case's session and its trace from motion_0."""

    motion: Motion
    trace: EditTrace = EditTrace()


def evaluate_checks(case: Case, source: Version, previous: Version, edited: Version) -> tuple[CheckResult, ...]:
    """Every check of `case` (an edit case) on the edited motion, each against its reference."""
    views = {"source": View.of(source.motion),
             "previous": View.of(previous.motion) if previous is not source else None}
    views["previous"] = views["previous"] or views["source"]
    traces = {"source": source.trace, "previous": previous.trace}
    edit_view = View.of(edited.motion)
    pairs: dict[str, Pairing] = {}
    out = []
    for c in case.checks:
        against = c.get("against", case.reference)
        if against not in pairs:
            pairs[against] = Pairing.of(views[against], traces[against], edit_view, edited.trace)
        out.append(evaluate_check(c, pairs[against]))
    return tuple(out)


# ---------------------------------------------------------------------------------------------- running


@dataclasses.dataclass(frozen=True)
class CaseResult:
    """One case through one translator."""

    id: str
    kind: str
    level: str
    half: str
    instruction: str
    expect: str
    outcome: str
    """One of `OUTCOMES`."""
    checks: tuple[CheckResult, ...] = ()
    programs: tuple[str, ...] = ()
    """The programs the session ran, `before` first."""
    message: str = ""
    """The refusal's or error's text (type and message for an error)."""
    seconds: float = 0.0

    @property
    def failed(self) -> tuple[CheckResult, ...]:
        return tuple(c for c in self.checks if not c.passed)

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["checks"] = [dataclasses.asdict(c) for c in self.checks]
        return d


class _Scripted:
    """A translator that answers with given programs, in order (to run a case's oracle)."""

    def __init__(self, programs: Sequence[str]):
        self.programs = list(programs)

    def translate(self, request, feedback) -> str:
        return self.programs.pop(0)


_CLIPS: dict[str, Motion] = {}


def _clip(name: str) -> Motion:
    if name not in _CLIPS:
        from ..io import load
        _CLIPS[name] = load(name)
    return _CLIPS[name]


def run_case(case: Case, translator=None, infill: Any = EDIT_INFILL, *, programs: Sequence[str] | None = None,
             seed: int = 0) -> CaseResult:
    """Run `case` in a fresh session with `translator` (or, given `programs`, with those programs
    for its instructions, `before` first) and judge it."""
    from ..errors import TranslationError
    from ..session import Session

    started = time.perf_counter()
    if programs is not None:
        translator = _Scripted(programs)
    base = dict(id=case.id, kind=case.kind, level=case.level, half=case.half, instruction=case.instruction,
                expect=case.expect)
    source = Version(_clip(case.clip))
    session = Session(source.motion, context=case.context, translator=translator, infill=infill, seed=seed)
    ran: list[str] = []
    previous = source
    for said in case.before:
        try:
            step = session.edit(said)
        except Exception as error:  # noqa: BLE001 - any failure of setup is reported as one
            return CaseResult(**base, outcome="setup", programs=tuple(ran), message=f"{said!r}: {_what(error)}",
                              seconds=time.perf_counter() - started)
        ran.append(step.program)
        previous = Version(step.motion, step.trace)
    try:
        step = session.edit(case.instruction)
    except TranslationError as error:
        outcome = "right" if case.expect == "decline" else "refused"
        return CaseResult(**base, outcome=outcome, programs=tuple(ran), message=str(error),
                          seconds=time.perf_counter() - started)
    except Exception as error:  # noqa: BLE001 - the benchmark reports every other failure as an error
        return CaseResult(**base, outcome="error", programs=tuple(ran), message=_what(error),
                          seconds=time.perf_counter() - started)
    ran.append(step.program)
    if case.expect == "decline":
        return CaseResult(**base, outcome="silent_wrong", programs=tuple(ran),
                          message="an edit came out for a request the language cannot express",
                          seconds=time.perf_counter() - started)
    checks = evaluate_checks(case, source, previous, Version(step.motion, step.trace))
    outcome = "right" if all(c.passed for c in checks) else "silent_wrong"
    return CaseResult(**base, outcome=outcome, checks=checks, programs=tuple(ran),
                      seconds=time.perf_counter() - started)


def _what(error: BaseException) -> str:
    return f"{type(error).__name__}: {error}"


@dataclasses.dataclass(frozen=True)
class PhrasingsReport:
    """The results of a run, with the table `meojax eval --task phrasings` prints."""

    results: tuple[CaseResult, ...]
    translator: str
    infill: str
    half: str
    seconds: float

    def counts(self, **where) -> dict[str, int]:
        """Outcome -> number of cases, over the results whose fields equal `where`'s."""
        sel = [r for r in self.results if all(getattr(r, k) == v for k, v in where.items())]
        out = {o: 0 for o in OUTCOMES}
        for r in sel:
            out[r.outcome] += 1
        out["n"] = len(sel)
        return out

    def table(self) -> str:
        """Per kind and level, then per half and in all: right / refused / silent wrong / error
        (and failed setups) of n; then every silent wrong edit with its failed checks."""
        head = f"{'kind':<12} {'level':<6} {'right':>6} {'refused':>8} {'silent':>7} {'error':>6} {'setup':>6} {'n':>4}"
        lines = [f"phrasings benchmark: translator {self.translator}, infill {self.infill}, half {self.half}, "
                 f"{len(self.results)} cases in {self.seconds:.0f} s", head, "-" * len(head)]

        def row(label, level, c):
            lines.append(f"{label:<12} {level:<6} {c['right']:>6} {c['refused']:>8} {c['silent_wrong']:>7} "
                         f"{c['error']:>6} {c['setup']:>6} {c['n']:>4}")
        for kind in KINDS:
            for level in LEVELS:
                c = self.counts(kind=kind, level=level)
                if c["n"]:
                    row(kind, level, c)
        lines.append("-" * len(head))
        for half in HALVES:
            for level in LEVELS:
                c = self.counts(half=half, level=level)
                if c["n"]:
                    row(half, level, c)
            c = self.counts(half=half)
            if c["n"]:
                row(half, "all", c)
        row("total", "all", self.counts())
        wrong = [r for r in self.results if r.outcome == "silent_wrong"]
        if wrong:
            lines.append("")
            lines.append(f"silent wrong edits ({len(wrong)}):")
            for r in wrong:
                lines.append(f"  {r.id} [{r.kind}/{r.level}/{r.half}] {r.instruction!r}")
                for c in r.failed:
                    lines.append(f"      failed: {c.check}: {c.measured}")
                if not r.checks:
                    lines.append(f"      {r.message}")
        errors = [r for r in self.results if r.outcome in ("error", "setup")]
        if errors:
            lines.append("")
            lines.append(f"errors and failed setups ({len(errors)}):")
            for r in errors:
                lines.append(f"  {r.id} [{r.outcome}] {r.instruction!r}: {r.message[:300]}")
        return "\n".join(lines)

    def to_json(self) -> dict:
        return {"translator": self.translator, "infill": self.infill, "half": self.half, "seconds": self.seconds,
                "counts": {"all": self.counts(), **{h: self.counts(half=h) for h in HALVES}},
                "cases": [r.to_json() for r in self.results]}


def select(cases: Sequence[Case], half: str = "all") -> tuple[Case, ...]:
    """The cases of one of `HALVES`, or "all": dev and held_out."""
    if half not in ("all",) + HALVES:
        raise ValueError(f"half is {', '.join(HALVES)} or all, not {half!r}")
    return tuple(c for c in cases if c.half == half or (half == "all" and c.half in ALL_HALVES))


def run_phrasings(translator=None, half: str = "all", infill: Any = EDIT_INFILL, *,
                  cases: Sequence[Case] | None = None, pattern: str | None = None, seed: int = 0,
                  progress: Callable[[CaseResult], None] | None = None) -> PhrasingsReport:
    """Run the benchmark's cases of `half` (all: dev and held_out; or one of `HALVES`) through
    `translator` (None: the offline one) with the `infill` engine (the edits' default unless given);
    `pattern`: only the ids that match this glob ("look-*"). Logs a line per case (logger
    ``meojax.evaluation.phrasings``) and calls `progress` with each result."""
    if translator is None:
        from ..translate.offline import OfflineTranslator
        translator = OfflineTranslator()
    chosen = select(cases if cases is not None else load_cases(), half)
    if pattern:
        chosen = tuple(c for c in chosen if fnmatch.fnmatchcase(c.id, pattern))
    started = time.perf_counter()
    results = []
    for k, case in enumerate(chosen, 1):
        r = run_case(case, translator, infill, seed=seed)
        results.append(r)
        log.info("[%d/%d] %s %s (%.1f s)%s", k, len(chosen), case.id, r.outcome, r.seconds,
                 "".join(f"; failed {c.check}: {c.measured}" for c in r.failed))
        if progress is not None:
            progress(r)
    name = type(translator).__name__
    return PhrasingsReport(tuple(results), name, infill if isinstance(infill, str) else type(infill).__name__, half,
                           time.perf_counter() - started)

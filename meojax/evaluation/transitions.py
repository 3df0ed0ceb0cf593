"""The edit-transition benchmark: edited windows against real windows of the same event.

An edit's transition window is judged by comparison with real motion. Against random real windows
(the `run` figures) an engine that adds no motion looks best: a window in which the wrist rises
25 cm is not like a random stretch of walking, whatever the engine. Here every edit makes one
joint's extreme bigger, and its window is compared with real windows *of that event*: windows of
the same length centred on the same joint's real extremes, in other real clips. So an engine is
neither rewarded for adding no motion (the reference is extremes, where the joint does move) nor
for adding any (the reference is real motion, which moves the way real bodies do).

The protocol, on the validation clips of the dataset cache (clips the infill was not trained on):

* events (`EVENTS`): each wrist's highest frame (the edit raises the hand 20 cm), each ankle's
  highest (the foot 15 cm) and the pelvis's lowest (a crouch 10 cm lower), each an MEO program,
  `let e = when J highest` and `translate J up by N cm at e`, run through `meojax.apply_batch`
  with each engine;
* real windows of the same event: in every validation clip, each frame where the joint is at
  its extreme over the window centred on it (`2 * 15 + 1` frames at 30 fps: the engine's
  transition window, `infill.base.TRANSITION_SECONDS` each side; the first of ties) that rises at least
  `PROMINENCE_M` above (or dips below) both of the window's ends, the window inside the clip with
  a frame to spare each side (`extreme_frames`);
* edits: every validation clip and event whose extreme (the frame `when J highest` finds) is
  such an event, and not a plateau `when` could resolve to another frame of (`clip_extreme`).
  Each clip is cut around the window first, `CONTEXT` frames kept either side (the extreme stays
  the cut's own), so every edit shares one compiled kernel; an edit whose program resolves to
  another frame is a failure;
* folds: the clips are split in two (`fold_of`, by a hash of the name), and an edit's window is
  compared only with the real windows of the *other* fold's clips, so no window is compared with
  itself or with another extreme of its own clip.

The figures, per row (real, sources, each engine), each with a bootstrap 95 % range:

* window FID_k (`metrics.fid_k`: kinetic features, standardised by the reference) of each
  fold's windows against real windows of the other fold, drawn per event in the proportions of
  the fold's edits (as many as the scarcest event allows), the two folds averaged, weighted by
  their edits; beside it per event, each against all of its own event's real windows. A Fréchet
  distance between small samples is biased upward by the sample size, so every row has the same
  number of windows per event and fold: the sources and the engines one per edit, the *real* row
  a draw of that many real event windows of the edit's fold. The real row is the floor: what
  real motion of the event scores against other real motion of the event. With a `spline` row,
  each row's FID_k over the spline's, with the range of the paired bootstrap;
* median jerk in the window (`metrics.jerk` of the window's joint positions, m/s³);
* foot skate on planted frames: the mean horizontal speed (cm/s) of a foot's lowest joint over
  the window's steps where that joint is under `PLANTED_M` (5 cm, a strict contact test) in both
  frames, pooled over windows;
* ground penetration: the mean depth (mm) of the lowest joint below the floor (y = 0) over the
  window's frames;
* the count of windows;
* what was not asked (`kept_joints`): per engine and event, the peak distance (mm) from the source,
  over the whole cut, of the joints outside the edit's own limb (for a hand or foot, every joint
  but that limb's, in the world; for the crouch, the upper body relative to the pelvis, the legs
  being what lowers it): its median over the edits, its 90th percentile, and the share of edits
  under `KEPT_MM`. A target out of the limb's reach brings the spine and pelvis in
  (`edits.spatial`), which this counts as moved.

The ranges resample the edits (stratified by event and fold; the same resamples for every row, so
rows are compared on the same edits) `bootstrap` times and take the 2.5th and 97.5th percentiles.
Resampling with replacement repeats windows, which by itself raises a Fréchet distance; the FID
ranges are therefore the bootstrap's percentiles shifted by the difference between the
bootstrap's mean and the full-sample figure (the bias-corrected spread), and centred on it.

Edits the engine fails on are left out of every row (with the error listed), so every row is
measured on the same edits.

A known answer (`known_answer_edits`): a real edit window is *lowered* by an operation that is
neither engine's (its extreme flattened by a temporal blur of the whole body, `BLUR_SIGMA_S`,
blended in with a raised cosine that is 0 at the window's ends), and the edit asks for the extreme
back: `translate J up by D cm`, D the height the blur took away. The truth is the real window; the
errors are the distance (cm) to it over the window of the edited joint and of every joint, beside
the lowered source's own. The blur also changes what the edit cannot ask back (the other joints,
the joint's horizontal path), so only the edited joint's figure can fall far below the source's.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..errors import MeojaxError
from ..infill.base import window_margin
from ..kinematics.reference import motion_positions
from ..metrics import fid_k, jerk, kinetic_features
from ..metrics.contact import contact_steps
from ..motion import Motion
from ..skeleton import JOINT_INDEX
from .dataset import DEFAULT_DATASET, open_dataset
from .engines import Engine, as_engines

CONTEXT = 16
"""Frames of the clip kept either side of the window when it is cut for the edit."""
PROMINENCE_M = 0.01
"""A real extreme rises this far above both ends of its window (or dips this far below them)."""
PLANTED_M = 0.05
"""The strict contact test of the foot-skate figure: a foot's lowest joint under 5 cm."""
BOOTSTRAP = 1000
"""Bootstrap resamples of the edits for the ranges."""
FOLDS = 2
KEPT_MM = 5.0
"""What was not asked is kept when it stays this close to the source (mm)."""


@dataclasses.dataclass(frozen=True)
class Event:
    """One joint's extreme and the edit that makes it bigger."""

    joint: str
    extreme: str
    """"highest" or "lowest"."""
    cm: float
    """How far the edit moves the joint at the extreme (up for highest, down for lowest)."""
    label: str

    @property
    def sign(self) -> int:
        return 1 if self.extreme == "highest" else -1

    @property
    def program(self) -> str:
        return f"load motion_0\nlet e = when {self.joint} {self.extreme}\n{self.statement('e')}\nsave motion_1\n"

    def statement(self, moment: str, cm: float | None = None) -> str:
        direction = "up" if self.extreme == "highest" else "down"
        return f"translate {self.joint} {direction} by {self.cm if cm is None else cm:g}cm at {moment}"


def kept_joints(event: "Event") -> tuple[np.ndarray, bool]:
    """The joints an edit of `event` does not ask to move, and whether they are measured relative to
    the pelvis (the crouch: the pelvis and legs are its chain, the upper body rides on them)."""
    if event.joint == "pelvis":
        chain = {"pelvis"} | {f"{s}_{b}" for s in ("left", "right") for b in ("hip", "knee", "ankle", "foot")}
        relative = True
    else:
        side = event.joint.split("_")[0]
        parts = ("collar", "shoulder", "elbow", "wrist") if event.joint.endswith("wrist") else ("hip", "knee", "ankle", "foot")
        chain, relative = {f"{side}_{b}" for b in parts}, False
    return np.array(sorted(j for n, j in JOINT_INDEX.items() if n not in chain)), relative


def kept_mm(edited: np.ndarray, source: np.ndarray, event: "Event") -> float:
    """The peak distance (mm) of `kept_joints` from the source over the frames of (T, 22, 3)
    positions of an edit and its source."""
    joints, relative = kept_joints(event)
    if relative:
        edited, source = edited - edited[:, :1], source - source[:, :1]
    return float(1000.0 * np.linalg.norm(edited[:, joints] - source[:, joints], axis=-1).max())


EVENTS = (
    Event("right_wrist", "highest", 20.0, "right hand higher"),
    Event("left_wrist", "highest", 20.0, "left hand higher"),
    Event("right_ankle", "highest", 15.0, "right foot higher"),
    Event("left_ankle", "highest", 15.0, "left foot higher"),
    Event("pelvis", "lowest", 10.0, "crouch lower"),
)
"""The events of the benchmark: each wrist, each ankle and the pelvis."""


def fold_of(name: str) -> int:
    """The clip's fold (0 or 1), a stable hash of its name."""
    return int(hashlib.sha1(Path(name).stem.encode()).hexdigest()[:8], 16) % FOLDS


def extreme_frames(P: np.ndarray, event: Event, half: int, prominence: float = PROMINENCE_M) -> np.ndarray:
    """Frames of the (frames, 22, 3) positions where the event's joint is at its extreme over the
    window of `half` frames either side (the first of ties), the window inside the clip with a
    frame to spare each side, and the extreme `prominence` beyond both of the window's ends."""
    y = event.sign * np.asarray(P, np.float64)[:, JOINT_INDEX[event.joint], 1]
    if len(y) < 2 * half + 3:
        return np.zeros(0, int)
    w = np.lib.stride_tricks.sliding_window_view(y, 2 * half + 1)[1:-1]  # centred on frames half+1 .. T-half-2
    t = np.arange(half + 1, len(y) - half - 1)
    keep = (np.argmax(w, axis=1) == half) & (y[t] - np.maximum(w[:, 0], w[:, -1]) >= prominence)
    return t[keep]


def clip_extreme(P: np.ndarray, event: Event, half: int, prominence: float = PROMINENCE_M) -> int | None:
    """The clip's extreme frame of the event (as `when J highest` finds it) where it is an event
    by `extreme_frames`' test (its window inside the clip, the extreme prominent), else None."""
    y = event.sign * np.asarray(P, np.float64)[:, JOINT_INDEX[event.joint], 1]
    t = int(np.argmax(y))
    if not half + 1 <= t <= len(P) - half - 2:
        return None
    if np.any(y[t] - y[np.r_[0:t, t + 1:len(y)]] < 1e-4):  # a plateau: `when` may pick any frame of it
        return None
    return t if y[t] - max(y[t - half], y[t + half]) >= prominence else None


# -------------------------------------------------------------------------------------- windows


@dataclasses.dataclass(frozen=True, eq=False)
class Windows:
    """Figures of a set of windows, one row each."""

    kinetic: np.ndarray
    """(N, 66) kinetic features."""
    jerk: np.ndarray
    """(N,) m/s³."""
    skate_sum: np.ndarray
    """(N,) summed horizontal speed (m/s) of planted feet over the window's contact steps."""
    skate_steps: np.ndarray
    """(N,) contact steps."""
    penetration: np.ndarray
    """(N,) mean depth (m) of the lowest joint below the floor."""

    @staticmethod
    def of(windows: Sequence[np.ndarray], fps: float) -> "Windows":
        """From (frames, 22, 3) joint positions, one per window."""
        if not windows:
            return Windows(np.zeros((0, 66)), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))
        kin, jk, ss, sn, pen = [], [], [], [], []
        for P in windows:
            P = np.asarray(P, np.float64)
            kin.append(kinetic_features(P, fps))
            jk.append(jerk(P, fps))
            contact, speed = contact_steps(P, fps, height=PLANTED_M)
            ss.append(float(speed[contact].sum()))
            sn.append(int(contact.sum()))
            pen.append(float(np.clip(-P[:, :, 1].min(axis=1), 0.0, None).mean()))
        return Windows(np.stack(kin), np.asarray(jk), np.asarray(ss), np.asarray(sn, float), np.asarray(pen))

    def __len__(self) -> int:
        return len(self.jerk)

    def take(self, idx) -> "Windows":
        return Windows(self.kinetic[idx], self.jerk[idx], self.skate_sum[idx], self.skate_steps[idx], self.penetration[idx])


@dataclasses.dataclass(frozen=True, eq=False)
class Edit:
    """One edit of the benchmark: a validation clip cut around its extreme of one event."""

    clip: str
    fold: int
    event: Event
    motion: Motion
    """The cut the edit runs on."""
    frame: int
    """The extreme's frame in the cut (the window is `frame - half .. frame + half`)."""
    cut_start: int
    """The cut's first frame in the clip."""


def edits_of(clips: Sequence[tuple[str, Motion]], events: Sequence[Event] = EVENTS, *, crop: int | None = None) -> list[Edit]:
    """The benchmark's edits: every clip and event whose window fits (`clip_extreme`), each clip cut
    to `crop` frames (default: the window and `CONTEXT` frames each side) around its extreme."""
    import jax.numpy as jnp

    out = []
    for name, motion in clips:
        half = window_margin(motion.fps)
        n = crop or 2 * (half + CONTEXT) + 1
        P = motion_positions(motion)
        root, rotations = np.asarray(motion.root), np.asarray(motion.rotations)
        for event in events:
            t = clip_extreme(P, event, half)
            if t is None:
                continue
            start = int(np.clip(t - n // 2, 0, max(motion.num_frames - n, 0)))
            stop = min(start + n, motion.num_frames)
            cut = Motion(jnp.asarray(root[start:stop]), jnp.asarray(rotations[start:stop]), motion.fps)
            out.append(Edit(name, fold_of(name), event, cut, t - start, start))
    return out


def real_event_windows(clips: Sequence[tuple[str, Motion]], events: Sequence[Event] = EVENTS) -> dict[tuple[Event, int], list[np.ndarray]]:
    """(event, fold) -> the real windows of the event (`extreme_frames`) in the fold's clips."""
    out: dict[tuple[Event, int], list[np.ndarray]] = {(e, f): [] for e in events for f in range(FOLDS)}
    for name, motion in clips:
        half = window_margin(motion.fps)
        P = motion_positions(motion)
        for event in events:
            for t in extreme_frames(P, event, half):
                out[event, fold_of(name)].append(P[t - half : t + half + 1])
    return out


def source_window(edit: Edit) -> np.ndarray:
    half = window_margin(edit.motion.fps)
    return motion_positions(edit.motion)[edit.frame - half : edit.frame + half + 1]


EditFn = Callable[[str, list[Motion]], list]
"""(program, motions) -> the edited motions, each a `Motion` or (Motion, the frame the program
edited): how an engine is run (tests pass their own)."""


def engine_edit_fn(engine: Engine, seed: int = 0) -> EditFn:
    """`meojax.apply_batch` with the engine's infill, checked to edit the frame the benchmark expects."""
    from ..engine import apply_batch

    def run(program: str, motions: list[Motion]) -> list[tuple[Motion, int]]:
        return [(r.motion, r.plan.constraints[0].span[0]) for r in apply_batch(program, motions, infill=engine.infill, seed=seed)]

    return run


def run_edits(edits: Sequence[Edit], edit_fn: EditFn, *, batch: int = 64, progress: Callable[[int, int], None] | None = None
              ) -> tuple[list[np.ndarray | None], list[float | None], list[tuple[str, str]]]:
    """Every edit through `edit_fn` in batches of one event, each padded to one size (the last
    edit repeated): each edit's window of the edited motion and its `kept_mm` (None where it
    failed), and (clip and event, error) for each failure."""
    windows: list[np.ndarray | None] = [None] * len(edits)
    kept: list[float | None] = [None] * len(edits)
    failures = []
    done = 0
    by_event = {event: [i for i, e in enumerate(edits) if e.event == event] for event in dict.fromkeys(e.event for e in edits)}
    size = min(batch, max(len(v) for v in by_event.values()))  # every call one batch size: one compile
    for event, idx in by_event.items():
        for k in range(0, len(idx), size):
            chunk = idx[k : k + size]
            try:
                motions = [edits[i].motion for i in chunk]
                out = edit_fn(event.program, motions + [motions[-1]] * (size - len(chunk)))[: len(chunk)]
            except Exception as exc:  # noqa: BLE001 - a batch that fails is retried one edit at a time
                out = []
                for i in chunk:
                    try:
                        out.extend(edit_fn(event.program, [edits[i].motion]))
                    except Exception as one:  # noqa: BLE001
                        out.append(None)
                        failures.append((f"{edits[i].clip} {event.label}", f"{type(one).__name__}: {one}"))
                del exc
            for i, m in zip(chunk, out):
                if m is None:
                    continue
                m, frame = m if isinstance(m, tuple) else (m, edits[i].frame)
                if frame != edits[i].frame:
                    failures.append((f"{edits[i].clip} {event.label}", f"the program edited frame {frame}, not the extreme at {edits[i].frame}"))
                    continue
                if m.num_frames != edits[i].motion.num_frames:
                    failures.append((f"{edits[i].clip} {event.label}", f"the edit changed the length ({m.num_frames} frames)"))
                    continue
                half = window_margin(m.fps)
                P = motion_positions(m)
                windows[i] = P[edits[i].frame - half : edits[i].frame + half + 1]
                kept[i] = kept_mm(P, motion_positions(edits[i].motion), event)
            done += len(chunk)
            if progress is not None:
                progress(done, len(edits))
    return windows, kept, failures


# ------------------------------------------------------------------------------------ the figures


@dataclasses.dataclass(frozen=True)
class Figure:
    value: float
    low: float
    high: float

    def text(self, fmt: str = "{:.2f}") -> str:
        if not math.isfinite(self.value):
            return "-"
        return f"{fmt.format(self.value)} [{fmt.format(self.low)}, {fmt.format(self.high)}]"

    def to_json(self) -> dict:
        return {k: (v if math.isfinite(v) else None) for k, v in dataclasses.asdict(self).items()}


@dataclasses.dataclass(frozen=True, eq=False)
class Row:
    """One row of the table: real windows, the sources' windows, or an engine's."""

    name: str
    windows: int
    fid_k: Figure
    """Window FID_k against real windows of the same events (the other fold's), mean over the folds."""
    fid_k_by_event: dict[str, float]
    """The same per event (each against its own event's real windows; small samples, noisier)."""
    jerk: Figure
    """Median jerk in the window, m/s³."""
    foot_skate: Figure
    """Mean horizontal speed of planted feet, cm/s."""
    penetration: Figure
    """Mean depth of the lowest joint below the floor, mm."""
    fid_k_samples: np.ndarray = dataclasses.field(repr=False, default_factory=lambda: np.zeros(0))
    """The bootstrap's FID_k, one per resample (the same resamples of the edits for every row)."""

    def to_json(self) -> dict:
        d = {"name": self.name, "windows": self.windows, "fid_k_by_event": self.fid_k_by_event}
        d.update({k: getattr(self, k).to_json() for k in ("fid_k", "jerk", "foot_skate", "penetration")})
        return d


def _percentiles(samples: np.ndarray) -> tuple[float, float]:
    samples = samples[np.isfinite(samples)]
    if not len(samples):
        return float("nan"), float("nan")
    lo, hi = np.percentile(samples, [2.5, 97.5])
    return float(lo), float(hi)


def _skate(w: Windows, idx=slice(None)) -> float:
    n = w.skate_steps[idx].sum()
    return float(100.0 * w.skate_sum[idx].sum() / n) if n else float("nan")


class Frechet:
    """`metrics.fid_k` against one reference set, with the reference's part computed once: the
    bootstrap measures thousands of resamples against the same reference. Tr (S_a S_b)^(1/2) is
    taken as Tr (S_b^(1/2) S_a S_b^(1/2))^(1/2) (similar matrices), one symmetric eigenvalue
    problem per call where `fid_g` solves two."""

    def __init__(self, reference: np.ndarray):
        ref = np.asarray(reference, np.float64)
        self.count = len(ref)
        if self.count < 2:
            return
        self.mu = ref.mean(0)
        sd = ref.std(0)
        self.sd = np.where(sd > 0, sd, 1.0)
        z = (ref - self.mu) / self.sd
        self.mean = z.mean(0)
        cov = np.atleast_2d(np.cov(z, rowvar=False))
        w, V = np.linalg.eigh(cov)
        self.sqrt = (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T
        self.trace = float(np.trace(cov))

    def __call__(self, features: np.ndarray) -> float:
        if self.count < 2 or len(features) < 2:
            return float("nan")
        z = (np.asarray(features, np.float64) - self.mu) / self.sd
        mean = z.mean(0)
        c = z - mean
        cov = c.T @ c / (len(z) - 1)
        middle = self.sqrt @ cov @ self.sqrt
        trace_sqrt = np.sqrt(np.clip(np.linalg.eigvalsh(0.5 * (middle + middle.T)), 0.0, None)).sum()
        return float(np.sum((mean - self.mean) ** 2) + max(float(np.trace(cov) + self.trace - 2.0 * trace_sqrt), 0.0))


def _fid(features: np.ndarray, reference: np.ndarray) -> float:
    return fid_k(features, reference) if len(features) >= 2 and len(reference) >= 2 else float("nan")


def _weighted(values, weights) -> float:
    values, weights = np.asarray(values, float), np.asarray(weights, float)
    ok = np.isfinite(values) & (weights > 0)
    return float(np.dot(values[ok], weights[ok]) / weights[ok].sum()) if ok.any() else float("nan")


def measure(name: str, cells: dict[tuple[Event, int], Windows], reference: dict[int, np.ndarray],
            event_reference: dict[tuple[Event, int], np.ndarray], resamples: dict[tuple[Event, int], np.ndarray]) -> Row:
    """A row's figures. cells: its windows per (event, fold); reference: per fold, the real kinetic
    features its windows are compared with (the other fold's, the events in the fold's
    proportions); event_reference: per (event, fold), the other fold's windows of that event;
    resamples: per cell, (B, n) bootstrap indices into the cell."""
    keys = list(cells)
    pooled = _concat([cells[k] for k in keys])
    starts = np.cumsum([0] + [len(cells[k]) for k in keys])
    folds = sorted({f for _, f in keys})
    fold_rows = {f: np.concatenate([np.arange(starts[i], starts[i + 1]) for i, k in enumerate(keys) if k[1] == f]).astype(int)
                 for f in folds}
    fold_n = [len(fold_rows[f]) for f in folds]
    frechet = {f: Frechet(reference[f]) for f in folds}
    point = _weighted([_fid(pooled.kinetic[fold_rows[f]], reference[f]) for f in folds], fold_n)
    by_event: dict[str, tuple[list, list]] = {}
    for k in keys:
        v, n = by_event.setdefault(k[0].label, ([], []))
        v.append(_fid(cells[k].kinetic, event_reference[k]))
        n.append(len(cells[k]))
    fid_by_event = {lab: _weighted(v, n) for lab, (v, n) in by_event.items()}

    B = min((len(r) for r in resamples.values()), default=0)
    boot = {"fid": np.full(B, np.nan), "jerk": np.full(B, np.nan), "skate": np.full(B, np.nan), "pen": np.full(B, np.nan)}
    for b in range(B):
        idx = {k: starts[i] + resamples[k][b] for i, k in enumerate(keys)}
        fids = [frechet[f](pooled.kinetic[np.concatenate([idx[k] for k in keys if k[1] == f])]) for f in folds]
        boot["fid"][b] = _weighted(fids, fold_n)
        every = np.concatenate(list(idx.values())).astype(int)
        if len(every):
            boot["jerk"][b] = float(np.median(pooled.jerk[every]))
            boot["skate"][b] = _skate(pooled, every)
            boot["pen"][b] = 1000.0 * float(pooled.penetration[every].mean())
    lo, hi = _percentiles(boot["fid"])
    shift = float(np.nanmean(boot["fid"])) - point if B and np.isfinite(boot["fid"]).any() and math.isfinite(point) else 0.0
    return Row(
        name, len(pooled), Figure(point, max(lo - shift, 0.0), hi - shift), fid_by_event,
        Figure(float(np.median(pooled.jerk)) if len(pooled) else float("nan"), *_percentiles(boot["jerk"])),
        Figure(_skate(pooled), *_percentiles(boot["skate"])),
        Figure(1000.0 * float(pooled.penetration.mean()) if len(pooled) else float("nan"), *_percentiles(boot["pen"])),
        fid_k_samples=boot["fid"],
    )


def _concat(parts: Sequence[Windows]) -> Windows:
    parts = [p for p in parts if len(p)]
    if not parts:
        return Windows.of([], 30.0)
    return Windows(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in dataclasses.fields(Windows)))


def ratio(row: Row, base: Row) -> Figure:
    """row's window FID_k over base's, with the range of the paired bootstrap (the same resamples)."""
    value = row.fid_k.value / base.fid_k.value if base.fid_k.value > 0 else float("nan")
    n = min(len(row.fid_k_samples), len(base.fid_k_samples))
    if not n:
        return Figure(value, float("nan"), float("nan"))
    with np.errstate(divide="ignore", invalid="ignore"):
        return Figure(value, *_percentiles(row.fid_k_samples[:n] / base.fid_k_samples[:n]))


@dataclasses.dataclass(frozen=True, eq=False)
class TransitionResult:
    rows: list[Row]
    edits: int
    """Edits measured (those every engine completed)."""
    edits_attempted: int
    clips: int
    real_windows: dict[str, int]
    """Event label -> real event windows available (both folds)."""
    reference_windows: int
    """Real windows the edits' FID_k is measured against (both folds' references)."""
    failures: dict[str, list[tuple[str, str]]]
    seconds: dict[str, float]
    """Engine -> wall time of its edits."""
    bootstrap: int
    known_answer: list[dict] = dataclasses.field(default_factory=list)
    kept: dict[str, dict[str, dict[str, float]]] = dataclasses.field(default_factory=dict)
    """Engine -> event label -> what was not asked (module docstring): "median_mm", "p90_mm",
    "within" (the share of edits under `KEPT_MM`)."""
    base: str = "spline"
    """The row the `× base` column divides by (when there is one)."""

    def row(self, name: str) -> Row:
        return next(r for r in self.rows if r.name == name)

    def ratios(self) -> dict[str, Figure]:
        names = [r.name for r in self.rows]
        if self.base not in names:
            return {}
        base = self.row(self.base)
        return {r.name: ratio(r, base) for r in self.rows}

    def table(self) -> str:
        ratios = self.ratios()
        head = (f"{'':<12} {'windows':>7}  {'window FID_k':<22} " + (f"{'x ' + self.base:<20} " if ratios else "")
                + f"{'median jerk m/s^3':<24} {'foot skate cm/s':<20} {'penetration mm':<18}")
        lines = [f"Edits against real motion of the same event: {self.edits} edits of {self.clips} validation clips "
                 f"(of {self.edits_attempted} that fit), window FID_k against {self.reference_windows} real windows of the same events "
                 f"in the other fold's clips; 95% bootstrap ranges over {self.bootstrap} resamples of the edits", head]
        for r in self.rows:
            lines.append(f"{r.name:<12} {r.windows:>7}  {r.fid_k.text():<22} " + (f"{ratios[r.name].text():<20} " if ratios else "")
                         + f"{r.jerk.text('{:.1f}'):<24} {r.foot_skate.text('{:.2f}'):<20} {r.penetration.text('{:.2f}'):<18}")
        labels = list(dict.fromkeys(lab for r in self.rows for lab in r.fid_k_by_event))
        lines.append("window FID_k per event (each against its own event's real windows):")
        lines.append(f"  {'':<12} " + " ".join(f"{lab:>18}" for lab in labels))
        for r in self.rows:
            lines.append(f"  {r.name:<12} " + " ".join(f"{r.fid_k_by_event.get(lab, float('nan')):>18.2f}" for lab in labels))
        lines.append("  real event windows: " + ", ".join(f"{k} {v}" for k, v in self.real_windows.items()))
        if self.kept:
            lines.append(f"what was not asked: peak distance from the source of the joints outside the edit's limb, mm "
                         f"(median / 90th percentile / share of edits under {KEPT_MM:g} mm):")
            labels = list(dict.fromkeys(lab for per in self.kept.values() for lab in per))
            lines.append(f"  {'':<12} " + " ".join(f"{lab:>22}" for lab in labels))
            for name, per in self.kept.items():
                lines.append(f"  {name:<12} " + " ".join(
                    f"{per[lab]['median_mm']:>7.1f} / {per[lab]['p90_mm']:>5.1f} / {per[lab]['within']:>4.0%}" if lab in per else f"{'-':>22}"
                    for lab in labels))
        if self.known_answer:
            lines.append(f"known answer ({len(self.known_answer)} real extremes lowered by a blur, the edit asks for them back): "
                         "distance to the truth over the window, cm")
            for name in dict.fromkeys(n for k in self.known_answer for n in k["errors"]):
                got = [k["errors"][name] for k in self.known_answer if name in k["errors"]]
                joint, body = (np.array([g[part] for g in got]) for part in ("joint", "body"))
                lines.append(f"  {name:<12} edited joint {joint.mean():.2f} (median {np.median(joint):.2f}), "
                             f"every joint {body.mean():.2f}; {len(got)} edits")
        for name, fails in self.failures.items():
            for what, err in fails:
                lines.append(f"  failed [{name}] {what}: {err}")
        return "\n".join(lines)

    def to_json(self) -> dict:
        return {"edits": self.edits, "edits_attempted": self.edits_attempted, "clips": self.clips, "real_windows": self.real_windows,
                "reference_windows": self.reference_windows, "bootstrap": self.bootstrap, "seconds": self.seconds,
                "rows": [r.to_json() for r in self.rows], "ratios": {k: v.to_json() for k, v in self.ratios().items()},
                "failures": {k: [{"edit": w, "error": e} for w, e in v] for k, v in self.failures.items()},
                "known_answer": self.known_answer, "kept": self.kept}

    def write_json(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_json(), indent=1) + "\n")


def validation_clips(dataset: str | Path = DEFAULT_DATASET, *, limit: int | None = None) -> list[tuple[str, Motion]]:
    """(name, motion) of the dataset cache's validation clips (the first `limit`, or all)."""
    ds = open_dataset(dataset, wanted_by="the edit-transition benchmark")
    chosen = [c for c in range(ds.num_clips) if ds.validation[c]]
    if not chosen:
        raise MeojaxError(f"the dataset cache {dataset} has no validation clips")
    return [(ds.names[c], ds.clip(c)) for c in chosen[:limit]]


def _draw(rng, windows: Sequence[np.ndarray], n: int) -> list[np.ndarray]:
    n = min(n, len(windows))
    return [windows[i] for i in np.sort(rng.choice(len(windows), size=n, replace=False))] if n else []


def evaluate_transitions(clips: Sequence[tuple[str, Motion]], infill=("spline", "diffusion"), *, events: Sequence[Event] = EVENTS,
                         seed: int = 0, bootstrap: int = BOOTSTRAP, edit_fns: dict[str, EditFn] | None = None, limit: int | None = None,
                         batch: int = 64, known_answer: int = 0, progress: Callable[[str, int, int], None] | None = None) -> TransitionResult:
    """The benchmark on `clips` (validation clips: `validation_clips()`): every engine of `infill`
    (names or `Engine`s; or `edit_fns`, name -> `EditFn`, instead) on every edit (`edits_of`; the
    first `limit` edits of each event with `limit`), measured against the real event windows of
    all of `clips` (see the module docstring). known_answer: how many known-answer edits per
    event (0: none)."""
    if edit_fns is None:
        edit_fns = {e.name: engine_edit_fn(e, seed) for e in as_engines(infill)}
    if not edit_fns:
        raise MeojaxError("no engines to measure")
    reserved = {"real", "sources"} & set(edit_fns)
    if reserved:
        raise MeojaxError(f"engine names {sorted(reserved)} are the table's own rows; name the engine otherwise")
    edits = edits_of(clips, events)
    if limit is not None:
        edits = [e for ev in events for e in [x for x in edits if x.event == ev][:limit]]
    if len(edits) < 2:
        raise MeojaxError(f"only {len(edits)} edits fit the given clips; the benchmark needs longer or more clips")
    fps = edits[0].motion.fps
    real = real_event_windows(clips, events)
    results, kept, failures, seconds = {}, {}, {}, {}
    for name, fn in edit_fns.items():
        t0 = time.perf_counter()
        results[name], kept[name], failures[name] = run_edits(edits, fn, batch=batch, progress=None if progress is None else
                                                              (lambda d, n, name=name: progress(name, d, n)))
        seconds[name] = time.perf_counter() - t0
    ok = [i for i in range(len(edits)) if all(results[n][i] is not None for n in edit_fns)]
    keys = [(e, f) for e in events for f in range(FOLDS)]
    where = {k: [i for i in ok if (edits[i].event, edits[i].fold) == k] for k in keys}
    rng = np.random.default_rng(seed)
    # per fold: the other fold's real windows, the events in the proportions of this fold's edits
    reference, reference_count = {}, 0
    for f in range(FOLDS):
        need = {e: len(where[e, f]) for e in events if where[e, f]}
        scale = min((len(real[e, 1 - f]) / n for e, n in need.items()), default=0.0)
        drawn = [w for e, n in need.items() for w in _draw(rng, real[e, 1 - f], int(n * scale))]
        reference[f] = Windows.of(drawn, fps).kinetic
        reference_count += len(drawn)
    event_reference = {(e, f): Windows.of(real[e, 1 - f], fps).kinetic for e, f in keys}
    resamples = {k: rng.integers(0, max(len(where[k]), 1), size=(bootstrap, len(where[k]))) for k in keys}
    real_cells = {(e, f): Windows.of(_draw(rng, real[e, f], len(where[e, f])), fps) for e, f in keys}
    real_resamples = {k: (resamples[k] if len(real_cells[k]) == len(where[k])
                          else rng.integers(0, max(len(real_cells[k]), 1), size=(bootstrap, len(real_cells[k])))) for k in keys}
    rows = [measure("real", real_cells, reference, event_reference, real_resamples),
            measure("sources", {k: Windows.of([source_window(edits[i]) for i in where[k]], fps) for k in keys},
                    reference, event_reference, resamples)]
    for name in edit_fns:
        rows.append(measure(name, {k: Windows.of([results[name][i] for i in where[k]], fps) for k in keys},
                            reference, event_reference, resamples))
    ka = known_answer_edits(clips, events, edit_fns, per_event=known_answer) if known_answer else []
    kept_table = {}
    for name in edit_fns:
        per = {}
        for e in events:
            mm = np.array([kept[name][i] for i in ok if edits[i].event == e])
            if len(mm):
                per[e.label] = {"median_mm": float(np.median(mm)), "p90_mm": float(np.percentile(mm, 90)),
                                "within": float(np.mean(mm < KEPT_MM))}
        kept_table[name] = per
    return TransitionResult(rows, len(ok), len(edits), len(clips), {e.label: len(real[e, 0]) + len(real[e, 1]) for e in events},
                            reference_count, failures, seconds, bootstrap, ka, kept_table)


# --------------------------------------------------------------------------------- known answer

BLUR_SIGMA_S = 0.2
"""The known answer's blur: a Gaussian of this many seconds over the window."""


def lowered(motion: Motion, frame: int, half: int, sigma_frames: float) -> Motion:
    """`motion` with the window around `frame` blurred in time (root and rotations, a Gaussian of
    `sigma_frames`), blended in by a raised cosine that is 1 at `frame` and 0 at the window's ends:
    a real extreme made smaller by an operation that is neither engine's."""
    import jax.numpy as jnp

    from ..rotations import quat_normalize

    root, q = np.asarray(motion.root, np.float64), np.asarray(motion.rotations, np.float64)
    T = len(root)
    offsets = np.arange(-3 * int(math.ceil(sigma_frames)), 3 * int(math.ceil(sigma_frames)) + 1)
    kernel = np.exp(-0.5 * (offsets / sigma_frames) ** 2)
    kernel /= kernel.sum()
    frames = np.clip(np.arange(T)[:, None] + offsets[None, :], 0, T - 1)
    q_aligned = q[frames] * np.sign(np.sum(q[frames] * q[:, None], axis=-1, keepdims=True) + 1e-12)
    blur_root = np.einsum("tk,tkc->tc", np.broadcast_to(kernel, frames.shape), root[frames])
    blur_q = np.einsum("tk,tkjc->tjc", np.broadcast_to(kernel, frames.shape), q_aligned)
    d = np.abs(np.arange(T) - frame)
    w = np.where(d <= half, 0.5 * (1 + np.cos(np.pi * np.minimum(d / half, 1.0))), 0.0)
    new_root = root + w[:, None] * (blur_root - root)
    new_q = q + w[:, None, None] * (blur_q - q)
    new_q = np.asarray(quat_normalize(jnp.asarray(new_q, jnp.float32)))
    return Motion(jnp.asarray(new_root, jnp.float32), jnp.asarray(new_q, jnp.float32), motion.fps)


def known_answer_edits(clips: Sequence[tuple[str, Motion]], events: Sequence[Event], edit_fns: dict[str, EditFn], *,
                       per_event: int = 10, min_drop_cm: float = 3.0) -> list[dict]:
    """The known-answer protocol (module docstring): up to `per_event` edits per event, on the
    edits whose blur lowers the extreme by at least `min_drop_cm`, each asked back at its frame
    (`at frame N`: the blur may move the lowered joint's extreme). Per
    edit, for the lowered source and each engine: "joint", the mean distance (cm) of the edited
    joint to its true path over the window, and "body", that of every joint."""
    rows = []
    for event in events:
        j = JOINT_INDEX[event.joint]
        cases = []
        for edit in edits_of(clips, [event]):
            half = window_margin(edit.motion.fps)
            truth = motion_positions(edit.motion)
            low = lowered(edit.motion, edit.frame, half, BLUR_SIGMA_S * edit.motion.fps)
            P_low = motion_positions(low)
            drop = 100.0 * event.sign * (truth[edit.frame, j, 1] - P_low[edit.frame, j, 1])
            if drop < min_drop_cm:
                continue
            cases.append((edit, low, truth, round(float(drop), 1)))
            if len(cases) >= per_event:
                break
        for edit, low, truth, cm in cases:
            half = window_margin(edit.motion.fps)
            span = slice(edit.frame - half, edit.frame + half + 1)

            def errors(P):
                d = 100 * np.linalg.norm(P[span] - truth[span], axis=-1)
                return {"joint": float(d[:, j].mean()), "body": float(d.mean())}

            row = {"clip": edit.clip, "event": event.label, "cm": cm, "errors": {"source": errors(motion_positions(low))}}
            program = f"load motion_0\n{event.statement(f'frame {edit.frame}', cm)}\nsave motion_1\n"
            for name, fn in edit_fns.items():
                try:
                    (out,) = fn(program, [low])
                    out, frame = out if isinstance(out, tuple) else (out, edit.frame)
                    if frame == edit.frame and out.num_frames == low.num_frames:
                        row["errors"][name] = errors(motion_positions(out))
                except Exception:  # noqa: BLE001 - one failed edit is left out of that engine's figure
                    pass
            rows.append(row)
    return rows

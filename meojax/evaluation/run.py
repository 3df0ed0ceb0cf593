"""The run: every pair through every engine, measured, and the figures summed up per engine.

What is measured is `meojax.evaluation`'s module docstring; `evaluate` is the entry point.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..constraints.plan import FixTarget, PauseTarget, PlaceTarget, RetimeTarget, TranslateTarget
from ..errors import MeojaxError
from ..kinematics.reference import motion_positions
from ..metrics import fid_g, fid_k, fidelity_checks, foot_skate, g_mpjpe, geometric_features, jerk
from ..metrics.fidelity import Check
from ..motion import Motion
from ..skeleton import JOINT_INDEX
from .benchmark import STATEMENT_KINDS, BenchmarkItem
from .engines import Engine, as_engines
from .reference import Segments
from .report import PAPER, format_table, plot_result

SEGMENT_MIN_FRAMES = 9
"""Changed stretches shorter than this (on the source's or the edited timeline) are left out of
the transition-window figures."""
UNCHANGED = "unchanged frames"
"""The check every pair has, reported on its own: frames outside the windows are the source's."""


@dataclasses.dataclass(frozen=True, eq=False)
class PairResult:
    """One pair through one engine."""

    item: str
    engine: str
    source_name: str
    seconds: float
    """Wall time of `apply` (the first pairs of each size include compilation)."""
    error: str | None = None
    """The error the program raised, or None."""
    num_statements: int = 0
    checks: tuple[Check, ...] = ()
    """The statements' fidelity checks, in source order."""
    kinds: tuple[str, ...] = ()
    """The statement kind (rotate, ...) of each check."""
    unchanged: Check | None = None
    source_frames: int = 0
    edited_frames: int = 0
    g_mpjpe: float | None = None
    """Metres; a retimed pair on the source's timeline (see the module docstring)."""
    retimed: bool = False
    """Whether a speed or pause changed the length."""
    foot_skate_source: float | None = None
    foot_skate_edited: float | None = None
    jerk_source: float | None = None
    jerk_edited: float | None = None
    keyframe_error: float | None = None
    """Mean distance (m) of the moved joint to its target over `keyframe_targets` targets."""
    keyframe_targets: int = 0
    features: np.ndarray | None = dataclasses.field(default=None, repr=False)
    """(32,) geometric features of the edited motion."""
    segments: Segments | None = dataclasses.field(default=None, repr=False)
    """The changed stretches of the edited motion (see the module docstring)."""
    source_segments: Segments | None = dataclasses.field(default=None, repr=False)
    """The same stretches of the source, where they were before the edit."""

    def to_json(self) -> dict:
        skip = ("features", "checks", "unchanged", "segments", "source_segments")
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in skip}
        d["segment_frames"] = list(self.segments.lengths) if self.segments else []
        d["checks"] = [dict(dataclasses.asdict(c), kind=k) for c, k in zip(self.checks, self.kinds)]
        d["unchanged"] = dataclasses.asdict(self.unchanged) if self.unchanged else None
        return d


@dataclasses.dataclass(frozen=True, eq=False)
class EngineSummary:
    """One engine's figures over the benchmark."""

    name: str
    pairs: int
    completed: int
    fidelity: float
    """Fidelity-Auto: statement checks passed / statement checks, over the pairs that ran."""
    fidelity_per_pair: float
    """The mean over pairs of each pair's fraction of checks passed."""
    fidelity_counting_failures: float
    """As `fidelity`, with every statement of a failed pair counted as a failed check."""
    checks_passed: int
    checks_total: int
    by_kind: dict[str, tuple[int, int]]
    """Statement kind -> (checks passed, checks)."""
    unchanged_passed: int
    unchanged_total: int
    g_mpjpe: float
    g_mpjpe_same_length: float
    retimed_pairs: int
    fid_g: float
    fid_g_source_same_pairs: float
    """FID_g of the sources of the pairs that ran (equals the benchmark's when none failed)."""
    foot_skate: float
    foot_skate_source: float
    jerk: float
    jerk_source: float
    window_fid_g: float
    """FID_g of the changed stretches against the real windows (nan without `window_reference`)."""
    window_fid_k: float
    """FID_k of the changed stretches against the real windows."""
    window_fid_g_source: float
    """The same for the sources' stretches of the pairs that ran."""
    window_fid_k_source: float
    segments: int
    keyframe_error: float
    """Mean over every IK target (a long `fix` or `place` range weighs by its frames)."""
    keyframe_error_per_pair: float
    """Mean over the pairs with IK targets of each pair's mean (a missed one-frame target shows)."""
    keyframe_targets: int
    failures: list[tuple[str, str]]
    """(pair, error message) for each pair that raised."""
    seconds: float
    """Wall time of all its `apply` calls."""

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["by_kind"] = {k: {"passed": p, "total": t} for k, (p, t) in self.by_kind.items()}
        d["failures"] = [{"pair": p, "error": e} for p, e in self.failures]
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


@dataclasses.dataclass(frozen=True, eq=False)
class EvalResult:
    """Every engine's figures, the per-pair results, and the source set's own figures."""

    engines: dict[str, EngineSummary]
    pairs: list[PairResult]
    fid_g_source: float
    """FID_g of all the benchmark's source motions (one per pair) against the reference set."""
    reference_count: int
    items: int
    sources: dict[str, int]
    """Pairs per source collection (deepmimic, bandai, file)."""
    window_fid_g_source: float = float("nan")
    """FID_g of every pair's changed stretches of the source against the real windows."""
    window_fid_k_source: float = float("nan")
    window_reference_count: int = 0
    """Real windows in the transition-window reference (0: not measured)."""

    def table(self) -> str:
        return format_table(self)

    def to_json(self) -> dict:
        return {
            "items": self.items,
            "sources": self.sources,
            "reference_count": self.reference_count,
            "fid_g_source": self.fid_g_source,
            "window_fid_g_source": _finite(self.window_fid_g_source),
            "window_fid_k_source": _finite(self.window_fid_k_source),
            "window_reference_count": self.window_reference_count,
            "paper": PAPER,
            "engines": {name: s.to_json() for name, s in self.engines.items()},
            "pairs": [p.to_json() for p in self.pairs],
        }

    def write_json(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_json(), indent=1, default=_json_default) + "\n")

    def plot(self, path: str | Path) -> None:
        plot_result(self, path)


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _json_default(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")



# ------------------------------------------------------------------------------------------ the run


def evaluate(items: Sequence[BenchmarkItem], infill=("diffusion", "spline"), *, reference_features: np.ndarray, seed: int = 0,
             progress: Callable[[PairResult], None] | None = None,
             window_reference: Callable[[Sequence[int]], Segments] | None = None) -> EvalResult:
    """Run every pair through every engine and measure it (see the module docstring).

    infill: engine names, `Infiller`s or `Engine`s (one or a sequence), e.g. `["spline"]` or
    `[Engine("ENG", diffusion), Engine("ENG-Interp", "spline")]`. reference_features: (N, 32) real
    clips' geometric features (`reference_features()`). progress: called with each PairResult as
    it finishes. window_reference: real windows for given stretch lengths (`reference_windows`);
    it is called once, with the lengths of the sources' changed stretches (the plan does not
    depend on the engine). Without it the transition-window figures are nan.
    """
    engines = as_engines(infill)
    reference = np.asarray(reference_features, np.float64)
    if reference.ndim != 2 or len(reference) < 2:
        raise MeojaxError(f"reference_features must be (clips, 32) with at least 2 clips, got {reference.shape}")
    if not items:
        raise MeojaxError("no benchmark pairs to evaluate")
    sources = [_SourceFigures.of(item.motion) for item in items]
    runs: list[list[PairResult]] = []
    for engine in engines:
        mine = []
        for item, src in zip(items, sources):
            r = _run_pair(item, src, engine, seed)
            mine.append(r)
            if progress is not None:
                progress(r)
        runs.append(mine)
    # the sources' stretches, from the first engine that ran each pair
    source_segments = [next((r.source_segments for r in per_item if r.source_segments), None) for per_item in zip(*runs)]
    all_source = Segments.concat([s for s in source_segments if s is not None])
    windows = window_reference(all_source.lengths) if window_reference is not None and len(all_source.lengths) >= 2 else None
    summaries = {engine.name: _summarise(engine.name, mine, sources, reference, windows) for engine, mine in zip(engines, runs)}
    kinds: dict[str, int] = {}
    for item in items:
        kind = item.source_name.split(":", 1)[0] if ":" in item.source_name else "file"
        kinds[kind] = kinds.get(kind, 0) + 1
    return EvalResult(
        summaries, [p for mine in runs for p in mine], _fid(np.stack([s.features for s in sources]), reference), len(reference),
        len(items), kinds, window_fid_g_source=_window_fid(all_source, windows, "geometric"),
        window_fid_k_source=_window_fid(all_source, windows, "kinetic"), window_reference_count=len(windows.lengths) if windows else 0,
    )


@dataclasses.dataclass(frozen=True, eq=False)
class _SourceFigures:
    positions: np.ndarray
    features: np.ndarray
    foot_skate: float
    jerk: float

    @staticmethod
    def of(motion: Motion) -> "_SourceFigures":
        P = motion_positions(motion)
        return _SourceFigures(P, geometric_features(P, motion.fps), foot_skate(P, motion.fps), jerk(P, motion.fps))


def _run_pair(item: BenchmarkItem, src: _SourceFigures, engine: Engine, seed: int) -> PairResult:
    from ..engine import apply
    from ..language import parse

    base = dict(item=item.name, engine=engine.name, source_name=item.source_name, source_frames=item.motion.num_frames)
    t0 = time.perf_counter()
    n_statements = 1  # a program that does not parse counts as one failed statement
    try:
        program = parse(item.program_text)
        n_statements = len(program.edits)
        result = apply(program, item.motion, infill=engine.infill, seed=seed)
    except Exception as e:  # noqa: BLE001 - one pair's failure, even a bug, must not end a long run
        kind = type(e).__name__ if isinstance(e, MeojaxError) else f"internal error {type(e).__name__}"
        return PairResult(seconds=time.perf_counter() - t0, error=f"{kind}: {e}", num_statements=n_statements, **base)
    seconds = time.perf_counter() - t0
    motion = result.motion
    P = motion_positions(motion)
    checks = fidelity_checks(result, item.motion)
    is_unchanged = [c.line == 0 and c.statement == UNCHANGED for c in checks]
    statement_checks = [c for c, u in zip(checks, is_unchanged) if not u]
    unchanged = next((c for c, u in zip(checks, is_unchanged) if u), None)
    kind_of_line = {c.line: c.kind for c in result.plan.constraints}
    fmap = np.asarray(result.frame_map)
    retimed = any(isinstance(c.target, (RetimeTarget, PauseTarget)) for c in result.plan.constraints)
    aligned = P[fmap] if retimed else P
    kf_err, kf_n = _keyframe_error(result, src.positions, P, fmap)
    spans = [(first, last, int(fmap[first]), int(fmap[last])) for first, last in result.plan.window()]
    spans = [s for s in spans if min(s[1] - s[0], s[3] - s[2]) + 1 >= SEGMENT_MIN_FRAMES]
    return PairResult(
        seconds=seconds, num_statements=n_statements, checks=tuple(statement_checks),
        kinds=tuple(kind_of_line.get(c.line, "?") for c in statement_checks), unchanged=unchanged,
        edited_frames=motion.num_frames, g_mpjpe=g_mpjpe(src.positions, aligned), retimed=retimed,
        foot_skate_source=src.foot_skate, foot_skate_edited=foot_skate(P, motion.fps),
        jerk_source=src.jerk, jerk_edited=jerk(P, motion.fps), keyframe_error=kf_err, keyframe_targets=kf_n,
        features=geometric_features(P, motion.fps), segments=Segments.of([P[a : b + 1] for _, _, a, b in spans], motion.fps),
        source_segments=Segments.of([src.positions[f : l + 1] for f, l, _, _ in spans], item.motion.fps), **base,
    )


def _keyframe_error(result, P_src: np.ndarray, P: np.ndarray, fmap: np.ndarray) -> tuple[float | None, int]:
    """Mean distance of each pinned joint to its target: translate targets and place goals at their
    frames, fix positions over their range (the targets the engine hands to IK)."""
    from ..engine import place_goals  # the engine's own placement goals: the targets IK was given

    distances = []
    for c in result.plan.constraints:
        t = c.target
        if isinstance(t, TranslateTarget):
            frames, goals = np.asarray(t.frames), np.asarray(t.target)
        elif isinstance(t, PlaceTarget):
            frames = np.asarray(t.frames)
            # aimed at the target joint where it ends up (other statements may move it)
            goals = np.asarray(place_goals(c, t, P_src, P[fmap[np.arange(len(P_src))]]))
        elif isinstance(t, FixTarget):
            frames = np.arange(c.frames[0], c.frames[1] + 1)
            goals = np.broadcast_to(np.asarray(t.position), (len(frames), 3))
        else:
            continue
        j = JOINT_INDEX[c.joints[0]]
        distances.append(np.linalg.norm(P[fmap[frames], j] - goals, axis=-1))
    if not distances:
        return None, 0
    d = np.concatenate(distances)
    return float(d.mean()), int(d.size)


def _fid(a: np.ndarray, reference: np.ndarray) -> float:
    return fid_g(a, reference) if len(a) >= 2 else float("nan")


def _window_fid(segments: Segments, windows: Segments | None, kind: str) -> float:
    """FID_g ("geometric") or FID_k ("kinetic") of the stretches against the real windows."""
    if windows is None or len(segments.lengths) < 2:
        return float("nan")
    if kind == "geometric":
        return fid_g(segments.geometric, windows.geometric)
    return fid_k(segments.kinetic, windows.kinetic)


def _mean(values) -> float:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else float("nan")


def _summarise(name: str, pairs: list[PairResult], sources: list[_SourceFigures], reference: np.ndarray,
               windows: Segments | None) -> EngineSummary:
    ok = [p for p in pairs if p.error is None]
    edited, before = Segments.concat([p.segments for p in ok]), Segments.concat([p.source_segments for p in ok])
    ok_sources = [s for p, s in zip(pairs, sources) if p.error is None]
    passed = sum(c.passed for p in ok for c in p.checks)
    total = sum(len(p.checks) for p in ok)
    failed_statements = sum(p.num_statements for p in pairs if p.error is not None)
    by_kind = {k: (0, 0) for k in STATEMENT_KINDS}
    for p in ok:
        for c, k in zip(p.checks, p.kinds):
            a, b = by_kind.get(k, (0, 0))
            by_kind[k] = (a + int(c.passed), b + 1)
    kf = [(p.keyframe_error, p.keyframe_targets) for p in ok if p.keyframe_targets]
    kf_n = sum(n for _, n in kf)
    return EngineSummary(
        name=name, pairs=len(pairs), completed=len(ok),
        fidelity=passed / total if total else float("nan"),
        fidelity_per_pair=_mean([sum(c.passed for c in p.checks) / len(p.checks) for p in ok if p.checks]),
        fidelity_counting_failures=passed / (total + failed_statements) if total + failed_statements else float("nan"),
        checks_passed=passed, checks_total=total, by_kind=by_kind,
        unchanged_passed=sum(bool(p.unchanged and p.unchanged.passed) for p in ok),
        unchanged_total=sum(p.unchanged is not None for p in ok),
        g_mpjpe=_mean([p.g_mpjpe for p in ok]),
        g_mpjpe_same_length=_mean([p.g_mpjpe for p in ok if not p.retimed]),
        retimed_pairs=sum(p.retimed for p in ok),
        fid_g=_fid(np.stack([p.features for p in ok]) if ok else np.zeros((0, reference.shape[1])), reference),
        fid_g_source_same_pairs=_fid(np.stack([s.features for s in ok_sources]) if ok else np.zeros((0, reference.shape[1])), reference),
        foot_skate=_mean([p.foot_skate_edited for p in ok]), foot_skate_source=_mean([p.foot_skate_source for p in ok]),
        jerk=_mean([p.jerk_edited for p in ok]), jerk_source=_mean([p.jerk_source for p in ok]),
        window_fid_g=_window_fid(edited, windows, "geometric"), window_fid_k=_window_fid(edited, windows, "kinetic"),
        window_fid_g_source=_window_fid(before, windows, "geometric"), window_fid_k_source=_window_fid(before, windows, "kinetic"),
        segments=len(edited.lengths),
        keyframe_error=sum(e * n for e, n in kf) / kf_n if kf_n else float("nan"),
        keyframe_error_per_pair=_mean([e for e, _ in kf]), keyframe_targets=kf_n,
        failures=[(p.item, p.error) for p in pairs if p.error is not None],
        seconds=float(sum(p.seconds for p in pairs)),
    )

"""Quality figures of the edit engine on a benchmark of (motion, program) pairs (paper section 5.3).

A benchmark is a folder of `.meo` files, one pair each. The header comments name the source motion
and say the edit in words:

    # source: deepmimic:kick                  (or `bandai:<clip name>` from the dataset cache, or a path)
    # context: A person does a kick with the right leg.
    # instruction: "Can you get that kick higher?"
    load motion_0
    ...
    save motion_1

`evaluate(items, engines, reference_features=...)` runs every pair through every engine (an infill
strategy: "diffusion", its ablations "diffusion-single" and "diffusion:STEPS", "spline", each an
`Infiller` or a name `apply` knows) and measures, on joint positions:

* Fidelity-Auto: the fraction of the statements' fidelity checks (`metrics.fidelity_checks`,
  docs/language.md "What each statement must achieve") that pass, pooled over all statements of the
  pairs that ran. The "unchanged frames" check is not a statement's: it is reported on its own;
* G-MPJPE between the source and the edited motion (rigid alignment, metres). A `speed` or `pause`
  changes the length; such a pair is compared on the source's timeline, each source frame against
  the edited frame it became (`ApplyResult.frame_map`), so the figure measures the pose change and
  not the retime. `g_mpjpe_same_length` gives the mean over the pairs that kept their length;
* FID_g of the edited set and of the source set, each against a reference set of real clips
  (`reference_features`: by default 1000 training clips of the Bandai cache, as the paper's 1000
  ground-truth motions);
* foot skating of edited and source motions (`metrics.foot_skate`), jerk alike. Foot skating
  counts contact steps faster than a fixed speed, so a slowed-down pair skates less by
  construction; compare each pair with its own source;
* on the transition windows alone (given `window_reference`): each pair's changed stretches
  (`Plan.window()`, mapped through the frame map; `SEGMENT_MIN_FRAMES` or more), FID_g and
  FID_k (`metrics.fid_k`, kinetic features: speed and acceleration) against real windows of
  the same lengths (`reference_windows`), beside the sources' stretches at the same places.
  Whole-clip features dilute a transition among untouched frames, and fractions of frames do not
  see a joint that jitters; on the windows the infill is all there is, and FID_k sees how it moves;
* keyframe error: how far the IK-moved joint is from its target at the frames the program pins
  (`translate` targets, `place` goals as the engine computes them, `fix` positions);
* failures: pairs whose program raised, with the message.

Our FID_g is not on the paper's scale: the reference set is Bandai mocap, not AMASS, and the
paper does not say whether it normalised the features; compare the edited set with the source set
here, and the paper's ratios (4.95 / 4.33 for its engine, 8.05 / 4.33 for spline infill) with ours.

The paper's figures are on its own data (AMASS sources and MDM / MoMask baselines) and are shown
beside ours as anchors, not as targets to match: `PAPER`.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .constraints.plan import FixTarget, PauseTarget, PlaceTarget, RetimeTarget, TranslateTarget
from .kinematics.reference import motion_positions
from .errors import MeojaxError
from .metrics import GEOMETRIC_FEATURES, KINETIC_FEATURE_NAMES, fid_g, fid_k, fidelity_checks, foot_skate, geometric_features, g_mpjpe, jerk, kinetic_features
from .metrics.fidelity import Check
from .motion import Motion
from .skeleton import JOINT_INDEX

DEFAULT_DATASET = Path("cache/bandai.npz")
"""The dataset cache `bandai:` sources and the reference set come from (relative to the working
directory, the repository root)."""
BUILD_COMMAND = "python experiments/build_dataset.py"
REFERENCE_CLIPS = 1000
"""Real clips in the reference set of FID_g (the paper compares against 1000 ground-truth motions)."""
FEATURES_VERSION = 1
"""Bumped when `geometric_features` changes meaning, so cached reference features are rebuilt."""
SEGMENT_MIN_FRAMES = 9
"""Changed stretches shorter than this (on the source's or the edited timeline) are left out of
the transition-window figures."""
WINDOWS_PER_SEGMENT = 20
"""Real windows drawn per changed stretch for the transition-window reference."""
UNCHANGED = "unchanged frames"
STATEMENT_KINDS = ("rotate", "translate", "place", "fix", "speed", "pause", "mirror")

PAPER = {
    "fidelity": (0.82, 0.882),
    "g_mpjpe_m": (0.063, 0.08),
    "fid_g": {"source": 4.33, "ENG (diffusion)": 4.95, "ENG-SS": 5.25, "ENG-Interp (spline)": 8.05},
}
"""The paper's figures (Table 2 and the ablation of section 5.3.4), on its own data: Fidelity-Auto
0.82 (vs MDM sources) and 0.882 (vs MoMask), G-MPJPE 0.08 and 0.063 m, FID_g of AMASS sources and
of each engine against 1000 AMASS motions."""


# ------------------------------------------------------------------------------------------ benchmark


@dataclasses.dataclass(frozen=True, eq=False)
class BenchmarkItem:
    """One (motion, program) pair of a benchmark."""

    name: str
    """The file's stem (`dm_kick_higher`)."""
    source_name: str
    """Where the motion comes from, as the header says: `deepmimic:kick`, `bandai:<clip>`, a path."""
    motion: Motion
    """The source motion the program edits (its `motion_0`)."""
    program_text: str
    """The whole `.meo` file, comments included."""
    instruction: str = ""
    """The edit in words (the `# instruction:` header), for a translator benchmark."""
    context: str = ""
    """What the source motion shows (the `# context:` header)."""


def read_header(text: str) -> dict[str, str]:
    """The `# key: value` comment lines at the top of a `.meo` file, before its first statement."""
    header: dict[str, str] = {}
    for line in text.splitlines():
        line = line.strip()
        if not line:
            continue
        if not line.startswith("#"):
            break
        key, sep, value = line[1:].partition(":")
        if sep and key.strip().isidentifier():
            header.setdefault(key.strip().lower(), value.strip().strip('"'))
    return header


def load_benchmark(folder: str | Path, *, dataset: str | Path = DEFAULT_DATASET, limit: int | None = None,
                   pattern: str = "*.meo") -> list[BenchmarkItem]:
    """Every `.meo` file of `folder` matching `pattern` (sorted by name; the first `limit` of them)
    with its source motion.

    A `bandai:<clip name>` source (with or without `.bvh`) is read from the dataset cache
    `dataset`, opened once and only if some pair needs it; `deepmimic:NAME` and paths go through
    `meojax.load` (a relative path is taken from the `.meo` file's folder). Raises MeojaxError for
    an empty folder, a file without a `# source:` line, an unknown clip, or a missing cache.
    """
    from .io import load

    folder = Path(folder)
    files = sorted(f for f in folder.glob(pattern) if f.suffix == ".meo")
    if not files:
        raise MeojaxError(f"{folder}: no .meo files matching {pattern!r} here (a benchmark is a folder of programs with a `# source:` header)")
    if limit is not None:
        files = files[: max(int(limit), 0)]
    bandai = _BandaiClips(Path(dataset))
    items = []
    for path in files:
        text = path.read_text()
        header = read_header(text)
        source = header.get("source")
        if not source:
            raise MeojaxError(f"{path}: no `# source: ...` comment naming the motion (e.g. `# source: deepmimic:kick`)")
        if source.startswith("bandai:"):
            motion = bandai.clip(source.removeprefix("bandai:").strip(), path)
        elif source.startswith("deepmimic:"):
            motion = load(source)
        else:
            p = Path(source)
            motion = load(p if p.is_absolute() or p.exists() else path.parent / p)
        items.append(BenchmarkItem(path.stem, source, motion, text, header.get("instruction", ""), header.get("context", "")))
    return items


class _BandaiClips:
    """The dataset cache, opened on first use."""

    def __init__(self, path: Path):
        self.path = path
        self._dataset = None
        self._index: dict[str, int] = {}

    def clip(self, name: str, wanted_by: Path) -> Motion:
        if self._dataset is None:
            self._dataset = open_dataset(self.path, wanted_by=f"{wanted_by} (a bandai: source)")
            self._index = {n: i for i, n in enumerate(self._dataset.names)}
        key = name if name in self._index else name + ".bvh"
        if key not in self._index:
            close = difflib.get_close_matches(name, list(self._index), n=3, cutoff=0.6)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise MeojaxError(f"{wanted_by}: no clip {name!r} in {self.path}{hint}")
        return self._dataset.clip(self._index[key])


def open_dataset(path: str | Path = DEFAULT_DATASET, *, wanted_by: str = "the evaluation"):
    """The `MotionDataset` cache, or a MeojaxError that says how to build it."""
    from .io.dataset import MotionDataset

    path = Path(path)
    if not path.exists():
        raise MeojaxError(f"{wanted_by} needs the dataset cache {path}, which is missing: build it with `{BUILD_COMMAND}`")
    return MotionDataset.open(path)


# ------------------------------------------------------------------------------------------ reference set


def reference_features(dataset: str | Path = DEFAULT_DATASET, *, clips: int = REFERENCE_CLIPS, split: str = "train",
                       seed: int = 0, cache: str | Path | None = None) -> np.ndarray:
    """(clips, 32) geometric features of real clips of the dataset cache: the FID_g reference set.

    `clips` clips of the `split` ("train" or "validation"; all of them if there are fewer) are
    drawn with `seed`. The features are cached in `cache` (default: beside the dataset,
    `reference_features_<split>_<clips>_s<seed>.npz`) and rebuilt when the dataset file changes.
    """
    if split not in ("train", "validation"):
        raise MeojaxError(f"split must be 'train' or 'validation', got {split!r}")
    path = Path(dataset)
    cache = Path(cache) if cache is not None else path.with_name(f"reference_features_{split}_{clips}_s{seed}.npz")
    if not path.exists():
        raise MeojaxError(f"the FID_g reference set needs the dataset cache {path}, which is missing: build it with `{BUILD_COMMAND}`")
    stat = path.stat()
    fingerprint = f"{path.resolve()}:{stat.st_size}:{stat.st_mtime_ns}:v{FEATURES_VERSION}"
    if cache.exists():
        with np.load(cache) as d:
            if str(d["fingerprint"]) == fingerprint:
                return np.asarray(d["features"])
    ds = open_dataset(path, wanted_by="the FID_g reference set")
    pool = np.flatnonzero(~ds.validation if split == "train" else ds.validation)
    pool = pool[np.diff(ds.offsets)[pool] >= 2]
    chosen = np.sort(np.random.default_rng(seed).choice(pool, size=min(clips, len(pool)), replace=False))
    features = np.stack([_features(_positions_of(ds, c), ds.fps) for c in chosen])
    cache.parent.mkdir(parents=True, exist_ok=True)
    tmp = cache.with_name(cache.name + ".tmp.npz")
    np.savez(tmp, features=features, names=np.array([ds.names[c] for c in chosen]), fingerprint=fingerprint)
    tmp.replace(cache)
    return features


def _positions_of(ds, c: int) -> np.ndarray:
    a, b = ds.offsets[c], ds.offsets[c + 1]
    return motion_positions(Motion(ds.root[a:b], ds.rotations[a:b], ds.fps))


def _features(P: np.ndarray, fps: float) -> np.ndarray:
    return geometric_features(P, fps)


@dataclasses.dataclass(frozen=True, eq=False)
class Segments:
    """Stretches of motion, each described by its geometric (32) and kinetic (66) features."""

    lengths: tuple[int, ...]
    geometric: np.ndarray
    """(S, 32)"""
    kinetic: np.ndarray
    """(S, 66)"""

    @staticmethod
    def of(stretches: Sequence[np.ndarray], fps: float) -> "Segments":
        """From (frames, 22, 3) joint positions, one per stretch."""
        if not stretches:
            return Segments((), np.zeros((0, len(GEOMETRIC_FEATURES))), np.zeros((0, len(KINETIC_FEATURE_NAMES))))
        return Segments(tuple(len(P) for P in stretches), np.stack([geometric_features(P, fps) for P in stretches]),
                        np.stack([kinetic_features(P, fps) for P in stretches]))

    @staticmethod
    def concat(parts: Sequence["Segments"]) -> "Segments":
        parts = [p for p in parts if p.lengths]
        if not parts:
            return Segments.of([], 1.0)
        return Segments(sum((p.lengths for p in parts), ()), np.concatenate([p.geometric for p in parts]),
                        np.concatenate([p.kinetic for p in parts]))


def reference_windows(lengths: Sequence[int], dataset: str | Path = DEFAULT_DATASET, *, per_length: int = WINDOWS_PER_SEGMENT,
                      split: str = "train", seed: int = 0) -> Segments:
    """Real windows of the dataset cache, `per_length` of each of `lengths` frames (a length
    repeated draws again), from clips of `split` longer than the window, drawn with `seed`: the
    reference of the transition-window figures. A function of the sorted lengths and the seed."""
    if split not in ("train", "validation"):
        raise MeojaxError(f"split must be 'train' or 'validation', got {split!r}")
    ds = open_dataset(dataset, wanted_by="the transition-window reference set")
    pool = np.flatnonzero(~ds.validation if split == "train" else ds.validation)
    sizes = np.diff(ds.offsets)
    rng = np.random.default_rng(seed)
    stretches = []
    for n in sorted(int(n) for n in lengths):
        longer = pool[sizes[pool] > n]
        if not len(longer):
            raise MeojaxError(f"no {split} clip of the dataset is longer than {n} frames, for a reference window of that length")
        for c in rng.choice(longer, size=per_length):
            s = ds.offsets[c] + rng.integers(0, sizes[c] - n + 1)
            stretches.append(motion_positions(Motion(ds.root[s : s + n], ds.rotations[s : s + n], ds.fps)))
    return Segments.of(stretches, ds.fps)


# ------------------------------------------------------------------------------------------ engines


@dataclasses.dataclass(frozen=True, eq=False)
class Engine:
    """An engine under evaluation: a name for the tables and the infill strategy `apply` runs."""

    name: str
    infill: object
    """An infill name `apply` accepts ("spline"), or an `Infiller`."""


def as_engines(infill) -> list[Engine]:
    """Engines from a name, an `Infiller`, an `Engine`, or a sequence of them (names must differ)."""
    specs = [infill] if isinstance(infill, (str, Engine)) or callable(infill) else list(infill)
    engines = []
    for spec in specs:
        if isinstance(spec, Engine):
            engines.append(spec)
        elif isinstance(spec, str):
            engines.append(Engine(spec, spec))
        else:
            engines.append(Engine(getattr(spec, "name", type(spec).__name__), spec))
    names = [e.name for e in engines]
    if not engines or len(set(names)) != len(names):
        raise MeojaxError(f"engines need distinct names, got {names}")
    return engines


# ------------------------------------------------------------------------------------------ results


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


# ------------------------------------------------------------------------------------------ evaluation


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
        return _SourceFigures(P, _features(P, motion.fps), foot_skate(P, motion.fps), jerk(P, motion.fps))


def _run_pair(item: BenchmarkItem, src: _SourceFigures, engine: Engine, seed: int) -> PairResult:
    from .engine import apply
    from .language import parse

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
        features=_features(P, motion.fps), segments=Segments.of([P[a : b + 1] for _, _, a, b in spans], motion.fps),
        source_segments=Segments.of([src.positions[f : l + 1] for f, l, _, _ in spans], item.motion.fps), **base,
    )


def _keyframe_error(result, P_src: np.ndarray, P: np.ndarray, fmap: np.ndarray) -> tuple[float | None, int]:
    """Mean distance of each pinned joint to its target: translate targets and place goals at their
    frames, fix positions over their range (the targets the engine hands to IK)."""
    from .engine import place_goals  # the engine's own placement goals: the targets IK was given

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


# ------------------------------------------------------------------------------------------ reporting


def _f(x: float, digits: int = 3) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}"


def format_table(result: EvalResult) -> str:
    """The figures as one plain-text table: a column for the sources and one per engine, and the
    paper's numbers (on its own data) beside them."""
    engines = list(result.engines.values())
    rows: list[tuple[str, str, list[str], str]] = []
    p = PAPER

    def row(label, source, per_engine, paper=""):
        rows.append((label, source, per_engine, paper))

    row("Fidelity-Auto (statement checks passed)", "", [f"{_f(s.fidelity)} ({s.checks_passed}/{s.checks_total})" for s in engines],
        f"{p['fidelity'][0]}-{p['fidelity'][1]}")
    row("  mean over pairs", "", [_f(s.fidelity_per_pair) for s in engines])
    row("  counting failed pairs as failed", "", [_f(s.fidelity_counting_failures) for s in engines])
    row("'Unchanged frames' check (pairs)", "", [f"{s.unchanged_passed}/{s.unchanged_total}" for s in engines])
    row("G-MPJPE source vs edited (m)", "", [_f(s.g_mpjpe, 4) for s in engines], f"{p['g_mpjpe_m'][0]}-{p['g_mpjpe_m'][1]}")
    row("  same-length pairs only", "", [f"{_f(s.g_mpjpe_same_length, 4)} ({s.completed - s.retimed_pairs})" for s in engines])
    fid_paper = p["fid_g"]
    row(f"FID_g vs {result.reference_count} real clips", _f(result.fid_g_source, 4), [_f(s.fid_g, 4) for s in engines],
        f"src {fid_paper['source']} / ENG {fid_paper['ENG (diffusion)']} / spline {fid_paper['ENG-Interp (spline)']}")
    if result.window_reference_count:  # what tells infills apart: the transitions' kinetics
        row("Transition windows: FID_k (speed, acceleration)", _f(result.window_fid_k_source, 2), [_f(s.window_fid_k, 2) for s in engines])
    row("Foot skate (fraction of contact steps)", _f(engines[0].foot_skate_source), [_f(s.foot_skate) for s in engines])
    row("Jerk (m/s^3)", _f(engines[0].jerk_source, 1), [_f(s.jerk, 1) for s in engines])
    if result.window_reference_count:
        row(f"Transition windows: FID_g vs {result.window_reference_count} real", _f(result.window_fid_g_source, 4),
            [_f(s.window_fid_g, 4) for s in engines])
        row("  changed stretches measured", "", [str(s.segments) for s in engines])
    row("Keyframe error (m, mean over IK targets)", "", [f"{_f(s.keyframe_error, 4)} ({s.keyframe_targets})" for s in engines])
    row("  mean over pairs with IK targets", "", [_f(s.keyframe_error_per_pair, 4) for s in engines])
    row("Failures (pairs that raised)", "", [f"{len(s.failures)}/{s.pairs}" for s in engines])
    row("Time in apply (s)", "", [f"{s.seconds:.1f}" for s in engines])
    for kind in STATEMENT_KINDS:
        row(f"  fidelity: {kind}", "", [_kind_cell(s.by_kind.get(kind, (0, 0))) for s in engines])

    head = ("metric", "sources", [s.name for s in engines], "paper (its own data)")
    table = [head] + rows
    w0 = max(len(r[0]) for r in table)
    w1 = max(len(r[1]) for r in table)
    we = [max(len(r[2][i]) for r in table) for i in range(len(engines))]
    lines = [f"Benchmark: {result.items} pairs ({', '.join(f'{n} {k}' for k, n in result.sources.items())}); "
             f"FID_g reference: {result.reference_count} real clips"]
    for k, (label, source, cells, paper) in enumerate(table):
        cells_text = "  ".join(c.rjust(w) for c, w in zip(cells, we))
        lines.append(f"{label.ljust(w0)}  {source.rjust(w1)}  {cells_text}  {paper}".rstrip())
        if k == 0:
            lines.append("-" * len(lines[-1]))
    return "\n".join(lines)


def _kind_cell(pt: tuple[int, int]) -> str:
    passed, total = pt
    return f"{passed}/{total}" if total else "-"


def plot_result(result: EvalResult, path: str | Path) -> None:
    """Bars per metric and engine (sources beside them where they have a value), with the paper's
    numbers drawn as anchors, to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    engines = list(result.engines.values())
    names = [s.name for s in engines]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(3, 3, figsize=(14, 12))

    def bars(ax, labels, values, title, unit=""):
        vals = [v if v is not None and math.isfinite(v) else 0.0 for v in values]
        offset = 1 if labels[0] == "source" else 0  # an engine keeps its colour in every panel
        ax.bar(labels, vals, color=[("0.6" if i < offset else colours[(i - offset) % len(colours)]) for i in range(len(labels))])
        for i, v in enumerate(values):
            ax.text(i, vals[i], _f(v, 3), ha="center", va="bottom", fontsize=8)
        ax.set_title(title + (f" ({unit})" if unit else ""), fontsize=10)

    ax = axes[0, 0]
    bars(ax, names, [s.fidelity for s in engines], "Fidelity-Auto")
    ax.axhspan(*PAPER["fidelity"], color="0.85", zorder=0, label="paper 0.82-0.88")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, loc="lower right")

    ax = axes[0, 1]
    bars(ax, names, [s.g_mpjpe for s in engines], "G-MPJPE source vs edited", "m")
    ax.axhspan(*PAPER["g_mpjpe_m"], color="0.85", zorder=0, label="paper 0.063-0.08 m")
    ax.legend(fontsize=7, loc="upper right")

    ax = axes[0, 2]
    bars(ax, ["source"] + names, [result.fid_g_source] + [s.fid_g for s in engines], f"FID_g vs {result.reference_count} real clips")
    for (label, value), style in zip(((k, v) for k, v in PAPER["fid_g"].items() if k != "ENG-SS"), (":", "--", "-.")):
        ax.axhline(value, color="0.3", linestyle=style, linewidth=1, label=f"paper {label} {value} (AMASS)")
    ax.legend(fontsize=7, loc="upper left")

    ax = axes[1, 0]
    bars(ax, ["source"] + names, [engines[0].foot_skate_source] + [s.foot_skate for s in engines], "Foot skate", "fraction")

    ax = axes[1, 1]
    bars(ax, names, [s.keyframe_error_per_pair for s in engines], "Keyframe error, mean over pairs", "m")

    ax = axes[1, 2]
    width = 0.8 / max(len(engines), 1)
    x = np.arange(len(STATEMENT_KINDS))
    for i, s in enumerate(engines):
        frac = [s.by_kind[k][0] / s.by_kind[k][1] if s.by_kind.get(k, (0, 0))[1] else 0.0 for k in STATEMENT_KINDS]
        ax.bar(x + i * width, frac, width, label=s.name, color=colours[i % len(colours)])
    ax.set_xticks(x + width * (len(engines) - 1) / 2, STATEMENT_KINDS, fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_title("Fidelity by statement", fontsize=10)
    ax.legend(fontsize=7)

    ax = axes[2, 0]
    bars(ax, ["source"] + names, [engines[0].jerk_source] + [s.jerk for s in engines], "Jerk", "m/s^3")

    windows = f"changed stretches vs {result.window_reference_count} real windows"
    ax = axes[2, 1]
    bars(ax, ["source"] + names, [result.window_fid_g_source] + [s.window_fid_g for s in engines], f"Window FID_g, {windows}")

    ax = axes[2, 2]
    bars(ax, ["source"] + names, [result.window_fid_k_source] + [s.window_fid_k for s in engines], f"Window FID_k, {windows}")

    fig.suptitle(f"meojax edit benchmark: {result.items} pairs. Grey bands and lines: the paper's numbers on its own data "
                 "(AMASS / MDM / MoMask), anchors, not like-for-like", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)


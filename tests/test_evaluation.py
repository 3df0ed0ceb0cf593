"""The edit benchmark and the evaluation: the benchmark folder's programs parse, name their source
and cover every statement, timing form and kind of moment of the language (checked on the parsed
syntax trees); every program fits its motion; `evaluate` on three short pairs gives figures in
range; the reference set is cached; a missing dataset cache is a clear error; the `eval` parser.

Data-dependent tests skip when the shared data (DeepMimic clips) or the dataset cache is missing,
saying how to get it. The `evaluate` run uses three DeepMimic pairs that share one padded length
and compile only rotation kernels, so it stays a few seconds after compilation.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from _shared import need_data

from meojax import language as L
from meojax.errors import MeojaxError
from meojax.evaluation import (
    STATEMENT_KINDS, Engine, Segments, as_engines, evaluate, load_benchmark, read_header, reference_features,
    reference_windows,
)
from meojax.language import parse

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT / "experiments" / "benchmark"
CACHE = ROOT / "cache" / "bandai.npz"
FILES = sorted(BENCHMARK.glob("*.meo"))
SMALL = ("dm_kick_arms_out", "dm_kick_faster", "dm_walk_pause")


SMALL_CACHE_TRAIN_CLIPS = 40


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    """The dataset cache `experiments/build_dataset.py` writes, if it is there; else one built here
    from ../shared/data/bandai the same way, of the clips the benchmark names and the first
    `SMALL_CACHE_TRAIN_CLIPS` training clips (12 s here, where the whole dataset takes 6 minutes)."""
    if CACHE.exists():
        return CACHE
    import tarfile

    from meojax.io.dataset import build, is_validation

    bandai = need_data("bandai")
    named = {line.split("bandai:", 1)[1].strip() for f in FILES for line in f.read_text().splitlines()
             if line.startswith("# source: bandai:")}
    named |= {n + ".bvh" for n in named}
    train = []

    def wanted(name: str) -> bool:
        if not name.endswith(".bvh"):
            return False
        if Path(name).name in named:
            return True
        if len(train) < SMALL_CACHE_TRAIN_CLIPS and not is_validation(name, 0.1):
            train.append(name)
            return True
        return False

    def clips():  # each tarball read once, as a stream
        for tar_path in sorted(bandai.glob("*.tar.gz")):
            with tarfile.open(tar_path, "r|gz") as tf:
                for member in tf:
                    if wanted(member.name):
                        yield member.name, tf.extractfile(member).read().decode(), "{}"

    dataset, _ = build(clips(), fps=30.0, validation_fraction=0.1)
    path = tmp_path_factory.mktemp("dataset") / "bandai.npz"
    dataset.save(path)
    return path


def nodes(node):
    """Every syntax-tree node under `node` (itself included), depth first."""
    yield node
    if dataclasses.is_dataclass(node):
        for f in dataclasses.fields(node):
            value = getattr(node, f.name)
            for v in value if isinstance(value, tuple) else (value,):
                if isinstance(v, L.Node):
                    yield from nodes(v)


PROGRAMS = {p.stem: parse(p.read_text()) for p in FILES}


# --------------------------------------------------------------------------- the benchmark folder


def test_the_benchmark_has_at_least_60_pairs():
    assert len(FILES) >= 60, f"{BENCHMARK} holds {len(FILES)} .meo files"


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_every_pair_names_its_source_and_says_the_edit(path):
    header = read_header(path.read_text())
    kind, _, name = header.get("source", "").partition(":")
    assert kind in ("deepmimic", "bandai") and name, f"{path.name}: header {header}"
    assert header.get("instruction"), f"{path.name}: no `# instruction:` comment"
    program = PROGRAMS[path.stem]
    assert program.loaded == "motion_0" and program.saved == "motion_1"
    assert 1 <= len(program.edits) <= 3, f"{path.name} has {len(program.edits)} edit statements"


def test_the_benchmark_covers_every_statement_timing_and_moment():
    seen: set[str] = set()
    for program in PROGRAMS.values():
        for n in nodes(program):
            if isinstance(n, L.Edit):
                seen.add(n.keyword)
            elif isinstance(n, (L.At, L.Starting, L.FromTo, L.Throughout)):
                seen.add(n.keyword)
            elif isinstance(n, L.Extremum):
                seen.add(f"when {n.query}")
            elif isinstance(n, L.Shifted):
                seen.add("shift +" if n.offset > 0 else "shift -")
            elif isinstance(n, L.Let):
                seen.add("let")
            else:
                seen.add(type(n).__name__)
    wanted = {
        *STATEMENT_KINDS, "at", "starting", "from", "throughout",
        "Start", "Middle", "End", "FrameAt", "NamedMoment", "let", "shift +", "shift -",
        "Before", "After", "Between",
        *(f"when {q}" for q in ("highest", "lowest", "furthest_from_body", "closest_to_body", "fastest")),
    }
    assert wanted <= seen, f"not covered: {sorted(wanted - seen)}"


def test_the_benchmark_mixes_sources_and_statement_counts():
    sources = [read_header(p.read_text())["source"] for p in FILES]
    assert sum(s.startswith("bandai:") for s in sources) >= 20
    assert sum(s.startswith("deepmimic:") for s in sources) >= 20
    counts = {len(p.edits) for p in PROGRAMS.values()}
    assert counts == {1, 2, 3}


def test_every_program_fits_its_motion(cache):
    """Every source exists (Bandai ones among the validation clips) and every program resolves on
    it: each moment a frame of the motion, each search over a non-empty set of frames."""
    need_data("deepmimic")
    from meojax.constraints import compile_program, resolve
    from meojax.io.dataset import MotionDataset

    items = load_benchmark(BENCHMARK, dataset=cache)
    assert len(items) == len(FILES)
    ds = MotionDataset.open(cache)
    validation = {n for n, v in zip(ds.names, ds.validation) if v}
    for item in items:
        if item.source_name.startswith("bandai:"):
            name = item.source_name.removeprefix("bandai:")
            assert name in validation or name + ".bvh" in validation, f"{item.name}: {name} is not a validation clip"
        resolve(compile_program(parse(item.program_text)), item.motion)


# --------------------------------------------------------------------------- evaluate


@pytest.fixture(scope="module")
def small_result():
    need_data("deepmimic")
    import meojax as mj
    from meojax.kinematics import motion_positions
    from meojax.evaluation import BenchmarkItem
    from meojax.metrics import geometric_features

    items = []
    for name in SMALL:
        text = (BENCHMARK / f"{name}.meo").read_text()
        source = read_header(text)["source"]
        items.append(BenchmarkItem(name, source, mj.load(source), text))
    # a stand-in reference set that needs no cache: the DeepMimic clips themselves
    clips = ("walk", "run", "jump", "kick", "punch", "spin", "dance_a", "dance_b", "cartwheel", "roll")
    motions = [mj.load(f"deepmimic:{c}") for c in clips]
    reference = np.stack([geometric_features(motion_positions(m), m.fps) for m in motions])
    asked = []

    def windows(lengths):  # and stand-in real windows: the first `n` frames of each clip long enough
        asked.append(tuple(lengths))
        return Segments.of([motion_positions(m)[:n] for n in lengths for m in motions if m.num_frames >= n], motions[0].fps)

    result = evaluate(items, ["spline"], reference_features=reference, window_reference=windows)
    return result, asked


def test_evaluate_gives_figures_in_range(small_result, tmp_path):
    small_result, asked = small_result
    s = small_result.engines["spline"]
    assert s.pairs == s.completed == 3 and not s.failures
    assert s.checks_total == 4  # two rotates, a speed, a pause
    assert 0.0 <= s.fidelity <= 1.0 and 0.0 <= s.fidelity_per_pair <= 1.0
    assert s.by_kind["rotate"][1] == 2 and s.by_kind["speed"][1] == 1 and s.by_kind["pause"][1] == 1
    assert s.unchanged_total == 3
    assert 0.0 <= s.g_mpjpe < 0.2 and 0.0 <= s.g_mpjpe_same_length < 0.2
    assert s.retimed_pairs == 2
    assert np.isfinite(s.fid_g) and s.fid_g >= 0.0 and np.isfinite(small_result.fid_g_source)
    assert 0.0 <= s.foot_skate <= 1.0 and 0.0 <= s.foot_skate_source <= 1.0
    assert s.keyframe_targets == 0  # rotations and retimes pin no IK target
    # the transition windows: one changed stretch per pair here, the reference asked for once, for the sources' lengths
    assert s.segments == 3 and len(asked) == 1
    assert sorted(asked[0]) == sorted(n for p in small_result.pairs for n in p.source_segments.lengths)
    assert all(n >= 9 for n in asked[0])
    assert small_result.window_reference_count > 3
    for v in (s.window_fid_g, s.window_fid_k, small_result.window_fid_g_source, small_result.window_fid_k_source):
        assert np.isfinite(v) and v >= 0.0
    assert s.window_fid_k_source == small_result.window_fid_k_source  # every pair ran
    slow = {p.item: p for p in small_result.pairs}["dm_kick_faster"]
    assert slow.segments.lengths[0] < slow.source_segments.lengths[0]  # the edited stretch is the retimed one
    retimed = {p.item: p for p in small_result.pairs}
    assert retimed["dm_walk_pause"].edited_frames == retimed["dm_walk_pause"].source_frames + 15
    assert retimed["dm_kick_faster"].edited_frames < retimed["dm_kick_faster"].source_frames

    table = small_result.table()
    assert "Fidelity-Auto" in table and "spline" in table and "G-MPJPE" in table and "FID_k" in table
    out = tmp_path / "eval.json"
    small_result.write_json(out)
    data = json.loads(out.read_text())
    assert data["engines"]["spline"]["checks_total"] == 4 and len(data["pairs"]) == 3
    assert data["window_fid_k_source"] > 0 and data["engines"]["spline"]["window_fid_k"] >= 0
    assert [len(p["segment_frames"]) for p in data["pairs"]] == [1, 1, 1]
    png = tmp_path / "eval.png"
    small_result.plot(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_keyframe_error_measures_the_ik_targets():
    need_data("deepmimic")
    import meojax as mj
    from meojax.evaluation import BenchmarkItem

    text = (BENCHMARK / "dm_kick_higher.meo").read_text()
    item = BenchmarkItem("dm_kick_higher", "deepmimic:kick", mj.load("deepmimic:kick"), text)
    result = evaluate([item], "spline", reference_features=np.eye(3, 32))
    assert result.window_reference_count == 0 and np.isnan(result.engines["spline"].window_fid_k)  # none asked for
    assert "FID_k" not in result.table()
    pair = result.pairs[0]
    assert pair.keyframe_targets == 1 and 0.0 <= pair.keyframe_error < 0.05
    assert pair.checks[0].passed


def test_a_failing_pair_is_listed_not_raised():
    need_data("deepmimic")
    import meojax as mj
    from meojax.evaluation import BenchmarkItem

    bad = "# source: deepmimic:kick\nload motion_0\ntranslate right_ankle up at frame 400\nsave motion_1\n"
    item = BenchmarkItem("out_of_range", "deepmimic:kick", mj.load("deepmimic:kick"), bad)
    s = evaluate([item], "spline", reference_features=np.eye(3, 32)).engines["spline"]
    assert s.completed == 0 and s.failures and "400" in s.failures[0][1]
    assert s.fidelity_counting_failures == 0.0


def test_engines_come_from_names_infillers_or_engine_objects():
    from meojax.infill import SplineInfill

    spline = SplineInfill()
    engines = as_engines(["spline", Engine("ENG-Interp", spline)])
    assert [e.name for e in engines] == ["spline", "ENG-Interp"] and engines[1].infill is spline
    assert as_engines("spline")[0].infill == "spline"
    with pytest.raises(MeojaxError):
        as_engines(["spline", "spline"])


# --------------------------------------------------------------------------- sources and the reference set


def test_a_missing_cache_says_how_to_build_it(tmp_path):
    (tmp_path / "p.meo").write_text("# source: bandai:dataset-1_bow_proud_001\nload motion_0\npause at middle for 5 frames\nsave motion_1\n")
    with pytest.raises(MeojaxError, match="build_dataset.py"):
        load_benchmark(tmp_path, dataset=tmp_path / "missing.npz")
    with pytest.raises(MeojaxError, match="build_dataset.py"):
        reference_features(tmp_path / "missing.npz")


def test_a_pattern_picks_pairs(tmp_path):
    need_data("deepmimic")
    for name in ("dm_a", "dm_b", "xx_c"):
        (tmp_path / f"{name}.meo").write_text("# source: deepmimic:walk\nload motion_0\npause at middle for 5 frames\nsave motion_1\n")
    assert [i.name for i in load_benchmark(tmp_path, pattern="dm_*")] == ["dm_a", "dm_b"]
    with pytest.raises(MeojaxError, match="matching"):
        load_benchmark(tmp_path, pattern="zz_*")


def test_a_pair_without_a_source_is_refused(tmp_path):
    (tmp_path / "p.meo").write_text("load motion_0\npause at middle for 5 frames\nsave motion_1\n")
    with pytest.raises(MeojaxError, match="source"):
        load_benchmark(tmp_path)


def test_bandai_sources_and_the_cached_reference_set(tmp_path, cache):
    (tmp_path / "p.meo").write_text("# source: bandai:dataset-1_bow_proud_001\nload motion_0\npause at middle for 5 frames\nsave motion_1\n")
    (item,) = load_benchmark(tmp_path, dataset=cache)
    assert item.motion.num_frames == 137 and item.motion.fps == 30.0
    (tmp_path / "p.meo").write_text("# source: bandai:dataset-1_bow_prod_001\nload motion_0\nsave motion_1\n")
    with pytest.raises(MeojaxError, match="did you mean"):
        load_benchmark(tmp_path, dataset=cache)

    features_file = tmp_path / "ref.npz"
    first = reference_features(cache, clips=12, cache=features_file)
    assert first.shape == (12, 32) and ((first >= 0) & (first <= 1)).all()
    with np.load(features_file) as d:
        names = list(d["names"])
    from meojax.io.dataset import MotionDataset

    ds = MotionDataset.open(cache)
    train = {n for n, v in zip(ds.names, ds.validation) if not v}
    assert set(names) <= train
    np.testing.assert_array_equal(reference_features(cache, clips=12, cache=features_file), first)


def test_reference_windows_are_real_stretches_of_the_asked_lengths(cache):
    w = reference_windows([30, 12, 30], cache, per_length=2)
    assert w.lengths == (12, 12, 30, 30, 30, 30) and w.geometric.shape == (6, 32) and w.kinetic.shape == (6, 66)
    again = reference_windows([12, 30, 30], cache, per_length=2)
    np.testing.assert_array_equal(again.kinetic, w.kinetic)  # a function of the sorted lengths and the seed
    assert not np.array_equal(reference_windows([12, 30, 30], cache, per_length=2, seed=1).kinetic, w.kinetic)
    assert (w.kinetic > 0).all()  # real motion moves every joint
    with pytest.raises(MeojaxError, match="longer than"):
        reference_windows([10**6], cache)


# --------------------------------------------------------------------------- the command line


def test_the_eval_parser():
    from meojax.cli.eval import add_eval_parser, cmd_eval

    ap = argparse.ArgumentParser()
    add_eval_parser(ap.add_subparsers(dest="command"))
    args = ap.parse_args(["eval", "--infill", "spline", "diffusion", "--limit", "5", "--json", "o.json", "--plot", "o.png"])
    assert args.func is cmd_eval and args.infill == ["spline", "diffusion"] and args.limit == 5
    assert args.benchmark == "experiments/benchmark" and args.json == "o.json" and args.plot == "o.png"
    assert ap.parse_args(["eval"]).infill is None and ap.parse_args(["eval"]).task == "edit"  # the engines default by task, in cmd_eval
    inbetween = ap.parse_args(["eval", "--task", "inbetween", "--clips", "a.bvh", "d/"])
    assert inbetween.task == "inbetween" and inbetween.clips == ["a.bvh", "d/"]
    assert ap.parse_args(["eval", "--pattern", "bd_*"]).pattern == "bd_*"
    assert ap.parse_args(["eval", "--weights", "w"]).weights == "w" and ap.parse_args(["eval"]).weights is None

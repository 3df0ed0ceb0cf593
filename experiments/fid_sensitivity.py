"""How much FID_g can tell infill engines apart on a benchmark split: the diffusion engine over
several seeds, the spline, and an engine that pastes the keyframes into the untouched source with
no transition at all (the keyframes' own share of the edited set's FID_g).

    python experiments/fid_sensitivity.py [--pattern 'bd_*'] [--seeds 0 1 2] [--windows]

Prints one JSON row per run (FID_g, foot skate, jerk) and the sources' FID_g.

`--windows` adds FID_g on the transition windows alone: each pair's changed frames
(`Plan.window()`, mapped through the edit's frame map), against real windows of the same lengths
(`WINDOWS_PER_SEGMENT` per segment, from the reference set's training clips), next to the
sources' segments at the same places. Whole-clip features are fractions of frames, so a few
infilled frames move them little; on the windows the infill is all there is.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from meojax.constraints.plan import motion_positions
from meojax.engine import apply
from meojax.evaluation import Engine, evaluate, load_benchmark, open_dataset, reference_features
from meojax.infill.base import enforce_constraints
from meojax.language import parse
from meojax.metrics import fid_g, geometric_features
from meojax.motion import Motion

WINDOWS_PER_SEGMENT = 20
"""Real windows drawn per edited segment, of the segment's length."""


def paste_keyframes(problem, key):
    """The keyframes on the source: every free frame left as it was."""
    return enforce_constraints(problem, problem.source)


def _segments(items, engine, seed):
    """[(features of the edited segment, features of the source segment, length)] over the pairs."""
    out = []
    for item in items:
        result = apply(parse(item.program_text), item.motion, infill=engine.infill if isinstance(engine, Engine) else engine, seed=seed)
        P, P_src, fmap = motion_positions(result.motion), motion_positions(item.motion), np.asarray(result.frame_map)
        fps = item.motion.fps
        for first, last in result.plan.window():
            a, b = int(fmap[first]), int(fmap[last])
            if b - a < 8 or last - first < 8:
                continue
            out.append((geometric_features(P[a : b + 1], fps), geometric_features(P_src[first : last + 1], fps), b - a + 1))
    return out


def _real_windows(lengths, seed=0):
    """Features of real training windows, `WINDOWS_PER_SEGMENT` per requested length."""
    ds = open_dataset(wanted_by="the window reference set")
    rng = np.random.default_rng(seed)
    clips = np.flatnonzero(~ds.validation)
    feats = []
    for n in lengths:
        for _ in range(WINDOWS_PER_SEGMENT):
            while True:
                c = rng.choice(clips)
                a, b = ds.offsets[c], ds.offsets[c + 1]
                if b - a > n:
                    break
            s = a + rng.integers(0, b - a - n)
            m = Motion(ds.root[s : s + n], ds.rotations[s : s + n], ds.fps)
            feats.append(geometric_features(motion_positions(m), ds.fps))
    return np.stack(feats)


def main(pattern: str, seeds: list[int], windows: bool) -> None:
    items = load_benchmark("experiments/benchmark", pattern=pattern)
    reference = reference_features()
    runs = [(f"diffusion seed {s}", "diffusion", s) for s in seeds]
    runs += [("spline", "spline", 0), ("paste keyframes", Engine("paste keyframes", paste_keyframes), 0)]
    for label, engine, seed in runs:
        result = evaluate(items, [engine], reference_features=reference, seed=seed)
        e = next(iter(result.engines.values()))
        print(json.dumps({"run": label, "pairs": e.completed, "fid_g": round(e.fid_g, 4), "fid_g_sources": round(result.fid_g_source, 4),
                          "foot_skate": round(e.foot_skate, 4), "jerk": round(e.jerk, 1)}), flush=True)
    if not windows:
        return
    real = None
    for label, engine, seed in runs:
        segs = _segments(items, engine, seed)
        if real is None:
            real = _real_windows([n for _, _, n in segs])
            print(json.dumps({"run": "source segments", "segments": len(segs), "window_fid_g": round(fid_g(np.stack([s for _, s, _ in segs]), real), 4)}), flush=True)
        print(json.dumps({"run": label, "segments": len(segs), "window_fid_g": round(fid_g(np.stack([f for f, _, _ in segs]), real), 4)}), flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pattern", default="bd_*", help="which benchmark pairs (default: the Bandai validation clips)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--windows", action="store_true", help="also FID_g on the transition windows alone")
    a = ap.parse_args()
    main(a.pattern, a.seeds, a.windows)

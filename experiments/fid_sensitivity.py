"""How much FID_g and FID_k can tell infill engines apart on a benchmark split: the diffusion engine
over several seeds, the spline, and an engine that pastes the keyframes into the untouched source
with no transition at all (the keyframes' own share of the edited set's figures).

    python experiments/fid_sensitivity.py [--pattern 'bd_*'] [--seeds 0 1 2]

Prints one JSON row per run: whole-clip FID_g, foot skate and jerk, and the transition-window
FID_g and FID_k of `meojax.evaluation` (each pair's changed stretches against real windows of the
same lengths), then the sources' figures. Whole-clip features are fractions of frames, so a few
infilled frames move them little; on the windows the infill is all there is.

Each row also names the windows FID_k leans on most (`influence`: how far FID_k falls when that
window alone is left out, the pair it belongs to): a few dozen windows in 66 dimensions make a
covariance that one window can swing.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from meojax.evaluation import Engine, Segments, evaluate, load_benchmark, reference_features, reference_windows
from meojax.infill.base import enforce_constraints
from meojax.metrics.kinetic import fid_k

INFLUENTIAL = 3


def paste_keyframes(problem, key):
    """The keyframes on the source: every free frame left as it was."""
    return enforce_constraints(problem, problem.source)


def influence(pairs, attribute: str, reference: Segments | None) -> list[tuple[str, float]]:
    """The windows whose leaving out lowers FID_k most: (pair, FID_k - FID_k without it); none
    without a `reference`."""
    if reference is None:
        return []
    parts = [(p.item, getattr(p, attribute)) for p in pairs if getattr(p, attribute)]
    owners = [item for item, segments in parts for _ in segments.lengths]
    k = Segments.concat([segments for _, segments in parts]).kinetic
    whole = fid_k(k, reference.kinetic)
    drop = [whole - fid_k(np.delete(k, i, axis=0), reference.kinetic) for i in range(len(k))]
    return [(owners[i], round(float(drop[i]), 2)) for i in np.argsort(drop)[::-1][:INFLUENTIAL]]


def main(pattern: str, seeds: list[int]) -> None:
    items = load_benchmark("experiments/benchmark", pattern=pattern)
    reference = reference_features()
    runs = [(f"diffusion seed {s}", "diffusion", s) for s in seeds]
    runs += [("spline", "spline", 0), ("paste keyframes", Engine("paste keyframes", paste_keyframes), 0)]
    result = None
    drawn = {}  # the real windows the current run measured against

    def window_reference(lengths):
        drawn["windows"] = reference_windows(lengths)
        return drawn["windows"]

    for label, engine, seed in runs:
        drawn.clear()  # none drawn (fewer than two stretches): no window figures, not the last run's
        result = evaluate(items, [engine], reference_features=reference, seed=seed, window_reference=window_reference)
        e = next(iter(result.engines.values()))
        ok = [p for p in result.pairs if p.error is None]
        windows = drawn.get("windows")
        print(json.dumps({"run": label, "pairs": e.completed, "fid_g": round(e.fid_g, 4), "foot_skate": round(e.foot_skate, 4),
                          "jerk": round(e.jerk, 1), "segments": e.segments, "window_fid_g": round(e.window_fid_g, 4),
                          "window_fid_k": round(e.window_fid_k, 2), "influence": influence(ok, "segments", windows)}), flush=True)
    print(json.dumps({"run": "sources", "fid_g": round(result.fid_g_source, 4), "window_fid_g": round(result.window_fid_g_source, 4),
                      "window_fid_k": round(result.window_fid_k_source, 2), "real_windows": result.window_reference_count,
                      "influence": influence(ok, "source_segments", windows)}), flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pattern", default="bd_*", help="which benchmark pairs (default: the Bandai validation clips)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    a = ap.parse_args()
    main(a.pattern, a.seeds)

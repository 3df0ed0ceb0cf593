"""The Bandai benchmark's programs on other clips: each `bd_*` program applied to another Bandai
validation clip of the same action (the first by name that no pair uses), a check of the infill
figures on pairs that played no part in choosing the sampler's settings.

    python experiments/other_clips.py [--smooth 0 3 4 6] [--seed 0]

A program that does not fit its new clip (a frame past its end, say) counts as a failed pair, the
same for every engine. Prints `meojax eval`'s table for the diffusion engine at each filter width
(`DiffusionInfill.load(smooth=S)`) and the spline, then one JSON row per engine.
"""

from __future__ import annotations

import argparse
import json
import re

from meojax.evaluation import (BenchmarkItem, Engine, evaluate, load_benchmark, open_dataset, reference_features,
                               reference_windows)
from meojax.infill.diffusion import DiffusionInfill


def other_clip_items(pattern: str = "bd_*") -> tuple[list[BenchmarkItem], list[str]]:
    """The moved pairs, and the names of the programs left out (no unused clip of their action)."""
    items = load_benchmark("experiments/benchmark", pattern=pattern)
    ds = open_dataset()
    used = {it.source_name.removeprefix("bandai:") for it in items}
    free = sorted(n for n, v in zip(ds.names, ds.validation) if v and n not in used)
    index = {n: i for i, n in enumerate(ds.names)}
    moved, left_out = [], []
    for it in items:
        name = it.source_name.removeprefix("bandai:")
        action = re.match(r"(dataset-\d_[a-z-]+)_", name).group(1)  # dataset-2_wave-right-hand
        other = next((n for n in free if n.startswith(action + "_")), None)
        if other is None:
            left_out.append(it.name)
            continue
        free.remove(other)
        moved.append(BenchmarkItem(it.name, f"bandai:{other}", ds.clip(index[other]), it.program_text.replace(name, other),
                                   it.instruction, it.context))
    return moved, left_out


def main(smooth: list[float], seed: int) -> None:
    items, left_out = other_clip_items()
    print(json.dumps({"pairs": len(items), "left_out": left_out}), flush=True)
    engines = [Engine(f"diffusion smooth={s:g}", DiffusionInfill.load(smooth=s)) for s in smooth] + [Engine("spline", "spline")]
    result = evaluate(items, engines, reference_features=reference_features(), window_reference=reference_windows, seed=seed)
    print(result.table())
    for name, e in result.engines.items():
        print(json.dumps({"engine": name, "pairs": e.completed, "fidelity": round(e.fidelity, 4), "fid_g": round(e.fid_g, 4),
                          "foot_skate": round(e.foot_skate, 4), "jerk": round(e.jerk, 1), "g_mpjpe": round(e.g_mpjpe, 4),
                          "window_fid_g": round(e.window_fid_g, 4), "window_fid_k": round(e.window_fid_k, 2)}), flush=True)
    print(json.dumps({"engine": "sources", "fid_g": round(result.fid_g_source, 4), "window_fid_g": round(result.window_fid_g_source, 4),
                      "window_fid_k": round(result.window_fid_k_source, 2)}), flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smooth", type=float, nargs="+", default=[0.0, 3.0, 4.0, 6.0])
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    main(a.smooth, a.seed)

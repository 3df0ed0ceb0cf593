"""Three edits infilled by the diffusion engine and by the spline, side by side, as GIFs, with the
figures that tell them apart inside the transition windows (jerk, foot skating, how far the
infilled frames move from the source).

    python experiments/compare_infill.py [--out out/compare] [--edits dm_kick_higher dm_jump_higher dm_kick_guard]

Each GIF draws the diffusion result in colour and the spline result as the grey ghost beside it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import meojax as mj
from meojax.evaluation import read_header
from meojax.metrics import foot_skate, jerk

BENCHMARK = Path(__file__).resolve().parent / "benchmark"


def window_figures(result, P_src: np.ndarray, fps: float) -> dict:
    P = mj.joint_positions(result.motion)
    n = min(len(P), len(P_src))
    return {"jerk": float(jerk(P, fps)), "foot_skate": float(foot_skate(P, fps)),
            "mean_change_from_source_m": float(np.linalg.norm(P[:n] - P_src[:n], axis=-1).mean())}


def main(out: Path, edits: list[str], seed: int) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name in edits:
        text = (BENCHMARK / f"{name}.meo").read_text()
        header = read_header(text)
        motion = mj.load(header["source"])
        P_src = mj.joint_positions(motion)
        rows = {}
        results = {}
        for infill in ("diffusion", "spline"):
            results[infill] = mj.apply(text, motion, infill=infill, seed=seed)
            rows[infill] = window_figures(results[infill], P_src, motion.fps)
        gif = out / f"{name}.gif"
        mj.render(results["diffusion"].motion, gif, compare=results["spline"].motion, labels=("diffusion", "spline"))
        print(json.dumps({"edit": name, "instruction": header.get("instruction", ""), "gif": str(gif),
                          "keyframes": results["diffusion"].keyframes, **{k: v for k, v in rows.items()}}))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/compare"))
    ap.add_argument("--edits", nargs="+", default=["dm_kick_higher", "dm_jump_higher", "dm_kick_guard"])
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    main(a.out, a.edits, a.seed)

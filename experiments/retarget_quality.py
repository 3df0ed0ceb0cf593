"""Retargeting quality on real clips, as a Markdown table, plus a GIF of deepmimic:kick beside a
Bandai kick.

    python experiments/retarget_quality.py [--data ../shared/data] [--bandai-every 10] [--gif out/kicks.gif]

Per source: the mean and worst angle between each source bone's world direction and the
retargeted bone's, and the canonical feet's height error on the source's contact frames.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

import meojax as mj
from meojax.io import load_with_report
from meojax.io.dataset import iter_bandai
from meojax.io.formats import load_bvh

ROOT = Path(__file__).resolve().parents[1]


@dataclasses.dataclass(frozen=True)
class Config:
    data: Path = ROOT.parent / "shared" / "data"
    """The shared data folder."""
    bandai_every: int = 10
    """Use every n-th Bandai clip."""
    gif: Path = ROOT / "out" / "deepmimic_kick_vs_bandai_kick.gif"
    """Where the comparison GIF goes."""


def row(name: str, reports: list) -> str:
    mean = np.mean([r.bone_angle_mean_deg for r in reports])
    worst = np.max([r.bone_angle_max_deg for r in reports])
    feet = np.mean([abs(r.contact_height_mean_m) for r in reports]) * 100
    feet_worst = np.max([r.contact_height_max_m for r in reports]) * 100
    return f"| {name} | {len(reports)} | {mean:.3f} | {worst:.2f} | {feet:.2f} | {feet_worst:.2f} |"


def main(cfg: Config) -> None:
    print("| source | clips | bone angle mean (deg) | worst (deg) | feet on contact frames: mean abs (cm) | worst (cm) |")
    print("|---|---|---|---|---|---|")
    bandai, kick = [], None
    for k, (name, text, _) in enumerate(iter_bandai(cfg.data / "bandai")):
        if "dataset-1_kick_normal" in name:
            kick = load_bvh(name, text=text)[0]
        if k % cfg.bandai_every == 0:
            bandai.append(load_bvh(name, text=text)[1])
    print(row(f"Bandai (every {cfg.bandai_every}th clip)", bandai))
    for f in ("cmu_01_01.bvh", "reactidle_003.bvh"):
        print(row(f, [load_with_report(cfg.data / "fixtures" / f)[1]]))
    names = sorted(p.stem.removeprefix("humanoid3d_") for p in (cfg.data / "deepmimic").glob("humanoid3d_*.txt"))
    print(row("DeepMimic (all clips)", [load_with_report(f"deepmimic:{n}")[1] for n in names]))
    if kick is not None:
        cfg.gif.parent.mkdir(parents=True, exist_ok=True)
        mj.render(mj.load("deepmimic:kick"), cfg.gif, compare=kick, labels=("deepmimic:kick", "Bandai kick_normal_001"))
        print(f"\nwrote {cfg.gif}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in dataclasses.fields(Config):
        ap.add_argument(f"--{f.name.replace('_', '-')}", type=type(f.default), default=f.default)
    main(Config(**vars(ap.parse_args())))

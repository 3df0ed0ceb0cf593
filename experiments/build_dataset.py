"""Build the training dataset: every Bandai-Namco clip, read from the tarballs in place, retargeted
to SMPL-22, cached as one array file with a train/validation split by clip.

    python experiments/build_dataset.py [--data ../shared/data] [--out cache/bandai.npz]

Prints how long it took, how big it is, and the retargeting quality over all clips.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from meojax.io.dataset import build, count_bandai, iter_bandai

ROOT = Path(__file__).resolve().parents[1]


@dataclasses.dataclass(frozen=True)
class Config:
    data: Path = ROOT.parent / "shared" / "data"
    """The shared data folder (with bandai/ inside)."""
    out: Path = ROOT / "cache" / "bandai.npz"
    """Where the dataset is written."""
    fps: float = 30.0
    """Frame rate of the dataset."""
    validation_fraction: float = 0.1
    """Share of clips held out, chosen by a hash of the clip name."""


def main(cfg: Config) -> None:
    bandai = cfg.data / "bandai"
    t0 = time.perf_counter()
    with tqdm(total=count_bandai(bandai), desc="retargeting", unit="clip") as bar:
        ds, rows = build(iter_bandai(bandai), fps=cfg.fps, validation_fraction=cfg.validation_fraction, progress=bar)
    cfg.out.parent.mkdir(parents=True, exist_ok=True)
    ds.save(cfg.out)
    (cfg.out.with_suffix(".report.jsonl")).write_text("".join(json.dumps(r) + "\n" for r in rows))
    seconds = time.perf_counter() - t0
    mean = np.array([r["bone_angle_mean_deg"] for r in rows])
    worst = np.array([r["bone_angle_max_deg"] for r in rows])
    contact = np.array([r["contact_height_mean_m"] for r in rows])
    print(json.dumps({
        "clips": ds.num_clips, "validation_clips": int(ds.validation.sum()), "frames": int(ds.offsets[-1]),
        "hours": round(float(ds.offsets[-1]) / cfg.fps / 3600, 3), "seconds": round(seconds, 1),
        "file": str(cfg.out), "megabytes": round(cfg.out.stat().st_size / 2**20, 1),
        "bone_angle_mean_deg": float(mean.mean()), "bone_angle_worst_deg": float(worst.max()),
        "contact_height_mean_m": float(contact.mean()), "contact_height_worst_m": float(np.max([r["contact_height_max_m"] for r in rows])),
    }, indent=1))


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in dataclasses.fields(Config):
        ap.add_argument(f"--{f.name.replace('_', '-')}", type=type(f.default), default=f.default)
    main(Config(**vars(ap.parse_args())))

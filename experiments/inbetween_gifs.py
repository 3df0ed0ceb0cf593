"""Transitions of the in-betweening benchmark as GIFs: SLERP and the shipped diffusion engine
across one gap, each drawn over the truth (grey), on Bandai validation clips the models never saw.

    python experiments/inbetween_gifs.py [--gap 30] [--kinds walk-turn-left run wave-right-hand] [--out docs/images]

For each kind, the first window (`meojax.inbetween.windows`, 16 past and 16 future frames known) of
the first validation clip whose name holds it; writes `inbetween-<kind>.gif` (left: SLERP, right:
the engine; the gap is frames 16 to 16 + gap - 1) and prints one JSON row per GIF with each
engine's L2P in metres over the gap (mean joint distance to the truth, as `inbetween.figures`).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image, ImageSequence

from meojax import inbetween
from meojax.engine import make_infiller
from meojax.evaluation import DEFAULT_DATASET, open_dataset
from meojax.io.atomic import atomic_target
from meojax.kinematics import joint_positions
from meojax.motion import Motion
from meojax.render import render

PAST = FUTURE = 16


def side_by_side(left: Path, right: Path, out: Path) -> None:
    """One GIF of two of the same length, frame by frame, left beside right."""
    a, b = Image.open(left), Image.open(right)
    frames, durations = [], []
    for fa, fb in zip(ImageSequence.Iterator(a), ImageSequence.Iterator(b)):
        durations.append(fa.info.get("duration", 33))
        fa, fb = fa.convert("RGB"), fb.convert("RGB")
        both = Image.new("RGB", (fa.width + fb.width, max(fa.height, fb.height)), "white")
        both.paste(fa, (0, 0))
        both.paste(fb, (fa.width, 0))
        frames.append(both.quantize(colors=64))
    with atomic_target(out, suffix=".gif") as tmp:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=durations, loop=0)


def main(gap: int, kinds: list[str], out_dir: Path) -> None:
    ds = open_dataset(DEFAULT_DATASET, wanted_by="the in-betweening GIFs")
    names = {ds.names[c]: c for c in range(ds.num_clips) if ds.validation[c]}
    engines = {"SLERP": make_infiller("slerp"), "meojax diffusion": make_infiller("diffusion")}
    for kind in kinds:
        name = next((n for n in sorted(names) if f"_{kind}_" in n), None)
        if name is None:
            raise SystemExit(f"no validation clip named *_{kind}_*")
        w = inbetween.windows([(name, ds.clip(names[name]))], PAST, FUTURE, gap=gap)
        L = PAST + gap + FUTURE
        truth_root, truth_q = w.root[:1, :L], w.rotations[:1, :L]
        truth = Motion(truth_root[0], truth_q[0], inbetween.FPS)
        P_truth = np.asarray(joint_positions(truth))
        row = {"gif": f"inbetween-{kind}.gif", "clip": name, "gap": gap, "gap_frames": [PAST, PAST + gap - 1]}
        with tempfile.TemporaryDirectory() as tmp:
            parts = []
            for label, infiller in engines.items():
                root, q = inbetween.run_engine(infiller, truth_root, truth_q, PAST, gap)
                motion = Motion(root[0], q[0], inbetween.FPS)
                d = np.linalg.norm(np.asarray(joint_positions(motion)) - P_truth, axis=-1)[PAST: PAST + gap]
                row[f"l2p_m {label}"] = round(float(d.mean()), 4)
                parts.append(Path(tmp) / f"{len(parts)}.gif")
                render(motion, parts[-1], compare=truth, labels=(label, "truth"), layout="overlay", size=(420, 380), fps=15)
            side_by_side(parts[0], parts[1], out_dir / row["gif"])
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gap", type=int, default=30)
    ap.add_argument("--kinds", nargs="+", default=["walk-turn-left", "run", "wave-right-hand"])
    ap.add_argument("--out", type=Path, default=Path("docs/images"))
    a = ap.parse_args()
    main(a.gap, a.kinds, a.out)

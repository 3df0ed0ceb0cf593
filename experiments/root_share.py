"""How much of the engine's in-betweening error is the root's path: the diffusion engine of each
weights folder on the benchmark's P16/F16 windows (`meojax.inbetween`, the Bandai validation clips),
its L2P as a ratio to SLERP's beside the same answer with the pelvis's path replaced:

- by the truth's (what the body alone gets wrong);
- by a cubic Hermite curve through the known positions with the known frames' velocities as
  tangents (no model: what knowing where the known frames are buys by itself).

    python experiments/root_share.py [--weights DIR ...] [--gaps 15 30 45] [--mirror 0]

`--weights` defaults to the shipped weights; pass an older export (`git show` it into a folder)
to compare root models, and `--mirror 0` for single predictions, as the engine made them before
mirror averaging (`sampling.mirror_normalised`). Prints one JSON row per weights folder and gap.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from meojax import inbetween
from meojax.engine import make_infiller
from meojax.evaluation import DEFAULT_DATASET, open_dataset
from meojax.infill import DiffusionInfill

PAST = FUTURE = 16


def hermite_root(root: np.ndarray, gap: int) -> np.ndarray:
    """(W, L, 3) windows with the gap's pelvis path the cubic Hermite curve between the last past
    and first future frame, their one-frame velocities as tangents."""
    a, b = PAST - 1, PAST + gap
    n = gap + 1
    s = (np.arange(1, gap + 1) / n)[None, :, None]
    va, vb = root[:, a] - root[:, a - 1], root[:, b + 1] - root[:, b]
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    out = root.copy()
    out[:, PAST: PAST + gap] = h00 * root[:, a, None] + h10 * n * va[:, None] + h01 * root[:, b, None] + h11 * n * vb[:, None]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", nargs="+", default=[None], help="exported weights folders (default: the shipped ones)")
    ap.add_argument("--gaps", nargs="+", type=int, default=[15, 30, 45])
    ap.add_argument("--mirror", type=int, choices=(0, 1), default=1, help="average each prediction with its mirror image's (default 1)")
    args = ap.parse_args()
    ds = open_dataset(DEFAULT_DATASET, wanted_by="experiments/root_share.py")
    clips = [(ds.names[c], ds.clip(c)) for c in range(ds.num_clips) if ds.validation[c]]
    train = [c for c in range(ds.num_clips) if not ds.validation[c]]
    stats = inbetween.statistics([(ds.names[c], ds.clip(c)) for c in train[:: max(1, len(train) // 400)]], source="Bandai training clips")
    w = inbetween.windows(clips, PAST, FUTURE)
    slerp = make_infiller("slerp")
    for weights in args.weights:
        engine = DiffusionInfill.load(weights, mirror=bool(args.mirror))
        for gap in args.gaps:
            L = PAST + gap + FUTURE
            truth_root, truth_q = w.root[:, :L], w.rotations[:, :L]

            def l2p(root, q):
                return inbetween.figures(truth_root, truth_q, root, q, PAST, gap, stats)["l2p"]

            base = l2p(*inbetween.run_engine(slerp, truth_root, truth_q, PAST, gap))
            root, q = inbetween.run_engine(engine, truth_root, truth_q, PAST, gap)
            hermite = root.copy()
            hermite[..., [0, 2]] = hermite_root(truth_root, gap)[..., [0, 2]]  # the engine's height kept
            print(json.dumps({"weights": weights or "shipped", "mirror": args.mirror, "gap": gap, "windows": len(truth_root),
                              "engine": round(l2p(root, q) / base, 3),
                              "engine_body_truth_root": round(l2p(truth_root, q) / base, 3),
                              "engine_body_hermite_root_path": round(l2p(hermite, q) / base, 3)}), flush=True)


if __name__ == "__main__":
    main()

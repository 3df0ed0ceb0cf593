"""`meojax eval`: the quality figures of the engine on an edit benchmark (`meojax.evaluation`).

    meojax eval [--benchmark experiments/benchmark] [--infill diffusion spline [diffusion-single ...]]
                [--weights DIR] [--json out.json] [--plot out.png] [--limit N] [--pattern 'bd_*']

Prints one table (a column per engine, the sources' own figures and the paper's beside them;
whole clips, then the changed stretches alone against real windows of their lengths) and a line
per pair on stderr as it runs.
"""

from __future__ import annotations

import sys
import time



def add_eval_parser(subparsers):
    """Add the `eval` subcommand to an `argparse` subparsers object; returns its parser."""
    p = subparsers.add_parser("eval", help="quality figures (fidelity, G-MPJPE, FID_g, FID_k, foot skate) on an edit benchmark")
    p.add_argument("--benchmark", default="experiments/benchmark", help="folder of .meo pairs with `# source:` headers")
    p.add_argument("--infill", nargs="+", default=["diffusion", "spline"], metavar="ENGINE",
                   help="engines to compare, each an infill name apply() accepts (diffusion, diffusion-single, diffusion:STEPS, spline)")
    p.add_argument("--weights", help="a folder of exported weights (meojax train --export-to DIR) for the diffusion engines, instead of the shipped ones")
    p.add_argument("--json", help="write every figure and every pair's checks to this JSON file")
    p.add_argument("--plot", help="write a PNG of the figures, with the paper's anchors")
    p.add_argument("--limit", type=int, help="only the first N pairs (by file name)")
    p.add_argument("--pattern", default="*.meo", help="only the pairs whose file name matches (e.g. 'bd_*': the Bandai validation clips)")
    p.add_argument("--dataset", help="the dataset cache (bandai: sources, reference set; default: cache/bandai.npz)")
    p.add_argument("--reference-clips", type=int, help="real training clips in the FID_g reference set (default: 1000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true", help="no per-pair lines on stderr")
    p.set_defaults(func=cmd_eval)
    return p


def cmd_eval(args) -> None:
    from ..evaluation import DEFAULT_DATASET, REFERENCE_CLIPS, Engine, evaluate, load_benchmark, reference_features, reference_windows
    from .main import infill_option

    if args.dataset is None:
        args.dataset = str(DEFAULT_DATASET)
    if args.reference_clips is None:
        args.reference_clips = REFERENCE_CLIPS

    t0 = time.perf_counter()
    engines = [Engine(name, infill_option(name, args.weights)) for name in args.infill]
    items = load_benchmark(args.benchmark, dataset=args.dataset, limit=args.limit, pattern=args.pattern)
    reference = reference_features(args.dataset, clips=args.reference_clips)

    def progress(pair):
        if args.quiet:
            return
        if pair.error:
            status = f"FAILED {pair.error}"
        else:
            status = f"{sum(c.passed for c in pair.checks)}/{len(pair.checks)} checks"
            bad = [c.statement for c in pair.checks if not c.passed]
            if bad:
                status += " (failed: " + "; ".join(bad) + ")"
        print(f"[{pair.engine}] {pair.item}: {status} in {pair.seconds:.1f} s", file=sys.stderr, flush=True)

    result = evaluate(items, engines, reference_features=reference, seed=args.seed, progress=progress,
                      window_reference=lambda lengths: reference_windows(lengths, args.dataset))
    print(result.table())
    print(f"total {time.perf_counter() - t0:.1f} s")
    failures = [(name, item, err) for name, s in result.engines.items() for item, err in s.failures]
    if failures:
        print("failures:")
        for name, item, err in failures:
            print(f"  [{name}] {item}: {err}")
    if args.json:
        result.write_json(args.json)
        print(f"wrote {args.json}")
    if args.plot:
        result.plot(args.plot)
        print(f"wrote {args.plot}")

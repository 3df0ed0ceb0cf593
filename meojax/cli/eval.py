"""`meojax eval`: the quality figures of the engine on an edit benchmark (`meojax.evaluation`).

    meojax eval [--benchmark experiments/benchmark] [--infill diffusion spline [diffusion-single ...]]
                [--weights DIR] [--json out.json] [--plot out.png] [--limit N] [--pattern 'bd_*']

Prints one table (a column per engine, the sources' own figures and the paper's beside them;
whole clips, then the changed stretches alone against real windows of their lengths) and a line
per pair on stderr as it runs.

    meojax eval --task phrasings [--llm offline|anthropic] [--half dev|held_out|fresh|blind|unseen|sealed|veiled|hidden|masked|unread|untold|unsaid|unheard|unspoken|unvoiced|unwritten|unsung|unbidden|unasked|unprompted|unscripted|all] [--infill spline] [--json out.json]

runs the phrasings benchmark (`meojax.evaluation.phrasings`): instructions as animators type them,
translated and edited, each judged on the edited motion; a table per kind and level, the totals per
half, and every silent wrong edit with the check it failed. `all` is dev and held_out; `fresh` is the
blind half written after the translator was tuned on those two (phrasings_fresh.toml), and `blind` a
second one written without sight of the translator or the other cases (phrasings_blind.toml), and
`unseen` a third one written the same way (phrasings_unseen.toml), and `sealed` a fourth
(phrasings_sealed.toml), and `veiled` a fifth (phrasings_veiled.toml), and `hidden` a sixth
(phrasings_hidden.toml), and `masked` a seventh (phrasings_masked.toml), and `unread` an eighth
(phrasings_unread.toml), and `untold` a ninth (phrasings_untold.toml), and `unsaid` a tenth
(phrasings_unsaid.toml), and `unheard` an eleventh (phrasings_unheard.toml), and `unspoken` a twelfth
(phrasings_unspoken.toml), and `unvoiced` a thirteenth (phrasings_unvoiced.toml), and `unwritten` a fourteenth
(phrasings_unwritten.toml), `unsung` a fifteenth (phrasings_unsung.toml), `unbidden` a sixteenth
(phrasings_unbidden.toml), `unasked` a seventeenth (phrasings_unasked.toml), `unprompted` an eighteenth
(phrasings_unprompted.toml) and `unscripted` a nineteenth (phrasings_unscripted.toml), each run on its own.

    meojax eval --task transitions [--infill spline diffusion] [--clips N] [--limit N] [--json out.json]

runs the edit-transition benchmark (`meojax.evaluation.transitions`): edits that make an extreme
bigger on the validation clips (the first N with --clips N; the first --limit edits per event),
their windows against real windows of the same event in other clips, with bootstrap ranges.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import MeojaxError
from ..infill.config import EDIT_INFILL
from .common import infill_option, load_motion



def add_eval_parser(subparsers):
    """Add the `eval` subcommand to an `argparse` subparsers object; returns its parser."""
    p = subparsers.add_parser("eval", help="quality figures: the edit benchmark (fidelity, G-MPJPE, FID_g, FID_k, foot skate), or in-betweening")
    p.add_argument("--task", choices=("edit", "inbetween", "phrasings", "transitions"), default="edit",
                   help="edit: the .meo pairs of --benchmark; inbetween: reconstruct held-out motion across gaps (LaFAN1's protocol); "
                        "phrasings: instructions in words, translated, edited and judged on the motion; "
                        "transitions: edits of extremes against real windows of the same event")
    p.add_argument("--llm", choices=("offline", "anthropic"), default="offline", help="phrasings: the translator")
    p.add_argument("--half", choices=("dev", "held_out", "fresh", "blind", "unseen", "sealed", "veiled", "hidden", "masked", "unread", "untold", "unsaid", "unheard", "unspoken", "unvoiced", "unwritten", "unsung", "unbidden", "unasked", "unprompted", "unscripted", "all"), default="all",
                   help="phrasings: which half of the cases (all: dev and held_out; fresh, blind, unseen, sealed, veiled, hidden, masked, unread, untold, unsaid, unheard, unspoken, unvoiced, unwritten, unsung, unbidden, unasked, unprompted, unscripted: the blind halves, each on its own)")
    p.add_argument("--cases", help="phrasings: a cases file instead of the shipped ones (meojax/evaluation/phrasings.toml, phrasings_fresh.toml, phrasings_blind.toml, phrasings_unseen.toml, phrasings_sealed.toml, phrasings_veiled.toml, phrasings_hidden.toml, phrasings_masked.toml, phrasings_unread.toml, phrasings_untold.toml, phrasings_unsaid.toml, phrasings_unheard.toml, phrasings_unspoken.toml, phrasings_unvoiced.toml, phrasings_unwritten.toml, phrasings_unsung.toml, phrasings_unbidden.toml, phrasings_unasked.toml, phrasings_unprompted.toml and phrasings_unscripted.toml)")
    p.add_argument("--clips", nargs="+", metavar="PATH", help="inbetween: clips, folders or globs to cut windows from (default: the dataset's validation split); "
                        "transitions: N, the first N validation clips")
    p.add_argument("--benchmark", default="experiments/benchmark", help="folder of .meo pairs with `# source:` headers")
    p.add_argument("--infill", nargs="+", metavar="ENGINE",
                   help="engines to compare, each an infill name apply() accepts (diffusion, diffusion-single, diffusion:STEPS, spline, slerp, "
                        "zero-velocity; default: diffusion spline for edit and transitions, spline for phrasings, zero-velocity slerp spline diffusion "
                        "for inbetween)")
    p.add_argument("--weights", help="a folder of exported weights (meojax train --export-to DIR) for the diffusion engines, instead of the shipped ones")
    p.add_argument("--json", help="write every figure and every pair's checks to this JSON file")
    p.add_argument("--plot", help="write a PNG of the figures, with the paper's anchors")
    p.add_argument("--limit", type=int, help="only the first N pairs (by file name); inbetween: the first N windows per setting")
    p.add_argument("--pattern", default="*.meo", help="only the pairs whose file name matches (e.g. 'bd_*': the Bandai validation clips)")
    p.add_argument("--dataset", help="the dataset cache (bandai: sources, reference set; default: cache/bandai.npz)")
    p.add_argument("--reference-clips", type=int, help="real training clips in the FID_g reference set (default: 1000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true", help="no per-pair lines on stderr")
    p.set_defaults(func=cmd_eval)
    return p


def cmd_eval(args) -> None:
    if args.task == "inbetween":
        return cmd_inbetween(args)
    if args.task == "phrasings":
        return cmd_phrasings(args)
    if args.task == "transitions":
        return cmd_transitions(args)
    if args.clips:
        raise MeojaxError("--clips is for --task inbetween")
    args.infill = args.infill or ["diffusion", "spline"]
    from ..evaluation import DEFAULT_DATASET, REFERENCE_CLIPS, Engine, evaluate, load_benchmark, reference_features, reference_windows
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


def cmd_transitions(args) -> None:
    from ..evaluation import DEFAULT_DATASET, Engine
    from ..evaluation.transitions import evaluate_transitions, validation_clips

    if args.clips and (len(args.clips) != 1 or not args.clips[0].isdigit()):
        raise MeojaxError("--task transitions takes --clips N: the first N validation clips")
    t0 = time.perf_counter()
    clips = validation_clips(args.dataset or DEFAULT_DATASET, limit=int(args.clips[0]) if args.clips else None)
    engines = [Engine(name, infill_option(name, args.weights)) for name in args.infill or ["spline", "diffusion"]]

    def progress(name, done, total):
        if not args.quiet:
            print(f"[{name}] {done}/{total} edits ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    result = evaluate_transitions(clips, engines, seed=args.seed, limit=args.limit, known_answer=10, progress=progress)
    print(result.table())
    print(f"total {time.perf_counter() - t0:.1f} s ({', '.join(f'{k} {v:.1f} s' for k, v in result.seconds.items())})")
    if args.json:
        result.write_json(args.json)
        print(f"wrote {args.json}")


def cmd_phrasings(args) -> None:
    import json
    import logging

    from ..evaluation.phrasings import load_cases, run_phrasings
    from .chat import make_translator

    names = args.infill or [EDIT_INFILL]
    if len(names) != 1:
        raise MeojaxError("--task phrasings takes one --infill engine")
    infill = infill_option(names[0], args.weights)
    cases = load_cases(args.cases)
    if not args.quiet:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        logger = logging.getLogger("meojax.evaluation.phrasings")
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
    report = run_phrasings(make_translator(args.llm), half=args.half, infill=infill, cases=cases,
                           pattern=None if args.pattern == "*.meo" else args.pattern, seed=args.seed)
    print(report.table())
    if args.json:
        Path(args.json).write_text(json.dumps(report.to_json(), indent=1) + "\n")
        print(f"wrote {args.json}")


def cmd_inbetween(args) -> None:
    from .. import inbetween
    from ..evaluation import DEFAULT_DATASET, open_dataset
    from ..progress import Progress

    t0 = time.perf_counter()
    names = args.infill or list(inbetween.DEFAULT_ENGINES)
    engines = [(name, infill_option(name, args.weights) if name.startswith("diffusion") else name) for name in names]
    dataset = Path(args.dataset or DEFAULT_DATASET)
    ds = open_dataset(dataset, wanted_by="--task inbetween") if args.clips is None or dataset.exists() else None
    if args.clips:
        clips = _read_clips(args.clips, args)
    else:
        clips = [(ds.names[c], _at_30(ds.clip(c))) for c in range(ds.num_clips) if ds.validation[c]]
    if ds is not None:
        train = [c for c in range(ds.num_clips) if not ds.validation[c]]
        stats = inbetween.statistics([(ds.names[c], ds.clip(c)) for c in train[:: max(1, len(train) // 400)]],
                                     source=f"Bandai training clips ({dataset})")
    else:
        stats = inbetween.statistics(clips, source="the given clips themselves (no dataset cache)")
    total = sum(len(inbetween.windows(clips, p, f).root) if args.limit is None else args.limit for p, f in inbetween.SETTINGS)
    total *= len(inbetween.GAPS) * (len(engines) + ("slerp" not in names))
    progress = Progress(quiet=args.quiet)
    with progress.bar(total, "in-betweening") as bar:
        result = inbetween.evaluate(clips, engines, stats=stats, seed=args.seed, limit=args.limit, progress=bar.update,
                                    say=None if progress.live else progress.say)
    print(inbetween.format_tables(result))
    print(f"total {time.perf_counter() - t0:.1f} s")
    if args.json:
        result.to_json(args.json)
        print(f"wrote {args.json}")
    if args.plot:
        inbetween.plot(result, args.plot)
        print(f"wrote {args.plot}")


def _at_30(motion):
    from ..inbetween import FPS
    from ..motion import resample

    return motion if abs(motion.fps - FPS) < 1e-6 else resample(motion, FPS)


def _read_clips(paths, args):
    from ..io.sources import expand_sources

    return [(source, _at_30(load_motion(source, args))) for source in expand_sources(paths)]


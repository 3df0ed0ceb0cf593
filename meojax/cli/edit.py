"""`meojax edit`: one program, from a file or from words, applied to one motion or to many.

    meojax edit SOURCE -p PROGRAM.meo -o OUT.bvh
    meojax edit SOURCE... -p PROGRAM.meo -o DIR/ [--format bvh|npz]

SOURCE is a .bvh or .npz file, `deepmimic:NAME`, a folder (its .bvh and .npz files) or a glob.
Several sources, a folder, a glob or an `-o` ending in "/" edit in one process: the clips are
grouped by frame rate and length bucket and each group runs through `engine.apply_batch`, in
chunks padded to a power of two (so that compiled kernels are shared between runs: the batching
policy of `engine.apply_many`); one file per source is written into DIR, named after it. A clip that cannot be
read, or that the program does not fit (a frame past its end), is reported and skipped; the
others are written. Exit status: 0 when every clip was edited, 1 when some failed, 2 for a usage
error (a program that does not parse, no sources, `-o` naming a file). `--cluster ADDRESS` edits
them on a Dask cluster instead (`meojax.cluster`, docs/scale.md).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import MeojaxError
from ..io.sources import MOTION_SUFFIXES, expand_sources, is_many, output_names
from ..progress import Progress
from .common import frames_text, infill_option, load_motion, read_mapping, read_program


def is_batch(args) -> bool:
    return is_many(args.source) or args.output.endswith(("/", "\\")) or Path(args.output).is_dir()


def cmd_edit(args) -> int:
    if (args.program is None) == (args.say is None):
        raise MeojaxError("give either -p PROGRAM.meo or --say \"instruction\"")
    progress = Progress(quiet=args.quiet)
    infill = infill_option(args.infill, args.weights)
    if getattr(args, "cluster", None):
        return _edit_on_cluster(args, infill, progress)
    if is_batch(args):
        return _edit_many(args, infill, progress)
    if args.format:
        raise MeojaxError("--format is for a folder of outputs; for one, the suffix of -o says the format")
    return _edit_one(args, infill, progress)


def _edit_one(args, infill, progress: Progress) -> int:
    program = read_program(args.program) if args.program is not None else None
    with progress.step(f"reading {args.source[0]}"):
        motion = load_motion(args.source[0], args)
    from ..engine import apply, prefetch  # JAX, once the inputs are known to be good
    from ..io.rig import save_edit

    prefetch([motion], infill=infill, seed=args.seed)
    if args.say is not None:
        from ..session import Session
        from .chat import make_translator

        session = Session(motion, context=args.context or "", translator=make_translator(args.llm), infill=infill, seed=args.seed)
        with progress.step("translating and editing"):
            result = session.edit(args.say)
        print(result.program.rstrip())
    else:
        with progress.step("editing"):
            result = apply(program, motion, infill=infill, seed=args.seed)
    with progress.step(f"writing {args.output}"):
        save_edit(result, args.output, args.source[0], skeleton=args.skeleton, mapping=read_mapping(args.map))
    print(f"wrote {args.output}: {result.motion.num_frames} frames; keyframes {frames_text(result.keyframes)}")
    return 0


def _edit_many(args, infill, progress: Progress) -> int:
    from ..engine import apply_many
    from ..io.rig import save_edit
    from ..language import parse

    t0 = time.perf_counter()
    out_dir = Path(args.output)
    if out_dir.exists() and not out_dir.is_dir():
        raise MeojaxError(f"-o {args.output}: with several sources -o names a folder, and this is a file")
    if out_dir.suffix.lower() in MOTION_SUFFIXES and not args.output.endswith(("/", "\\")):
        raise MeojaxError(f"-o {args.output}: with several sources -o names a folder (end it with /)")
    suffix = "." + (args.format or "bvh")
    sources = expand_sources(args.source)
    program = read_program(args.program) if args.program is not None else None
    mapping = read_mapping(args.map)
    failed: dict[str, str] = {}
    motions: dict[str, object] = {}
    with progress.bar(len(sources), "reading") as bar:
        for source in sources:
            try:
                motions[source] = load_motion(source, args)
            except MeojaxError as e:
                failed[source] = str(e)
            bar.update()
    if not motions:
        _summary(0, len(sources), out_dir, failed, time.perf_counter() - t0)
        return 1
    if program is None:
        from ..session import Session
        from .chat import make_translator

        first = next(iter(motions.values()))
        with progress.step("translating"):
            session = Session(first, context=args.context or "", translator=make_translator(args.llm))
            text = session.translate(args.say)
        print(text.rstrip())
        program = parse(text)

    def say(count: int, bucket: int, fps: float) -> None:
        if not progress.live:
            progress.say(f"editing {count} clip{'s' * (count > 1)} of up to {bucket} frames at {fps:g} fps")

    names = dict(zip(sources, output_names(sources, suffix)))
    readable = list(motions)
    edited = 0
    with progress.bar(len(readable), "editing") as bar:
        for i, outcome in apply_many(program, list(motions.values()), infill=infill, seed=args.seed, on_batch=say):
            source = readable[i]
            if isinstance(outcome, MeojaxError):
                failed[source] = str(outcome)
            else:
                try:
                    save_edit(outcome, out_dir / names[source], source, skeleton=args.skeleton, mapping=mapping)
                    edited += 1
                except MeojaxError as e:
                    failed[source] = str(e)
            bar.update()
    _summary(edited, len(sources), out_dir, failed, time.perf_counter() - t0)
    return 0 if not failed else 1


def _edit_on_cluster(args, infill, progress: Progress) -> int:
    """`--cluster ADDRESS`: the clips edited on a Dask cluster (`meojax.cluster`; docs/scale.md),
    outputs already done for this program skipped; exit status as for a folder of outputs."""
    from .. import kernels
    from ..cluster import edit_files

    if args.program is None:
        raise MeojaxError("--cluster edits with -p PROGRAM.meo (translate --say against one clip first)")
    if Path(args.output).exists() and not Path(args.output).is_dir():
        raise MeojaxError(f"-o {args.output}: with --cluster -o names a folder, and this is a file")
    if Path(args.output).suffix.lower() in MOTION_SUFFIXES and not args.output.endswith(("/", "\\")):
        raise MeojaxError(f"-o {args.output}: with --cluster -o names a folder (end it with /)")
    program = read_program(args.program)
    sources = expand_sources(args.source)
    with progress.bar(len(sources), "editing on the cluster") as bar:
        report = edit_files(sources, program, args.output, address=args.cluster, infill=infill, seed=args.seed,
                            fmt=args.format or "bvh", skeleton=args.skeleton, mapping=read_mapping(args.map),
                            cache_dir=kernels.store().parent if kernels.store() is not None else False,
                            on_result=lambda *_: bar.update())
    first, *failures = report.summary().splitlines()
    print(first.replace(" failed:", " failed") if failures else first)
    for line in failures:
        print(line, file=sys.stderr)
    return 0 if not report.failed else 1


def _summary(edited: int, total: int, out_dir: Path, failed: dict[str, str], seconds: float) -> None:
    print(f"edited {edited} of {total} clip{'s' * (total != 1)} into {out_dir}/ in {seconds:.1f} s"
          + (f"; {len(failed)} failed:" if failed else ""))
    for source, reason in failed.items():
        message = reason if reason.startswith(source) else f"{source}: {reason}"
        print(f"  {message}", file=sys.stderr)

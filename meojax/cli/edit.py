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
error (a program that does not parse, no sources, `-o` naming a file).
"""

from __future__ import annotations

import glob
import sys
import time
from collections import defaultdict
from pathlib import Path

from ..errors import MeojaxError
from ..progress import Progress

MOTION_SUFFIXES = (".bvh", ".npz")


def is_batch(args) -> bool:
    return (len(args.source) > 1 or args.output.endswith(("/", "\\")) or Path(args.output).is_dir()
            or any(not s.startswith("deepmimic:") and (Path(s).is_dir() or (glob.has_magic(s) and not Path(s).exists())) for s in args.source))


def expand_sources(items: list[str]) -> list[str]:
    """Files, folders (their .bvh and .npz files, sorted) and globs -> sources, in order, once
    each. A name that is not there stays, to fail at reading with its own message."""
    out: list[str] = []
    for item in items:
        path = Path(item)
        if item.startswith("deepmimic:"):
            found = [item]
        elif path.is_dir():
            found = sorted(str(f) for f in path.iterdir() if f.is_file() and f.suffix.lower() in MOTION_SUFFIXES)
            if not found:
                raise MeojaxError(f"{item}: no .bvh or .npz files in this folder")
        elif glob.has_magic(item) and not path.exists():
            found = sorted(f for f in glob.glob(item) if Path(f).suffix.lower() in MOTION_SUFFIXES)
            if not found:
                raise MeojaxError(f"{item}: matches no .bvh or .npz file")
        else:
            found = [item]
        out += [f for f in found if f not in out]
    return out


def output_names(sources: list[str], suffix: str) -> list[str]:
    """One file name per source, after its own name (`deepmimic:kick` -> kick.bvh); a name that
    repeats gets -2, -3, ..."""
    names, seen = [], defaultdict(int)
    for s in sources:
        stem = s.split(":", 1)[1] if s.startswith("deepmimic:") else Path(s).stem
        seen[stem] += 1
        names.append(f"{stem}{'' if seen[stem] == 1 else f'-{seen[stem]}'}{suffix}")
    return names


def cmd_edit(args) -> int:
    from .main import infill_option

    if (args.program is None) == (args.say is None):
        raise MeojaxError("give either -p PROGRAM.meo or --say \"instruction\"")
    progress = Progress(quiet=args.quiet)
    infill = infill_option(args.infill, args.weights)
    if is_batch(args):
        return _edit_many(args, infill, progress)
    if args.format:
        raise MeojaxError("--format is for a folder of outputs; for one, the suffix of -o says the format")
    return _edit_one(args, infill, progress)


def _edit_one(args, infill, progress: Progress) -> int:
    from .main import _frames_text, _load, _read_mapping, _read_program

    program = _read_program(args.program) if args.program is not None else None
    with progress.step(f"reading {args.source[0]}"):
        motion = _load(args.source[0], args)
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
        save_edit(result, args.output, args.source[0], skeleton=args.skeleton, mapping=_read_mapping(args.map))
    print(f"wrote {args.output}: {result.motion.num_frames} frames; keyframes {_frames_text(result.keyframes)}")
    return 0


def _edit_many(args, infill, progress: Progress) -> int:
    from ..engine import apply_many
    from ..io.rig import save_edit
    from ..language import parse
    from .main import _load, _read_mapping, _read_program

    t0 = time.perf_counter()
    out_dir = Path(args.output)
    if out_dir.exists() and not out_dir.is_dir():
        raise MeojaxError(f"-o {args.output}: with several sources -o names a folder, and this is a file")
    if out_dir.suffix.lower() in MOTION_SUFFIXES and not args.output.endswith(("/", "\\")):
        raise MeojaxError(f"-o {args.output}: with several sources -o names a folder (end it with /)")
    suffix = "." + (args.format or "bvh")
    sources = expand_sources(args.source)
    program = _read_program(args.program) if args.program is not None else None
    mapping = _read_mapping(args.map)
    failed: dict[str, str] = {}
    motions: dict[str, object] = {}
    with progress.bar(len(sources), "reading") as bar:
        for source in sources:
            try:
                motions[source] = _load(source, args)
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


def _summary(edited: int, total: int, out_dir: Path, failed: dict[str, str], seconds: float) -> None:
    print(f"edited {edited} of {total} clip{'s' * (total != 1)} into {out_dir}/ in {seconds:.1f} s"
          + (f"; {len(failed)} failed:" if failed else ""))
    for source, reason in failed.items():
        message = reason if reason.startswith(source) else f"{source}: {reason}"
        print(f"  {message}", file=sys.stderr)

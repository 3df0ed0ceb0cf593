"""`meojax`: one subcommand per job. User errors print one line on stderr and exit with status 2
(``--debug`` shows the traceback)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..errors import NUL_IN_PATH, MeojaxError, printable, shown
from ..infill.config import EDIT_INFILL
from .common import infill_option, load_motion, read_mapping, read_program


def cmd_convert(args) -> None:
    from ..io import load_with_report, save

    motion, report = load_with_report(args.input, mapping=read_mapping(args.map), scale=args.scale)
    save(motion, args.output)
    msg = f"wrote {args.output}: {motion.num_frames} frames at {motion.fps:g} fps"
    if report is not None:
        msg += f" (retargeted: bone directions within {report.bone_angle_mean_deg:.2f} deg on average)"
    print(msg)


def cmd_render(args) -> None:
    from ..render import render

    motion = load_motion(args.motion, args)
    compare = load_motion(args.compare, args) if args.compare else None
    render(motion, args.output, compare=compare, layout=args.layout, labels=(Path(args.motion).name, Path(args.compare).name if args.compare else ""))
    print(f"wrote {args.output}")


def cmd_chat(args) -> None:
    from .chat import chat, make_translator, open_session

    session = open_session(args.source, args.context or "", args.session, make_translator(args.llm), lambda s: load_motion(s, args))
    chat(session)


def cmd_studio(args) -> None:
    from ..studio.server import Studio, bind, serve, url, warn_if_exposed
    from .chat import make_translator, open_session

    translator = make_translator(args.llm)
    session = open_session(args.source, args.context or "", args.session, translator, lambda s: load_motion(s, args))
    sock = bind(args.host, args.port)
    warn_if_exposed(args.host)
    print(f"meojax studio: {url(sock)} (Ctrl-C stops it)", flush=True)
    serve(Studio(session, translator=translator), sock)


def cmd_explain(args) -> None:
    program = read_program(args.program)
    motion = load_motion(args.source, args)
    from ..constraints import compile_program, resolve

    print(resolve(compile_program(program), motion).explain())


def cmd_bench(args) -> None:
    from ..bench import run_bench

    run_bench(args)


def cmd_train(args) -> None:
    import logging

    from ..infill.config import config_from_args
    from ..infill.trainer import run

    handler = logging.StreamHandler(sys.stdout)  # the trainer logs what it does; the command shows it
    handler.setFormatter(logging.Formatter("%(message)s"))
    logger = logging.getLogger("meojax.infill.trainer")
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        run(config_from_args(args), bar=True)
    finally:
        logger.removeHandler(handler)


class _Parser(argparse.ArgumentParser):
    """Argparse, whose usage errors are one line (with where to read more) and exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="meojax", description="Edit character animation with words.")
    ap.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("convert", help="convert between .bvh, .npz and deepmimic:NAME")
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("--map", help="JSON file: SMPL joint -> source joint name, for rigs not recognised automatically")
    p.add_argument("--scale", type=float, help="source units -> metres for the root path (default: from leg lengths)")
    p.set_defaults(func=cmd_convert)

    p = sub.add_parser("edit", help="apply an MEO program to a motion, or to many in one go")
    p.add_argument("source", nargs="+", help="a .bvh, .npz or deepmimic:NAME; several, folders or globs edit each into the folder -o names")
    p.add_argument("-p", "--program", help="the .meo program")
    p.add_argument("--say", help="the edit in words, translated into a program")
    p.add_argument("--context", help="what the motion shows, for --say (e.g. \"a person kicks with the right leg\")")
    p.add_argument("--llm", choices=("offline", "anthropic"), default="offline", help="the translator for --say")
    p.add_argument("-o", "--output", required=True, help="the edited motion (.bvh or .npz); for many sources a folder (DIR/)")
    p.add_argument("--format", choices=("bvh", "npz"), help="the files written into a folder -o (default bvh)")
    p.add_argument("--infill", default=EDIT_INFILL, help="spline (default: it measures closest to real motion on edits), diffusion, "
                   "diffusion-single or diffusion:STEPS (the learned infill)")
    p.add_argument("--weights", help="a folder of exported weights (meojax train --export-to DIR) for the diffusion engine, instead of the shipped ones")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--map", help="JSON joint map for BVH inputs")
    p.add_argument("--skeleton", choices=("auto", "source", "canonical"), default="auto",
                   help="auto (default): an output in the source's own format (a .bvh of a .bvh, an .npz of an AMASS .npz) "
                        "is written on the source's skeleton, with only the edit in it; canonical: SMPL-22")
    p.add_argument("--quiet", action="store_true", help="say nothing on stderr about what it is doing")
    p.add_argument("--cluster", metavar="ADDRESS", help="edit the clips on a Dask cluster: a scheduler (tcp://host:8786) or "
                                                        "local:N worker processes (pip install 'meojax[cluster]'; docs/scale.md)")
    p.set_defaults(func=cmd_edit)

    p = sub.add_parser("chat", help="edit a motion by conversation")
    p.add_argument("source", nargs="?", help="the motion to start from (not needed to resume a --session)")
    p.add_argument("--context", help="what the motion shows")
    p.add_argument("--session", help="a directory that keeps every step (resumed if it holds a session)")
    p.add_argument("--llm", choices=("offline", "anthropic"), default="offline")
    p.add_argument("--map", help="JSON joint map for BVH inputs")
    p.add_argument("--quiet", action="store_true", help="do not announce kernels compiled for the first time")
    p.set_defaults(func=cmd_chat)

    p = sub.add_parser("studio", help="edit in the browser: see the motion, talk to it, compare versions")
    p.add_argument("source", nargs="?", help="the motion to start from (not needed to resume a --session)")
    p.add_argument("--session", help="a directory that keeps every step (resumed if it holds a session)")
    p.add_argument("--context", help="what the motion shows")
    p.add_argument("--llm", choices=("offline", "anthropic"), default="offline")
    p.add_argument("--port", type=int, default=0, help="the port to listen on (default: a free one)")
    p.add_argument("--host", default="127.0.0.1", help="the address to listen on (default loopback only)")
    p.add_argument("--map", help="JSON joint map for BVH inputs")
    p.add_argument("--quiet", action="store_true", help="do not announce kernels compiled for the first time")
    p.set_defaults(func=cmd_studio)

    p = sub.add_parser("explain", help="what a program will do to a motion: frames, joints, targets")
    p.add_argument("source")
    p.add_argument("-p", "--program", required=True)
    p.add_argument("--map", help="JSON joint map for BVH inputs")
    p.set_defaults(func=cmd_explain)

    p = sub.add_parser("render", help="draw a motion (and optionally a second one as a ghost) to .gif or .mp4")
    p.add_argument("motion")
    p.add_argument("--compare", help="a second motion, drawn as a ghost")
    p.add_argument("--layout", choices=("beside", "overlay"), default="beside")
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--map", help="JSON joint map for BVH inputs")
    p.set_defaults(func=cmd_render)

    from .eval import add_eval_parser

    add_eval_parser(sub)

    from .blender import add_blender_parser

    add_blender_parser(sub)

    p = sub.add_parser("bench", help="speed figures as JSON rows")
    p.add_argument("what", nargs="*", default=["fk", "ik"], help="which benchmarks (fk, ik, io, load, edit, edit_batch, sampler, startup, kernels, model)")
    p.add_argument("--repeats", type=int, default=10)
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("-o", "--output", help="also append the JSON rows to this file")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("warmup", help="compile the edit kernels for the common clip lengths ahead of time (kept in the cache)")
    p.add_argument("--frames", type=int, nargs="+", default=list(WARMUP_FRAMES), help="clip lengths to prepare (each rounds up to its bucket)")
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--infill", default=EDIT_INFILL)
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_warmup)

    from ..infill.config import add_arguments

    p = sub.add_parser("train", help="train the infilling models (resumes from the last checkpoint)")
    add_arguments(p)
    p.set_defaults(func=cmd_train)
    return ap


WARMUP_FRAMES = (64, 128, 256, 512)
"""The length buckets `meojax warmup` prepares by default (`engine.length_bucket`)."""


def cmd_edit(args) -> int:
    from .edit import cmd_edit as edit

    return edit(args)


def cmd_warmup(args) -> int:
    from .. import kernels
    from ..progress import Progress
    from ..warmup import EFFECTORS, buckets, warmup

    progress = Progress(quiet=args.quiet)
    with progress.bar(len(buckets(args.frames)) * len(EFFECTORS), "warming up") as bar:
        def step(done: int, total: int, text: str) -> None:
            bar.n = done
            bar.refresh()
            if done == total:
                bar.close()
                kept = kernels.store()
                progress.say(text + (f" are in {kept.parent}" if kept is not None else ""))
            elif not progress.live:
                progress.say(text)

        warmup(args.frames, fps=args.fps, infill=infill_option(args.infill, None), progress=step)
    return 0


COMPILE_CACHED = ("edit", "chat", "studio", "eval", "warmup")
"""Commands that keep their compiled kernels on disk between runs (`use_compile_cache`), chosen at
their start and announcing what they compile; not `bench`, which times compiling, nor `train`,
which compiles once per run (`UNCACHED`: the store off). The others have the library's default."""
UNCACHED = ("bench", "train")


def use_compile_cache() -> None:
    """Keep compiled kernels on disk between runs (`meojax.kernels`: the exported kernels and
    JAX's persistent compilation cache), so that a second `meojax edit` loads its kernels instead
    of tracing and compiling them: in $MEOJAX_CACHE_DIR (default ~/.cache/meojax), the store the
    Python API uses by default too (`kernels.enable_default`, which this is, done at the start so
    that JAX reads the settings when it is imported). MEOJAX_COMPILE_CACHE=0 turns it off; a
    JAX_COMPILATION_CACHE_DIR in the environment also leaves JAX's cache to JAX."""
    from .. import kernels

    kernels.enable_default()


def cache_dir() -> Path:
    from ..kernels import default_directory

    return default_directory()


def _check_arguments(args) -> None:
    """A MeojaxError for an argument that holds a NUL byte, before anything runs (a shell cannot
    pass one, but a caller of `main` can, and the file system would refuse it with a bare
    ValueError, perhaps only once an edit is done)."""
    for value in vars(args).values():
        for v in value if isinstance(value, (list, tuple)) else (value,):
            if isinstance(v, str) and "\x00" in v:
                raise MeojaxError(f"{shown(printable(v), 300)}: {NUL_IN_PATH}")


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    from ..progress import Progress

    voice = Progress(quiet=getattr(args, "quiet", False))
    try:
        _check_arguments(args)
        if args.command in COMPILE_CACHED:
            use_compile_cache()
            if not voice.quiet:
                voice.announce_compiles(str(cache_dir()))
        elif args.command in UNCACHED:
            from .. import kernels

            kernels.disable()
        status = args.func(args)
    except MeojaxError as e:
        if args.debug:
            raise
        voice.last_words("".join(f"meojax: error: {line}\n" for line in str(e).splitlines() or [type(e).__name__]))
        return 2
    except OSError as e:  # the file system refused: a full disk, a folder one may not write in
        if args.debug:
            raise
        where = f"{shown(e.filename, 200)}: " if e.filename else ""
        voice.last_words(f"meojax: error: {where}{e.strerror or e}\n")
        return 2
    except KeyboardInterrupt:
        voice.last_words("meojax: interrupted\n")
        return 130
    return status if isinstance(status, int) else 0


def entry() -> None:
    """The `meojax` command: `main`, then the process ends at once. Tearing down the loaded XLA
    executables and JAX's runtime costs half a second that a finished command need not wait for;
    everything it wrote is complete (files are written whole). Kernels still being prepared in
    the background are waited for after a success, so the next run finds them; after any failure
    (a user error, an interruption, a usage error, a bug's traceback, Ctrl-C while waiting) the
    process ends without them (`kernels.abandon`: the store takes a kernel whole or not at all),
    so a mistake is answered at once, not after a compile it no longer needs."""
    try:
        status = main()
    except SystemExit as e:  # argparse: --help, a usage error (its message already written)
        status = e.code if isinstance(e.code, int) else 0 if e.code is None else 2
        if isinstance(e.code, str):
            print(e.code, file=sys.stderr)
    except BaseException:  # a bug, or --debug: the traceback, then out as any failure
        import traceback

        traceback.print_exc()
        status = 1
    os._exit(_finish(status))


def _finish(status: int) -> int:
    """The exit status, once the background kernels are finished (a success) or abandoned."""
    if "meojax.kernels" in sys.modules:
        from .. import kernels

        try:
            kernels.wait() if status == 0 else kernels.abandon()
        except KeyboardInterrupt:  # no longer wanted: leave them
            print("meojax: interrupted", file=sys.stderr)
            kernels.abandon()
            status = 130
    sys.stdout.flush()
    sys.stderr.flush()
    return status


if __name__ == "__main__":
    entry()

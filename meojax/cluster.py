"""Editing many clips over a cluster: one program over a list (or a glob, or a folder) of motion
files, in batches on the workers of a Dask distributed cluster.

    from meojax.cluster import edit_files
    report = edit_files(["clips/*.bvh"], program, "out/", address="tcp://scheduler:8786")
    report = edit_files(sources, program, "out/", address="local:4")     # 4 worker processes here

(`meojax edit SOURCES... -p P.meo -o DIR/ --cluster ADDRESS` on the command line; `pip install
'meojax[cluster]'` brings Dask distributed.) The client parses and checks the program at once (a
wrong program fails before anything is sent) and expands the sources; everything that reads or
writes a file runs on the workers, which must see the same paths (a shared file system):

1. *plan*: tasks of up to `PLAN_CHUNK` sources each read each file's header (frame rate and
   frame count, not the motion) and say which outputs are already done for this job (`Job.key`:
   the program, infill, seed and output options; a sidecar beside the output names it and the
   source's size and modification time), so a rerun skips them;
2. *batch*: the client groups the clips as `engine.apply_many` does, by frame rate and length
   bucket, and cuts each group into chunks of at most `batch_size` (`engine.batch.chunk_sizes`),
   each padded to a power of two, so a worker's compiled kernels serve every chunk of that shape;
3. *edit*: a task per chunk reads its clips, runs them through `apply_many` (one `apply_batch`;
   a clip that fails, a broken file or a program that does not fit it, is reported with its
   one-line reason and the others are written), writes each output whole (`io.atomic`, as every
   writer of `meojax.io`) and then its sidecar.

Each worker process keeps its state in this module (`_WORKER`): the kernel store enabled once in
the shared cache folder (`meojax.kernels.enable`; the client's folder by default), the infill
engine built once per name, the program parsed once. The client keeps a bounded number of tasks in
flight (`IN_FLIGHT_PER_THREAD` per worker thread) and collects outcomes as they come, so the
scheduler never holds more than a few tasks per worker whatever the number of clips.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import time
from collections import defaultdict, deque
from collections.abc import Callable, Iterable
from pathlib import Path

from .errors import MeojaxError
from .infill.config import EDIT_INFILL

log = logging.getLogger(__name__)

PLAN_CHUNK = 256
"""Most sources per planning task (each reads the headers of its files); fewer when that spreads
a small job's planning over every worker (at least 16)."""
IN_FLIGHT_PER_THREAD = 3
"""Tasks the client keeps submitted per worker thread: enough that a worker never waits for the
next batch, few enough that the scheduler's queue stays short."""
DONE_FOLDER = ".meojax"
"""The sidecars that say an output is done live in DIR/.meojax/NAME.json."""
INSTALL = "the cluster needs Dask distributed: pip install 'meojax[cluster]'"


def _distributed():
    try:
        import distributed
    except ImportError:
        raise MeojaxError(INSTALL) from None
    return distributed


@dataclasses.dataclass(frozen=True)
class Job:
    """What every task of one run needs to know (small: it travels with each task)."""

    program: str
    """The checked program's text."""
    infill: str | None
    """The infill name, built once on each worker; None when an `Infiller` object travels instead."""
    seed: int
    suffix: str
    """".bvh" or ".npz": the outputs' format."""
    skeleton: str
    mapping: tuple[tuple[str, str], ...] | None
    scale: float | None
    cache_dir: str | None
    """The kernel store's folder on the workers (`meojax.kernels.enable`), or None for none."""
    key: str
    """The hash that a done output's sidecar holds: program, infill, seed and output options."""

    def options(self) -> dict:
        return {"mapping": dict(self.mapping) if self.mapping is not None else None, "scale": self.scale}


@dataclasses.dataclass
class ClusterReport:
    """What `edit_files` did: per source, the output written, the output already there, or why not."""

    done: dict[str, str] = dataclasses.field(default_factory=dict)
    """source -> the output written."""
    skipped: dict[str, str] = dataclasses.field(default_factory=dict)
    """source -> its output, done earlier for the same job."""
    failed: dict[str, str] = dataclasses.field(default_factory=dict)
    """source -> the one-line reason."""
    seconds: float = 0.0
    """From the first task sent to the last outcome (the cluster's start not counted)."""
    start_seconds: float = 0.0
    """Connecting to (or starting) the cluster and preparing the workers."""
    workers: int = 0
    batches: int = 0
    """Edit tasks run."""

    @property
    def clips_per_second(self) -> float:
        """Clips edited and written per second of `seconds`."""
        return len(self.done) / self.seconds if self.seconds > 0 else 0.0

    def summary(self) -> str:
        """One line: counts, throughput; then a line per failed clip."""
        total = len(self.done) + len(self.skipped) + len(self.failed)
        line = (f"edited {len(self.done)} of {total} clip{'s' * (total != 1)} on {self.workers} worker"
                f"{'s' * (self.workers != 1)} in {self.seconds:.1f} s ({self.clips_per_second:.1f} clips/s, "
                f"{self.batches} batch{'es' * (self.batches != 1)})")
        if self.skipped:
            line += f"; {len(self.skipped)} already done"
        if self.failed:
            line += f"; {len(self.failed)} failed:"
        return "\n".join([line] + [f"  {reason if reason.startswith(source) else f'{source}: {reason}'}"
                                   for source, reason in self.failed.items()])


def edit_files(sources: Iterable[str], program, out_dir, *, address, infill=EDIT_INFILL, seed: int = 0,
               batch_size: int | None = None, fmt: str = "bvh", skeleton: str = "auto", mapping=None,
               scale: float | None = None, cache_dir=None, redo: bool = False,
               on_result: Callable[[str, str, str], None] | None = None) -> ClusterReport:
    """Edit every motion of `sources` with `program` into the folder `out_dir` on a Dask cluster.

    sources: files, folders, globs and ``deepmimic:NAME`` (`io.sources.expand_sources`); one output
    per source, named after it (`io.sources.output_names`). program: MEO text or a `Program`.
    address: a scheduler's address ("tcp://host:8786"), "local:N" (a cluster of N one-thread
    worker processes on this machine, closed at the end) or a `distributed.Client`. infill: a name
    ("spline", the default, "diffusion", ...) or an `Infiller` (sent to each worker once). batch_size: most
    clips per batch (`engine.batch.CHUNK` by default). fmt: "bvh" or "npz". skeleton, mapping,
    scale: as `meojax edit` (`io.save_edit`, `io.load`). cache_dir: the kernel store's folder on
    the workers (default: the client's, `meojax.kernels.store()`: $MEOJAX_CACHE_DIR or
    ~/.cache/meojax unless MEOJAX_COMPILE_CACHE=0; False: none). redo: edit outputs already done.
    on_result(source, "done" | "skipped" | "failed", output or reason) is called as each clip is
    settled (also logged on this module's logger).
    """
    from .engine.batch import CHUNK
    from .io.sources import expand_sources, output_names
    from .language import Program, parse

    t_start = time.perf_counter()
    if fmt not in ("bvh", "npz"):
        raise MeojaxError(f"unknown output format {fmt!r}: use bvh or npz")
    text = program.to_text() if isinstance(program, Program) else str(program)
    parse(text)  # a program that does not parse or check fails here, before the cluster is touched
    distributed = _distributed()
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise MeojaxError(f"{out_dir}: the outputs go into a folder, and this is a file")
    sources = expand_sources(list(sources) if not isinstance(sources, str) else [sources])
    if not sources:
        raise MeojaxError("no sources to edit")
    most = batch_size or CHUNK
    if most < 1:
        raise MeojaxError(f"batch_size must be at least 1, got {most}")
    out_dir = out_dir.absolute()
    targets = dict(zip(sources, (str(out_dir / name) for name in output_names(sources, f".{fmt}"))))
    job = _job(text, infill, seed, f".{fmt}", skeleton, mapping, scale, _cache_folder(cache_dir))

    client, own = _client(distributed, address)
    report = ClusterReport()
    try:
        infill_arg = infill if isinstance(infill, str) else client.scatter(infill, broadcast=True, hash=False)
        client.run(_prepare, job)  # every worker now: the kernel store, the infill engine (a bad name fails here)
        threads = sum(client.nthreads().values())
        report.workers = len(client.nthreads())
        report.start_seconds = time.perf_counter() - t_start
        t0 = time.perf_counter()
        _run(client, distributed, job, infill_arg, sources, targets, most, max(2, IN_FLIGHT_PER_THREAD * threads),
             redo, report, on_result)
        report.seconds = time.perf_counter() - t0
    finally:
        if own:
            cluster = client.cluster
            client.close()
            if cluster is not None:
                cluster.close()
    order = {s: i for i, s in enumerate(sources)}
    for field in ("done", "skipped", "failed"):
        setattr(report, field, dict(sorted(getattr(report, field).items(), key=lambda kv: order[kv[0]])))
    log.info(report.summary())
    return report


def _job(text, infill, seed, suffix, skeleton, mapping, scale, cache_dir) -> Job:
    from . import __version__

    if isinstance(infill, str):
        infill_id = infill
    else:  # an Infiller object: its pickled bytes say what it is
        import cloudpickle

        infill_id = "object:" + hashlib.sha256(cloudpickle.dumps(infill)).hexdigest()
    mapping = tuple(sorted(dict(mapping).items())) if mapping is not None else None
    what = json.dumps([__version__, text, infill_id, seed, suffix, skeleton, mapping, scale])
    return Job(text, infill if isinstance(infill, str) else None, int(seed), suffix, skeleton, mapping, scale,
               cache_dir, hashlib.sha256(what.encode()).hexdigest()[:16])


def _cache_folder(cache_dir) -> str | None:
    if cache_dir is False:
        return None
    if cache_dir is not None:
        return str(Path(cache_dir).absolute())
    from . import kernels

    store = kernels.store()  # the client's, as the library chooses it ($MEOJAX_CACHE_DIR, MEOJAX_COMPILE_CACHE=0, ...)
    return str(store.parent.absolute()) if store is not None else None


def _client(distributed, address):
    """(client, whether this call started it and must close it)."""
    if isinstance(address, distributed.Client):
        return address, False
    address = str(address)
    if address.startswith("local:"):
        count = address.split(":", 1)[1]
        if not count.isdigit() or int(count) < 1:
            raise MeojaxError(f"--cluster {address}: local:N takes a number of workers, e.g. local:4")
        # dashboard on a free port (None still serves the scheduler's HTTP routes on 8787); only errors logged
        cluster = distributed.LocalCluster(n_workers=int(count), threads_per_worker=1, processes=True,
                                           dashboard_address=":0", silence_logs=logging.ERROR)
        return distributed.Client(cluster), True
    try:
        return distributed.Client(address, timeout="10s"), True
    except (OSError, TimeoutError) as e:
        raise MeojaxError(f"cannot reach the Dask scheduler at {address} ({str(e).splitlines()[0][:160]})") from None


def _run(client, distributed, job, infill_arg, sources, targets, most, limit, redo, report, on_result) -> None:
    """The client's loop: planning tasks, then edit tasks per chunk as groups fill, at most `limit`
    in flight; each clip's outcome into `report`."""
    from .engine.batch import chunk_sizes

    step = max(16, min(PLAN_CHUNK, -(-len(sources) // max(1, limit // IN_FLIGHT_PER_THREAD))))
    plans = deque(sources[i:i + step] for i in range(0, len(sources), step))
    groups: dict[tuple, list[str]] = defaultdict(list)
    ready: deque[list[str]] = deque()
    running = distributed.as_completed()
    what: dict = {}  # future -> ("plan" | "edit", its sources)
    planning = 0

    def settle(source: str, status: str, detail: str) -> None:
        getattr(report, status)[source] = detail
        log.debug("%s %s: %s", status, source, detail)
        if on_result is not None:
            on_result(source, status, detail)

    def submit(kind: str, chunk: list[str], fn, *args) -> None:
        future = client.submit(fn, job, [(s, targets[s]) for s in chunk], *args, pure=False, retries=1)
        what[future] = (kind, chunk)
        running.add(future)

    def top_up() -> None:
        nonlocal planning
        while len(what) < limit:
            if ready:
                submit("edit", ready.popleft(), _edit_batch, infill_arg)
                report.batches += 1
            elif plans:
                submit("plan", plans.popleft(), _plan, redo)
                planning += 1
            elif planning == 0 and groups:  # every clip planned: the groups' last, smaller chunks
                for key in sorted(groups):
                    members = groups.pop(key)
                    for size in chunk_sizes(len(members), most):
                        ready.append(members[:size])
                        members = members[size:]
            else:
                return

    top_up()
    while what:
        future = next(running)
        kind, chunk = what.pop(future)
        try:
            outcomes = future.result()
        except Exception as e:  # the task itself failed (a worker died twice, a bug): its clips fail
            reason = f"the {kind} task failed on the cluster ({type(e).__name__}: {str(e).splitlines()[0][:200] if str(e) else ''})"
            outcomes = [(s, "failed", reason) for s in chunk]
        if kind == "plan":
            planning -= 1
            for source, status, detail in outcomes:
                if status == "edit":
                    fps, frames = detail
                    group = groups[(fps, _bucket(frames))]
                    group.append(source)
                    if len(group) == most:
                        ready.append(groups.pop((fps, _bucket(frames))))
                else:
                    settle(source, status, detail)
        else:
            for source, status, detail in outcomes:
                settle(source, status, detail)
        top_up()


def _bucket(frames: int) -> int:
    from .engine.batch import length_bucket

    return length_bucket(frames)


# ---------------------------------------------------------------------------------------------
# on the workers


_WORKER: dict = {"store": False, "infillers": {}, "programs": {}}
"""This worker process's state: the kernel store's folder as the last job set it (None: off;
False: not set yet, so the first job's choice is applied, not the library's default), the infill
engines by name, the parsed programs by text."""


def _prepare(job: Job) -> str:
    """Make this worker ready for `job`: the kernel store enabled, the infill engine built."""
    if _WORKER["store"] != job.cache_dir:  # the job's kernel store, or none
        from . import kernels

        kernels.enable(job.cache_dir) if job.cache_dir is not None else kernels.disable()
        _WORKER["store"] = job.cache_dir
    if job.infill is not None:
        _infiller(job.infill)
    return job.cache_dir or ""


def _infiller(infill):
    if not isinstance(infill, str):
        return infill
    if infill not in _WORKER["infillers"]:
        from .engine import make_infiller

        _WORKER["infillers"][infill] = make_infiller(infill)
    return _WORKER["infillers"][infill]


def _program(text: str):
    if text not in _WORKER["programs"]:
        from .language import parse

        _WORKER["programs"][text] = parse(text)
    return _WORKER["programs"][text]


def _sidecar(target: str) -> Path:
    path = Path(target)
    return path.parent / DONE_FOLDER / f"{path.name}.json"


def _source_id(source: str):
    """What says a source has not changed since its output was made: a file's size and
    modification time; a built-in clip's name."""
    if source.startswith("deepmimic:"):
        return source
    st = os.stat(source)
    return [st.st_size, st.st_mtime_ns]


def _is_done(job: Job, source: str, target: str) -> bool:
    try:
        record = json.loads(_sidecar(target).read_bytes())
        return (record.get("job") == job.key and record.get("source") == source and record.get("id") == _source_id(source)
                and Path(target).is_file())
    except (OSError, ValueError):
        return False


def _plan(job: Job, items: list[tuple[str, str]], redo: bool) -> list[tuple[str, str, object]]:
    """Per (source, output): ("skipped", output) when done for this job, ("edit", (fps, frames))
    from the file's header, or ("failed", reason) for a file that cannot be read."""
    out = []
    for source, target in items:
        if not redo and _is_done(job, source, target):
            out.append((source, "skipped", target))
            continue
        try:
            out.append((source, "edit", _header(source, job)))
        except MeojaxError as e:
            out.append((source, "failed", str(e)))
    return out


def _header(source: str, job: Job) -> tuple[float, int]:
    """(frame rate, frames) of a motion file as `io.load` will read it, from its header where the
    format has one (BVH, .npz); otherwise, or where the header does not say, the file is loaded."""
    from .motion import snap_fps

    try:
        suffix = Path(source).suffix.lower()
        if suffix == ".bvh" and not source.startswith("deepmimic:"):
            frames = frame_time = None
            with open(source, "rb") as f:
                for _, raw in zip(range(100_000), f):  # the header: up to the MOTION block's second line
                    line = raw.decode("utf-8", "replace").strip()
                    if line.lower().startswith("frames:"):
                        frames = int(line.split(":", 1)[1])
                    elif line.lower().startswith("frame time:"):
                        frame_time = float(line.split(":", 1)[1])
                        break
            if frames and frame_time and frame_time > 0:
                return snap_fps(1.0 / frame_time), frames
        elif suffix == ".npz" and not source.startswith("deepmimic:"):
            import numpy as np

            with np.load(source, allow_pickle=False) as data:
                if "format" in data.files:
                    return snap_fps(float(data["fps"])), int(data["root"].shape[0])
                if {"trans", "poses"} <= set(data.files):
                    fps = float(data["mocap_framerate"]) if "mocap_framerate" in data.files else 120.0
                    return snap_fps(fps), int(data["trans"].shape[0])
    except Exception:  # whatever a damaged header raises: loading says what is wrong with the file
        pass
    from .io import load

    motion = load(source, **job.options())
    return motion.fps, motion.num_frames


def _edit_batch(job: Job, items: list[tuple[str, str]], infill) -> list[tuple[str, str, str]]:
    """Read, edit and write one chunk of clips; per clip ("done", output) or ("failed", reason)."""
    from .engine import apply_many
    from .io import load
    from .io.rig import save_edit

    _prepare(job)
    infiller, program = _infiller(infill), _program(job.program)
    out, motions, kept = [], [], []
    for source, target in items:
        try:
            motions.append(load(source, **job.options()))
            kept.append((source, target))
        except MeojaxError as e:
            out.append((source, "failed", str(e)))
    if not motions:
        return out
    try:
        for i, outcome in apply_many(program, motions, infill=infiller, seed=job.seed, most=len(motions)):
            source, target = kept[i]
            if isinstance(outcome, MeojaxError):
                out.append((source, "failed", str(outcome)))
                continue
            try:
                save_edit(outcome, target, source, skeleton=job.skeleton, mapping=job.options()["mapping"])
                _write_sidecar(job, source, target)
                out.append((source, "done", target))
            except MeojaxError as e:
                out.append((source, "failed", str(e)))
            except OSError as e:  # the file system refused (full, read-only): this clip, not the batch
                out.append((source, "failed", f"{e.filename or target}: cannot write it ({e.strerror or e})"))
    except Exception as e:  # not a user error: say so for the clips not settled, and finish the others
        settled = {s for s, _, _ in out}
        reason = f"unexpected {type(e).__name__} while editing: {str(e).splitlines()[0][:200] if str(e) else ''} (please report it)"
        out += [(s, "failed", reason) for s, _ in kept if s not in settled]
    return out


def _write_sidecar(job: Job, source: str, target: str) -> None:
    """Say that `target` is done for `job`, once it is written (atomically, as the output)."""
    from .io.atomic import atomic_write_bytes

    record = {"job": job.key, "source": source, "id": _source_id(source), "output": Path(target).name}
    atomic_write_bytes(_sidecar(target), json.dumps(record).encode())

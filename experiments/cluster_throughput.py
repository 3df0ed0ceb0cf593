"""Throughput of `meojax.cluster.edit_files` on a local Dask cluster of 1 and 2 worker processes,
each held to one core (docs/results.md, "Editing on a cluster").

    .venv/bin/python experiments/cluster_throughput.py [--clips 256] [--infill diffusion] [--workers 1 2]

The clips: the six 60 fps DeepMimic clips of at least 120 frames, cut to 120 frames (one length
bucket, 128), copied to `--clips` .npz files. The program: kick_higher.meo (translate the right
ankle up at its highest moment). For each worker count: a cluster of that many one-thread worker
processes, worker i pinned to core i (`os.sched_setaffinity`, before JAX starts in it, so XLA's
thread pool has one core); one untimed run fills the kernel store (shared by both clusters, so the
second cluster's workers load the kernels instead of compiling them) and warms the workers; then
`--repeats` timed runs with redo=True (every clip edited and written again) and the best is kept.
Prints one JSON row per worker count: clips/s of the best run, the seconds, the batch size.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

CLIPS = ("cartwheel", "crawl", "dance_b", "getup_facedown", "getup_faceup", "roll")
PROGRAM = Path(__file__).parent / "programs" / "kick_higher.meo"


def make_clips(folder: Path, count: int) -> None:
    import meojax as mj

    cut = [mj.load(f"deepmimic:{name}")[:120] for name in CLIPS]
    for i in range(count):
        mj.save(cut[i % len(cut)], folder / f"clip{i:05d}.npz")


def pin(core: int) -> None:
    os.sched_setaffinity(0, {core})


def measure(workers: int, sources: str, out: Path, cache: Path, infill: str, batch: int, repeats: int) -> dict:
    import distributed

    from meojax.cluster import edit_files

    program = PROGRAM.read_text()
    cores = sorted(os.sched_getaffinity(0))
    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        for i, address in enumerate(sorted(client.nthreads())):
            client.run(pin, cores[i % len(cores)], workers=[address])
        t = time.perf_counter()
        first = edit_files([sources], program, out, address=client, infill=infill, batch_size=batch, cache_dir=cache, redo=True)
        warm = time.perf_counter() - t
        runs = [edit_files([sources], program, out, address=client, infill=infill, batch_size=batch, cache_dir=cache, redo=True)
                for _ in range(repeats)]
    best = max(runs, key=lambda r: r.clips_per_second)
    assert not best.failed and not first.failed, (best.failed, first.failed)
    return {"name": f"cluster_{infill}", "workers": workers, "clips": len(best.done), "batch_size": batch,
            "clips_per_s": round(best.clips_per_second, 2), "seconds": round(best.seconds, 2),
            "all_runs_clips_per_s": [round(r.clips_per_second, 2) for r in runs], "first_run_s": round(warm, 1),
            "load_average_1min": round(os.getloadavg()[0], 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clips", type=int, default=256)
    ap.add_argument("--infill", default="diffusion")
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--cache", help="the kernel store (default: a fresh temporary folder)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="meojax-cluster-"))
    try:
        (work / "src").mkdir()
        make_clips(work / "src", args.clips)
        cache = Path(args.cache) if args.cache else work / "cache"
        for n in args.workers:
            row = measure(n, str(work / "src" / "*.npz"), work / f"out{n}", cache, args.infill, args.batch_size, args.repeats)
            print(json.dumps(row), flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()

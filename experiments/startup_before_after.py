"""Start-up of an older checkout against this one, on the same machine in the same rounds.

    python experiments/startup_before_after.py OLD_CHECKOUT [--rounds 3]

Runs `meojax --help` and one warm `meojax edit deepmimic:kick -p kick_higher.meo` of each tree
with this checkout's virtual environment (PYTHONPATH picks the tree), each with its own
compilation cache filled by one untimed run first, and a bare `import jax.numpy; jnp.zeros(1)`
(T_jax) in every round. Prints medians and ratios to T_jax. The old tree needs the same
dependencies (it was measured at c97ccc5, the release before the kernel store).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(argv: list[str], tree: Path, cache: str) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree), "MEOJAX_CACHE_DIR": cache, "MEOJAX_DATA": str(ROOT.parent / "shared" / "data")}
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, *argv], env=env, cwd=tree, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} in {tree} failed: {done.stderr.strip()[-300:]}")
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    edit = ["-m", "meojax.cli.main", "edit", "deepmimic:kick", "-p", "experiments/programs/kick_higher.meo", "-o",
            str(Path(tempfile.mkdtemp()) / "k.bvh")]
    trees = {"old": args.old.resolve(), "new": ROOT}
    caches = {tag: tempfile.mkdtemp(prefix=f"meojax-{tag}-") for tag in trees}
    for tag, tree in trees.items():
        run(edit, tree, caches[tag])
    times: dict[str, list[float]] = {"T_jax": []}
    for _ in range(args.rounds):
        times["T_jax"].append(run(["-c", "import jax.numpy as jnp; jnp.zeros(1)"], ROOT, caches["new"]))
        for tag, tree in trees.items():
            times.setdefault(f"{tag} --help", []).append(run(["-m", "meojax.cli.main", "--help"], tree, caches[tag]))
            times.setdefault(f"{tag} edit", []).append(run(edit, tree, caches[tag]))
    t_jax = statistics.median(times["T_jax"])
    for name, values in times.items():
        m = statistics.median(values)
        print(f"{name:12s} {m:6.2f} s  {m / t_jax:5.2f} x T_jax  (rounds: {', '.join(f'{v:.2f}' for v in values)})")


if __name__ == "__main__":
    main()

"""`meojax bench`: speed figures as JSON rows (one per figure), compilation timed apart from the
steady state. Each row names the device, the versions and the dtype, so figures from different
machines are never mixed up."""

from __future__ import annotations

import dataclasses
import json
import platform
import time
from collections.abc import Callable
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class BenchConfig:
    """How each figure is measured."""

    warmup: int = 3
    """Untimed runs after the first (compiling) call."""
    repeats: int = 10
    """Timed runs; the row gives their median and 95th percentile."""


def environment() -> dict:
    dev = jax.devices()[0]
    return {
        "device": f"{dev.platform}:{getattr(dev, 'device_kind', '')}",
        "num_devices": jax.device_count(),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "jax": jax.__version__,
        "python": platform.python_version(),
    }


def time_call(fn: Callable, args: tuple, cfg: BenchConfig) -> dict:
    """Compile time (first call, includes tracing) and steady-state seconds of `fn(*args)`."""
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    compile_s = time.perf_counter() - t0
    for _ in range(cfg.warmup):
        jax.block_until_ready(fn(*args))
    times = []
    for _ in range(cfg.repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
    return {"compile_s": compile_s, "median_s": float(np.median(times)), "p95_s": float(np.percentile(times, 95)), "repeats": cfg.repeats}


def _random_poses(shape: tuple[int, ...], seed: int = 0):
    from .rotations import axis_angle_to_quat

    rng = np.random.default_rng(seed)
    q = axis_angle_to_quat(jnp.asarray(rng.normal(scale=0.4, size=shape + (22, 3)), jnp.float32))
    root = jnp.asarray(rng.normal(size=shape + (3,)), jnp.float32)
    return q, root


def bench_fk(cfg: BenchConfig, frames: int = 120, clips: tuple[int, ...] = (1, 64, 1024)) -> list[dict]:
    from .kinematics import forward_kinematics
    from .skeleton import SMPL22

    fk = jax.jit(jax.vmap(jax.vmap(lambda q, t: forward_kinematics(SMPL22, q, t)[1])))
    rows = []
    for n in clips:
        q, root = _random_poses((n, frames))
        t = time_call(fk, (q, root), cfg)
        poses = n * frames
        rows.append({"bench": "fk", "clips": n, "frames": frames, "dtype": "float32", **t,
                     "poses_per_s": poses / t["median_s"]})
    return rows


def bench_io(cfg: BenchConfig, frames: int = 2000) -> list[dict]:
    """Load time of a BVH of `frames` frames (the CMU fixture cut to length, retargeted), and the
    error of saving it as BVH and loading it back."""
    import tempfile

    from .io import load, save
    from .kinematics import joint_positions

    src = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "fixtures" / "cmu_01_01.bvh"
    if not src.exists():
        return [{"bench": "io", "skipped": f"needs {src}"}]
    head, _, body = src.read_text().partition("MOTION")
    lines = body.strip().splitlines()
    text = f"{head}MOTION\nFrames: {frames}\n{lines[1]}\n" + "\n".join(lines[2 : 2 + frames]) + "\n"
    with tempfile.TemporaryDirectory() as tmp:
        cut = Path(tmp) / "cut.bvh"
        cut.write_text(text)
        load(cut)  # imports and first-call costs, not part of the figure
        times = []
        for _ in range(cfg.repeats):
            t0 = time.perf_counter()
            motion = load(cut)
            times.append(time.perf_counter() - t0)
        out = Path(tmp) / "round_trip.bvh"
        save(motion, out)
        err = float(np.abs(joint_positions(load(out)) - joint_positions(motion)).max())
    return [{"bench": "bvh_load", "frames": frames, "joints": 31, "median_s": float(np.median(times)),
             "p95_s": float(np.percentile(times, 95)), "repeats": cfg.repeats},
            {"bench": "bvh_round_trip", "frames": frames, "max_joint_error_mm": err * 1000}]


def bench_ik(cfg: BenchConfig, frames: int = 120) -> list[dict]:
    """Two-bone IK (one arm) and the iterative solver (head and both hands, feet pinned), vmapped
    over a clip of `frames` poses."""
    from .kinematics import LEFT_ARM, forward_kinematics, pin_targets, solve_ik, two_bone_ik
    from .skeleton import JOINT_INDEX as J
    from .skeleton import SMPL22

    q, root = _random_poses((frames,), seed=1)
    q = q * jnp.array([1.0, 0.3, 0.3, 0.3])  # milder poses: an arm that can reach
    from .rotations import quat_normalize

    q = quat_normalize(q)
    P = jax.vmap(lambda a, b: forward_kinematics(SMPL22, a, b)[1])(q, root)
    goal = P[:, J["left_wrist"]] + jnp.array([0.05, 0.1, 0.1])
    two = jax.jit(jax.vmap(lambda a, b, g: two_bone_ik(SMPL22, a, b, LEFT_ARM, g)))
    hands = jnp.array([J["head"], J["left_wrist"], J["right_wrist"]])

    def iterative(a, b, p):
        feet = pin_targets(SMPL22, a, b, jnp.array([J["left_ankle"], J["right_ankle"]]), weight=4.0)
        targets = (jnp.concatenate([hands, feet.joints]), jnp.concatenate([p[hands] + 0.1, feet.positions]),
                   jnp.concatenate([jnp.ones(3), feet.weights]))
        return solve_ik(SMPL22, a, b, targets, iterations=20)

    it = jax.jit(jax.vmap(iterative))
    rows = []
    for name, fn, args in (("ik_two_bone", two, (q, root, goal)), ("ik_iterative_20_steps", it, (q, root, P))):
        t = time_call(fn, args, cfg)
        rows.append({"bench": name, "frames": frames, "dtype": "float32", **t, "us_per_frame": t["median_s"] / frames * 1e6})
    return rows


KICK_HIGHER = """load motion_0
let kick = when right_ankle highest
translate right_ankle up a_lot at kick
save motion_1
"""


def _kick_program():
    from .language import parse

    return parse(KICK_HIGHER)


def bench_edit(cfg: BenchConfig, lengths: tuple[int, ...] = (60, 300, 3000), infills=("diffusion", "spline")) -> list[dict]:
    """One edit end to end (`apply`): "kick higher" on deepmimic:kick looped to each length, with
    each infill. The first call (compiling the kernels for that length bucket) is timed apart."""
    from .engine import apply
    from .io import load
    from .motion import concatenate

    kick = load("deepmimic:kick")
    program = _kick_program()
    rows = []
    for infill in infills:
        for n in lengths:
            motion = concatenate([kick] * (n // kick.num_frames + 1))[:n]
            t = time_call(lambda: apply(program, motion, infill=infill).motion.root, (), cfg)
            rows.append({"bench": f"edit_{infill}", "frames": n, "program": "kick higher", **t,
                         "frames_per_s": n / t["median_s"]})
    return rows


def bench_sampler(cfg: BenchConfig, steps: tuple[int, ...] = (5, 10, 20, 50, 1000)) -> list[dict]:
    """One edit ("kick higher" on deepmimic:kick) with the diffusion infiller at several DDIM step
    counts (1000: the paper's ancestral sampler), and each one's time against the default's."""
    from .engine import apply
    from .infill.diffusion import DEFAULT_STEPS
    from .io import load

    kick = load("deepmimic:kick")
    program = _kick_program()
    rows = []
    for k in sorted(set(steps) | {DEFAULT_STEPS}):
        t = time_call(lambda: apply(program, kick, infill=f"diffusion:{k}").motion.root, (), cfg)
        rows.append({"bench": "edit_diffusion_steps", "steps": k, "frames": kick.num_frames, **t})
    base = next(r["median_s"] for r in rows if r["steps"] == DEFAULT_STEPS)
    for r in rows:
        r["time_vs_default"] = r["median_s"] / base
    return rows


def bench_edit_batch(cfg: BenchConfig, batch: int = 64, frames: int = 120, infills=("diffusion", "spline")) -> list[dict]:
    """The same program over a batch of motions in one `apply_batch` call: the DeepMimic clips,
    looped to `frames` frames and cycled to `batch` motions. With several JAX devices the batch is
    sharded across them (test on CPU: XLA_FLAGS=--xla_force_host_platform_device_count=4)."""
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    from .engine import apply_batch
    from .io import load
    from .io.deepmimic import available_clips
    from .motion import concatenate, resample

    clips = []
    for name in available_clips():
        m = load(f"deepmimic:{name}")
        m = resample(m, 30.0) if m.fps != 30.0 else m
        clips.append(concatenate([m] * (frames // m.num_frames + 1))[:frames])
    motions = [clips[i % len(clips)] for i in range(batch)]
    program = _kick_program()
    devices = jax.devices()
    sharding = None
    if len(devices) > 1 and batch % len(devices) == 0:
        sharding = NamedSharding(Mesh(np.array(devices), ("batch",)), PartitionSpec("batch"))
    rows = []
    for infill in infills:
        t = time_call(lambda: apply_batch(program, motions, infill=infill, sharding=sharding)[-1].motion.root, (), cfg)
        rows.append({"bench": f"edit_batch_{infill}", "batch": batch, "frames": frames,
                     "sharded_over": len(devices) if sharding else 1, **t, "edits_per_s": batch / t["median_s"]})
    return rows


def bench_model(cfg: BenchConfig, batch: int = 64) -> list[dict]:
    """What bounds the diffusion engine's batch: one pass of the body model on `batch` windows
    (its FLOPs by XLA's cost analysis, its time, its rate), a plain matmul of the model's widest
    shape for the machine's rate, and the passes the shipped sampler makes per window (each DDIM
    step's, doubled by mirror averaging, and the root model's). `least_batch_s` is the body passes'
    FLOPs over that matmul rate: less than any batch of edits needing one window each can take here
    (the root passes and everything else come on top)."""
    from .engine.batch import make_infiller
    from .infill.features import FEATURE_DIM, WINDOW
    from .infill.model import Denoiser

    infiller = make_infiller("diffusion")
    model = Denoiser(infiller.body)
    x = jnp.zeros((batch, WINDOW, FEATURE_DIM), jnp.float32)
    mask = jnp.zeros(x.shape, bool)
    seeded = infiller.body.seed_input  # (the seed's shape is the input's: any array serves to count FLOPs)
    body = jax.jit(jax.vmap(lambda x, c, m: model.apply({"params": infiller.params["body"]}, x, jnp.int32(500), c, m, c if seeded else None)))
    cost = body.lower(x, x, mask).compile().cost_analysis()
    flops = float((cost[0] if isinstance(cost, (list, tuple)) else cost)["flops"])
    t = time_call(body, (x, x, mask), cfg)
    width = infiller.body.width
    a, b = jnp.ones((batch * WINDOW, width), jnp.float32), jnp.ones((width, width * infiller.body.mlp_ratio), jnp.float32)
    mm = time_call(jax.jit(jnp.matmul), (a, b), cfg)
    rate = 2 * a.shape[0] * a.shape[1] * b.shape[1] / mm["median_s"]
    sampler = infiller.sampler
    body_passes = (1 + sampler.mirror) * sampler.steps
    return [{"bench": "model_body_pass", "windows": batch, "gflop": flops / 1e9, **t, "gflop_per_s": flops / 1e9 / t["median_s"]},
            {"bench": "matmul", "shape": [batch * WINDOW, width, width * infiller.body.mlp_ratio], **mm, "gflop_per_s": rate / 1e9},
            {"bench": "model_passes_per_window", "body": body_passes, "root": (1 + sampler.mirror) * sampler.two_stage,
             "windows": batch, "least_batch_s": body_passes * flops / rate, "most_edits_per_s": batch * rate / (body_passes * flops)}]


REPO = Path(__file__).resolve().parents[1]
"""The checkout: the startup bench's programs are its experiments/programs (an installed package
has none, and that bench says so)."""
BATCH_PROGRAM = REPO / "experiments" / "programs" / "raise_right_hand.meo"


def bandai_validation_clips(count: int, folder: Path, data: Path | None = None) -> list[Path]:
    """Write the BVH files of the first `count` Bandai validation clips (the dataset's split) into
    `folder`, read from the tarballs in ../shared/data/bandai; [] without them."""
    from .io.dataset import is_validation, iter_bandai

    bandai = data if data is not None else REPO.parent / "shared" / "data" / "bandai"
    if not bandai.is_dir():
        return []
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, text, _ in iter_bandai(bandai):
        if is_validation(name, 0.1):  # experiments/build_dataset.py's validation_fraction
            out.append(folder / Path(name).name)
            out[-1].write_text(text)
            if len(out) == count:
                break
    return out


def bench_startup(cfg: BenchConfig, clips: int = 40) -> list[dict]:
    """Whole `meojax` commands in fresh processes, each against T_jax, a bare
    `python -c "import jax.numpy as jnp; jnp.zeros(1)"`, timed in the same round (the ratio is
    the median of each round's ratio): `--help`; one edit of deepmimic:kick (47 frames) with the
    kernel store warm; the same with an empty one (once); `clips` Bandai validation BVH files in
    one `meojax edit DIR/ -o OUT/`, warm (the first, cold run timed apart). The store is a fresh
    temporary folder, so the figures do not depend on what this machine compiled before."""
    import os
    import shutil
    import subprocess
    import sys
    import tempfile

    from .io.sources import expand_sources

    kick = str(REPO / "experiments" / "programs" / "kick_higher.meo")
    if not Path(kick).is_file():
        return [{"bench": "startup", "skipped": f"needs {kick} (a checkout of meojax)"}]
    tmp = Path(tempfile.mkdtemp(prefix="meojax-bench-"))
    edit = ["edit", "deepmimic:kick", "-p", kick, "-o", str(tmp / "k.bvh"), "--quiet"]
    clip_files = bandai_validation_clips(clips, tmp / "clips")
    batch = ["edit", str(tmp / "clips"), "-p", str(BATCH_PROGRAM), "-o", str(tmp / "out") + "/", "--quiet"]
    rounds = max(1, min(cfg.repeats, 5))

    def run(argv, cache: Path) -> float:
        env = {**os.environ, "MEOJAX_CACHE_DIR": str(cache)}
        env.pop("JAX_COMPILATION_CACHE_DIR", None)
        env.pop("MEOJAX_COMPILE_CACHE", None)
        t0 = time.perf_counter()
        done = subprocess.run(argv if argv[0] == sys.executable else [sys.executable, "-m", "meojax.cli.main", *argv],
                              env=env, capture_output=True, text=True)
        seconds = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed: {done.stderr.strip()[-500:]}")
        return seconds

    t_jax_cmd = [sys.executable, "-c", "import jax.numpy as jnp; jnp.zeros(1)"]
    warm = tmp / "cache"
    cases = {"help": ["--help"], "edit_warm": edit}
    cold = {"edit_cold": edit}
    if clip_files:
        cases["edit_batch_warm"] = cold["edit_batch_cold"] = batch
    rows = []
    for name, argv in cold.items():  # the first runs fill the store the warm rows use
        t_jax = run(t_jax_cmd, warm)
        seconds = run(argv, warm)
        rows.append({"bench": "startup", "command": name, "runs": 1, "median_s": seconds, "t_jax_s": t_jax, "x_t_jax": seconds / t_jax})
    timings = {name: ([], []) for name in ["t_jax", *cases]}
    for _ in range(rounds):
        t_jax = run(t_jax_cmd, warm)
        timings["t_jax"][0].append(t_jax)
        for name, argv in cases.items():
            seconds = run(argv, warm)
            timings[name][0].append(seconds)
            timings[name][1].append(seconds / t_jax)
    rows.insert(0, {"bench": "startup", "command": "t_jax", "runs": rounds, "median_s": float(np.median(timings["t_jax"][0]))})
    for name in cases:
        seconds, ratios = timings[name]
        rows.append({"bench": "startup", "command": name, "runs": rounds, "median_s": float(np.median(seconds)),
                     "t_jax_s": rows[0]["median_s"], "x_t_jax": float(np.median(ratios))})
    for row in rows:
        if row["command"].startswith("edit_batch"):
            row["clips"] = len(clip_files)
            row["files_out"] = len(expand_sources([str(tmp / "out")])) if (tmp / "out").is_dir() else 0
    shutil.rmtree(tmp, ignore_errors=True)
    return rows


def _fresh_process(code: str, cache: Path, *args: str) -> tuple[float, list[dict]]:
    """Run `code` in a fresh Python process whose kernel store is `cache` (on, as a user's is by
    default): its wall time and the JSON rows it printed, one a line."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "MEOJAX_CACHE_DIR": str(cache)}
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    env.pop("MEOJAX_COMPILE_CACHE", None)
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"a benchmark process failed: {done.stderr.strip()[-800:]}")
    return seconds, [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]


_COLD_EDIT = """
import json, sys, time
t0 = time.perf_counter()
import meojax as mj
from meojax import kernels
motion = mj.load("deepmimic:kick")
t1 = time.perf_counter()
mj.apply(sys.argv[1], motion, infill=sys.argv[2]).motion.root.block_until_ready()
t2 = time.perf_counter()
for row in kernels.timings():
    print(json.dumps(row))
print(json.dumps({"total": True, "import_load_s": t1 - t0, "edit_s": t2 - t1}))
"""


def bench_kernels(cfg: BenchConfig, infills=("diffusion", "spline")) -> list[dict]:
    """Each kernel the engine compiles for one edit ("kick higher" on deepmimic:kick, 47 frames),
    cold: a fresh process with an empty kernel store and compilation cache, as after a fresh
    install. One row per kernel: trace_lower_s (tracing and lowering, the export) and compile_s
    (XLA), and whether it was prepared in the background while the keyframes were solved (then it
    shared the CPU with them). Then the whole edit in that process (`edit_cold_python`: wall time,
    interpreter start included) and against T_jax, a bare `python -c "import jax.numpy as jnp;
    jnp.zeros(1)"` timed in the same run; then the same process again with the store warm
    (`edit_warm_python`: nothing traced or compiled)."""
    import shutil
    import sys
    import tempfile

    rows = []
    for infill in infills:
        tmp = Path(tempfile.mkdtemp(prefix="meojax-bench-"))
        try:
            t_jax = _fresh_process("import jax.numpy as jnp; jnp.zeros(1)", tmp / "none")[0]
            for state in ("cold", "warm"):
                wall, out = _fresh_process(_COLD_EDIT, tmp / "cache", KICK_HIGHER, infill)
                total = out.pop()
                if state == "cold":
                    rows += [{"bench": "kernel_cold", "infill": infill, **r} for r in out]
                rows.append({"bench": f"edit_{state}_python", "infill": infill, "frames": 47, "wall_s": wall,
                             "edit_s": total["edit_s"], "import_load_s": total["import_load_s"], "t_jax_s": t_jax,
                             "x_t_jax": wall / t_jax, "kernels_compiled": sum(not r["loaded"] for r in out),
                             "kernels_loaded": sum(r["loaded"] for r in out), "python": sys.version.split()[0]})
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return rows


_COLD_LOAD = """
import json, logging, sys, time
t0 = time.perf_counter()
import jax
jax.config.update("jax_log_compiles", True)
compiles = []
class _Seen(logging.Handler):
    def emit(self, record):
        if record.getMessage().startswith("Finished XLA compilation"):
            compiles.append(record.getMessage())
logging.getLogger("jax").addHandler(_Seen())
import meojax as mj
import meojax.io
t1 = time.perf_counter()
mj.load(sys.argv[1])
t2 = time.perf_counter()
first = len(compiles)
motion = mj.load(sys.argv[1])
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_s": t2 - t1, "second_s": t3 - t2, "xla_compiles": first,
                  "frames": motion.num_frames, "fps": motion.fps}))
"""


def load_fixtures(folder: Path) -> dict[str, str]:
    """One file of each format `mj.load` reads, by a name for it: the shared fixtures (AMASS,
    a CMU BVH, a Blender-rig BVH) where ../shared/data has them, a DeepMimic clip, and a meojax
    .npz (written into `folder`)."""
    from .io import load, save

    shared = REPO.parent / "shared" / "data" / "fixtures"
    out = {name: str(shared / f) for name, f in (("amass_npz", "amass_sample.npz"), ("bvh_cmu", "cmu_01_01.bvh"),
                                                 ("bvh_blender_rig", "reactidle_003.bvh")) if (shared / f).exists()}
    out["deepmimic"] = "deepmimic:kick"
    folder.mkdir(parents=True, exist_ok=True)
    save(load("deepmimic:walk"), folder / "walk.npz")
    out["meojax_npz"] = str(folder / "walk.npz")
    return out


def bench_load(cfg: BenchConfig) -> list[dict]:
    """Reading a file cold: for each format, a fresh process (JAX imported first, timed apart as
    import_s) times its first `mj.load` (first_s: what a user waits for) and its second
    (second_s), and counts the XLA programs the first compiled (xla_compiles: 0, reading is NumPy)."""
    import shutil
    import tempfile

    tmp = Path(tempfile.mkdtemp(prefix="meojax-bench-"))
    try:
        rows = []
        for name, source in load_fixtures(tmp / "files").items():
            _, (row,) = _fresh_process(_COLD_LOAD, tmp / "cache", source)
            rows.append({"bench": "load_cold", "format": name, "source": Path(source).name, **row})
        return rows
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


BENCHES: dict[str, Callable[[BenchConfig], list[dict]]] = {
    "fk": bench_fk, "ik": bench_ik, "io": bench_io, "edit": bench_edit, "edit_batch": bench_edit_batch,
    "sampler": bench_sampler, "startup": bench_startup, "kernels": bench_kernels, "load": bench_load, "model": bench_model,
}


def register(name: str, fn: Callable[[BenchConfig], list[dict]]) -> None:
    BENCHES[name] = fn


def run_bench(args) -> None:
    from .errors import MeojaxError

    cfg = BenchConfig(warmup=max(args.warmup, 0), repeats=max(args.repeats, 1))
    unknown = [w for w in args.what if w not in BENCHES]
    if unknown:
        raise MeojaxError(f"unknown benchmark {', '.join(unknown)}; choose from {', '.join(BENCHES)}")
    env = environment()
    out = Path(args.output) if args.output else None
    for name in args.what:
        for row in BENCHES[name](cfg):
            line = json.dumps({**row, **env})
            print(line, flush=True)
            if out is not None:
                with out.open("a") as f:
                    f.write(line + "\n")

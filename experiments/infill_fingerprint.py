"""The infill's and the evaluation's output, hashed: a guard for refactors that must not change a bit of it.

    XLA_FLAGS=--xla_backend_optimization_level=0 MEOJAX_COMPILE_CACHE=0 \\
        .venv/bin/python experiments/infill_fingerprint.py -o /tmp/infill.json [--compare OLD.json] [--only diffusion,...]

Three parts (`--only` picks some):

- diffusion: the shipped `DiffusionInfill` on edit-like `InfillProblem`s built from DeepMimic clips
  (a window in the middle; a window before a known last frame and one reaching the clip's end,
  both padded to a length bucket as `apply` pads), vmapped as the engine runs it, at 30 fps, at
  60 fps and at 24 fps (the frame-rate adapter), with the default settings and a few others
  (single-stage, DDIM with eta, no mirror, no filter, no foot lock); and one unpadded clip
  shorter than a window, not vmapped;
- inbetween: `inbetween.run_engine` on windows of three clips in both settings (slerp, spline,
  diffusion), and the benchmark's figures (L2P, L2Q, NPSS, foot skate, jerk) of each answer;
- evaluation: `metrics` on a few clips (geometric and kinetic features, FID_g and FID_k, foot
  skate, jerk, G-MPJPE), `evaluation.evaluate` on three benchmark pairs with the spline (its
  JSON and table, wall times left out), and the dataset-backed reference sets
  (`reference_features`, `reference_windows`, a `bandai:` benchmark source) from a small
  dataset of DeepMimic clips written to a temporary folder.

Writes per case SHA-256 hashes of float32 outputs (float figures as their exact repr). With
--compare, says which cases differ from an earlier run and exits 1 if any do. Run with the same
XLA_FLAGS each time (compiling at another level rounds differently); like
experiments/engine_fingerprint.py, which guards the engine.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PARTS = ("diffusion", "inbetween", "evaluation")
SETTINGS = {  # infill name -> the problem sets it runs on
    "diffusion": ("30fps", "60fps", "24fps"),
    "diffusion-single": ("30fps",),
    "diffusion:4:eta=1:mirror=0:smooth=0:foot_lock=0": ("30fps",),
    "diffusion:blend=0.3:smooth=2:foot_ease=5": ("60fps",),
}


def digest(a) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def text_digest(value) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=repr).encode()).hexdigest()


def motion_hashes(root, rotations) -> dict:
    return {"root": digest(np.asarray(root, np.float32)), "rotations": digest(np.asarray(rotations, np.float32))}


# ------------------------------------------------------------------------------------------ diffusion


def _edit_problem(motion, length: int, key_frames, margin: int, *, padded: bool = True):
    """An edit-like problem: the left elbow bent, the right shoulder raised and the pelvis moved
    at `key_frames`, free `margin` frames around them (cut at the clip's end), the clip padded
    with its last frame to `length` as `apply` pads."""
    import jax.numpy as jnp

    from meojax import rotations as rot
    from meojax.infill import InfillProblem
    from meojax.motion import Motion
    from meojax.skeleton import JOINT_INDEX

    T = motion.num_frames
    n = length if padded else T
    root = np.concatenate([np.asarray(motion.root), np.repeat(np.asarray(motion.root[-1:]), n - T, 0)])
    q = np.concatenate([np.asarray(motion.rotations), np.repeat(np.asarray(motion.rotations[-1:]), n - T, 0)])
    source = Motion(jnp.asarray(root), jnp.asarray(q), motion.fps)
    keys = np.asarray(key_frames)
    known = np.zeros(n, bool)
    known[keys] = True
    free = np.zeros(n, bool)
    for k in keys:
        free[max(k - margin, 0): min(k + margin + 1, T)] = True
    t_q, t_root = q.copy(), root.copy()
    for joint, axis_angle in (("left_elbow", [0.0, 0.0, 1.05]), ("right_shoulder", [0.0, 0.3, -0.6])):
        turn = np.asarray(rot.axis_angle_to_quat(jnp.asarray(axis_angle, jnp.float32)))
        j = JOINT_INDEX[joint]
        t_q[keys, j] = np.asarray(rot.quat_multiply(jnp.asarray(turn), jnp.asarray(q[keys, j])))
    t_root[keys] += np.array([0.05, -0.08, 0.1], np.float32)
    target = Motion(jnp.asarray(t_root), jnp.asarray(t_q), motion.fps)
    padding = jnp.asarray(np.arange(n) >= T) if padded else None
    return InfillProblem(source, target, jnp.asarray(known), jnp.asarray(free), padding)


def problem_sets() -> dict:
    """name -> (case names, problems of one length and rate)."""
    import meojax as mj
    from meojax.motion import resample

    punch = mj.load("deepmimic:punch")  # 65 frames at 30 fps
    jump = mj.load("deepmimic:jump")  # 107 frames at 60 fps
    walk24 = resample(mj.load("deepmimic:walk"), 24.0)  # 31 frames at 24 fps
    sets = {
        "30fps": {"middle": _edit_problem(punch, 128, (24, 40), 12),
                  "end_known": _edit_problem(punch, 128, (52,), 8),  # free to 60; frames 61-64 known: the tail is sampled
                  "end_free": _edit_problem(punch, 128, (58,), 12)},  # the free run reaches the clip's end
        "60fps": {"middle": _edit_problem(jump, 128, (50,), 30),
                  "end_known": _edit_problem(jump, 128, (90,), 12),
                  "end_free": _edit_problem(jump, 128, (100,), 24)},
        "24fps": {"middle": _edit_problem(walk24, 64, (15,), 10),
                  "end_free": _edit_problem(walk24, 64, (27,), 10)},
    }
    return sets


def diffusion(out: dict, say) -> None:
    import jax

    from meojax.infill.diffusion import from_name

    sets = problem_sets()
    for name, wanted in SETTINGS.items():
        infiller = from_name(name)
        run = jax.jit(jax.vmap(infiller))
        for set_name in wanted:
            cases = sets[set_name]
            batch = jax.tree.map(lambda *a: np.stack(a), *cases.values())
            keys = jax.random.split(jax.random.PRNGKey(7), len(cases))
            t0 = time.perf_counter()
            result = run(batch, keys)
            for b, case in enumerate(cases):
                out[f"diffusion/{name}/{set_name}/{case}"] = motion_hashes(result.root[b], result.rotations[b])
            say(f"diffusion {name} {set_name}: {time.perf_counter() - t0:.1f} s")
    # a clip shorter than a window, no padding, one problem (not vmapped)
    import meojax as mj

    kick = mj.load("deepmimic:kick")  # 47 frames at 30 fps
    problem = _edit_problem(kick, kick.num_frames, (20,), 10, padded=False)
    t0 = time.perf_counter()
    result = jax.jit(from_name("diffusion"))(problem, jax.random.PRNGKey(11))
    out["diffusion/diffusion/unpadded/kick"] = motion_hashes(result.root, result.rotations)
    say(f"diffusion unpadded: {time.perf_counter() - t0:.1f} s")


# ------------------------------------------------------------------------------------------ in-betweening


def _figure_hashes(f: dict) -> dict:
    return {k: repr(v) for k, v in sorted(f.items())}


def inbetweening(out: dict, say) -> None:
    import meojax as mj
    from meojax import inbetween as ib
    from meojax.infill import SplineInfill
    from meojax.infill.baselines import InterpolationInfill
    from meojax.infill.diffusion import from_name
    from meojax.motion import resample

    engines = {"slerp": InterpolationInfill(), "spline": SplineInfill(), "diffusion": from_name("diffusion")}
    clips = [(n, mj.load(f"deepmimic:{n}")) for n in ("walk", "run", "jump")]
    clips = [(n, m if m.fps == ib.FPS else resample(m, ib.FPS)) for n, m in clips]
    long_clips = [(n, resample(mj.load(f"deepmimic:{n}"), ib.FPS)) for n in ("cartwheel", "dance_b", "getup_faceup")]
    stats = ib.statistics(long_clips, source="deepmimic")
    out["inbetween/statistics"] = {"mean": digest(np.asarray(stats.mean)), "std": digest(np.asarray(stats.std)),
                                   "windows": stats.windows}
    gap = 15
    for past, future in ib.SETTINGS:
        w = ib.windows(clips, past, future, stride=10, gap=gap)
        L = past + gap + future
        truth_root, truth_q = w.root[:, :L], w.rotations[:, :L]
        for engine, infiller in engines.items():
            t0 = time.perf_counter()
            root, q = ib.run_engine(infiller, truth_root, truth_q, past, gap)
            out[f"inbetween/P{past}F{future}/{engine}"] = {"windows": len(w.root), **motion_hashes(root, q)}
            out[f"inbetween/P{past}F{future}/{engine}/figures"] = _figure_hashes(ib.figures(truth_root, truth_q, root, q, past, gap, stats))
            say(f"inbetween P{past}F{future} {engine} ({len(w.root)} windows): {time.perf_counter() - t0:.1f} s")
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(3, 20, 8)), rng.normal(size=(3, 20, 8))
    out["inbetween/npss"] = {"same": repr(ib.npss(a, a)), "other": repr(ib.npss(a, b))}


# ------------------------------------------------------------------------------------------ evaluation


def _without_times(value):
    if isinstance(value, dict):
        return {k: _without_times(v) for k, v in value.items() if k != "seconds"}
    if isinstance(value, list):
        return [_without_times(v) for v in value]
    return value


def _positions(motion):
    from meojax.kinematics import joint_positions

    return np.asarray(joint_positions(motion), np.float64)


def evaluation(out: dict, say) -> None:
    import meojax as mj
    from meojax import evaluation as ev
    from meojax import metrics
    from meojax.io.dataset import MotionDataset
    from meojax.motion import resample

    t0 = time.perf_counter()
    names = ("walk", "run", "jump", "kick", "punch", "spin", "dance_a", "dance_b", "cartwheel", "roll")
    motions = {n: mj.load(f"deepmimic:{n}") for n in names}
    P = {n: _positions(m) for n, m in motions.items()}
    geo = np.stack([metrics.geometric_features(P[n], motions[n].fps) for n in names])
    kin = np.stack([metrics.kinetic_features(P[n], motions[n].fps) for n in names])
    out["metrics/geometric_features"] = digest(geo)
    out["metrics/kinetic_features"] = digest(kin)
    out["metrics/fid"] = {"fid_g": repr(metrics.fid_g(geo[:5], geo[5:])), "fid_k": repr(metrics.fid_k(kin[:5], kin[5:]))}
    out["metrics/per_clip"] = {n: {"foot_skate": repr(metrics.foot_skate(P[n], motions[n].fps)), "jerk": repr(metrics.jerk(P[n], motions[n].fps)),
                                   "g_mpjpe_half": repr(metrics.g_mpjpe(P[n][: len(P[n]) // 2], P[n][len(P[n]) - len(P[n]) // 2:]))}
                               for n in names}
    say(f"metrics: {time.perf_counter() - t0:.1f} s")

    # evaluate, as tests/test_evaluation.py runs it: three pairs, the spline, stand-in references
    t0 = time.perf_counter()
    benchmark = Path("experiments/benchmark")
    items = []
    for name in ("dm_kick_arms_out", "dm_kick_faster", "dm_walk_pause"):
        text = (benchmark / f"{name}.meo").read_text()
        source = ev.read_header(text)["source"]
        items.append(ev.BenchmarkItem(name, source, mj.load(source), text))
    reference = geo

    def windows(lengths):
        return ev.Segments.of([P[n][:k] for k in lengths for n in names if len(P[n]) >= k], motions["walk"].fps)

    result = ev.evaluate(items, ["spline"], reference_features=reference, window_reference=windows)
    with tempfile.TemporaryDirectory() as tmp:
        result.write_json(Path(tmp) / "eval.json")
        out["evaluation/evaluate/json"] = text_digest(_without_times(json.loads((Path(tmp) / "eval.json").read_text())))
    table = "\n".join(line for line in result.table().splitlines() if not line.startswith("Time in apply"))
    out["evaluation/evaluate/table"] = hashlib.sha256(table.encode()).hexdigest()
    say(f"evaluate: {time.perf_counter() - t0:.1f} s")

    # the dataset-backed parts on a small dataset of DeepMimic clips
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        at30 = [m if m.fps == 30.0 else resample(m, 30.0) for m in motions.values()]
        offsets = np.concatenate([[0], np.cumsum([m.num_frames for m in at30])])
        ds = MotionDataset(np.concatenate([np.asarray(m.root) for m in at30]), np.concatenate([np.asarray(m.rotations) for m in at30]),
                           offsets, tuple(f"{n}.bvh" for n in names), ("",) * len(names),
                           np.array([n in ("kick", "punch", "roll") for n in names]), 30.0)
        path = Path(tmp) / "ds.npz"
        ds.save(path)
        feats = ev.reference_features(path, clips=5, seed=1)
        again = ev.reference_features(path, clips=5, seed=1)  # from its cache
        out["evaluation/reference_features"] = {"features": digest(feats), "cached_same": bool(np.array_equal(feats, again))}
        segs = ev.reference_windows([12, 20, 20], path, per_length=3, seed=2)
        out["evaluation/reference_windows"] = {"lengths": list(segs.lengths), "geometric": digest(segs.geometric), "kinetic": digest(segs.kinetic)}
        folder = Path(tmp) / "bench"
        folder.mkdir()
        (folder / "k.meo").write_text("# source: bandai:kick\nload motion_0\nrotate left_elbow flex at frame 10\nsave motion_1\n")
        (folder / "p.meo").write_text((benchmark / "dm_kick_faster.meo").read_text())
        loaded = ev.load_benchmark(folder, dataset=path)
        out["evaluation/load_benchmark"] = {i.name: {"source": i.source_name, **motion_hashes(i.motion.root, i.motion.rotations)} for i in loaded}
    say(f"reference sets: {time.perf_counter() - t0:.1f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--compare", help="an earlier fingerprint: list the hashes that differ")
    ap.add_argument("--only", default=",".join(PARTS), help=f"comma-separated parts of {', '.join(PARTS)}")
    args = ap.parse_args(argv)
    parts = [p for p in args.only.split(",") if p]
    if set(parts) - set(PARTS):
        ap.error(f"--only takes {', '.join(PARTS)}")
    say = lambda text: print(text, file=sys.stderr, flush=True)  # noqa: E731
    t0 = time.perf_counter()
    out: dict = {}
    for part in parts:
        {"diffusion": diffusion, "inbetween": inbetweening, "evaluation": evaluation}[part](out, say)
    Path(args.output).write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    say(f"wrote {args.output}: {len(out)} cases in {time.perf_counter() - t0:.0f} s")
    if args.compare:
        old = json.loads(Path(args.compare).read_text())
        prefixes = tuple(f"{p}/" for p in parts) + (("metrics/",) if "evaluation" in parts else ())
        old = {k: v for k, v in old.items() if k.startswith(prefixes)}
        differ = [k for k in sorted(set(old) | set(out)) if old.get(k) != out.get(k)]
        for k in differ:
            say(f"DIFFERS {k}")
        say(f"{len(differ)} of {len(out)} cases differ from {args.compare}" if differ else f"all {len(out)} cases as in {args.compare}")
        return 1 if differ else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())

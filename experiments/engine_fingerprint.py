"""The engine's output, hashed: a guard for refactors that must not change a bit of it.

    XLA_FLAGS=--xla_backend_optimization_level=0 MEOJAX_COMPILE_CACHE=0 \\
        .venv/bin/python experiments/engine_fingerprint.py -o /tmp/fingerprint.json [--compare OLD.json]

Runs a fixed set of edits (the programs of experiments/programs as they were, and programs covering every
statement kind, alone and together, on DeepMimic's kick, punch, walk and jump, with the spline and
the diffusion infill), one `apply_batch` of four motions, `meojax edit` on several clips into a
folder (the batching policy), and the in-betweening engine (`inbetween.run_engine`) on a few
windows; writes, per case, SHA-256 hashes of the edited root and rotations (float32 bytes), the
keyframes, preserved frames, frame map, the trace's warps and goals, and the plan's window and
`explain()`. With --compare, says which hashes differ from an earlier run and exits 1 if any do.
Run with the same XLA_FLAGS each time (the tests' level: compiling at another level rounds
differently).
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

PROGRAM_FILES = {  # experiments/programs/*.meo as the guard was first run on them (frozen here: the files change)
    "kick_higher": ("# A person does a side kick with the right leg. \"Can you get that kick higher?\"\nload motion_0\n"
                    "let kick = when right_ankle highest\ntranslate right_ankle up a_lot at kick\nsave motion_1\n"),
    "raise_right_hand": ("# \"Raise your right hand higher at its highest.\" A program that fits any clip: the startup bench's 40-clip batch.\n"
                         "load motion_0\nlet top = when right_wrist highest\ntranslate right_wrist up by 10cm at top\nsave motion_1\n"),
}
PROGRAMS = {  # name -> body (between `load motion_0` and `save motion_1`)
    "rotate_at": "let top = when right_ankle highest\nrotate right_knee flex a_lot at top",
    "rotate_degrees_range": "rotate left_elbow flex by 30deg from frame 5 to frame 20",
    "translate_starting": "translate right_wrist forward by 20cm starting frame 8",
    "translate_range_pelvis_down": "translate pelvis down slightly from frame 10 to frame 25",
    "place_in_front": "place left_wrist in_front_of head from middle to end",
    "place_on_ground": "place right_ankle on ground at frame 20",
    "place_above": "place right_wrist above head at middle",
    "fix": "fix left_ankle from frame 5 to frame 30",
    "mirror": "mirror left_arm from frame 5 to frame 30",
    "speed_faster": "let top = when right_ankle highest\nspeed faster from start to top",
    "speed_slower": "speed slower by 1.5x from frame 10 to frame 30",
    "pause": "pause at middle for 10 frames",
    "several": ("let top = when right_wrist highest\ntranslate right_wrist up by 10cm at top\n"
                "rotate spine2 flex slightly at top\nspeed faster by 1.25x from frame 2 to frame 20\npause at frame 30 for 4 frames"),
    "guard_face": ("let top = when right_wrist highest\nplace left_wrist in_front_of head from frame 20 to end\n"
                   "place right_wrist in_front_of head from frame 20 to end"),
    "goal_sweeps": ("translate left_wrist up by 15cm at frame 15\nplace right_wrist beside left_wrist at frame 15\n"
                    "fix right_ankle from frame 10 to frame 20"),
    "mirror_leg_and_translate": "mirror right_leg from frame 3 to frame 25\ntranslate left_ankle up by 10cm at frame 15",
}
CLIPS = ("kick", "punch", "walk", "jump")
DIFFUSION = {  # clip -> programs run with the diffusion infill too (kernels compile per length bucket)
    "kick": "all",
    "walk": ("several", "fix", "mirror"),
}


def program_text(body: str) -> str:
    return f"load motion_0\n{body}\nsave motion_1\n"


def digest(a) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def result_hashes(result) -> dict:
    goals = [[g.joint, list(g.frames), g.kind, g.target] for g in result.trace.goals]
    return {
        "root": digest(np.asarray(result.motion.root, np.float32)),
        "rotations": digest(np.asarray(result.motion.rotations, np.float32)),
        "frames": int(result.motion.num_frames),
        "keyframes": digest(np.asarray(result.keyframes, np.int64)),
        "preserved": digest(np.asarray(result.preserved, np.int64)),
        "frame_map": digest(np.asarray(result.frame_map, np.int64)),
        "warps": [digest(np.asarray(w, np.float64)) for w in result.trace.warps],
        "goals": hashlib.sha256(json.dumps(goals).encode()).hexdigest(),
        "plan_window": [list(w) for w in result.plan.window()],
        "explain": hashlib.sha256(result.plan.explain().encode()).hexdigest(),
    }


def edits(out: dict, say) -> None:
    import meojax as mj
    from meojax.engine import apply, apply_batch

    clips = {name: mj.load(f"deepmimic:{name}") for name in CLIPS}
    for name, motion in clips.items():  # what the edits start from: a change here is not the engine's
        out[f"input/{name}"] = {"root": digest(np.asarray(motion.root, np.float32)), "rotations": digest(np.asarray(motion.rotations, np.float32))}
    programs = dict(PROGRAM_FILES) | {name: program_text(body) for name, body in PROGRAMS.items()}
    for clip, motion in clips.items():
        for name, text in programs.items():
            infills = ["spline"]
            wanted = DIFFUSION.get(clip, ())
            if wanted == "all" or name in wanted:
                infills.append("diffusion")
            for infill in infills:
                case = f"apply/{clip}/{name}/{infill}"
                t0 = time.perf_counter()
                try:
                    out[case] = result_hashes(apply(text, motion, infill=infill))
                except mj.MeojaxError as e:
                    out[case] = {"error": f"{type(e).__name__}: {e}"}
                say(f"{case}: {time.perf_counter() - t0:.1f} s")

    # the options of apply: a preserved frame, a narrower window, a key instead of a seed
    kick = clips["kick"]
    text = programs["kick_higher"]
    out["apply/kick/kick_higher/preserve"] = result_hashes(apply(text, kick, infill="diffusion", preserve=(20, 21, 30)))
    out["apply/kick/kick_higher/window_0.3"] = result_hashes(apply(text, kick, infill="spline", window_seconds=0.3))
    out["apply/kick/several/window_0.3/diffusion"] = result_hashes(apply(programs["several"], kick, window_seconds=0.3))
    import jax

    out["apply/kick/kick_higher/key"] = result_hashes(apply(text, kick, key=jax.random.PRNGKey(3)))
    out["apply/kick/kick_higher/seed"] = result_hashes(apply(text, kick, seed=5))
    say("apply options done")

    batch = [clips["kick"], clips["walk"], clips["punch"], kick[5:45]]
    for infill in ("spline", "diffusion"):
        t0 = time.perf_counter()
        results = apply_batch(programs["raise_right_hand"], batch, infill=infill, preserve=[(), (3,), (), (30,)])
        for k, r in enumerate(results):
            out[f"apply_batch/{infill}/{k}"] = result_hashes(r)
        say(f"apply_batch/{infill}: {time.perf_counter() - t0:.1f} s")


def command_line(out: dict, say) -> None:
    """`meojax edit` on several clips into a folder: grouping, chunking, padding and a clip the
    program does not fit."""
    from meojax.cli.main import main

    with tempfile.TemporaryDirectory() as tmp:
        program = Path(tmp) / "p.meo"
        program.write_text(program_text("translate right_wrist up by 10cm at frame 30\nrotate left_knee flex at frame 20"))
        # groups of one, two and three clips (three run as four); run and backflip are too short
        sources = ["deepmimic:kick", "deepmimic:walk", "deepmimic:punch", "deepmimic:jump", "deepmimic:run", "deepmimic:kick",
                   "deepmimic:spinkick", "deepmimic:backflip", "deepmimic:dance_a", "deepmimic:getup_faceup"]
        status = main(["edit", *sources, "-p", str(program), "-o", f"{tmp}/out/", "--format", "npz", "--infill", "spline", "--quiet"])
        out["cli/status"] = status
        for f in sorted((Path(tmp) / "out").iterdir()):
            with np.load(f) as data:
                out[f"cli/{f.name}"] = {k: digest(data[k]) for k in sorted(data.files)}
    say("command line done")


def inbetweening(out: dict, say) -> None:
    import meojax as mj
    from meojax import inbetween as ib
    from meojax.engine import make_infiller
    from meojax.motion import resample

    clips = [(n, mj.load(f"deepmimic:{n}")) for n in ("walk", "run", "jump")]
    clips = [(n, m if m.fps == ib.FPS else resample(m, ib.FPS)) for n, m in clips]
    for past, future in ib.SETTINGS:
        w = ib.windows(clips, past, future, stride=10, gap=15)
        L = past + 15 + future
        for engine in ("slerp", "spline", "diffusion"):
            t0 = time.perf_counter()
            root, q = ib.run_engine(make_infiller(engine), w.root[:, :L], w.rotations[:, :L], past, 15)
            out[f"inbetween/P{past}F{future}/{engine}"] = {"windows": len(w.root), "root": digest(np.asarray(root, np.float32)),
                                                          "rotations": digest(np.asarray(q, np.float32))}
            say(f"inbetween P{past}F{future} {engine} ({len(w.root)} windows): {time.perf_counter() - t0:.1f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--compare", help="an earlier fingerprint: list the hashes that differ")
    args = ap.parse_args(argv)
    say = lambda text: print(text, file=sys.stderr, flush=True)  # noqa: E731
    t0 = time.perf_counter()
    out: dict = {}
    edits(out, say)
    command_line(out, say)
    inbetweening(out, say)
    Path(args.output).write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    say(f"wrote {args.output}: {len(out)} cases in {time.perf_counter() - t0:.0f} s")
    if args.compare:
        old = json.loads(Path(args.compare).read_text())
        new = sorted(set(out) - set(old))
        if new:
            say(f"not in {args.compare} (not compared): {', '.join(new)}")
        differ = [k for k in sorted(old) if old.get(k) != out.get(k)]
        for k in differ:
            a, b = old.get(k), out.get(k)
            fields = sorted(f for f in set(a or {}) | set(b or {}) if (a or {}).get(f) != (b or {}).get(f)) if isinstance(a, dict) and isinstance(b, dict) else "all"
            say(f"DIFFERS {k}: {fields}")
        say(f"{len(differ)} of {len(old)} cases differ from {args.compare}" if differ else f"all {len(old)} cases as in {args.compare}")
        return 1 if differ else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())

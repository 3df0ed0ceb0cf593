"""The three-edit kick session of docs/language.md, run through the engine: "kick higher", then
"kick faster", then "after you kick, guard your face with your hands". Prints each program's
`explain` output and its fidelity checks, and renders the result beside the source.

    python experiments/kick_session.py [--source deepmimic:kick] [--out out/kick_session]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import meojax as mj
from meojax.engine import apply
from meojax.metrics import fidelity_checks

PROGRAMS = [
    """# A person does a side kick with the right leg. "Can you get that kick higher?"
load motion_0
let kick = when right_ankle highest
translate right_ankle up a_lot at kick
save motion_1
""",
    """# "Kick faster!"
load motion_1
let kick = when right_ankle highest
speed faster from start to kick
save motion_2
""",
    """# "After you kick, guard your face with your hands."
load motion_2
let kick = when right_ankle highest
place left_wrist in_front_of head from kick + 5 to end
place right_wrist in_front_of head from kick + 5 to end
save motion_3
""",
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", default="deepmimic:kick")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "out" / "kick_session")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    stack = {"motion_0": mj.load(args.source)}
    edited: dict[str, np.ndarray] = {"motion_0": np.zeros(0, int)}  # frames edited so far, per motion
    for text in PROGRAMS:
        program = mj.parse(text, session_names=list(stack))
        source = stack[program.loaded]
        result = apply(program, source, preserve=tuple(int(f) for f in edited[program.loaded]))
        stack[program.saved] = result.motion
        earlier = result.frame_map[edited[program.loaded]] if len(edited[program.loaded]) else np.zeros(0, int)
        edited[program.saved] = np.union1d(earlier, result.keyframes).astype(int)
        print(f"=== {program.loaded} -> {program.saved}\n{text}")
        print(result.plan.explain())
        for c in fidelity_checks(result, source):
            print(f"  [{'pass' if c.passed else 'FAIL'}] {c.statement}: {c.measured:.3f} ({c.what}; bound {c.bound:g})")
        mj.save(result.motion, args.out / f"{program.saved}.bvh")
        print()
    mj.render(stack["motion_3"], args.out / "motion_3_vs_motion_0.gif", compare=stack["motion_0"], labels=("motion_3", "motion_0"))
    print(f"wrote {args.out}/motion_1..3.bvh and motion_3_vs_motion_0.gif")


if __name__ == "__main__":
    main()

"""Edits of the edit-transition benchmark as GIFs: the spline (the edits' default) and the shipped
diffusion engine on the same edit, each drawn over its source (grey), on Bandai validation clips.

    python experiments/edit_gifs.py [--events "right hand higher" "left foot higher" "crouch lower"] [--out docs/images]

For each event, the first validation clip (`meojax.evaluation.transitions.edits_of`, the clip cut
around the extreme) whose edit fits; writes `edit-<event>.gif` (left: spline, right: diffusion; the
edit is at the cut's middle frame) and prints one JSON row per GIF: the clip, the frame, and for each
engine the window's median jerk (m/s³) and the peak distance (mm) of the joints outside the edited
limb from the source (`transitions.kept_mm`).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from inbetween_gifs import side_by_side
from meojax.engine import apply_batch
from meojax.evaluation import transitions as T
from meojax.infill.base import window_margin
from meojax.kinematics.reference import motion_positions
from meojax.metrics import jerk
from meojax.render import render

ENGINES = ("spline", "diffusion")


def main(labels: list[str], out_dir: Path) -> None:
    clips = T.validation_clips()
    events = {e.label: e for e in T.EVENTS}
    for label in labels:
        event = events[label]
        edit = T.edits_of(clips, [event])[0]
        half = window_margin(edit.motion.fps)
        src = motion_positions(edit.motion)
        row = {"event": label, "clip": edit.clip, "frame": edit.frame, "program": event.program.strip().splitlines()[1:-1]}
        with tempfile.TemporaryDirectory() as tmp:
            parts = []
            for name in ENGINES:
                (result,) = apply_batch(event.program, [edit.motion], infill=name)
                P = motion_positions(result.motion)
                window = slice(edit.frame - half, edit.frame + half + 1)
                row[name] = {"window_jerk": round(float(jerk(P[window], edit.motion.fps)), 1),
                             "kept_mm": round(T.kept_mm(P, src, event), 1)}
                part = Path(tmp) / f"{name}.gif"
                render(result.motion, part, compare=edit.motion, labels=(name, "source"), layout="overlay", size=(320, 320))
                parts.append(part)
            out = out_dir / f"edit-{label.replace(' ', '-')}.gif"
            side_by_side(parts[0], parts[1], out)
        row["source_window_jerk"] = round(float(jerk(src[edit.frame - half: edit.frame + half + 1], edit.motion.fps)), 1)
        print(json.dumps(row))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--events", nargs="+", default=["right hand higher", "left foot higher", "crouch lower"])
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "images")
    args = ap.parse_args()
    main(args.events, args.out)

"""How closely an edit written back onto a user's rig (`meojax.io.rig`) keeps its goals, per rig.

For each real rig (the CMU and ReActIdle fixtures, Bandai clips): a no-op round trip, then one
program with a world goal of each kind, edited on SMPL-22 and written onto the rig:

    translate right_wrist up by 20cm at frame T/2
    place left_wrist on head at frame T/2
    fix left_ankle from frame T/4 to frame 3T/8

and measured on the rig that was written (its own bones, in metres after the loader's scale):
the wrist's displacement against 20 cm up, the left wrist's distance from the rig's head (and the
same on SMPL-22), how far the fixed ankle moves over its range (and on SMPL-22), how far feet the
edit kept planted move, and whether joints the map does not know kept their channels.

    .venv/bin/python experiments/rig_writeback.py [--infill diffusion] [--out docs/rig_writeback.json]
"""

from __future__ import annotations

import argparse
import json
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

import meojax as mj
from meojax.kinematics import motion_positions
from meojax.io import load_with_report
from meojax.io.bvh import bvh_world_transforms, read_bvh
from meojax.io.names import detect_map
from meojax.io.rig import save_onto
from meojax.skeleton import JOINTS

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
BANDAI = ("punch_normal_001", "walk_normal_001", "kick_normal_001")


def rigs(folder: Path) -> dict[str, Path]:
    out = {"CMU 01_01 (31 joints, 120 fps, ~5.6 cm units)": DATA / "fixtures" / "cmu_01_01.bvh",
           "ReActIdle 003 (Rigify names, 24 fps, metres)": DATA / "fixtures" / "reactidle_003.bvh"}
    with tarfile.open(DATA / "bandai" / "dataset-1.tar.gz") as tf:
        for member in tf:
            for name in BANDAI:
                if member.name.endswith(f"dataset-1_{name}.bvh"):
                    path = folder / f"{name}.bvh"
                    path.write_bytes(tf.extractfile(member).read())
                    out[f"Bandai {name} (30 fps, cm)"] = path
    return out


def measure(path: Path, infill: str, out: Path) -> dict:
    motion, report = load_with_report(path)
    scale = report.scale
    T = motion.num_frames
    f, a, b = T // 2, T // 4, T // 4 + T // 8
    noop = out / "noop.bvh"
    save_onto(path, motion, noop)
    same = open(noop).read().split()[1:] == open(path).read().split()[1:]
    program = (f"load motion_0\ntranslate right_wrist up by 20cm at frame {f}\nplace left_wrist on head at frame {f}\n"
               f"fix left_ankle from frame {a} to frame {b}\nsave motion_1")
    res = mj.apply(program, motion, infill=infill)
    edited = out / "edited.bvh"
    started = time.perf_counter()
    written = save_onto(path, res, edited)
    seconds = time.perf_counter() - started
    src, dst = read_bvh(path), read_bvh(edited)
    _, P0 = bvh_world_transforms(src)
    _, P1 = bvh_world_transforms(dst)
    _, joint_map = detect_map(path, src.names)
    i = lambda j: src.names.index(joint_map[j])  # noqa: E731
    up = (P1[f, i("right_wrist")] - P0[f, i("right_wrist")]) * scale
    touch = np.linalg.norm(P1[f, i("left_wrist")] - P1[f, i("head")]) * scale
    Pc = motion_positions(res.motion)
    touch_can = np.linalg.norm(Pc[f, JOINTS.index("left_wrist")] - Pc[f, JOINTS.index("head")])
    ankle = P1[a:b + 1, i("left_ankle")] * scale
    ankle_can = Pc[a:b + 1, JOINTS.index("left_ankle")]
    mapped = {src.names.index(v) for v in joint_map.values() if v is not None}
    col, cols = 0, []
    for j, chans in enumerate(src.channels):
        if j not in mapped:
            cols += range(col, col + len(chans))
        col += len(chans)
    return {
        "frames": T, "fps": motion.fps, "joints": written.joints, "mapped": written.mapped,
        "no_op_identical": bool(same),
        "changed_frames": written.changed_frames,
        "translate_error_mm": float(np.linalg.norm(up - [0, 0.2, 0]) * 1000),
        "place_distance_mm": float(touch * 1000), "place_distance_smpl_mm": float(touch_can * 1000),
        "fix_drift_mm": float(np.linalg.norm(ankle - ankle[0], axis=-1).max() * 1000),
        "fix_drift_smpl_mm": float(np.linalg.norm(ankle_can - ankle_can[0], axis=-1).max() * 1000),
        "held_feet_drift_mm": written.held_drift_m * 1000,
        "unmapped_channels_unchanged": bool(np.array_equal(src.frames[:, cols], dst.frames[:, cols])),
        "write_seconds": seconds,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--infill", default="diffusion")
    ap.add_argument("--out", default="docs/rig_writeback.json")
    args = ap.parse_args()
    rows = {}
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        for name, path in rigs(d).items():
            rows[name] = measure(path, args.infill, d)
            print(name, json.dumps(rows[name]), flush=True)
    Path(args.out).write_text(json.dumps({"infill": args.infill, "rigs": rows}, indent=1) + "\n")
    print("\n| rig | joints (mapped) | no-op | translate 20 cm: error | place on head: rig (SMPL-22) | fix ankle: drift on rig (SMPL-22) | planted feet drift | unmapped channels |")
    print("|---|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        print(f"| {name} | {r['joints']} ({r['mapped']}) | {'identical' if r['no_op_identical'] else 'DIFFERS'} | "
              f"{r['translate_error_mm']:.2f} mm | {r['place_distance_mm']:.1f} mm ({r['place_distance_smpl_mm']:.1f} mm) | "
              f"{r['fix_drift_mm']:.1f} mm ({r['fix_drift_smpl_mm']:.1f} mm) | {r['held_feet_drift_mm']:.2f} mm | "
              f"{'unchanged' if r['unmapped_channels_unchanged'] else 'CHANGED'} |")


if __name__ == "__main__":
    main()

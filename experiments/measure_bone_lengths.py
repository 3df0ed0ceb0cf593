"""Measure the canonical skeleton's proportions on the Bandai-Namco clips.

Prints, as Python literals for `meojax/skeleton.py`: the median length of every SMPL-22 bone, and the
median rest geometry at the two branching joints (hips around the pelvis, neck and collars around
the chest) in a frame whose y axis runs up the spine and whose x axis runs from the right side to
the left. Usage: python experiments/measure_bone_lengths.py [--data ../shared/data]
"""

from __future__ import annotations

import argparse
import tarfile
from pathlib import Path

import numpy as np
from tqdm import tqdm

from meojax.io.bvh import read_bvh
from meojax.io.names import RIG_MAPS, resolve_map
from meojax.skeleton import JOINTS, PARENTS

# spine2 has no Bandai counterpart: it splits Spine->Chest in SMPL's proportion
_SPINE2_FRACTION = 0.1360 / (0.1360 + 0.0540)


def rest_positions(bvh) -> np.ndarray:
    p = np.zeros((len(bvh.names), 3))
    for j, parent in enumerate(bvh.parents):
        if parent >= 0:
            p[j] = p[parent] + bvh.offsets[j]
    return p


def frame(up: np.ndarray, across: np.ndarray) -> np.ndarray:
    """Rows: x (across, right to left), y (up, orthogonalised), z = x cross y (forward)."""
    x = across / np.linalg.norm(across)
    y = up - x * (up @ x)
    y /= np.linalg.norm(y)
    return np.stack([x, y, np.cross(x, y)])


def measure(bvh) -> dict[str, np.ndarray]:
    m = resolve_map(RIG_MAPS["bandai"], bvh.names)
    idx = {n: i for i, n in enumerate(bvh.names)}
    P = rest_positions(bvh) * 0.01  # centimetres
    at = {j: P[idx[m[j]]] for j in JOINTS if m[j] is not None}
    at["spine2"] = at["spine1"] + _SPINE2_FRACTION * (at["spine3"] - at["spine1"])
    out = {}
    for j, parent in zip(JOINTS[1:], PARENTS[1:]):
        out["len:" + j] = np.array([np.linalg.norm(at[j] - at[JOINTS[parent]])])
    F_pelvis = frame(at["spine1"] - at["pelvis"], at["left_hip"] - at["right_hip"])
    F_chest = frame(at["neck"] - at["spine3"], at["left_collar"] - at["right_collar"])
    out["dir:left_hip"] = F_pelvis @ (at["left_hip"] - at["pelvis"])
    out["dir:right_hip"] = F_pelvis @ (at["right_hip"] - at["pelvis"])
    out["dir:left_collar"] = F_chest @ (at["left_collar"] - at["spine3"])
    out["dir:right_collar"] = F_chest @ (at["right_collar"] - at["spine3"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[1] / ".." / "shared" / "data")
    args = ap.parse_args()
    rows: list[dict[str, np.ndarray]] = []
    for tar_path in sorted((args.data / "bandai").glob("*.tar.gz")):
        with tarfile.open(tar_path) as tf:
            members = [mem for mem in tf.getmembers() if mem.name.endswith(".bvh")]
            for mem in tqdm(members, desc=tar_path.name):
                text = tf.extractfile(mem).read().decode()
                header = text[: text.index("MOTION")] + "MOTION\nFrames: 1\nFrame Time: 0.0333\n" + " ".join(["0"] * (6 * 22)) + "\n"
                rows.append(measure(read_bvh(mem.name, header)))
    keys = rows[0].keys()
    med = {k: np.median(np.stack([r[k] for r in rows]), axis=0) for k in keys}
    print(f"# {len(rows)} clips")
    print("BONE_LENGTHS = {")
    for j in JOINTS[1:]:
        if not j.startswith("right_"):
            left = med["len:" + j][0]
            right = med.get("len:" + j.replace("left_", "right_"), med["len:" + j])[0]
            print(f'    "{j}": {0.5 * (left + right):.4f},')
    print("}")
    for side in ("hip", "collar"):
        left, right = med[f"dir:left_{side}"], med[f"dir:right_{side}"]
        sym = 0.5 * (left + right * np.array([-1, 1, 1]))
        print(f"left_{side} direction (symmetrised): ({sym[0]:.4f}, {sym[1]:.4f}, {sym[2]:.4f})")


if __name__ == "__main__":
    main()

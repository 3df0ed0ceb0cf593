"""meojax's BVH output opens in Blender's own BVH importer with the joints where
`mj.joint_positions` says (Debian's `blender` package; skipped where it is not installed)."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import meojax as mj

from _shared import need_data

SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "blender_positions.py"


def test_blender_imports_our_bvh_with_the_joints_in_place(tmp_path):
    blender = shutil.which("blender")
    if blender is None:
        pytest.skip("needs Blender (`apt-get install blender`) to check the BVH in its importer")
    need_data("deepmimic")
    motion = mj.load("deepmimic:punch")
    bvh = tmp_path / "punch.bvh"
    mj.save(motion, bvh)
    out = tmp_path / "positions.json"
    done = subprocess.run([blender, "-b", "--python-exit-code", "1", "-P", str(SCRIPT), "--", str(bvh), str(out)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    frames = json.loads(out.read_text())
    in_blender = np.array([[f[name] for name in mj.JOINTS] for f in frames])
    assert in_blender.shape == (motion.num_frames, 22, 3)
    assert np.abs(in_blender - mj.joint_positions(motion)).max() < 1e-4  # 0.1 mm

"""apply_batch: one program over many motions equals applying it to each; sharded across devices."""

import os
import subprocess
import sys
import textwrap

import numpy as np

import meojax as mj
from meojax.engine import apply_batch
from meojax.motion import resample

from _shared import need_data, xla_flags

PROGRAM = """load motion_0
let top = when right_wrist highest
translate right_wrist up slightly at top
rotate left_knee flex at middle
save motion_1
"""


def test_batch_equals_one_by_one():
    need_data("deepmimic")
    motions = [resample(mj.load(f"deepmimic:{n}"), 30.0) for n in ("punch", "kick", "walk")]
    batched = apply_batch(PROGRAM, motions)
    for m, r in zip(motions, batched):
        single = mj.apply(PROGRAM, m)
        assert r.keyframes == single.keyframes and r.motion.num_frames == m.num_frames
        np.testing.assert_allclose(mj.joint_positions(r.motion), mj.joint_positions(single.motion), atol=1e-3)  # 1 mm: batched damped least squares rounds differently


def test_sharded_batch_on_four_cpu_devices(tmp_path):
    """Four copies of a clip, split over four CPU devices (a process of its own, where XLA makes
    the four), each equal to the clip edited alone here."""
    need_data("deepmimic")
    reference = tmp_path / "reference.npy"
    np.save(reference, np.asarray(mj.joint_positions(mj.apply(PROGRAM, mj.load("deepmimic:punch")).motion)))
    script = textwrap.dedent(f"""
        import jax, numpy as np, meojax as mj
        from jax.sharding import Mesh, NamedSharding, PartitionSpec
        from meojax.engine import apply_batch
        assert jax.device_count() == 4, jax.devices()
        motions = [mj.load("deepmimic:punch")] * 4
        sharding = NamedSharding(Mesh(np.array(jax.devices()), ("batch",)), PartitionSpec("batch"))
        out = apply_batch({PROGRAM!r}, motions, sharding=sharding)
        ref = np.load({str(reference)!r})
        for r in out:
            np.testing.assert_allclose(mj.joint_positions(r.motion), ref, atol=1e-3)  # 1 mm: batched damped least squares rounds differently
        print("ok")""")
    env = dict(os.environ, XLA_FLAGS=xla_flags("--xla_force_host_platform_device_count=4"))
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and "ok" in done.stdout, done.stderr[-2000:]

"""apply_batch: one program over many motions equals applying it to each; sharded across devices."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import meojax as mj
from meojax.engine import ApplyResult, apply_batch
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
    motions = [resample(mj.load(f"deepmimic:{n}"), 30.0) for n in ("kick", "walk")]  # one length bucket: one compile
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
    # the spline: what is tested is the engine splitting its batch (the diffusion infiller's batching:
    # test_batch_equals_one_by_one and tests/test_diffusion.py)
    np.save(reference, np.asarray(mj.joint_positions(mj.apply(PROGRAM, mj.load("deepmimic:walk"), infill="spline").motion)))
    script = textwrap.dedent(f"""
        import jax, numpy as np, meojax as mj
        from jax.sharding import Mesh, NamedSharding, PartitionSpec
        from meojax.engine import apply_batch
        assert jax.device_count() == 4, jax.devices()
        motions = [mj.load("deepmimic:walk")] * 4
        sharding = NamedSharding(Mesh(np.array(jax.devices()), ("batch",)), PartitionSpec("batch"))
        out = apply_batch({PROGRAM!r}, motions, sharding=sharding, infill="spline")
        ref = np.load({str(reference)!r})
        for r in out:
            np.testing.assert_allclose(mj.joint_positions(r.motion), ref, atol=1e-3)  # 1 mm: batched damped least squares rounds differently
        print("ok")""")
    env = dict(os.environ, XLA_FLAGS=xla_flags("--xla_force_host_platform_device_count=4"))
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and "ok" in done.stdout, done.stderr[-2000:]


# --------------------------------------------------------------------------- the batched infill run and the batching policy


def test_length_buckets_are_powers_of_two_that_hold_the_clip():
    from meojax.engine.batch import length_bucket

    for T in (1, 2, 63, 64, 65, 100, 128, 129, 4000):
        n = length_bucket(T)
        assert n >= max(T, 64) and n & (n - 1) == 0 and (n == 64 or n // 2 < T)


def test_padding_repeats_the_last_frame_and_the_mask_says_where():
    from meojax.engine.batch import pad_batch, pad_frames, padding_mask

    a = np.arange(12, dtype=np.float32).reshape(4, 3)
    padded = pad_frames(a, 7)
    np.testing.assert_array_equal(padded[:4], a)
    np.testing.assert_array_equal(padded[4:], np.repeat(a[-1:], 3, axis=0))
    assert pad_frames(a, 4) is a
    assert pad_batch([a, a[:2]], 5).shape == (2, 5, 3)
    np.testing.assert_array_equal(padding_mask([4, 2], 5), [[0, 0, 0, 0, 1], [0, 0, 1, 1, 1]])


def test_the_batched_run_is_each_problem_on_its_own():
    """`run_infill` on a batch of problems gives each problem's answer from the infiller called on
    it alone (the spline: deterministic), padding frames as the source's."""
    import jax

    from meojax.engine.batch import batch_keys, pad_batch, padding_mask, prng_key, run_infill
    from meojax.infill import InfillProblem, SplineInfill

    motions = [mj.load("deepmimic:kick"), mj.load("deepmimic:walk")]
    n = 64
    root, q = pad_batch([m.root for m in motions], n), pad_batch([m.rotations for m in motions], n)
    target_q = q.copy()
    target_q[:, 20, 5] = [0.9, 0.3, 0.3, 0.1]
    known, free = np.zeros((2, n), bool), np.zeros((2, n), bool)
    known[:, 20] = True
    free[:, 10:30] = True
    free[:, 20] = False
    source, target = mj.Motion(root, q, 30.0), mj.Motion(root, target_q, 30.0)
    problems = InfillProblem(source, target, known, free, padding_mask([47, 39], n))
    out_root, out_q = run_infill(SplineInfill(), problems, batch_keys(prng_key(0), 2))
    for b in range(2):
        one = jax.tree.map(lambda x: x[b], problems)
        alone = jax.jit(SplineInfill())(one, prng_key(0))
        np.testing.assert_allclose(np.asarray(out_q)[b], np.asarray(alone.rotations), atol=1e-6)
        np.testing.assert_array_equal(np.asarray(out_q)[b, 40:], q[b, 40:])


@pytest.mark.parametrize("n", [1, 2, 3, 5, 7, 17, 24, 31, 32, 33, 40, 47, 64, 100, 129])
def test_a_group_is_cut_into_chunks_that_pad_little(n):
    from meojax.engine.batch import CHUNK, batch_size, chunk_sizes

    sizes = chunk_sizes(n)
    assert sum(sizes) == n and all(1 <= s <= CHUNK for s in sizes)
    assert all(batch_size(s) - s <= batch_size(s) // 4 for s in sizes)


def test_apply_many_takes_any_frame_rates_and_lengths_and_says_what_failed():
    """Motions of two frame rates and three length buckets, one the program does not fit: every
    other motion's result is `apply` of it alone (to 1 mm: batched solves round differently), the
    batches are the groups' (three clips run as four), and the misfit comes back as its error."""
    from meojax.engine import apply_many

    program = "load motion_0\ntranslate right_wrist up by 10cm at frame 30\nsave motion_1\n"
    names = ["kick", "jump", "run", "walk", "punch", "kick", "spinkick"]
    motions = [mj.load(f"deepmimic:{n}") for n in names]
    motions[5] = motions[5][:40]
    batches = []
    outcomes = dict(apply_many(program, motions, infill="spline", on_batch=lambda *b: batches.append(b)))
    assert sorted(outcomes) == list(range(len(motions)))
    assert isinstance(outcomes[2], mj.EditError) and "frame 30" in str(outcomes[2])
    assert sorted(batches) == [(1, 128, 30.0), (2, 128, 60.0), (3, 64, 30.0)]
    for i, outcome in outcomes.items():
        if i != 2:
            alone = mj.apply(program, motions[i], infill="spline")
            np.testing.assert_allclose(mj.joint_positions(outcome.motion), mj.joint_positions(alone.motion), atol=1e-3)
            assert outcome.keyframes == alone.keyframes


def test_apply_many_runs_a_failing_batch_again_clip_by_clip():
    """A chunk that fails as a whole (here an infiller that breaks on one clip's problem) is run
    again motion by motion: only the motion at fault fails."""
    import jax

    from meojax.engine import apply_many

    @jax.tree_util.register_static
    class Breaks:
        def __call__(self, problem, key):
            bad = problem.padding.sum() == 64 - 39  # the walk's problem
            q = jax.numpy.where(bad, jax.numpy.nan, problem.source.rotations)
            return mj.Motion(problem.source.root, q, problem.source.fps)

    program = "load motion_0\ntranslate right_wrist up by 10cm at frame 20\nsave motion_1\n"
    motions = [mj.load("deepmimic:kick"), mj.load("deepmimic:walk")]
    outcomes = dict(apply_many(program, motions, infill=Breaks()))
    assert isinstance(outcomes[1], mj.EditError) and "NaN" in str(outcomes[1])
    assert isinstance(outcomes[0], ApplyResult)

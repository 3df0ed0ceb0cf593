"""The in-betweening benchmark (`meojax.inbetween`): its baselines, its figures and its protocol."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import meojax as mj
from meojax import inbetween as ib
from meojax import rotations as rot
from meojax.cli.main import main
from meojax.infill import InfillProblem
from meojax.infill.baselines import InterpolationInfill, ZeroVelocityInfill
from meojax.motion import Motion


def _moving_clip(frames: int, seed: int = 0) -> Motion:
    """Standing, walking forward and swinging every joint at its own rate: real-looking enough
    for the figures, and a known answer for the baselines."""
    from meojax.warmup import standing_clip

    rng = np.random.default_rng(seed)
    base = standing_clip(frames, 30.0)
    t = np.arange(frames)[:, None, None] / 30.0
    axis = rng.normal(size=(1, 22, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = 0.4 * np.sin(2 * np.pi * rng.uniform(0.3, 1.5, (1, 22, 1)) * t + rng.uniform(0, 6, (1, 22, 1)))
    q = np.asarray(rot.axis_angle_to_quat(jnp.asarray(axis * angle, jnp.float32)))
    root = np.asarray(base.root).copy()
    root[:, 2] += 1.2 * t[:, 0, 0]
    return Motion(jnp.asarray(root), jnp.asarray(q), 30.0)


def _linear_clip(frames: int) -> Motion:
    """Root moving at constant velocity, every joint turning at a constant rate about a fixed
    axis: interpolation is exact on it."""
    t = np.arange(frames)[:, None, None]
    axis = np.tile(np.array([0.3, 0.8, -0.5]) / np.linalg.norm([0.3, 0.8, -0.5]), (1, 22, 1))
    q = np.asarray(rot.axis_angle_to_quat(jnp.asarray(axis * 0.02 * t, jnp.float32)))
    root = np.stack([0.01 * t[:, 0, 0], np.full(frames, 0.9), 0.03 * t[:, 0, 0]], -1).astype(np.float32)
    return Motion(jnp.asarray(root), jnp.asarray(q), 30.0)


def _stats(clips):
    return ib.statistics(clips, source="test clips")


def test_interpolation_is_exact_where_the_motion_is_linear_and_the_engine_never_sees_the_truth():
    clips = [("lin", _linear_clip(120))]
    w = ib.windows(clips, 10, 1)
    L = 10 + 15 + 1
    root, q = ib.run_engine(InterpolationInfill(), w.root[:, :L], w.rotations[:, :L], 10, 15)
    f = ib.figures(w.root[:, :L], w.rotations[:, :L], root, q, 10, 15, _stats(clips))
    assert f["l2p_m"] < 1e-4 and f["l2q"] < 1e-4

    @jax.tree_util.register_static
    class Peek:  # returns what it is given on the free frames: the truth, if it leaked
        def __call__(self, problem, key):
            return Motion(problem.target.root, problem.target.rotations, problem.source.fps)

    clips = [("moving", _moving_clip(150))]
    w = ib.windows(clips, 16, 16)
    L = 16 + 30 + 16
    args = (w.root[:, :L], w.rotations[:, :L], 16, 30)
    peek = ib.figures(*args[:2], *ib.run_engine(Peek(), *args), 16, 30, _stats(clips))
    slerp = ib.figures(*args[:2], *ib.run_engine(InterpolationInfill(), *args), 16, 30, _stats(clips))
    assert peek["l2p"] > 0 and peek["l2p"] == pytest.approx(slerp["l2p"], rel=1e-4)  # float64 seed, float32 slerp


def test_the_interpolation_infiller_agrees_with_the_protocols_interpolation():
    m = _moving_clip(80, seed=3)
    root, q = np.asarray(m.root)[None], np.asarray(m.rotations)[None]
    ref_root, ref_q = ib.interpolate(root, q, 12, 20)
    known = np.zeros(80, bool)
    known[:12] = known[32:] = True
    problem = InfillProblem(m, m, jnp.asarray(known), jnp.asarray(~known))
    out = jax.jit(InterpolationInfill())(problem, None)
    np.testing.assert_allclose(np.asarray(out.root), ref_root[0], atol=1e-5)
    assert np.abs(np.abs((np.asarray(out.rotations) * ref_q[0]).sum(-1)) - 1).max() < 1e-5
    held = ZeroVelocityInfill()(problem, None)
    np.testing.assert_array_equal(np.asarray(held.rotations[12:32]), np.broadcast_to(np.asarray(m.rotations[11]), (20, 22, 4)))


def test_figures_of_the_truth_are_zero_and_do_not_depend_on_where_the_clip_stands():
    clips = [("moving", _moving_clip(140, seed=1))]
    stats = _stats(clips)
    w = ib.windows(clips, 10, 1)
    L = 10 + 30 + 1
    truth = (w.root[:, :L], w.rotations[:, :L])
    zero = ib.figures(*truth, *truth, 10, 30, stats)
    assert zero["l2p"] == zero["l2q"] == zero["npss"] == 0.0 and zero["jerk"] == zero["truth_jerk"]
    held = ib.run_engine(ZeroVelocityInfill(), *truth, 10, 30)
    a = ib.figures(*truth, *held, 10, 30, stats)
    # the same clip turned 70 degrees about +y and moved: the canonical frame removes it
    turn = np.asarray(rot.axis_angle_to_quat(jnp.array([0.0, 1.2217, 0.0])))
    R = np.asarray(rot.quat_to_matrix(jnp.asarray(turn)), np.float64)

    def moved(root, q):
        q = q.copy()
        q[..., 0, :] = np.asarray(rot.quat_multiply(jnp.asarray(turn), jnp.asarray(q[..., 0, :])))
        return (root @ R.T + np.array([3.0, 0.0, -5.0])).astype(np.float32), q

    b = ib.figures(*moved(*truth), *moved(*held), 10, 30, stats)
    for k in ("l2p", "l2p_m", "l2q", "foot_skate", "jerk"):
        assert abs(a[k] - b[k]) <= 1e-3 * max(1.0, abs(a[k])), k
    assert a["l2p"] > 0 and a["jerk"] > 0


def test_npss_is_zero_for_the_same_spectrum_and_grows_with_a_different_one():
    t = np.arange(32)[None, :, None]
    slow, fast = np.sin(2 * np.pi * t / 32), np.sin(2 * np.pi * 6 * t / 32)
    assert ib.npss(slow, slow) == 0.0 and ib.npss(slow, 2 * slow) < 1e-12
    assert ib.npss(slow, fast) > ib.npss(slow, slow + 0.1 * fast) > 0


def test_eval_inbetween_on_clips_writes_every_setting_gap_and_engine(tmp_path, capsys):
    for k in range(2):
        mj.save(_moving_clip(160, seed=k), tmp_path / f"c{k}.npz")
    out = tmp_path / "ib.json"
    assert main(["eval", "--task", "inbetween", "--clips", str(tmp_path / "*.npz"), "--infill", "zero-velocity", "spline",
                 "--limit", "3", "--json", str(out), "--dataset", str(tmp_path / "none.npz"), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "P10/F1" in text and "TST (Qin 2022)" in text
    data = json.loads(out.read_text())
    rows = data["rows"]
    assert {(r["past"], r["future"], r["gap"], r["engine"]) for r in rows} == {
        (p, f, g, e) for p, f in ib.SETTINGS for g in ib.GAPS for e in ("slerp", "zero-velocity", "spline")}
    assert all(r["windows"] == 3 for r in rows)
    same = {(r["past"], r["future"], r["gap"], r["engine"]): (r["l2p_vs_slerp"], r["l2p"]) for r in rows if r["engine"] in ("slerp", "spline")}
    assert all(ratio == pytest.approx(1.0, rel=1e-3) for ratio, _ in same.values()), same  # spline: SLERP, by construction
    assert all(r["l2p_vs_slerp"] > 1.0 for r in rows if r["engine"] == "zero-velocity")
    assert data["normalisation"]["source"].startswith("the given clips")

"""Infilling: the promises of the interface (untouched frames bit-exact, known frames exact), the
shape of the spline (ease in and out of a keyframe, continuity, holding at the clip's edges), the
singular cases (half turns, garbage in unknown target frames), gradients, vmap = loop, and a
float64 NumPy loop over frames as the oracle for the scan-based kernel.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from meojax import rotations as rot
from meojax.infill import (
    Infiller,
    InfillProblem,
    SplineInfill,
    enforce_constraints,
    spline_infill,
    transition_windows,
    window_margin,
)
from meojax.motion import Motion, motion_from_arrays
from meojax.skeleton import JOINT_INDEX

T = 48  # every test but the long one uses this length: one compile for the module
ELBOW = JOINT_INDEX["left_elbow"]
_infill = jax.jit(spline_infill)


# --------------------------------------------------------------------------- NumPy helpers (oracle)


def _aa_to_quat_np(aa):
    aa = np.asarray(aa, np.float64)
    angle = np.linalg.norm(aa, axis=-1, keepdims=True)
    axis = aa / np.where(angle > 0, angle, 1.0)
    return np.concatenate([np.cos(angle / 2), axis * np.sin(angle / 2)], -1)


def _quat_to_aa_np(q):
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2 * np.arctan2(s, q[..., :1])
    return q[..., 1:] * np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)


def _quat_mul_np(a, b):
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], -1)


def _conj_np(q):
    return q * np.array([1.0, -1, -1, -1])


def _angle_np(a, b):
    """Angle in degrees between rotations (sign-invariant), over the last axis."""
    rel = _quat_mul_np(np.asarray(a, np.float64), _conj_np(np.asarray(b, np.float64)))
    return np.rad2deg(2 * np.arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0])))


def smooth_motion(num_frames=T, seed=0, fps=30.0) -> Motion:
    """A random smooth clip: integrated (twice) noise for the joint angles and the root."""
    rng = np.random.default_rng(seed)
    aa = np.cumsum(np.cumsum(rng.normal(scale=0.004, size=(num_frames, 22, 3)), 0), 0)
    aa += rng.normal(scale=0.5, size=(1, 22, 3))
    vel = np.cumsum(rng.normal(scale=0.002, size=(num_frames, 3)), 0) + [0.02, 0, 0.01]
    root = np.cumsum(vel, 0) + [0, 0.9, 0]
    return motion_from_arrays(root, _aa_to_quat_np(aa), fps)


def edit(source: Motion, frames, seed=1, angle_deg=30.0, offset=0.2) -> Motion:
    """A target: random rotations of up to `angle_deg` on every joint and a random root offset on
    `frames`; every other frame is zeros (the infiller must ignore it)."""
    rng = np.random.default_rng(seed)
    root = np.zeros((source.num_frames, 3))
    quats = np.zeros((source.num_frames, 22, 4))
    src_root, src_q = np.asarray(source.root, np.float64), np.asarray(source.rotations, np.float64)
    for f in frames:
        axis = rng.normal(size=(22, 3))
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        d = axis * np.deg2rad(angle_deg) * rng.uniform(0.2, 1.0, size=(22, 1))
        quats[f] = _quat_mul_np(_aa_to_quat_np(d), src_q[f])
        root[f] = src_root[f] + rng.normal(scale=offset, size=3)
    return Motion(jnp.asarray(root, jnp.float32), jnp.asarray(quats, jnp.float32), source.fps)


def mask(num_frames, frames):
    m = np.zeros(num_frames, bool)
    m[list(frames)] = True
    return jnp.asarray(m)


def keyframe_problem(source, frames, margin, preserved=(), **edit_kw) -> InfillProblem:
    target = edit(source, frames, **edit_kw)
    if preserved:
        keep = mask(source.num_frames, preserved)[:, None]
        target = Motion(jnp.where(keep, source.root, target.root),
                        jnp.where(keep[..., None], source.rotations, target.rotations), source.fps)
    known = mask(source.num_frames, [*frames, *preserved])
    free = transition_windows(mask(source.num_frames, frames), margin)
    return InfillProblem(source, target, known, free)


def spline_infill_np(problem: InfillProblem):
    """The oracle: the module docstring's spline, frame by frame and part by part (the root's
    position, then each joint's rotation, each with its anchors) in float64."""
    known, free = np.asarray(problem.known), np.asarray(problem.free)
    src_r, src_q = np.asarray(problem.source.root, np.float64), np.asarray(problem.source.rotations, np.float64)
    tgt_r, tgt_q = np.asarray(problem.target.root, np.float64), np.asarray(problem.target.rotations, np.float64)
    n = len(known)
    held = np.zeros((n, 22), bool) if problem.held is None else np.asarray(problem.held) & free[:, None]
    d = np.zeros((n, 23, 3))
    for t in np.flatnonzero(known):
        d[t, 0] = tgt_r[t] - src_r[t]
        d[t, 1:] = _quat_to_aa_np(_quat_mul_np(tgt_q[t], _conj_np(src_q[t])))
    disp = np.zeros((n, 23, 3))
    for part in range(23):
        anchors = [t for t in range(n) if known[t] or not free[t] or held[t, max(part - 1, 0)]]
        m = np.zeros((n, 3))
        for i, k in enumerate(anchors):
            if known[k] and 0 < i < len(anchors) - 1 and known[anchors[i - 1]] and known[anchors[i + 1]]:
                p, q = anchors[i - 1], anchors[i + 1]
                m[k] = (d[q, part] - d[p, part]) / (q - p)
        for t in range(n):
            before = [a for a in anchors if a <= t]
            after = [a for a in anchors if a >= t]
            if not before and not after:
                continue
            if not before:
                disp[t, part] = d[after[0], part]
            elif not after:
                disp[t, part] = d[before[-1], part]
            elif before[-1] == t:
                disp[t, part] = d[t, part]
            else:
                a, b = before[-1], after[0]
                h = b - a
                s = (t - a) / h
                disp[t, part] = ((2 * s**3 - 3 * s**2 + 1) * d[a, part] + (s**3 - 2 * s**2 + s) * h * m[a]
                                 + (-2 * s**3 + 3 * s**2) * d[b, part] + (s**3 - s**2) * h * m[b])
    root = src_r + disp[:, 0]
    quats = _quat_mul_np(_aa_to_quat_np(disp[:, 1:]), src_q)
    pinned, moves = known[:, None], free[:, None] & ~held
    root = np.where(pinned, tgt_r, np.where(moves[:, :1], root, src_r))
    quats = np.where(pinned[..., None], tgt_q, np.where(moves[..., None], quats, src_q))
    return root, quats


# --------------------------------------------------------------------------- windows


def _windows_np(edited, margin):
    edited = np.asarray(edited)
    idx = np.nonzero(edited)[0]
    return np.array([any(abs(t - i) <= margin for i in idx) for t in range(len(edited))])


@pytest.mark.parametrize("margin", [0, 1, 4, 60])
def test_transition_windows_dilate_and_clamp(margin):
    edited = mask(T, [0, 10, 11, 30, T - 2])
    np.testing.assert_array_equal(np.asarray(transition_windows(edited, margin)), _windows_np(edited, margin))
    traced = jax.jit(transition_windows)(edited, jnp.int32(margin))
    np.testing.assert_array_equal(np.asarray(traced), _windows_np(edited, margin))
    assert not np.asarray(transition_windows(jnp.zeros(T, bool), margin)).any()


def test_window_margin():
    assert window_margin(30.0) == 15 and window_margin(20.0) == 10 and window_margin(60.0, seconds=0.25) == 15
    assert window_margin(30.0, seconds=0.0) == 0
    with pytest.raises(ValueError):
        window_margin(30.0, seconds=-1.0)


# --------------------------------------------------------------------------- the interface's promises


def _mixed_problem(seed=0):
    """Keyframes inside the clip, one whose window runs off the start, consecutive keyframes,
    and a preserved frame inside a window."""
    src = smooth_motion(seed=seed)
    return keyframe_problem(src, [2, 20, 22, 23, 36], margin=4, preserved=[26], seed=seed + 1)


def test_frames_outside_the_windows_are_bit_identical_and_known_frames_exact():
    problem = _mixed_problem()
    out = _infill(problem)
    known, free = np.asarray(problem.known), np.asarray(problem.free)
    rest = ~known & ~free
    assert rest.sum() > 10 and (free & ~known).sum() > 10
    for got, src, tgt in ((out.root, problem.source.root, problem.target.root),
                          (out.rotations, problem.source.rotations, problem.target.rotations)):
        np.testing.assert_array_equal(np.asarray(got)[rest], np.asarray(src)[rest])
        np.testing.assert_allclose(np.asarray(got)[known], np.asarray(tgt)[known], atol=1e-6)
    assert out.fps == problem.source.fps
    # the free frames did move, and stay unit quaternions
    assert np.abs(np.asarray(out.root - problem.source.root)[free & ~known]).max() > 1e-3
    np.testing.assert_allclose(np.linalg.norm(np.asarray(out.rotations), axis=-1), 1.0, atol=1e-5)


def _assert_matches_the_oracle(problem: InfillProblem) -> Motion:
    """The spline's answer to `problem`, checked against `spline_infill_np`."""
    out = _infill(problem)
    root, quats = spline_infill_np(problem)
    np.testing.assert_allclose(np.asarray(out.root), root, atol=2e-5)
    assert _angle_np(out.rotations, quats).max() < 1e-3  # degrees
    return out


def test_matches_the_numpy_oracle():
    for seed in (0, 1):
        _assert_matches_the_oracle(_mixed_problem(seed))


def _held_problem(seed=0):
    """`_mixed_problem` with joints held on free frames: the pelvis and a leg on one frame, an arm
    on two, a joint on a frame that is not free (nothing to hold there)."""
    problem = _mixed_problem(seed)
    held = np.zeros((T, 22), bool)
    held[16, [0, 1, 4, 7, 10]] = True
    held[[33, 34], 17] = held[[33, 34], 19] = True
    held[45, 3] = True
    return problem.replace(held=jnp.asarray(held))


def test_held_joints_match_the_numpy_oracle_and_keep_the_sources_pose():
    """A joint held on a free frame is an anchor of its own channels with zero displacement (the
    pelvis of its position too): its rotation is the source's there, bit for bit, while the
    joints not held move through the frame; holding nothing is bit-identical to no mask."""
    for seed in (0, 1):
        problem = _held_problem(seed)
        out = _assert_matches_the_oracle(problem)
        held = np.asarray(problem.held) & np.asarray(problem.free)[:, None]
        np.testing.assert_array_equal(np.asarray(out.rotations)[held], np.asarray(problem.source.rotations)[held])
        np.testing.assert_array_equal(np.asarray(out.root)[16], np.asarray(problem.source.root)[16])
        moved = np.asarray(out.rotations)[16, 2] != np.asarray(problem.source.rotations)[16, 2]
        assert moved.any()  # the other leg moves through the frame whose one leg is held
        none = problem.replace(held=jnp.zeros((T, 22), bool))
        for a, b in zip(jax.tree.leaves(_infill(none)), jax.tree.leaves(_infill(_mixed_problem(seed)))):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_target_equal_to_source_changes_nothing():
    src = smooth_motion(seed=3)
    known = mask(T, [5, 24, 25, 40])
    problem = InfillProblem(src, src, known, transition_windows(known, 6))
    out = _infill(problem)
    np.testing.assert_allclose(np.asarray(out.root), np.asarray(src.root), atol=1e-6)
    np.testing.assert_allclose(np.asarray(out.rotations), np.asarray(src.rotations), atol=1e-6)


def test_all_free_and_nothing_known_is_the_source():
    src = smooth_motion(seed=4)
    out = _infill(InfillProblem(src, src, jnp.zeros(T, bool), jnp.ones(T, bool)))
    np.testing.assert_array_equal(np.asarray(out.rotations), np.asarray(src.rotations))
    np.testing.assert_array_equal(np.asarray(out.root), np.asarray(src.root))


def test_enforce_constraints_selects_exactly():
    problem = _mixed_problem()
    junk = Motion(jnp.full((T, 3), 7.0), jnp.full((T, 22, 4), 0.5), problem.source.fps)
    out = enforce_constraints(problem, junk)
    known, free = np.asarray(problem.known), np.asarray(problem.free)
    np.testing.assert_array_equal(np.asarray(out.root)[free & ~known], 7.0)
    np.testing.assert_array_equal(np.asarray(out.rotations)[known], np.asarray(problem.target.rotations)[known])
    np.testing.assert_array_equal(np.asarray(out.root)[~free & ~known], np.asarray(problem.source.root)[~free & ~known])


def test_shape_mismatch_is_reported():
    src = smooth_motion()
    with pytest.raises(ValueError, match="known"):
        spline_infill(InfillProblem(src, src, jnp.zeros(T - 1, bool), jnp.zeros(T, bool)))


def test_spline_infill_is_an_infiller_pytree_and_ignores_the_key():
    infiller: Infiller = SplineInfill()
    problem = _mixed_problem()
    run = jax.jit(lambda f, p, k: f(p, k))
    a = run(infiller, problem, jax.random.key(0))
    b = run(infiller, problem, jax.random.key(1))
    np.testing.assert_array_equal(np.asarray(a.rotations), np.asarray(b.rotations))
    np.testing.assert_array_equal(np.asarray(a.rotations), np.asarray(_infill(problem).rotations))


# --------------------------------------------------------------------------- the shape of the transition

KEY, MARGIN = 24, 8


def _single_key_problem(angle_deg, axis=(0.3, -0.5, 0.8), root_offset=(0.0, 0.25, 0.1), seed=5):
    src = smooth_motion(seed=seed)
    axis = np.asarray(axis) / np.linalg.norm(axis)
    q = np.asarray(src.rotations, np.float64).copy()
    q[KEY, ELBOW] = _quat_mul_np(_aa_to_quat_np(axis * np.deg2rad(angle_deg)), q[KEY, ELBOW])
    root = np.asarray(src.root, np.float64).copy()
    root[KEY] += root_offset
    target = Motion(jnp.asarray(root, jnp.float32), jnp.asarray(q, jnp.float32), src.fps)
    known = mask(T, [KEY])
    return InfillProblem(src, target, known, transition_windows(known, MARGIN))


def test_single_keyframe_eases_in_and_out():
    problem = _single_key_problem(40.0)
    out = _infill(problem)
    disp = _angle_np(out.rotations[:, ELBOW], problem.source.rotations[:, ELBOW])
    lo, hi = KEY - MARGIN - 1, KEY + MARGIN + 1  # the context frames
    np.testing.assert_allclose(disp[lo], 0.0, atol=1e-2)
    np.testing.assert_allclose(disp[hi], 0.0, atol=1e-2)
    np.testing.assert_allclose(disp[KEY], 40.0, atol=1e-2)
    assert np.all(np.diff(disp[lo:KEY + 1]) > 0) and np.all(np.diff(disp[KEY:hi + 1]) < 0)
    # eases: the first and last steps of the window are the smallest
    rise = np.diff(disp[lo:KEY + 1])
    assert rise[0] < rise[len(rise) // 2] and rise[-1] < rise[len(rise) // 2]
    # symmetric about the keyframe (Hermite with zero tangents on equal spans)
    np.testing.assert_allclose(disp[lo:KEY + 1], disp[KEY:hi + 1][::-1], atol=1e-2)
    # the other joints and the root's unedited axis only carry the source's motion
    np.testing.assert_allclose(np.asarray(out.root)[:, 0], np.asarray(problem.source.root)[:, 0], atol=1e-6)
    others = np.delete(np.arange(22), ELBOW)
    assert _angle_np(out.rotations[:, others], problem.source.rotations[:, others]).max() < 1e-3


def test_single_keyframe_is_continuous():
    problem = _single_key_problem(40.0)
    out = _infill(problem)
    h = MARGIN + 1  # frames from a context frame to the keyframe
    slope = 1.5 / h  # max |d/dt| of the Hermite basis with zero tangents, per unit of displacement
    src_r, out_r = np.asarray(problem.source.root, np.float64), np.asarray(out.root, np.float64)
    offset = np.linalg.norm(np.asarray(problem.target.root[KEY]) - src_r[KEY])
    src_jump = np.linalg.norm(np.diff(src_r, axis=0), axis=-1).max()
    out_jump = np.linalg.norm(np.diff(out_r, axis=0), axis=-1).max()
    assert out_jump <= src_jump + slope * offset + 1e-5
    q_src, q_out = problem.source.rotations[:, ELBOW], out.rotations[:, ELBOW]
    src_step = _angle_np(q_src[1:], q_src[:-1]).max()
    out_step = _angle_np(q_out[1:], q_out[:-1]).max()
    assert out_step <= src_step + slope * 40.0 + 1e-2


def test_windows_at_the_clip_edges_hold_the_displacement():
    src = smooth_motion(seed=6)
    problem = keyframe_problem(src, [2, T - 3], margin=5, seed=7)
    out = _infill(problem)
    d_root = np.asarray(out.root - src.root)
    np.testing.assert_allclose(d_root[0], d_root[2], atol=1e-6)
    np.testing.assert_allclose(d_root[1], d_root[2], atol=1e-6)
    np.testing.assert_allclose(d_root[T - 1], d_root[T - 3], atol=1e-6)
    rel = rot.quat_multiply(out.rotations, rot.quat_conjugate(src.rotations))
    assert _angle_np(rel[0], rel[2]).max() < 1e-3 and _angle_np(rel[T - 1], rel[T - 3]).max() < 1e-3
    # and still fade out toward the inside of the clip
    np.testing.assert_allclose(d_root[2 + 6], 0.0, atol=1e-6)
    assert np.all(np.abs(d_root[2:8]) >= np.abs(d_root[3:9]) - 1e-6)


def test_padding_past_the_clips_end_changes_nothing_on_its_frames():
    """A clip padded with its last frame (as `apply` pads to a length bucket) and told which
    frames are padding infills its own frames exactly as the clip alone: the window at its end
    still holds the displacement, rather than easing back to the source by the last frame."""
    src = smooth_motion(seed=6)
    problem = keyframe_problem(src, [T - 3], margin=5, seed=7)
    n = T + 20
    hold = lambda a: jnp.concatenate([a, jnp.repeat(a[-1:], n - T, 0)])  # noqa: E731
    extend = lambda m: Motion(hold(m.root), hold(m.rotations), m.fps)  # noqa: E731
    padded = InfillProblem(extend(problem.source), extend(problem.target), hold(problem.known) & (jnp.arange(n) < T),
                           hold(problem.free) & (jnp.arange(n) < T), jnp.arange(n) >= T)
    alone, out = _infill(problem), _infill(padded)
    np.testing.assert_allclose(out.root[:T], alone.root[:T], atol=1e-6)
    np.testing.assert_allclose(out.rotations[:T], alone.rotations[:T], atol=1e-6)
    np.testing.assert_array_equal(out.root[T:], padded.source.root[T:])


def test_catmull_rom_tangents_reproduce_a_linear_displacement_between_interior_keyframes():
    # keyframes 12, 16, 20, 24 whose displacement grows linearly in time: the tangents at 16 and 20
    # equal the secant slope, so on [16, 20] the displacement is exactly linear
    src = smooth_motion(seed=8)
    keys = np.array([12, 16, 20, 24])
    axis = np.array([0.6, 0.0, 0.8])
    c0, c1 = np.array([0.05, -0.02, 0.1]), np.array([0.01, 0.02, -0.015])
    root = np.asarray(src.root, np.float64).copy()
    q = np.asarray(src.rotations, np.float64).copy()
    root[keys] += c0 + c1 * keys[:, None]
    q[keys, ELBOW] = _quat_mul_np(_aa_to_quat_np(axis * np.deg2rad(2.5 * keys[:, None])), q[keys, ELBOW])
    target = Motion(jnp.asarray(root, jnp.float32), jnp.asarray(q, jnp.float32), src.fps)
    known = mask(T, keys)
    out = _infill(InfillProblem(src, target, known, transition_windows(known, 4)))
    t = np.arange(16, 21)
    np.testing.assert_allclose(np.asarray(out.root - src.root)[t], c0 + c1 * t[:, None], atol=1e-5)
    angle = _angle_np(out.rotations[t, ELBOW], src.rotations[t, ELBOW])
    np.testing.assert_allclose(angle, 2.5 * t, atol=1e-2)
    # outside the interior the zero tangents ease: not linear on [12, 16]
    t = np.arange(12, 17)
    assert np.abs(np.asarray(out.root - src.root)[t] - (c0 + c1 * t[:, None])).max() > 1e-3


# --------------------------------------------------------------------------- singular cases, gradients


@pytest.mark.parametrize("angle_deg", [179.0, 180.0])
def test_half_turn_displacement_stays_finite(angle_deg):
    problem = _single_key_problem(angle_deg)
    out = _infill(problem)
    assert np.isfinite(np.asarray(out.rotations)).all() and np.isfinite(np.asarray(out.root)).all()
    disp = _angle_np(out.rotations[:, ELBOW], problem.source.rotations[:, ELBOW])
    np.testing.assert_allclose(disp[KEY], angle_deg, atol=0.05)
    assert np.all(np.diff(disp[KEY - MARGIN - 1:KEY]) > 0)
    np.testing.assert_allclose(np.linalg.norm(np.asarray(out.rotations), axis=-1), 1.0, atol=1e-5)


def _loss(target_root, target_rotations, problem):
    out = spline_infill(problem.replace(target=Motion(target_root, target_rotations, problem.source.fps)))
    weights = jnp.linspace(0.5, 1.5, 4)
    return jnp.sum(out.root**2) + jnp.sum(out.rotations * weights)


_grad = jax.jit(jax.grad(_loss, argnums=(0, 1)))


@pytest.mark.parametrize("case", ["edit", "identity", "half_turn"])
def test_gradients_wrt_target_are_finite(case):
    if case == "edit":
        problem = _mixed_problem()
    elif case == "identity":
        src = smooth_motion(seed=10)
        known = mask(T, [12, 30])
        problem = InfillProblem(src, src, known, transition_windows(known, 5))
    else:
        problem = _single_key_problem(180.0)
    g_root, g_rot = _grad(problem.target.root, problem.target.rotations, problem)
    assert np.isfinite(np.asarray(g_root)).all() and np.isfinite(np.asarray(g_rot)).all()
    unknown = ~np.asarray(problem.known)
    np.testing.assert_array_equal(np.asarray(g_root)[unknown], 0.0)
    np.testing.assert_array_equal(np.asarray(g_rot)[unknown], 0.0)
    assert np.abs(np.asarray(g_rot)[~unknown]).max() > 0


def test_nan_in_unknown_target_frames_does_not_leak():
    problem = _mixed_problem()
    unknown = ~problem.known
    target = Motion(jnp.where(unknown[:, None], jnp.nan, problem.target.root),
                    jnp.where(unknown[:, None, None], jnp.nan, problem.target.rotations), problem.source.fps)
    poisoned = problem.replace(target=target)
    out = _infill(poisoned)
    np.testing.assert_array_equal(np.asarray(out.rotations), np.asarray(_infill(problem).rotations))
    g_root, g_rot = _grad(target.root, target.rotations, poisoned)
    assert np.isfinite(np.asarray(g_root)).all() and np.isfinite(np.asarray(g_rot)).all()


# --------------------------------------------------------------------------- batching and scale


def test_vmap_over_problems_equals_a_loop():
    problems = [
        keyframe_problem(smooth_motion(seed=20), [10], margin=6, seed=21),
        keyframe_problem(smooth_motion(seed=22), [3, 30, 31], margin=4, seed=23),
        keyframe_problem(smooth_motion(seed=24), [44], margin=10, preserved=[40], seed=25),
        InfillProblem(smooth_motion(seed=26), smooth_motion(seed=26), jnp.zeros(T, bool), jnp.zeros(T, bool)),
    ]
    batch = jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *problems)
    out = jax.jit(jax.vmap(SplineInfill()))(batch)
    for i, p in enumerate(problems):
        one = _infill(p)
        np.testing.assert_allclose(np.asarray(out.root[i]), np.asarray(one.root), atol=1e-6)
        np.testing.assert_allclose(np.asarray(out.rotations[i]), np.asarray(one.rotations), atol=1e-6)


def test_long_motion_with_one_small_window_changes_only_that_window():
    n = 3000
    src = smooth_motion(num_frames=n, seed=30)
    problem = keyframe_problem(src, [1700], margin=15, seed=31)
    out = jax.jit(spline_infill)(problem)
    window = np.asarray(problem.free) | np.asarray(problem.known)
    assert window.sum() == 31
    np.testing.assert_array_equal(np.asarray(out.root)[~window], np.asarray(src.root)[~window])
    np.testing.assert_array_equal(np.asarray(out.rotations)[~window], np.asarray(src.rotations)[~window])
    changed = np.any(np.asarray(out.root) != np.asarray(src.root), axis=-1)
    assert changed[1686:1715].all() and not changed[:1685].any() and not changed[1716:].any()

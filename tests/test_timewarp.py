"""Laws of time warps: identity outside the retimed segment, durations, monotonicity, round trips,
associative composition, exact pauses, and apply_warp's exactness, gradients and batching."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from meojax.edits import apply_warp, compose, frame_map, identity_warp, pause, retime
from meojax.errors import EditError
from meojax.motion import Motion, resample

T = 90
FACTORS = [0.5, 1 / 1.5, 0.8, 1.25, 1.5, 2.0, 3.0]
SEGMENTS = [(10, 40), (0, 30), (50, T - 1), (20, 23), (30, 31)]  # inside, from the start, to the end, short


def random_motion(num_frames=T, seed=0) -> Motion:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(num_frames, 22, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    root = np.cumsum(rng.normal(scale=0.02, size=(num_frames, 3)), axis=0)
    return Motion(jnp.asarray(root, jnp.float32), jnp.asarray(q, jnp.float32), 30.0)


def random_warp(num_out, num_in, rng) -> np.ndarray:
    """A smooth, strictly increasing map from [0, num_out - 1] onto [0, num_in - 1]."""
    speed = np.exp(np.convolve(rng.normal(size=num_out + 8), np.full(9, 0.1), mode="valid"))[: num_out - 1]
    t = np.concatenate([[0.0], np.cumsum(speed)])
    return (t / t[-1] * (num_in - 1)).astype(np.float32)


def duration_of(warp, first, last) -> int:
    w = np.asarray(warp)
    (u0,), (u1,) = np.nonzero(w == first), np.nonzero(w == last)
    return int(u1[0] - u0[0])


@pytest.mark.parametrize("first, last", SEGMENTS)
@pytest.mark.parametrize("factor", FACTORS)
def test_retime_keeps_the_rest_and_scales_the_segment(first, last, factor):
    w = np.asarray(retime(T, first, last, factor))
    duration = duration_of(w, first, last)
    assert duration == max(1, int(np.floor((last - first) / factor + 0.5))) and abs(duration - (last - first) / factor) < 1
    assert w.shape == (T - (last - first) + duration,)
    np.testing.assert_array_equal(w[: first + 1], np.arange(first + 1))
    np.testing.assert_array_equal(w[first + duration :], np.arange(last, T))
    assert np.all(np.diff(w) > 0)


@pytest.mark.parametrize("factor", FACTORS)
def test_retime_has_no_speed_jump(factor):
    # a hard retime changes speed in one frame; a ramp spreads the change, less per frame the longer it is
    changes = [np.abs(np.diff(np.asarray(retime(200, 20, 180, factor, blend_frames=b), np.float64), 2)).max() for b in (0, 5, 10, 20)]
    duration = np.floor(160 / factor + 0.5)
    assert changes[0] == pytest.approx(abs(160 / duration - 1), abs=1e-4)
    assert all(later < earlier for earlier, later in zip(changes, changes[1:]))
    assert changes[-1] < 0.25 * changes[0]


@pytest.mark.parametrize("first, last", [(10, 40), (0, 60), (30, T - 1), (20, 27)])
@pytest.mark.parametrize("factor", [1.25, 1.5, 2.0])
def test_faster_then_slower_is_the_identity(first, last, factor):
    fast = retime(T, first, last, factor)
    duration = duration_of(fast, first, last)
    slow = retime(fast.shape[0], first, first + duration, 1 / factor)
    both = compose(slow, fast)
    n = min(both.shape[0], T)
    assert abs(both.shape[0] - T) <= 1
    np.testing.assert_array_equal(np.asarray(both[: first + 1]), np.arange(first + 1))
    # every source frame is shown within one frame of where it was
    assert np.abs(np.asarray(frame_map(both, T))[:n] - np.arange(n)).max() <= 1
    # in source time: rounding both durations to whole frames can leave the end exactly one frame
    # off (2x on an odd segment); compose's linear interpolation over a short, sharply curved ramp
    # adds up to a fifth of a frame
    off_by = abs(both.shape[0] - T)
    np.testing.assert_allclose(np.asarray(both[:n]), np.arange(n), atol=off_by + 0.25)


def test_compose_is_associative_and_has_the_identity():
    rng = np.random.default_rng(1)
    for _ in range(5):
        a, b, c = (jnp.asarray(random_warp(n_out, n_in, rng)) for n_out, n_in in [(70, 80), (80, 60), (60, 90)])
        left, right = compose(compose(a, b), c), compose(a, compose(b, c))
        # equal up to linear interpolation of b-then-c between frames: a quarter of its slope change
        slope_change = float(jnp.abs(jnp.diff(compose(b, c), 2)).max())
        np.testing.assert_allclose(np.asarray(left), np.asarray(right), atol=0.25 * slope_change)
        np.testing.assert_array_equal(np.asarray(compose(a, identity_warp(80))), np.asarray(a))
        np.testing.assert_array_equal(np.asarray(compose(identity_warp(70), a)), np.asarray(a))
    # on whole-frame times composition is exact
    a, b, c = pause(T, 20, 7), retime(T + 7, 30, 60, 2.0, blend_frames=0), retime(T, 10, 50, 0.5)
    np.testing.assert_array_equal(np.asarray(compose(compose(a, b), c)), np.asarray(compose(a, compose(b, c))))


@pytest.mark.parametrize("frame, hold", [(30, 15), (0, 15), (T - 1, 15), (2, 15), (40, 0)])
def test_pause_adds_frames_and_holds_the_pose_exactly(frame, hold):
    m = random_motion()
    w = pause(T, frame, hold)
    out = apply_warp(m, w)
    assert out.num_frames == T + hold
    held = slice(frame, frame + hold + 1)
    np.testing.assert_array_equal(np.asarray(out.root[held]), np.broadcast_to(np.asarray(m.root[frame]), (hold + 1, 3)))
    np.testing.assert_array_equal(np.asarray(out.rotations[held]), np.broadcast_to(np.asarray(m.rotations[frame]), (hold + 1, 22, 4)))
    wn = np.asarray(w)
    assert np.all(np.diff(wn) >= 0) and np.all(np.diff(wn[frame + hold :]) > 0) and np.all(np.diff(wn[: frame + 1]) > 0)
    ease = 4
    np.testing.assert_array_equal(wn[: max(frame - ease, 0) + 1], np.arange(max(frame - ease, 0) + 1))
    np.testing.assert_array_equal(wn[frame + hold + ease :], np.arange(frame + ease, T))


def test_apply_warp_with_the_identity_is_exact():
    m = random_motion()
    out = apply_warp(m, identity_warp(T))
    np.testing.assert_array_equal(np.asarray(out.root), np.asarray(m.root))
    np.testing.assert_array_equal(np.asarray(out.rotations), np.asarray(m.rotations))
    assert out.fps == m.fps


def test_apply_warp_agrees_with_resample():
    m = random_motion(31)
    up = resample(m, 45.0)
    out = apply_warp(m, jnp.arange(up.num_frames) * (30.0 / 45.0))
    np.testing.assert_allclose(np.asarray(out.root), np.asarray(up.root), atol=1e-6)
    same_rotation = np.abs(np.sum(np.asarray(out.rotations) * np.asarray(up.rotations), axis=-1))  # q ~ -q
    np.testing.assert_allclose(same_rotation, 1.0, atol=1e-6)


def test_gradients_with_respect_to_the_motion_are_finite():
    m = random_motion()
    warp = compose(pause(T - 15, 20, 10), retime(T, 30, 60, 2.0))

    def loss(m):
        out = apply_warp(m, warp)
        return jnp.sum(out.root**2) + jnp.sum(out.rotations * jnp.array([1.0, 0.3, -0.2, 0.5]))

    g = jax.jit(jax.grad(loss))(m)
    assert np.isfinite(np.asarray(g.root)).all() and np.isfinite(np.asarray(g.rotations)).all()
    assert np.abs(np.asarray(g.rotations)).sum() > 0


def test_vmap_over_motions_matches_one_by_one():
    ms = [random_motion(seed=s) for s in range(3)]
    batch = jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *ms)
    warp = retime(T, 10, 50, 1.5)
    out = jax.jit(jax.vmap(apply_warp, in_axes=(0, None)))(batch, warp)
    assert out.root.shape == (3, warp.shape[0], 3) and out.fps == 30.0
    for i, m in enumerate(ms):
        one = apply_warp(m, warp)
        np.testing.assert_allclose(np.asarray(out.root[i]), np.asarray(one.root), atol=1e-6)
        np.testing.assert_allclose(np.asarray(out.rotations[i]), np.asarray(one.rotations), atol=1e-6)


@pytest.mark.parametrize("make", [lambda: retime(T, 10, 40, 2.0), lambda: retime(T, 10, 40, 0.4), lambda: pause(T, 30, 12)])
def test_frame_map_picks_the_nearest_output_frame(make):
    w = np.asarray(make())
    fm = np.asarray(frame_map(jnp.asarray(w)))
    assert fm.shape == (T,) and np.all(np.diff(fm) >= 0)
    dist = np.abs(w[None, :] - np.arange(T)[:, None])
    np.testing.assert_array_equal(fm, np.argmin(dist, axis=1))  # argmin: ties go to the earlier


def test_frame_map_moves_segment_ends_and_pauses():
    w = retime(T, 10, 40, 2.0)
    fm = np.asarray(frame_map(w))
    assert fm[10] == 10 and fm[40] == 25 and fm[60] == 45
    fm = np.asarray(frame_map(pause(T, 30, 12, ease_frames=0)))
    assert fm[30] == 30 and fm[31] == 43 and fm[T - 1] == T - 1 + 12
    fm = np.asarray(frame_map(pause(T, 30, 12)))
    assert fm[30] == 30 and fm[26] == 26 and fm[34] == 34 + 12


def test_builders_jit_with_static_arguments():
    jitted = jax.jit(retime, static_argnums=(0, 1, 2, 3), static_argnames="blend_frames")
    np.testing.assert_allclose(np.asarray(jitted(T, 10, 40, 1.5, blend_frames=6.0)), np.asarray(retime(T, 10, 40, 1.5, blend_frames=6.0)), atol=1e-5)
    w = retime(T, 10, 40, 1.5)
    np.testing.assert_array_equal(np.asarray(jax.jit(frame_map, static_argnums=1)(w, T)), np.asarray(frame_map(w)))


@pytest.mark.parametrize(
    "call",
    [
        lambda: retime(T, 40, 10, 2.0),
        lambda: retime(T, 10, 10, 2.0),
        lambda: retime(T, 10, T, 2.0),
        lambda: retime(T, -1, 10, 2.0),
        lambda: retime(T, 10, 40, 0.0),
        lambda: retime(T, 10, 40, float("nan")),
        lambda: retime(T, 10.5, 40, 2.0),
        lambda: pause(T, T, 5),
        lambda: pause(T, 10, -1),
        lambda: jax.jit(lambda f: retime(T, 10, 40, f))(2.0),
    ],
)
def test_bad_requests_are_edit_errors(call):
    with pytest.raises(EditError):
        call()

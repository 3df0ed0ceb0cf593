"""Laws of the foot lock from predicted contacts (`meojax.infill.contacts`)."""

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from meojax.infill import contacts as C
from meojax.infill.features import foot_contacts
from meojax.kinematics import joint_positions
from meojax.kinematics.two_bone import LEFT_LEG, RIGHT_LEG

from test_diffusion import _walk


def test_anchors_prefer_the_context_then_the_middle():
    planted = jnp.array([0, 1, 1, 1, 0, 1, 1, 1, 1, 1, 0, 1, 1], bool)
    known = jnp.array([0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1], bool)
    a = np.asarray(C._anchors(planted, known))
    assert list(a[1:4]) == [2, 2, 2]  # a free run: its middle frame
    assert list(a[5:10]) == [8] * 5  # a run touching the context: its known frame
    assert list(a[11:13]) == [12, 12]
    assert a[0] == 0 and a[4] == 4 and a[10] == 10  # not planted: itself
    w = np.asarray(C.ease_weights(jnp.array([0, 0, 0, 0, 1, 1, 0, 0, 0, 0], bool), 2))
    np.testing.assert_allclose(w, [0, 0, 1 / 3, 2 / 3, 1, 1, 2 / 3, 1 / 3, 0, 0], atol=1e-6)


def test_a_sliding_planted_foot_is_held_and_the_rest_left_alone():
    """A walk whose root slides 5 mm a frame on frames 20..40: where its labels say the left ankle
    is planted (frames 20..38, all free), the ankle stays over the anchor, the run's middle frame,
    as far as the leg reaches;
    known frames, and frames with no plant near, are bit-identical; the right leg is untouched
    when its labels are all zero."""
    m = _walk(frames=64)
    contacts = np.array(foot_contacts(m))
    contacts[:, [1, 3]] = 0.0
    contacts[:16] = contacts[48:] = 0.0  # the left foot's one plant in the free frames
    run = np.flatnonzero(contacts[:, 0])
    assert run[0] == 20 and run[-1] == 38 and contacts[20:39, 0].all()
    root = np.asarray(m.root).copy()
    root[20:41, 0] += 0.005 * np.arange(21)
    root[41:, 0] += 0.1
    slid = m.replace(root=jnp.asarray(root))
    known = np.ones(64, bool)
    known[16:48] = False
    out = jax.jit(C.lock_feet)(slid, jnp.asarray(contacts), jnp.asarray(known))
    P, P0 = joint_positions(out), joint_positions(slid)
    ankle = LEFT_LEG[2]
    xz = [0, 2]
    anchor = P0[29, ankle, xz]
    assert np.abs(P[20:36, ankle][:, xz] - anchor).max() < 2e-3
    assert np.abs(P0[20:36, ankle][:, xz] - anchor).max() > 0.04  # it did slide before
    # its height nearly as it was: the ankle moves on a sphere about the hip, so a move d changes
    # it by about d tan(the leg's lean), a few millimetres
    moved = np.linalg.norm((P[20:36, ankle] - P0[20:36, ankle])[:, xz], axis=-1)
    assert (np.abs(P[20:36, ankle, 1] - P0[20:36, ankle, 1]) <= 0.25 * moved + 1e-3).all()
    q, q0 = np.asarray(out.rotations), np.asarray(slid.rotations)
    np.testing.assert_array_equal(q[known], q0[known])
    untouched = np.r_[16:20 - C.EASE_FRAMES, 39 + C.EASE_FRAMES:48]
    np.testing.assert_array_equal(q[untouched], q0[untouched])
    right = [j for j in range(22) if j in RIGHT_LEG]
    np.testing.assert_array_equal(q[:, right], q0[:, right])
    # eased off, not popped: each ramp frame releases 1 / (EASE_FRAMES + 1) of the hold, so no
    # frame-to-frame step of the ankle grows by more than that share of the largest hold on the ramp
    step = lambda P: np.linalg.norm(np.diff(P[16:48, ankle], axis=0), axis=-1)  # noqa: E731
    hold = np.linalg.norm((P0[39:39 + C.EASE_FRAMES, ankle] - P0[29, ankle])[:, xz], axis=-1).max()
    assert (step(P) - step(P0)).max() < hold / (C.EASE_FRAMES + 1) + 2e-3
    # batched
    both = jax.vmap(C.lock_feet)(jax.tree.map(lambda a: jnp.stack([a, a]), slid), jnp.stack([contacts] * 2),
                                 jnp.stack([known] * 2))
    np.testing.assert_allclose(np.asarray(both.rotations[1]), q, atol=1e-6)


def _ease_by_shifts(planted: np.ndarray, frames: int) -> np.ndarray:
    """The ramp written as the engine first had it (the oracle): the largest of 1 - r / (frames + 1)
    over the planted frames r <= frames away, in float64, stored as float32."""
    w = planted.astype(np.float32)
    for r in range(1, frames + 1):
        ramp = 1.0 - r / (frames + 1)
        w[:, r:] = np.maximum(w[:, r:], planted[:, :-r] * ramp)
        w[:, :-r] = np.maximum(w[:, :-r], planted[:, r:] * ramp)
    return w


@settings(deadline=None)
@given(st.lists(st.booleans(), min_size=3 * 40 * 2, max_size=3 * 40 * 2), st.integers(1, 60))
def test_the_ease_is_one_ramp_on_the_host_and_in_jax(bits, frames):
    """`ease_weights` on a NumPy batch (B, T, feet) along its frames is the shifted-maxima ramp bit
    for bit, and its JAX form (float32 arithmetic) the same to float32 rounding, frame runs wider
    than the clip included."""
    planted = np.array(bits, bool).reshape(3, 40, 2)
    host = C.ease_weights(planted, frames, axis=1).astype(np.float32)
    np.testing.assert_array_equal(host, _ease_by_shifts(planted, frames))
    traced = _ease_jit(jnp.asarray(planted), frames, 1)
    np.testing.assert_allclose(np.asarray(traced), host, atol=1e-6)


_ease_jit = jax.jit(C.ease_weights, static_argnums=(1, 2))

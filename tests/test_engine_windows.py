"""The engine's transition windows and important frames (`meojax.engine.windows`): the host
dilation agrees with the infill package's jittable one (the oracle), and the window of a motion
partitions into kept and free frames around its keyframes, an important frame holding only its
limb."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meojax.kinematics import motion_positions
from meojax.engine import windows
from meojax.infill import transition_windows

from _clips import clip

masks = st.lists(st.booleans(), min_size=1, max_size=80).map(lambda bits: np.array(bits, bool))


_windows_jit = jax.jit(transition_windows)


@settings(deadline=None)
@given(st.lists(st.booleans(), min_size=80, max_size=80).map(lambda bits: np.array(bits, bool)), st.integers(0, 100))
def test_dilate_is_the_infill_packages_transition_window(mask, margin):
    """The host dilation against the jittable one (one compile: one length, the margin traced)."""
    np.testing.assert_array_equal(windows.dilate(mask, margin), np.asarray(_windows_jit(mask, jnp.int32(margin))))


@given(masks, st.integers(0, 10), st.integers(0, 10))
def test_dilating_twice_is_dilating_by_the_sum(mask, a, b):
    np.testing.assert_array_equal(windows.dilate(windows.dilate(mask, a), b), windows.dilate(mask, a + b))


def test_important_frames_are_extremes_among_the_candidates():
    """Every important frame is a candidate, and the lowest or highest (relative to the pelvis)
    or closest or furthest frame of a hand or foot whose signal spans `IMPORTANT_RANGE_M`; with
    every frame a candidate, the kick's kicking ankle gives its highest frame."""
    P = motion_positions(clip("deepmimic:kick"))
    rel = P - P[:, :1]
    extremes = set()
    for j in windows.IMPORTANT_JOINTS:
        for signal in (rel[:, j, 1], np.linalg.norm(rel[:, j, [0, 2]], axis=-1)):
            if np.ptp(signal) >= windows.IMPORTANT_RANGE_M:
                extremes |= {int(np.argmin(signal)), int(np.argmax(signal))}
    everything = windows.important_frames(P, np.ones(len(P), bool))
    assert set(np.flatnonzero(everything)) == extremes and extremes
    assert int(np.argmax(rel[:, windows.J["right_ankle"], 1])) in extremes
    half = np.arange(len(P)) < len(P) // 2
    assert set(np.flatnonzero(windows.important_frames(P, half))) == {f for f in extremes if half[f]}
    assert not windows.important_frames(P, np.zeros(len(P), bool)).any()


@pytest.mark.parametrize("keys, margin, preserve", [
    ([23], 15, ()), ([5, 6, 7, 8], 4, (0, 12, 30, 46, 99, -1)), ([0, 46], 10, (20,)), ([], 15, (3,)),
])
def test_a_window_is_its_keyframes_widened_and_split_into_kept_and_free(keys, margin, preserve):
    P = motion_positions(clip("deepmimic:kick"))
    known = np.zeros(len(P), bool)
    known[keys] = True
    w = windows.transition_window(known, margin, P, preserve)
    window = windows.dilate(known, margin)
    np.testing.assert_array_equal(w.keep | w.free, window | known)
    assert not (w.keep & w.free).any() and (w.keep >= known).all()
    near = windows.dilate(known, windows.IMPORTANT_CLEARANCE)
    asked = {f for f in preserve if 0 <= f < len(P) and window[f] and not known[f]}
    assert set(np.flatnonzero(w.keep & ~known)) == asked  # a preserved frame is kept whole
    holds = windows.important_holds(P, window & ~near & ~w.keep)
    np.testing.assert_array_equal(w.held, holds)  # an important frame is free, its limb held
    assert (w.free[w.held.any(-1)]).all()
    assert set(w.preserved) == set(np.flatnonzero(holds.any(-1))) | asked


def test_an_important_frame_holds_the_limb_whose_extreme_it_is():
    """The kick's kicking ankle at its highest holds the pelvis and the right leg down to the
    foot, and nothing of the arms or the other leg."""
    P = motion_positions(clip("deepmimic:kick"))
    top = int(np.argmax((P - P[:, :1])[:, windows.J["right_ankle"], 1]))
    only = np.zeros(len(P), bool)
    only[top] = True
    held = windows.important_holds(P, only)[top]
    names = {windows.SMPL22.names[j] for j in np.flatnonzero(held)}
    assert {"pelvis", "right_hip", "right_knee", "right_ankle", "right_foot"} <= names
    assert not names & {"left_knee", "left_ankle", "left_wrist", "right_wrist", "head"}


def test_a_batchs_windows_are_each_motions_own_and_padding_is_neither():
    motions = [clip("deepmimic:kick"), clip("deepmimic:walk")]
    P = [motion_positions(m) for m in motions]
    n = 64
    known = np.zeros((2, n), bool)
    known[0, 23] = known[1, [10, 11]] = True
    keep, free, held, preserved = windows.batch_windows(known, [15, 6], P, [(), (30,)])
    for b, (margin, frames) in enumerate(zip([15, 6], [(), (30,)])):
        T = len(P[b])
        w = windows.transition_window(known[b, :T], margin, P[b], frames)
        np.testing.assert_array_equal(keep[b, :T], w.keep)
        np.testing.assert_array_equal(free[b, :T], w.free)
        np.testing.assert_array_equal(held[b, :T], w.held)
        assert preserved[b] == w.preserved and not (keep[b, T:] | free[b, T:] | held[b, T:].any(-1)).any()


def test_the_window_an_edit_asks_for_is_the_plans_and_nothing_outside_it_changes():
    """`apply(window_seconds=...)` is the window the result's plan reports (the evaluation reads
    `plan.window()`): 0.3 s is 9 frames at 30 fps, and every frame outside `plan.window()` is
    the source's bit for bit; the default is `TRANSITION_SECONDS`."""
    from meojax.engine import apply
    from meojax.infill import TRANSITION_SECONDS

    motion = clip("deepmimic:kick")
    program = "load motion_0\ntranslate right_wrist up by 15cm at frame 20\nsave motion_1\n"
    narrow = apply(program, motion, infill="spline", window_seconds=0.3)
    assert narrow.plan.window_seconds == 0.3 and narrow.plan.transition_frames == 9
    assert narrow.plan.window() == ((11, 29),) and "0.3 s" in narrow.plan.explain()
    outside = ~narrow.plan.window_mask()
    np.testing.assert_array_equal(np.asarray(narrow.motion.rotations)[outside], np.asarray(motion.rotations)[outside])
    changed = np.flatnonzero((np.asarray(narrow.motion.rotations) != np.asarray(motion.rotations)).any(axis=(1, 2)))
    assert changed.min() < 20 - 5 and changed.max() > 20 + 5  # the window is used, not only the keyframe
    default = apply(program, motion, infill="spline")
    assert default.plan.window_seconds == TRANSITION_SECONDS and default.plan.window() == ((5, 35),)
    with pytest.raises(ValueError):
        apply(program, motion, infill="spline", window_seconds=-0.1)


def test_an_important_frame_holds_its_limb_and_the_rest_moves_with_the_edit():
    """The left hand raised 7 frames before the kick's top: with the spline, the kicking leg and
    the pelvis at the top are the source's, and the left hand is already on its way up there; an
    infiller that holds whole frames (a plain function) keeps that frame whole, as before."""
    from meojax.engine import apply
    from meojax.infill.spline import spline_infill

    motion = clip("deepmimic:kick")
    P = motion_positions(motion)
    top = int(np.argmax((P - P[:, :1])[:, windows.J["right_ankle"], 1]))
    program = f"load motion_0\ntranslate left_wrist up by 15cm at frame {top - 7}\nsave motion_1\n"
    held = apply(program, motion, infill="spline")
    whole = apply(program, motion, infill=lambda problem, key: spline_infill(problem))
    assert top in held.preserved and top in whole.preserved
    leg = [windows.J[n] for n in ("pelvis", "right_hip", "right_knee", "right_ankle", "right_foot")]
    src_q, src_root = np.asarray(motion.rotations), np.asarray(motion.root)
    for result in (held, whole):
        np.testing.assert_allclose(np.asarray(result.motion.rotations)[top, leg], src_q[top, leg], atol=1e-6)
        np.testing.assert_allclose(np.asarray(result.motion.root)[top], src_root[top], atol=1e-6)
    np.testing.assert_array_equal(np.asarray(whole.motion.rotations)[top], src_q[top])
    rise = motion_positions(held.motion)[top, windows.J["left_wrist"], 1] - P[top, windows.J["left_wrist"], 1]
    assert rise > 0.02  # the hand moves through the kick's top instead of dropping back to the source there

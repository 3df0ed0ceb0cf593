"""The diffusion infiller: its window machinery against the spline seed as an oracle (a sampler
that changes nothing must give back the seed, at any frame rate), the root-drift law, the
sampler's promises (known entries exact, seeded, vmap = loop), the shipped weights, the names
`apply` accepts, checkpoints and a short resumable training run."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import meojax as mj
import meojax.infill.diffusion as D
import meojax.infill.sampling as sampling
from meojax import rotations as rot
from meojax.errors import MeojaxError
from meojax.infill import InfillProblem, spline_infill
from meojax.infill import checkpoint
from meojax.infill.features import FEATURE_DIM, ROOT_FEATURES, ROOT_MODEL_DIM, ROOT_POSITION, SLICES, WINDOW, Normalizer, encode
from meojax.infill.model import Denoiser, ModelConfig, init_params
from meojax.infill.sampling import Sampler, ddim_timesteps, sample_body, smooth_in_time, warp_to_known
from meojax.kinematics import joint_positions
from meojax.motion import Motion, resample
from meojax.skeleton import JOINT_INDEX

from _shared import need_data

TINY = ModelConfig(width=32, depth=1, heads=2, num_steps=50)
TINY_ROOT = dataclasses.replace(TINY, feature_dim=ROOT_MODEL_DIM)
"""A root model with the position channels, as the shipped one."""


def _walk(fps: float = 30.0, frames: int = 120) -> Motion:
    need_data("deepmimic")
    m = mj.load("deepmimic:walk")
    m = resample(m, 30.0) if m.fps != 30.0 else m
    copies, root = [], np.asarray(m.root)
    for _ in range(frames // m.num_frames + 1):  # walk on: each copy starts where the last ended
        start = copies[-1][-1] + (root[1] - root[0]) - root[0] if copies else np.zeros(3)
        copies.append(root + start * [1, 0, 1])
    m = Motion(jnp.asarray(np.concatenate(copies)[:frames]), jnp.tile(m.rotations, (len(copies), 1, 1))[:frames], 30.0)
    return resample(m, fps) if fps != 30.0 else m


def _problem(m: Motion, keys=(40,), margin=12) -> InfillProblem:
    """Bend the left elbow 60 degrees at the key frames; free +-margin frames around them."""
    T = m.num_frames
    known = np.zeros(T, bool)
    known[list(keys)] = True
    free = np.zeros(T, bool)
    for k in keys:
        free[max(k - margin, 0): k + margin + 1] = True
    bend = rot.axis_angle_to_quat(jnp.array([0.0, 0.0, 1.05]))
    e = JOINT_INDEX["left_elbow"]
    q = m.rotations.at[jnp.asarray(keys), e].set(rot.quat_multiply(bend, m.rotations[jnp.asarray(keys), e]))
    return InfillProblem(m, m.replace(rotations=q), jnp.asarray(known), jnp.asarray(free))


def _tiny_infiller(**settings) -> D.DiffusionInfill:
    params = {"body": init_params(TINY, jax.random.key(0)), "root": init_params(TINY_ROOT, jax.random.key(1))}
    norm = Normalizer(jnp.zeros(FEATURE_DIM), jnp.ones(FEATURE_DIM))
    return D.DiffusionInfill(params, norm, TINY, TINY_ROOT).replace(**settings)


# --------------------------------------------------------------------------- windows, oracle


@pytest.mark.parametrize("fps", [30.0, 24.0, 60.0])
@pytest.mark.parametrize("keys", [(40,), (5,), (20, 70, 110)])
def test_a_sampler_that_changes_nothing_gives_back_the_spline_seed(monkeypatch, fps, keys):
    """Encoding, windows (one, at the clip's start, several), decoding, drift correction and the
    resampling round trip add nothing of their own (the foot lock, which changes what it is asked
    to, is off; `test_contacts.py` has its laws)."""
    monkeypatch.setattr(sampling, "infill_window", lambda params, body, root, x, root_given, body_given, key, **kw: x)
    m = _walk(fps)
    keys = tuple(min(int(k * fps / 30), m.num_frames - 1) for k in keys)
    p = _problem(m, keys, margin=int(12 * fps / 30))
    out = jax.jit(_tiny_infiller(foot_lock=False))(p, jax.random.key(0))
    np.testing.assert_allclose(joint_positions(out), joint_positions(spline_infill(p)), atol=2e-5)


def test_root_drift_is_spread_over_the_free_run(monkeypatch):
    """A sampler that makes the pelvis run off (4 cm a frame more on every unknown frame: a metre
    over the run) still meets the known frames after the run: no jump at the seam."""
    def runaway(params, body, root, x, root_given, body_given, key, **kw):
        v = SLICES["root_velocity"]  # the tiny infiller's normaliser is the identity: metres
        return x.at[:, v].add(jnp.where(body_given[:, None], 0.0, 0.04))

    monkeypatch.setattr(sampling, "infill_window", runaway)
    m = _walk()
    p = _problem(m, (40,))
    out = _tiny_infiller(foot_lock=False)(p, jax.random.key(0))
    near = slice(20, 61)  # the window and a little around it
    steps = np.linalg.norm(np.diff(np.asarray(out.root[near]), axis=0), axis=-1)
    src_steps = np.linalg.norm(np.diff(np.asarray(m.root[near]), axis=0), axis=-1)
    assert np.abs(np.asarray(out.root) - np.asarray(m.root)).max() > 0.02  # it moved inside the run
    assert steps.max() < src_steps.max() + 0.07  # ...but the seams are continuous


@pytest.mark.parametrize("smooth", [0.0, D.DEFAULT_SMOOTH])
def test_frames_outside_windows_are_bit_identical_and_known_frames_exact(smooth):
    m = _walk()
    p = _problem(m, (40, 90))
    out = jax.jit(_tiny_infiller(steps=3, smooth=smooth))(p, jax.random.key(0))
    outside = ~np.asarray(p.free | p.known)
    np.testing.assert_array_equal(np.asarray(out.rotations)[outside], np.asarray(m.rotations)[outside])
    np.testing.assert_array_equal(np.asarray(out.root)[outside], np.asarray(m.root)[outside])
    known = np.asarray(p.known)
    np.testing.assert_array_equal(np.asarray(out.rotations)[known], np.asarray(p.target.rotations)[known])
    assert np.isfinite(np.asarray(out.rotations)).all()


def test_seeded_and_vmap_equals_loop():
    m = _walk()
    inf = _tiny_infiller(steps=3)  # the infiller above: its one-problem program is compiled already
    problems = [_problem(m, (30,)), _problem(m, (80,))]
    batch = jax.tree.map(lambda *a: jnp.stack(a), *problems)
    keys = jax.random.split(jax.random.key(3), 2)
    batched, single = jax.jit(jax.vmap(inf)), jax.jit(inf)  # each compiled once
    many = batched(batch, keys)
    for b, p in enumerate(problems):
        one = single(p, keys[b])
        np.testing.assert_allclose(many.rotations[b], one.rotations, atol=2e-5)
    again = batched(batch, keys)
    np.testing.assert_array_equal(np.asarray(again.root), np.asarray(many.root))
    other = batched(batch, jax.random.split(jax.random.key(4), 2))
    assert not np.array_equal(np.asarray(other.rotations), np.asarray(many.rotations))


def test_a_window_takes_a_free_run_whole_where_it_can():
    """16 frames of context before the first free frame; a run too long for 16 on both sides but
    not for `end_margin` (8) is taken whole, the rest split between its sides; a longer one a
    window at a time; the first window of a clip starts at 0."""
    def start(first, run, N=200, context=16, end_margin=8):
        done = np.ones(N, bool)
        done[first:first + run] = False
        return int(D.window_start(jnp.asarray(done), context, end_margin))

    assert start(50, 30) == 34  # 16 before, 18 after
    assert start(50, 45) == 40 and 40 + WINDOW - (50 + 45) == 9  # 10 before, 9 after
    assert start(50, 48) == 42 and 42 + WINDOW - (50 + 48) == 8
    assert start(50, 49) == 34 and start(50, 120) == 34  # too long: 16 before, the rest later
    assert start(5, 45) == 0 and start(190, 5) == 200 - WINDOW  # clipped to the clip


def test_a_clip_shorter_than_a_window():
    m = _walk(frames=40)
    assert m.num_frames < WINDOW
    out = jax.jit(_tiny_infiller(steps=2))(_problem(m, (20,), margin=8), jax.random.key(0))
    assert out.num_frames == 40 and np.isfinite(np.asarray(out.root)).all()


@pytest.mark.parametrize("key_frame, sampled", [(80, True), (95, False)])
def test_padding_after_a_known_last_frame_is_not_context(monkeypatch, key_frame, sampled):
    """Frames past a clip's end (`InfillProblem.padding`, as `apply` pads clips to a length
    bucket) are not context where the clip ends on a known frame: no window takes them as known
    (up to `context` of them). Where a free run reaches the clip's end (a key at 95, free to
    107), the held last frame stays what the run ends on. Either way they come out as the
    source, and a sampler that changes nothing still gives back the spline seed."""
    seen = []
    def identity(params, body, root, x, root_given, body_given, key, **kw):
        # the frames past the end the body samples: given to the root stage, not to the body
        jax.debug.callback(lambda k, p: seen.append((np.asarray(k), np.asarray(p))), body_given, root_given & ~body_given)
        return x

    monkeypatch.setattr(sampling, "infill_window", identity)
    m = _walk(frames=100)
    n = 128
    padded = Motion(jnp.concatenate([m.root, jnp.repeat(m.root[-1:], n - 100, 0)]),
                    jnp.concatenate([m.rotations, jnp.repeat(m.rotations[-1:], n - 100, 0)]), 30.0)
    p = _problem(padded, (key_frame,))
    p = p.replace(free=p.free & (jnp.arange(n) < 100), padding=jnp.arange(n) >= 100)
    out = _tiny_infiller(foot_lock=False)(p, jax.random.key(0))
    assert seen, "no window was sampled"
    assert not any((known_frames & padding).any() for known_frames, padding in seen)
    assert any(padding.any() for _, padding in seen) == sampled  # the last window runs past the clip's end
    assert all(padding.sum() <= 16 for _, padding in seen)  # the held frames beyond `context` are its known edge
    np.testing.assert_array_equal(np.asarray(out.root)[100:], np.asarray(padded.root)[100:])
    np.testing.assert_allclose(joint_positions(out)[:100], joint_positions(spline_infill(p))[:100], atol=2e-5)


def test_the_tail_past_a_known_last_frame_is_given_to_the_root_and_sampled_by_the_body(monkeypatch):
    """`Frames`: the first `context` frames past a clip that ends on a known frame are the tail
    (given to the root stage, not to the body); none where a free run reaches the end; and
    `infill_window` hands each stage its frames."""
    t = jnp.arange(WINDOW)
    padding = t >= 40
    ends_known = D.Frames.of((t >= 20) & (t < 30), padding, 16)
    np.testing.assert_array_equal(ends_known.tail, (t >= 40) & (t < 56))
    ends_free = D.Frames.of((t >= 20) & (t < 40), padding, 16)
    assert not ends_free.tail.any()
    done = ~ends_known.free
    root_given, body_given = ends_known.given(done)
    np.testing.assert_array_equal(root_given, done)
    np.testing.assert_array_equal(body_given, done & ~ends_known.tail)

    masks = {}
    def root_stage(params, config, known, known_frames, **kw):
        masks["root"] = known_frames
        return known

    def body_stage(params, config, known, mask, seed, key, **kw):
        masks["body"] = mask
        return known

    monkeypatch.setattr(sampling, "infill_root", root_stage)
    monkeypatch.setattr(sampling, "sample_body", body_stage)
    sampling.infill_window({"root": None, "body": None}, TINY, TINY_ROOT, jnp.zeros((WINDOW, FEATURE_DIM)), root_given, body_given,
                           jax.random.key(0), sampler=Sampler(steps=2))
    np.testing.assert_array_equal(masks["root"], root_given)
    body = ~jnp.asarray(ROOT_FEATURES)
    np.testing.assert_array_equal(np.asarray(masks["body"])[:, body].any(axis=1), body_given)


# --------------------------------------------------------------------------- sampler


def test_the_root_stage_with_positions_steps_along_its_warped_path():
    """A root model with the position channels: the body channels are kept, and so are the root
    channels of the known frames, but for the velocity of a known frame after a free one; the
    velocities step along the position it predicted, warped through the known frames' positions
    (which it read), so the path decodes to that position on every frame and lands on the known
    frames after the gap, whatever the seed held in it."""
    from meojax.infill import sampling
    from meojax.infill.features import root_offset_target, root_path, velocity_from_position, with_root_position

    m = _walk(frames=WINDOW)
    norm = Normalizer.fit([np.asarray(encode(m))])
    truth = norm.normalize(encode(m))
    # a seed off the motion's path in the gap, on it elsewhere: its step into frame 46 is wrong
    known = norm.normalize(encode(m.replace(root=m.root.at[16:46].add(jnp.array([0.3, 0.0, -0.2])))))
    known_frames = jnp.zeros(WINDOW, bool).at[:16].set(True).at[46:].set(True)
    params = init_params(TINY_ROOT, jax.random.key(3))
    out = np.asarray(sampling.infill_root(params, TINY_ROOT, known, known_frames, sampler=Sampler(smooth=0.0, mirror=False), normalizer=norm))
    kept = np.asarray(known_frames).copy()
    kept[46] = False
    np.testing.assert_array_equal(out[kept], np.asarray(known)[kept])
    not_velocity = np.ones(FEATURE_DIM, bool)
    not_velocity[SLICES["root_velocity"]] = False
    np.testing.assert_array_equal(out[46, not_velocity], np.asarray(known)[46, not_velocity])
    np.testing.assert_array_equal(out[:, ~ROOT_FEATURES], np.asarray(known)[:, ~ROOT_FEATURES])
    x = with_root_position(known, norm)
    pred = root_path(sampling.root_prediction(params, Denoiser(TINY_ROOT), x, known_frames), x, known_frames)
    path = np.asarray(sampling._meet_context(pred, x, known_frames[:, None], 0.0)[:, ROOT_POSITION])
    decoded = np.cumsum(np.asarray(norm.denormalize(jnp.asarray(out)))[:, SLICES["root_velocity"]], axis=0)
    np.testing.assert_allclose(decoded, path, atol=1e-4)
    truth_path = np.asarray(with_root_position(truth, norm)[:, ROOT_POSITION])
    np.testing.assert_allclose(decoded[46:], truth_path[46:], atol=1e-4)
    # the conversions are each other's inverses: positions and velocities, offsets and positions
    np.testing.assert_allclose(np.asarray(velocity_from_position(x, norm)), np.asarray(known), atol=1e-4)  # float32 sums
    np.testing.assert_allclose(np.asarray(root_path(root_offset_target(x, known_frames), x, known_frames)), np.asarray(x), atol=1e-5)
    np.testing.assert_array_equal(np.asarray(root_offset_target(x, known_frames))[known_frames][:, ROOT_POSITION], 0.0)


def test_mirror_averaging_makes_each_stage_mirror_equivariant():
    """With `mirror`, an (untrained, lopsided) model's root stage and body prediction for a
    mirrored window are the mirror images of those for the window; without it they are not."""
    m = _walk(frames=WINDOW)
    windows = [np.asarray(encode(m)), np.asarray(encode(mj.motion.mirror(m)))]
    norm = Normalizer.fit(windows)  # over windows and their mirror images, as the trainer's
    x = norm.normalize(encode(m))
    flip = lambda a: sampling.mirror_normalised(a, norm)  # noqa: E731
    np.testing.assert_allclose(flip(flip(x)), x, atol=1e-5)
    known_frames = jnp.zeros(WINDOW, bool).at[:16].set(True).at[46:].set(True)
    root_params = init_params(TINY_ROOT, jax.random.key(3))

    def root(a, mirror):
        return sampling.infill_root(root_params, TINY_ROOT, a, known_frames, sampler=Sampler(smooth=0.0, mirror=mirror), normalizer=norm)

    np.testing.assert_allclose(root(flip(x), True), flip(root(x, True)), atol=1e-4)
    assert np.abs(root(flip(x), False) - flip(root(x, False))).max() > 1e-2
    body_params = init_params(TINY, jax.random.key(4))
    mask = jnp.broadcast_to(known_frames[:, None], x.shape) | jnp.asarray(ROOT_FEATURES)[None, :]

    def body(a, mirror):
        fn = lambda b, c, k: Denoiser(TINY).apply({"params": body_params}, b, jnp.int32(20), c, k)  # noqa: E731
        return sampling._predict(fn, (a, a * mask), mask, norm if mirror else None)

    np.testing.assert_allclose(body(flip(x), True), flip(body(x, True)), atol=1e-4)
    assert np.abs(body(flip(x), False) - flip(body(x, False))).max() > 1e-2


def test_ddim_timesteps():
    np.testing.assert_array_equal(ddim_timesteps(1000, 1), [999])
    ts = np.asarray(ddim_timesteps(1000, 10))
    assert ts[0] == 999 and ts[-1] == 0 and (np.diff(ts) < 0).all()
    assert len(np.unique(ddim_timesteps(1000, 1000))) == 1000
    with pytest.raises(ValueError):
        ddim_timesteps(1000, 0)


def _smooth_window():
    t = jnp.arange(WINDOW, dtype=jnp.float32)[:, None]
    return jnp.sin(t / 9.0 + jnp.arange(5.0)) + 0.002 * t**2 / WINDOW


_KF = jnp.ones(WINDOW, bool).at[20:45].set(False).at[32].set(True)


def test_warp_leaves_a_prediction_that_meets_its_context_alone():
    truth = _smooth_window()
    out = warp_to_known(truth, truth, _KF)
    assert float(jnp.abs(out - truth).max()) < 2e-3  # second-order exact: only the third derivative shows


def test_warp_removes_steps_and_kinks_at_the_seams():
    truth = _smooth_window()
    off = truth + jnp.where(_KF[:, None], 0.0, 0.5) + jnp.where(_KF[:, None], 0.0, 0.02 * jnp.arange(WINDOW)[:, None])
    out = np.asarray(jnp.where(_KF[:, None], truth, warp_to_known(off, truth, _KF)))
    steps, true_steps = np.abs(np.diff(out, axis=0)), np.abs(np.diff(np.asarray(truth), axis=0))
    assert np.abs(np.asarray(off) - np.asarray(truth)).max() > 0.5
    # without the warp the seams step by 0.5 to 1.0; with it, a step is at most the slope that
    # spreading a miss of 1.0 over the 12 frames of a half-run takes
    assert (steps - true_steps).max() < 0.1


def test_smooth_in_time_keeps_lines_and_damps_white_noise():
    t = jnp.arange(WINDOW, dtype=jnp.float32)[:, None]
    line = 0.3 * t - 2.0 + jnp.arange(3.0)
    np.testing.assert_array_equal(smooth_in_time(line, 0.0), line)
    inner = slice(3, WINDOW - 3)  # 3 sigma from the ends, where the ends are repeated
    np.testing.assert_allclose(smooth_in_time(line, 1.0)[inner], line[inner], atol=1e-5)
    np.testing.assert_allclose(smooth_in_time(jnp.full((WINDOW, 2), 4.0), 1.5), 4.0, rtol=1e-6)
    noise = jax.random.normal(jax.random.key(0), (4096, 8))
    w = np.exp(-0.5 * (np.arange(-3, 4) / 1.0) ** 2)
    w /= w.sum()
    # a linear filter scales white noise's variance by the sum of its squared weights (0.28 here)
    assert float(jnp.var(smooth_in_time(noise, 1.0)[3:-3])) == pytest.approx(float((w**2).sum()), rel=0.05)


@pytest.mark.parametrize("steps,eta,smooth", [(4, 0.0, 0.0), (4, 0.0, D.DEFAULT_SMOOTH), (50, 1.0, 0.0)])
def test_sample_body_keeps_known_entries(steps, eta, smooth):
    params = init_params(TINY, jax.random.key(0))
    known = jax.random.normal(jax.random.key(1), (WINDOW, FEATURE_DIM))
    mask = jnp.zeros((WINDOW, FEATURE_DIM), bool).at[:10].set(True).at[:, jnp.asarray(ROOT_FEATURES)].set(True)
    sampler = Sampler(steps=steps, eta=eta, smooth=smooth, mirror=False)
    out = jax.jit(lambda k: sample_body(params, TINY, known, mask, known, k, sampler=sampler))(jax.random.key(2))
    np.testing.assert_array_equal(np.asarray(out)[np.asarray(mask)], np.asarray(known)[np.asarray(mask)])
    assert np.isfinite(np.asarray(out)).all() and not np.allclose(np.asarray(out)[~np.asarray(mask)], np.asarray(known)[~np.asarray(mask)])


def test_the_filter_takes_out_the_samples_jitter_and_keeps_the_known_frames():
    """With the filter, the free frames of an (untrained, so rough) model's sample lose their fast
    part, the known frames come back exact, and the free frames still run into them."""
    params = init_params(TINY, jax.random.key(0))
    t = jnp.arange(WINDOW, dtype=jnp.float32)[:, None]
    known = 0.5 * jnp.sin(2 * jnp.pi * t / 40.0) * jnp.ones((1, FEATURE_DIM))
    mask = jnp.zeros((WINDOW, FEATURE_DIM), bool).at[:12].set(True).at[-12:].set(True)
    free = ~np.asarray(mask.all(axis=-1))

    def sample(smooth):
        return np.asarray(sample_body(params, TINY, known, mask, known, jax.random.key(2), sampler=Sampler(steps=4, smooth=smooth, mirror=False)))

    def fast(x):  # energy of third differences along time
        return float((np.diff(x, n=3, axis=0) ** 2).mean())

    raw, filtered = sample(0.0), sample(D.DEFAULT_SMOOTH)
    assert fast(filtered[free]) < 0.2 * fast(raw[free])
    np.testing.assert_array_equal(filtered[np.asarray(mask)], np.asarray(known)[np.asarray(mask)])
    seam = np.abs(filtered[12] - filtered[11]).max()
    assert seam < np.abs(raw[12] - raw[11]).max() + 1e-6 and seam < 0.5


# --------------------------------------------------------------------------- names, weights, training


def test_infill_names():
    inf = D.from_name("diffusion")
    assert inf.sampler == Sampler() and inf.sampler.two_stage and inf.sampler.mirror and inf.sampler.eta == 0.0
    assert inf.sampler.steps == D.DEFAULT_STEPS and inf.sampler.smooth == D.DEFAULT_SMOOTH
    assert not D.from_name("diffusion-single").sampler.two_stage
    paper = D.from_name("diffusion:1000").sampler
    assert paper.steps == 1000 and paper.eta == 1.0
    raw = D.from_name("diffusion-single-unfiltered:5").sampler
    assert raw.smooth == 0.0 and not raw.two_stage and raw.steps == 5 and D.from_name("diffusion-unfiltered").sampler.two_stage
    tuned = D.from_name("diffusion:20:smooth=1.5:foot_lock=0")
    assert tuned.sampler.steps == 20 and tuned.sampler.smooth == 1.5 and not tuned.foot_lock and D.from_name("diffusion").foot_lock
    assert D.from_name("diffusion:foot_ease=3").foot_ease == 3 and D.from_name("diffusion").foot_ease == D.EASE_FRAMES
    assert not D.from_name("diffusion:mirror=0").sampler.mirror and D.from_name("diffusion:mirror=1").sampler.mirror
    for bad in ("diffusion:0", "diffusion:x", "diffusion:1001", "difusion", "diffusion-unfiltered-single", "diffusion:smooth=a",
                "diffusion:width=3", "diffusion:smooth=nan", "diffusion:smooth=-1", "diffusion:blend=2", "diffusion:foot_ease=-1",
                "diffusion:foot_ease=1.5", "diffusion:foot_lock=2", "diffusion:mirror=2"):
        with pytest.raises(MeojaxError):
            D.from_name(bad)


def test_infill_names_take_exported_weights(tmp_path):
    """`--weights DIR` (edit, eval): the diffusion engines load DIR's weights; other engines refuse it."""
    from meojax.cli.main import infill_option

    params = {"body": init_params(TINY, jax.random.key(0)), "root": init_params(TINY, jax.random.key(1))}
    checkpoint.save(tmp_path, params, Normalizer(jnp.zeros(FEATURE_DIM), jnp.ones(FEATURE_DIM)), TINY, TINY, {"steps": 1})
    inf = infill_option("diffusion-single:7", str(tmp_path))
    assert inf.body == TINY and inf.sampler.steps == 7 and not inf.sampler.two_stage
    np.testing.assert_array_equal(jax.tree.leaves(inf.params)[0], jax.tree.leaves(params)[0])
    assert infill_option("spline", None) == "spline"
    with pytest.raises(MeojaxError, match="--weights is for the diffusion engines"):
        infill_option("spline", str(tmp_path))
    with pytest.raises(MeojaxError, match="no infill weights in"):
        infill_option("diffusion", str(tmp_path / "nothing"))


def test_shipped_weights_are_small_and_documented():
    files = list(checkpoint.WEIGHTS_DIR.iterdir())
    assert sum(f.stat().st_size for f in files) <= 25 * 2**20
    assert (checkpoint.WEIGHTS_DIR / "MODEL_CARD.md").exists()
    w = checkpoint.load()
    assert w.meta["steps"] > 0 and np.isfinite(np.asarray(w.normalizer.std)).all()


def test_edits_default_to_the_spline_and_ask_for_the_shipped_model_by_name():
    m = _walk()
    prog = "load motion_0\nlet k = when left_wrist highest\nrotate left_elbow flex a_lot at k\nsave motion_1\n"
    d = mj.apply(prog, m, infill="diffusion", seed=0)
    s = mj.apply(prog, m, infill="spline")
    np.testing.assert_array_equal(np.asarray(mj.apply(prog, m).motion.rotations), np.asarray(s.motion.rotations))
    assert d.keyframes == s.keyframes
    k = d.keyframes[0]
    np.testing.assert_allclose(d.motion.rotations[k], s.motion.rotations[k], atol=1e-6)  # same keyframe
    assert not np.allclose(np.asarray(d.motion.rotations), np.asarray(s.motion.rotations))  # other infill
    again = mj.apply(prog, m, infill="diffusion", seed=0)
    np.testing.assert_array_equal(np.asarray(again.motion.rotations), np.asarray(d.motion.rotations))


def test_missing_weights_say_what_to_do(tmp_path):
    with pytest.raises(MeojaxError, match="train_infill"):
        checkpoint.load(tmp_path)


def _tiny_run(tmp_path, **settings):
    """A `RunConfig` for tiny models on a three-clip dataset (two training clips, one validation)
    written into tmp_path."""
    from meojax.infill.trainer import RunConfig
    from meojax.io.dataset import MotionDataset

    m = _walk(frames=200)
    n = m.num_frames
    ds = MotionDataset(np.concatenate([np.asarray(m.root)] * 3), np.concatenate([np.asarray(m.rotations)] * 3),
                       np.arange(4) * n, ("a", "b", "c"), ("", "", ""), np.array([False, False, True]), 30.0)
    ds.save(tmp_path / "ds.npz")
    return RunConfig(**{"dataset": tmp_path / "ds.npz", "batch_size": 4, "body_width": 32, "body_depth": 1, "root_width": 32,
                        "root_depth": 1, "eval_every": 2, "validation_windows": 8, **settings})


def test_a_run_exports_into_the_package_only_from_the_default_folder():
    from meojax.infill.trainer import RunConfig, add_arguments, config_from_args

    assert RunConfig().export_dir == checkpoint.WEIGHTS_DIR
    assert RunConfig(out=Path("cache/infill-wide")).export_dir == Path("cache/infill-wide/weights")
    assert RunConfig(out=Path("cache/infill-wide"), export_to=checkpoint.WEIGHTS_DIR).export_dir == checkpoint.WEIGHTS_DIR
    ap = argparse.ArgumentParser()
    add_arguments(ap)
    assert config_from_args(ap.parse_args([])).export_to is None
    assert config_from_args(ap.parse_args(["--export-to", "w", "--out", "r"])).export_dir == Path("w")

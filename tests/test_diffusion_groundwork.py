"""Groundwork for the diffusion infiller: features round trip, denoiser shapes, one training step."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import meojax as mj
from meojax.infill import features as F
from meojax.infill import model as M
from meojax.infill import training as TR
from meojax.kinematics import joint_positions
from meojax.motion import resample

from _shared import need_data

TINY = M.ModelConfig(window=16, width=32, depth=2, heads=2, num_steps=50)


def _walk():
    need_data("deepmimic")
    m = mj.load("deepmimic:walk")
    return resample(m, F.FEATURE_FPS) if m.fps != F.FEATURE_FPS else m


def test_round_trip_reproduces_joint_positions():
    m = _walk()
    f = jax.jit(F.encode)(m)
    assert f.shape == (m.num_frames, F.FEATURE_DIM) and bool(jnp.isfinite(f).all())
    back = jax.jit(F.decode)(f, *F.start_of(m))
    assert np.abs(joint_positions(back) - joint_positions(m)).max() < 1e-3
    # the window frame: frame 0 over the origin facing +Z carries no world position or heading
    np.testing.assert_allclose(f[0, F.SLICES["root_velocity"]], 0.0)
    np.testing.assert_allclose(f[0, F.SLICES["heading"]], [0.0, 1.0], atol=1e-6)


def test_decode_places_window_where_asked_and_vmaps():
    m = _walk()[:16]
    f = F.encode(m)
    moved = F.decode(f, jnp.array([1.0, -2.0]), jnp.float32(0.7))
    np.testing.assert_allclose(moved.root[0, [0, 2]], [1.0, -2.0], atol=1e-6)
    np.testing.assert_allclose(mj.motion.facing_angle(moved)[0], 0.7, atol=1e-4)
    batch = jax.tree.map(lambda a: jnp.stack([a, a]), m)
    assert jax.vmap(F.encode)(batch).shape == (2, 16, F.FEATURE_DIM)


def test_normalizer_standardises():
    x = np.random.default_rng(0).normal(3.0, 2.0, (50, 8, F.FEATURE_DIM))
    n = F.Normalizer.fit(iter(x))
    z = n.normalize(jnp.asarray(x, jnp.float32))
    np.testing.assert_allclose(z.reshape(-1, F.FEATURE_DIM).mean(0), 0.0, atol=1e-3)
    np.testing.assert_allclose(z.reshape(-1, F.FEATURE_DIM).std(0), 1.0, atol=1e-3)
    np.testing.assert_allclose(n.denormalize(z), x, atol=1e-4)


def test_cosine_schedule_decreases():
    a = M.cosine_schedule(100)
    assert a.shape == (100,) and bool((jnp.diff(a) < 0).all()) and 0 < float(a[-1]) < 1e-3 < float(a[0]) <= 1


def test_denoiser_shapes_jit_vmap():
    params = M.init_params(TINY, jax.random.key(0))
    assert M.parameter_count(params) > 0
    net = M.Denoiser(TINY)
    x = jnp.ones((TINY.window, F.FEATURE_DIM))
    apply = jax.jit(lambda p, x, t: net.apply({"params": p}, x, t, x, jnp.ones((TINY.window, 1))))
    assert apply(params, x, jnp.int32(3)).shape == x.shape
    out = jax.vmap(lambda x, t: net.apply({"params": params}, x, t, x, jnp.zeros_like(x)))(jnp.stack([x, -x]), jnp.array([1, 7]))
    assert out.shape == (2,) + x.shape and bool(jnp.isfinite(out).all())


@pytest.mark.parametrize("t", [0, 20, 49])
def test_preconditioning_is_the_skip_around_the_same_network(t):
    """Oracle: the preconditioned model is sqrt(a_t) x_t + sqrt(1 - a_t) F with F the plain model's
    output on the same parameters, and it returns the known entries as given."""
    params = M.init_params(TINY, jax.random.key(0))
    k_x, k_m = jax.random.split(jax.random.key(1))
    x = jax.random.normal(k_x, (TINY.window, F.FEATURE_DIM))
    mask = jax.random.bernoulli(k_m, 0.3, x.shape).astype(x.dtype)
    plain = M.Denoiser(TINY).apply({"params": params}, x, jnp.int32(t), x * mask, mask)
    pre = M.Denoiser(dataclasses.replace(TINY, precondition=True)).apply({"params": params}, x, jnp.int32(t), x * mask, mask)
    a = M.cosine_schedule(TINY.num_steps)[t]
    expected = jnp.where(mask > 0, x, jnp.sqrt(a) * x + jnp.sqrt(1 - a) * plain)
    np.testing.assert_allclose(pre, expected, atol=1e-5)
    if t == 0:  # the skip copies a nearly clean input
        np.testing.assert_allclose(pre, x, atol=0.05 * float(jnp.abs(plain).max()))


def test_random_mask_keeps_edges_and_masks_something():
    cfg = TR.TrainConfig(min_margin=2, max_margin=4, edge_context=2)
    masks = jax.vmap(lambda k: TR.random_mask(k, cfg, 16, F.FEATURE_DIM))(jax.random.split(jax.random.key(1), 32))
    assert masks.shape == (32, 16, F.FEATURE_DIM)
    assert bool(masks[:, :2].all()) and bool(masks[:, -2:].all())
    assert bool((~masks).any(axis=(1, 2)).all())


def test_one_training_step_runs():
    """Both models learn: one step changes their parameters and EMAs, and the losses are finite."""
    cfg = TR.TrainConfig(batch_size=4, warmup_steps=1, total_steps=10, min_margin=2, max_margin=4, edge_context=2)
    state = TR.init_state(cfg, TINY, TINY, jax.random.key(0))
    norm = F.Normalizer(jnp.zeros(F.FEATURE_DIM), jnp.ones(F.FEATURE_DIM))
    step = jax.jit(TR.make_train_step(cfg, TINY, TINY, norm))
    m = _walk()[: TINY.window]
    root, rotations = jnp.stack([m.root] * cfg.batch_size), jnp.stack([m.rotations] * cfg.batch_size)
    new, metrics = step(state, root, rotations, jax.random.key(2))
    new, metrics = step(new, root, rotations, jax.random.key(3))  # the first step has learning rate 0 (warm-up)
    assert np.isfinite(float(metrics["body_loss"])) and np.isfinite(float(metrics["root_loss"])) and int(new.step) == 2
    for tree in ("params", "ema_params"):
        changed = jax.tree.map(lambda a, b: bool(jnp.any(a != b)), getattr(state, tree), getattr(new, tree))
        assert all(any(jax.tree_util.tree_leaves(changed[m])) for m in TR.MODELS)


def test_smoothness_loss_charges_jitter_not_a_slow_error():
    """Laws of the velocity and acceleration terms: zero for a perfect prediction, unchanged by a
    constant offset, and an alternating error costs far more than a slow one with the same x_0
    loss; spans of known frames do not count, and zero weights give zero."""
    cfg = TR.TrainConfig(velocity_weight=1.0, acceleration_weight=2.0, known_weight=0.0)
    T, D = 32, 5
    x0 = jax.random.normal(jax.random.key(0), (T, D))
    unknown = jnp.zeros((T, 1), bool)
    loss = lambda pred, mask=unknown: float(TR.smoothness_loss(pred, x0, mask, cfg))
    t = jnp.arange(T, dtype=jnp.float32)[:, None]
    jitter = 0.1 * jnp.where(t % 2 == 0, 1.0, -1.0) * jnp.ones((1, D))
    slow = 0.1 * jnp.sin(2 * jnp.pi * t / T) * jnp.sqrt(2.0) * jnp.ones((1, D))  # same mean square
    assert loss(x0) == 0.0 and loss(x0 + 0.3) < 1e-10
    np.testing.assert_allclose(float(jnp.mean(jitter**2)), float(jnp.mean(slow**2)), rtol=1e-2)
    assert loss(x0 + jitter) > 50 * loss(x0 + slow)
    half = jnp.arange(T)[:, None] < T // 2  # known (weight 0): jitter there costs nothing
    assert loss(x0 + jitter * ~half, half) == pytest.approx(loss(x0 + jitter, half), rel=0.2)
    assert loss(x0 + jitter * half, half) < 0.2 * loss(x0 + jitter, half)
    off = TR.TrainConfig()
    assert float(TR.smoothness_loss(x0 + jitter, x0, unknown, off)) == 0.0


def test_mirror_augmentation_mirrors():
    m = _walk()[:16]
    plain = TR.raw_features(m.root, m.rotations, jnp.bool_(False))
    flipped = TR.raw_features(m.root, m.rotations, jnp.bool_(True))
    np.testing.assert_allclose(flipped, F.encode(mj.motion.mirror(m)), atol=1e-5)
    assert not np.allclose(plain, flipped)


def test_mirror_features_is_the_mirror_image_in_feature_space():
    """encode and mirror commute through `mirror_features`, an involution that moves every
    channel (position channels included), on a walk whose contacts change."""
    m = _walk()[:40]
    f = F.encode(m)
    np.testing.assert_allclose(F.mirror_features(f), F.encode(mj.motion.mirror(m)), atol=1e-5)
    np.testing.assert_array_equal(F.mirror_features(F.mirror_features(f)), f)
    x = jnp.concatenate([f, jnp.ones((len(f), 2))], -1)
    np.testing.assert_array_equal(F.mirror_features(x)[:, F.ROOT_POSITION], np.tile([-1.0, 1.0], (len(f), 1)))
    assert sorted(F.MIRROR_PERM) == list(range(F.FEATURE_DIM)) and not np.allclose(F.mirror_features(f), f)


def test_contacts_see_planted_feet():
    """A walk plants each foot on some frames and lifts it on others (ankles included)."""
    c = np.asarray(F.foot_contacts(_walk()))
    assert ((c > 0).mean(axis=0) > 0.1).all() and ((c == 0).mean(axis=0) > 0.1).all()

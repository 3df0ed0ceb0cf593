"""Training the infill models: a run in parts, fine-tunes from checkpoints and exported weights,
gap masks, the geometric losses, and the same run over two processes (`jax.distributed`, on the CPU)."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import meojax.infill.diffusion as D
from meojax.errors import MeojaxError
from meojax.infill import checkpoint
from meojax.infill import features as F
from meojax.infill import training as TR
from meojax.infill.trainer import RunConfig, _settings_match, run
from meojax.kinematics import joint_positions

from _shared import xla_flags
from test_diffusion import _tiny_run, _walk


def test_gap_masks_are_one_run_between_known_edges():
    cfg = TR.TrainConfig(gap_prob=1.0, max_gap=20, edge_context=3)
    known = np.asarray(jax.vmap(lambda k: TR.random_known_frames(k, cfg, 32))(jax.random.split(jax.random.key(0), 256)))
    lengths = []
    for row in known:
        free = np.flatnonzero(~row)
        assert len(free) >= 1 and np.all(np.diff(free) == 1), "exactly one contiguous run of unknown frames"
        assert row[:3].all() and row[-3:].all()
        lengths.append(len(free))
    assert min(lengths) == 1 and max(lengths) == 20
    # gap_prob 0 draws the keyframe masks exactly as before the option existed
    base = TR.TrainConfig()
    k = jax.random.key(5)
    mixed = TR.random_known_frames(k, TR.TrainConfig(gap_prob=0.5), 32)
    assert mixed.shape == (32,)
    np.testing.assert_array_equal(TR.random_known_frames(k, base, 32), TR._keyframe_known_frames(k, base, 32))


def _features(m):
    x = F.encode(m)
    norm = F.Normalizer.fit([np.asarray(x)])
    return norm.normalize(x), norm


def test_geometric_loss_laws():
    """Zero at the truth; a joint rotated off costs in proportion to how far its children move; the
    root's velocity drifting costs on every later frame; the foot term charges sliding only on the
    truth's planted frames; zero weights give zero."""
    m = _walk(frames=64)
    x0, norm = _features(m)
    on = TR.TrainConfig(position_weight=1.0, foot_weight=1.0)
    loss = lambda pred, cfg=on: float(TR.geometric_loss(pred, x0, norm, cfg))  # noqa: E731
    assert loss(x0) == pytest.approx(0.0, abs=1e-8)
    # the positions are decode's, through forward kinematics
    decoded = F.decode(norm.denormalize(x0), jnp.zeros(2), jnp.zeros(()))
    np.testing.assert_allclose(TR.window_positions(x0, norm) * TR.POSITION_UNIT, joint_positions(decoded), atol=1e-4)
    np.testing.assert_allclose(TR.window_positions(x0, norm, root_only=True)[:, 0] * TR.POSITION_UNIT, decoded.root, atol=1e-5)
    dx = F.SLICES["root_velocity"].start
    drift = x0.at[10, dx].add(0.02 / norm.std[dx])  # 2 cm off on one frame's step
    pos = TR.TrainConfig(position_weight=1.0)
    # every later frame is 2 cm (0.2 units) off: 54 of 64 frames, 22 joints, 0.04 each
    assert loss(drift, pos) == pytest.approx(54 / 64 * 0.04, rel=1e-3)
    root_path = lambda pred: float(TR.geometric_loss(pred, x0, norm, on, root_only=True))  # noqa: E731
    assert root_path(drift) == pytest.approx(54 / 64 * 0.04, rel=1e-3)  # the pelvis alone: the same drift
    planted = np.asarray(norm.denormalize(x0)[:, F.SLICES["contacts"]] > 0.5)
    assert planted.any() and (~planted).any()
    slide = x0.at[:, dx].add(0.01 / norm.std[dx])  # the whole body slides 1 cm a frame: the feet too
    foot = TR.TrainConfig(foot_weight=1.0)
    assert loss(slide, foot) > 0.005
    assert float(TR.geometric_loss(slide, x0.at[:, F.SLICES["contacts"]].set(-10.0), norm, foot)) == 0.0
    assert float(TR.geometric_loss(slide, x0, norm, TR.TrainConfig())) == 0.0


@pytest.fixture(scope="module")
def base_run(tmp_path_factory):
    """The first two steps of a four-step run of tiny models (`stop_after`), checkpointed and
    exported (shared: each new training program costs its compilation)."""
    d = tmp_path_factory.mktemp("base")
    cfg = _tiny_run(d, out=d / "run", export_to=d / "weights", steps=4, stop_after=2)
    run(cfg)
    return cfg


def _steps(run_dir: Path) -> list[int]:
    return [h["step"] for h in json.loads((run_dir / "history.json").read_text())]


def test_a_run_in_two_parts_is_the_run_in_one(tmp_path, base_run):
    """`stop_after` checkpoints and exports; the same command resumes on the same schedule, to the
    same weights as the run without a stop; the exported weights are what the engine loads; other
    shapes are refused."""
    assert _steps(base_run.out) == [2] and (base_run.out / "loss_curves.png").stat().st_size > 0
    assert json.loads((base_run.export_to / "infill.json").read_text())["steps"] == 2
    parts = RunConfig(**{**base_run.__dict__, "out": tmp_path / "parts", "export_to": tmp_path / "w_parts", "stop_after": 0})
    shutil.copytree(base_run.out, parts.out)  # a copy: the other tests start from the base as it is
    run(parts)
    assert _steps(parts.out) == [2, 4]
    whole = RunConfig(**{**parts.__dict__, "out": tmp_path / "whole", "export_to": tmp_path / "w_whole"})
    run(whole)
    assert _steps(whole.out) == [2, 4]
    w_parts, w_whole = (checkpoint.read_msgpack((d / "infill.msgpack").read_bytes()) for d in (parts.export_to, whole.export_to))
    jax.tree.map(lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-7), w_parts, w_whole)
    inf = D.DiffusionInfill.load(parts.export_to, steps=2)  # what `infill=` names and the engine run
    assert inf.body.width == 32
    jax.tree.map(lambda a, b: np.testing.assert_array_equal(np.asarray(a), b), inf.params, w_parts["params"])
    with pytest.raises(MeojaxError, match="other settings"):
        run(RunConfig(**{**parts.__dict__, "body_width": 64, "steps": 8}))


def test_a_fine_tune_starts_from_a_checkpoint_or_exported_weights(tmp_path, base_run):
    """`init_from`: the weights, step count and history of the base run (a checkpoint) or its
    exported EMA weights, a fresh optimiser and the fine-tuning terms (smoothness, gap masks, the
    geometric losses); it resumes as its own run, and refuses a
    step count it has passed or models of other shapes (another output parameterisation is allowed)."""
    tune = RunConfig(**{**base_run.__dict__, "out": tmp_path / "tune", "export_to": tmp_path / "w1", "steps": 8, "stop_after": 2,
                        "warmup_steps": 1, "velocity_weight": 1.0, "acceleration_weight": 2.0, "gap_prob": 0.5,
                        "position_weight": 1.0, "foot_weight": 1.0, "init_from": str(base_run.out / "checkpoint.msgpack")})
    run(tune)
    history = json.loads((tune.out / "history.json").read_text())
    assert [h["step"] for h in history] == [2, 4]
    assert history[0]["val_body_smooth"] == 0.0 and history[1]["val_body_smooth"] > 0.0
    assert history[1]["val_body_geometry"] > 0.0 and history[1]["val_root_geometry"] > 0.0
    meta = json.loads((tune.export_to / "infill.json").read_text())
    assert meta["steps"] == 4 and meta["fine_tuned_from_step"] == 2
    assert meta["train"]["velocity_weight"] == 1.0 and meta["train"]["gap_prob"] == 0.5
    run(RunConfig(**{**tune.__dict__, "stop_after": 0}))  # resumes the fine-tune at step 4 (the same program: nothing recompiles)
    assert _steps(tune.out) == [2, 4, 6, 8]
    # from exported weights: no history comes with them
    from_weights = RunConfig(**{**tune.__dict__, "out": tmp_path / "from_w", "export_to": tmp_path / "w2",
                                "init_from": str(base_run.export_to)})
    run(from_weights)
    assert _steps(from_weights.out) == [4]
    assert json.loads((from_weights.export_to / "infill.json").read_text())["fine_tuned_from_step"] == 2
    with pytest.raises(MeojaxError, match="not past"):
        run(RunConfig(**{**tune.__dict__, "out": tmp_path / "again", "steps": 2}))
    with pytest.raises(MeojaxError, match="other shapes"):
        run(RunConfig(**{**tune.__dict__, "out": tmp_path / "wide", "body_width": 64}))
    with pytest.raises(MeojaxError, match="other shapes"):
        run(RunConfig(**{**tune.__dict__, "out": tmp_path / "deep", "body_depth": tune.body_depth + 1}))
    # the same shapes with another output parameterisation may start from it
    # (and a run outside the default folder exports into its own, not over the shipped weights)
    shipped = (checkpoint.WEIGHTS_DIR / "infill.msgpack").read_bytes()
    # (without the fine-tuning terms: one program less to compile, and the terms are not what is tested here)
    run(RunConfig(**{**tune.__dict__, "out": tmp_path / "pre", "export_to": None, "body_precondition": True, "velocity_weight": 0.0,
                     "acceleration_weight": 0.0, "gap_prob": 0.0, "position_weight": 0.0, "foot_weight": 0.0}))
    assert json.loads((tmp_path / "pre" / "weights" / "infill.json").read_text())["body"]["precondition"] is True
    assert (checkpoint.WEIGHTS_DIR / "infill.msgpack").read_bytes() == shipped
    # a checkpoint from before the smoothness terms and preconditioning resumes when they are left off
    old = {"train": {"batch_size": 4}, "body": {"width": 8}, "root": {"width": 8}}
    current = {"train": {"batch_size": 4, "velocity_weight": 0.0}, "body": {"width": 8, "precondition": False},
               "root": {"width": 8, "precondition": False}, "init_from": ""}
    assert _settings_match(old, current)
    assert not _settings_match(old, {**current, "train": {"batch_size": 4, "velocity_weight": 1.0}})
    assert not _settings_match(old, {**current, "body": {"width": 8, "precondition": True}})


def test_widening_a_root_model_keeps_what_it_computes():
    """`widen_root`: a root model without the position channels, widened, predicts the same root
    channels whatever the positions say, and predicts positions of zero, until it is trained."""
    from meojax.infill.model import Denoiser, ModelConfig, init_params

    old = ModelConfig(width=32, depth=1, heads=2, num_steps=50)
    new = ModelConfig(**{**old.__dict__, "feature_dim": F.ROOT_MODEL_DIM})
    params = init_params(old, jax.random.key(0))
    wide = TR.widen_root(params)
    assert jax.tree.map(jnp.shape, wide) == jax.tree.map(jnp.shape, init_params(new, jax.random.key(1)))
    x = jax.random.normal(jax.random.key(2), (F.WINDOW, F.FEATURE_DIM))
    known = jnp.arange(F.WINDOW) % 3 == 0
    before = TR.root_prediction(params, Denoiser(old), x, known)
    positions = 5 * jax.random.normal(jax.random.key(3), (F.WINDOW, 2))
    after = TR.root_prediction(wide, Denoiser(new), jnp.concatenate([x, positions], -1), known)
    np.testing.assert_allclose(np.asarray(after[:, : F.FEATURE_DIM]), np.asarray(before), rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(np.asarray(after[:, F.ROOT_POSITION]), 0.0)


def test_train_only_one_model_keeps_the_other(tmp_path, base_run):
    """`train_only`: a fine-tune of the root model alone leaves the body's weights exactly as they
    started and records no training figures for it; weights whose root model predates the
    position channels start the fine-tune widened (`widen_root`)."""
    from meojax.infill.model import ModelConfig, init_params

    base = checkpoint.load(base_run.export_to)
    old_root = ModelConfig(**{**base.root.__dict__, "feature_dim": F.FEATURE_DIM})
    checkpoint.save(tmp_path / "old", {"body": base.params["body"], "root": init_params(old_root, jax.random.key(0))},
                    base.normalizer, base.body, old_root, {"steps": 2})
    tune = RunConfig(**{**base_run.__dict__, "out": tmp_path / "tune", "export_to": tmp_path / "w", "steps": 4, "stop_after": 0,
                        "warmup_steps": 1, "train_only": "root", "init_from": str(tmp_path / "old")})
    run(tune)
    out = checkpoint.load(tune.export_to)
    jax.tree.map(lambda a, b: np.testing.assert_array_equal(np.asarray(a), np.asarray(b)), out.params["body"], base.params["body"])
    assert out.root.feature_dim == F.ROOT_MODEL_DIM
    assert out.params["root"]["output_projection"]["bias"].shape == (F.ROOT_MODEL_DIM,)
    assert np.abs(np.asarray(out.params["root"]["output_projection"]["bias"])[F.ROOT_POSITION]).max() > 0  # it learnt
    history = json.loads((tune.out / "history.json").read_text())
    assert history[-1]["train_body_loss"] is None and history[-1]["train_root_loss"] > 0 and history[-1]["val_body_loss"] > 0
    with pytest.raises(MeojaxError, match="--train-only"):
        run(RunConfig(**{**tune.__dict__, "out": tmp_path / "bad", "train_only": "feet"}))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_processes_train_as_one(tmp_path, base_run):
    """Data-parallel over two CPU processes (`--coordinator`, `--num-processes`, `--process-id`):
    the same losses and weights as the run in one process, written once."""
    one = base_run
    settings = {k: str(v) if isinstance(v, Path) else v for k, v in one.__dict__.items()}
    settings |= {"out": str(tmp_path / "two"), "export_to": str(tmp_path / "w2"), "coordinator": f"127.0.0.1:{_free_port()}",
                 "num_processes": 2}
    code = ("import json, logging, sys; from pathlib import Path; from meojax.infill.trainer import RunConfig, run; "
            "logging.basicConfig(stream=sys.stdout, level=logging.INFO, format='%(message)s'); "
            "s = json.loads(sys.argv[1]); s.update({k: Path(s[k]) for k in ('dataset', 'out', 'export_to')}); "
            "run(RunConfig(**s))")
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "XLA_FLAGS": xla_flags()}
    procs = [subprocess.Popen([sys.executable, "-c", code, json.dumps({**settings, "process_id": i})], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for i in range(2)]
    outputs = [p.communicate(timeout=600)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outputs
    assert '"devices": 2, "processes": 2' in outputs[0] and "exported" not in outputs[1]
    h1 = json.loads((one.out / "history.json").read_text())
    h2 = json.loads((tmp_path / "two" / "history.json").read_text())
    for a, b in zip(h1, h2):
        for k in a:
            if k.startswith(("train_", "val_")):
                assert b[k] == pytest.approx(a[k], rel=1e-4, abs=1e-7), k
    w1, w2 = checkpoint.read_msgpack((one.export_to / "infill.msgpack").read_bytes()), \
        checkpoint.read_msgpack((tmp_path / "w2" / "infill.msgpack").read_bytes())
    jax.tree.map(lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6), w1, w2)


def test_the_seeds_a_body_model_is_trained_on():
    """`seed_motion`'s two kinds, on a real walk: each is the truth on the known frames; the
    interpolation is the root's straight line and the joints' SLERP between the known frames
    either side of a run (an oracle written apart); the displacement is smooth, zero with zero slope
    where it leaves the known frames, and moves the free frames."""
    from meojax import rotations as rot

    m = _walk(frames=64)
    t = np.arange(64)
    known = jnp.asarray((t < 20) | (t >= 40) | (t == 30))
    line = TR.interpolated(m, known)
    moved = TR.displaced(m, known, jax.random.key(3))
    for seed in (line, moved):
        np.testing.assert_array_equal(np.asarray(seed.root)[np.asarray(known)], np.asarray(m.root)[np.asarray(known)])
        np.testing.assert_allclose(np.asarray(seed.rotations)[np.asarray(known)], np.asarray(m.rotations)[np.asarray(known)], atol=1e-6)
    for f, (a, b) in ((25, (19, 30)), (35, (30, 40))):
        w = (f - a) / (b - a)
        np.testing.assert_allclose(np.asarray(line.root[f]), np.asarray(m.root[a] * (1 - w) + m.root[b] * w), atol=1e-6)
        qa, qb = np.asarray(m.rotations[a], np.float64), np.asarray(m.rotations[b], np.float64)
        qb = np.where((qa * qb).sum(-1, keepdims=True) < 0, -qb, qb)
        theta = np.arccos(np.clip((qa * qb).sum(-1, keepdims=True), -1, 1))
        mid = np.where(theta < 1e-6, qa, (np.sin((1 - w) * theta) * qa + np.sin(w * theta) * qb) / np.maximum(np.sin(theta), 1e-12))
        np.testing.assert_allclose(np.abs((np.asarray(line.rotations[f]) * mid).sum(-1)), 1.0, atol=1e-5)
    off = np.linalg.norm(np.asarray(moved.root - m.root), axis=-1)
    angle = np.asarray(rot.quat_angle(rot.quat_multiply(moved.rotations, rot.quat_conjugate(m.rotations))))
    assert off.max() > 0.01 and angle.max() > 0.05  # it moves the free frames
    for edge in (20, 29, 31, 39):  # next to a known frame: little off (zero slope there, the anchors 3 or more frames in)
        assert off[edge] < 0.3 * off.max()
    assert np.abs(np.diff(off, 2)).max() < 0.5 * off.max()  # smooth: no jump from frame to frame
    pick = lambda p: TR.seed_motion(m, known, jax.random.key(5), TR.TrainConfig(displaced_prob=p))  # noqa: E731
    np.testing.assert_array_equal(np.asarray(pick(0.0).root), np.asarray(line.root))
    assert not np.array_equal(np.asarray(pick(1.0).root), np.asarray(line.root))


def test_a_body_model_that_reads_the_seed(tmp_path, base_run):
    """`body_seed_input`: a fine-tune from weights without it starts as those weights (the seed's
    input weights zero: `widen_seed` computes what the model did, whatever the seed), learns to read
    the seed, exports weights that load and sample, and a model is given the seed exactly when it
    reads it."""
    from meojax.infill.model import Denoiser

    base = checkpoint.load(base_run.export_to)
    seeded = base.body.__class__(**{**base.body.__dict__, "seed_input": True})
    wide = TR.widen_seed(base.params["body"])
    x = jax.random.normal(jax.random.key(0), (F.WINDOW, F.FEATURE_DIM))
    mask = (jnp.arange(F.WINDOW) % 4 == 0)[:, None]
    before = Denoiser(base.body).apply({"params": base.params["body"]}, x, jnp.int32(3), x * mask, mask)
    after = Denoiser(seeded).apply({"params": wide}, x, jnp.int32(3), x * mask, mask, 7 * x)
    np.testing.assert_allclose(np.asarray(after), np.asarray(before), atol=1e-5)  # (a wider matmul: rounding only)
    with pytest.raises(ValueError, match="seed_input"):
        Denoiser(seeded).apply({"params": wide}, x, jnp.int32(3), x * mask, mask)
    with pytest.raises(ValueError, match="seed_input"):
        Denoiser(base.body).apply({"params": base.params["body"]}, x, jnp.int32(3), x * mask, mask, x)
    tune = RunConfig(**{**base_run.__dict__, "out": tmp_path / "seed", "export_to": tmp_path / "w", "steps": 4, "stop_after": 0,
                        "warmup_steps": 1, "train_only": "body", "body_seed_input": True, "displaced_prob": 0.5,
                        "init_from": str(base_run.export_to)})
    run(tune)
    out = checkpoint.load(tune.export_to)
    assert out.body.seed_input and not out.root.seed_input
    seed_rows = np.asarray(out.params["body"]["input_projection"]["kernel"])[3 * F.FEATURE_DIM:]
    assert seed_rows.shape[0] == F.FEATURE_DIM and np.abs(seed_rows).max() > 0  # it learnt to read the seed
    motion = D.DiffusionInfill.load(tune.export_to, steps=2)(_problem_of(_walk(frames=90)), jax.random.key(0))
    assert np.isfinite(np.asarray(motion.root)).all()
    # weights whose body reads the seed cannot be loaded as one that does not, and the other way round
    checkpoint.save(tmp_path / "bad", out.params, out.normalizer, base.body, out.root, {"steps": 4})
    with pytest.raises(MeojaxError, match="do not fit"):
        checkpoint.load(tmp_path / "bad")


def _problem_of(m):
    from test_diffusion import _problem

    return _problem(m)

"""Training the infill models for in-betweening: gap masks, the geometric losses, fine-tunes from
exported weights, and the same run over two processes (`jax.distributed`, on the CPU)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from meojax.infill import features as F
from meojax.infill import training as TR
from meojax.kinematics import joint_positions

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
    """A two-step run of tiny models, exported (shared: each run costs its compilations)."""
    from meojax.infill.trainer import run

    d = tmp_path_factory.mktemp("base")
    cfg = _tiny_run(d, out=d / "run", export_to=d / "weights", steps=2)
    run(cfg)
    return cfg


def test_fine_tune_from_exported_weights(tmp_path, base_run):
    from meojax.infill.trainer import RunConfig, run

    tune = RunConfig(**{**base_run.__dict__, "out": tmp_path / "tune", "export_to": tmp_path / "w1", "steps": 4,
                        "warmup_steps": 1, "gap_prob": 0.5, "position_weight": 1.0, "foot_weight": 1.0,
                        "init_from": str(base_run.export_to)})
    run(tune)
    history = json.loads((tmp_path / "tune" / "history.json").read_text())
    assert [h["step"] for h in history] == [4]
    assert history[0]["val_body_geometry"] > 0.0 and history[0]["val_root_geometry"] > 0.0
    meta = json.loads((tmp_path / "w1" / "infill.json").read_text())
    assert meta["fine_tuned_from_step"] == 2 and meta["train"]["gap_prob"] == 0.5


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
    code = ("import json, sys; from pathlib import Path; from meojax.infill.trainer import RunConfig, run; "
            "s = json.loads(sys.argv[1]); s.update({k: Path(s[k]) for k in ('dataset', 'out', 'export_to')}); "
            "run(RunConfig(**s))")
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "XLA_FLAGS": ""}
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
    from meojax.infill import checkpoint

    w1, w2 = checkpoint.read_msgpack((one.export_to / "infill.msgpack").read_bytes()), \
        checkpoint.read_msgpack((tmp_path / "w2" / "infill.msgpack").read_bytes())
    jax.tree.map(lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6), w1, w2)

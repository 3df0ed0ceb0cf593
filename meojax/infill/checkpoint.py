"""The shipped infill weights: both models' parameters, the feature normaliser, their shapes.

`WEIGHTS_DIR` holds `infill.msgpack` (the EMA parameters of the body and root models and the
normaliser, float32) and `infill.json` (the model configs and how they were trained), written by
`experiments/train_infill.py`; `MODEL_CARD.md` beside them says what they are.
"""

from __future__ import annotations

import dataclasses
import json
from functools import lru_cache
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import MeojaxError
from ..io.atomic import atomic_write_bytes
from .features import Normalizer
from .config import ModelConfig

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
FORMAT_VERSION = 1


@dataclasses.dataclass(frozen=True)
class InfillWeights:
    body: ModelConfig
    root: ModelConfig
    params: dict
    """{"body": ..., "root": ...} parameter trees."""
    normalizer: Normalizer
    meta: dict
    """How they were trained (steps, losses, data), from `infill.json`."""


def save(directory: Path, params: dict, normalizer: Normalizer, body: ModelConfig, root: ModelConfig, meta: dict) -> None:
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    from flax import serialization

    blob = serialization.msgpack_serialize({
        "params": serialization.to_state_dict(jax.tree.map(lambda a: np.asarray(a, np.float32), params)),
        "normalizer": normalizer.to_dict(),
    })
    card = {"format_version": FORMAT_VERSION, "body": dataclasses.asdict(body), "root": dataclasses.asdict(root), **meta}
    atomic_write_bytes(directory / "infill.msgpack", blob)
    atomic_write_bytes(directory / "infill.json", json.dumps(card, indent=1).encode())


@lru_cache(maxsize=4)
def load(directory: Path = WEIGHTS_DIR) -> InfillWeights:
    """The weights in `directory` (cached: loaded once per process)."""
    directory = Path(directory)
    meta_path, blob_path = directory / "infill.json", directory / "infill.msgpack"
    if not (meta_path.exists() and blob_path.exists()):
        raise MeojaxError(f"no infill weights in {directory}: train them with `python experiments/train_infill.py`, or use infill='spline'")
    meta = json.loads(meta_path.read_text())
    if meta.get("format_version") != FORMAT_VERSION:
        raise MeojaxError(f"{meta_path} has format version {meta.get('format_version')}, expected {FORMAT_VERSION}")
    body, root = ModelConfig(**meta.pop("body")), ModelConfig(**meta.pop("root"))
    saved = read_msgpack(blob_path.read_bytes())
    params = {name: saved["params"].get(name) for name in ("body", "root")}
    for name, config in (("body", body), ("root", root)):
        _check_shapes(blob_path, name, config, params[name])
    params = jax.tree.map(jnp.asarray, params)
    normalizer = Normalizer.from_dict(saved["normalizer"])
    return InfillWeights(body, root, params, normalizer, meta)


def read_msgpack(blob: bytes) -> dict:
    """What `flax.serialization.msgpack_restore` reads, without importing Flax: nested dicts whose
    arrays are msgpack extension 1, (shape, dtype name, bytes); an `MeojaxError` if damaged."""
    import msgpack

    def ext(code: int, data: bytes):
        if code != 1:
            raise ValueError(f"extension type {code}")
        shape, dtype, buffer = msgpack.unpackb(data)
        return np.frombuffer(buffer, dtype=np.dtype(dtype)).reshape(shape)

    try:
        return msgpack.unpackb(blob, ext_hook=ext, raw=False, strict_map_key=False)
    except (ValueError, TypeError, msgpack.UnpackException) as e:
        raise MeojaxError(f"the infill weights cannot be read ({e}): export them again") from None


def _check_shapes(path: Path, name: str, config: ModelConfig, params) -> None:
    """Refuse weights that do not fit `config` (another depth or width) with one line, not a
    shape error deep inside the sampler. Checked on the blocks and the projections' widths, from
    the saved arrays alone (building the model to compare against would cost a trace)."""
    blocks = [k for k in (params or {}) if k.startswith("block_")]
    expected = [f"block_{i}" for i in range(config.depth)]
    try:
        rows, width_in = params["input_projection"]["kernel"].shape
        width_out, features = params["output_projection"]["kernel"].shape
    except (KeyError, TypeError, ValueError):
        raise MeojaxError(f"{path}: the {name} model's parameters are missing or damaged") from None
    inputs = (4 if config.seed_input else 3) * config.feature_dim  # [x_t, cond, mask] and the seed
    if (set(blocks) != set(expected) or width_in != config.width or (width_out, features) != (config.width, config.feature_dim)
            or rows != inputs):
        raise MeojaxError(f"{path}: the {name} model's parameters ({len(blocks)} blocks, width {width_in}) do not fit its config "
                          f"({config.depth} blocks, width {config.width}); export the weights again")

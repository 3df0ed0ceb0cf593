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
from flax import serialization

from ..errors import MeojaxError
from ..io._atomic import atomic_write_bytes
from .features import Normalizer
from .model import ModelConfig, init_params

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
    saved = serialization.msgpack_restore(blob_path.read_bytes())
    template = {"body": init_params(body, jax.random.key(0)), "root": init_params(root, jax.random.key(0))}
    params = serialization.from_state_dict(template, saved["params"])
    params = jax.tree.map(jnp.asarray, params)
    normalizer = Normalizer.from_dict(saved["normalizer"])
    return InfillWeights(body, root, params, normalizer, meta)

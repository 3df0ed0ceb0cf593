"""The clips the engine tests edit: DeepMimic clips as shipped, Bandai clips cut to
`BANDAI_FRAMES` (the 128-frame bucket, shared with punch and jump), each loaded once per process;
and the check every edited motion passes."""

from __future__ import annotations

import functools
import tarfile

import numpy as np

import meojax as mj
from meojax.kinematics import motion_positions
from meojax.io.formats import load_bvh

from _shared import need_data

BANDAI_FRAMES = 128

DEEPMIMIC = ("kick", "punch", "jump", "walk")
BANDAI = ("kick_normal_001", "punch_normal_001", "walk_normal_001", "dance-short_normal_001")
CLIPS = tuple(f"deepmimic:{n}" for n in DEEPMIMIC) + tuple(f"bandai:{n}" for n in BANDAI)


@functools.lru_cache(maxsize=None)
def _bandai_texts() -> dict[str, tuple[str, str]]:
    """The chosen Bandai clips' BVH text by short name, from one pass over the tarball."""
    out = {}
    with tarfile.open(need_data("bandai", "dataset-1.tar.gz")) as tf:
        for member in tf:
            for name in BANDAI:
                if member.name.endswith(f"dataset-1_{name}.bvh"):
                    out[name] = (member.name, tf.extractfile(member).read().decode())
    missing = set(BANDAI) - set(out)
    assert not missing, f"dataset-1 has no clip named {sorted(missing)}"
    return out


@functools.lru_cache(maxsize=None)
def clip(name: str) -> mj.Motion:
    """A test clip by name: deepmimic:NAME as shipped, bandai:NAME's first BANDAI_FRAMES frames."""
    kind, short = name.split(":")
    if kind == "deepmimic":
        need_data("deepmimic")
        return mj.load(name)
    path, text = _bandai_texts()[short]
    motion, _ = load_bvh(path, text=text)
    return motion[:BANDAI_FRAMES]


@functools.lru_cache(maxsize=None)
def positions(name: str) -> np.ndarray:
    return motion_positions(clip(name))


def assert_finite(motion: mj.Motion) -> None:
    assert np.isfinite(np.asarray(motion.root)).all() and np.isfinite(np.asarray(motion.rotations)).all()
    assert np.isfinite(motion_positions(motion)).all()

"""The reference sets of real motion: clips for FID_g, windows for the transition-window figures."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..kinematics.reference import motion_positions
from ..errors import MeojaxError
from ..metrics import GEOMETRIC_FEATURES, KINETIC_FEATURE_NAMES, geometric_features, kinetic_features
from ..motion import Motion
from .dataset import BUILD_COMMAND, DEFAULT_DATASET, open_dataset

REFERENCE_CLIPS = 1000
"""Real clips in the reference set of FID_g (the paper compares against 1000 ground-truth motions)."""
FEATURES_VERSION = 1
"""Bumped when `geometric_features` changes meaning, so cached reference features are rebuilt."""
WINDOWS_PER_SEGMENT = 20
"""Real windows drawn per changed stretch for the transition-window reference."""


def reference_features(dataset: str | Path = DEFAULT_DATASET, *, clips: int = REFERENCE_CLIPS, split: str = "train",
                       seed: int = 0, cache: str | Path | None = None) -> np.ndarray:
    """(clips, 32) geometric features of real clips of the dataset cache: the FID_g reference set.

    `clips` clips of the `split` ("train" or "validation"; all of them if there are fewer) are
    drawn with `seed`. The features are cached in `cache` (default: beside the dataset,
    `reference_features_<split>_<clips>_s<seed>.npz`) and rebuilt when the dataset file changes.
    """
    if split not in ("train", "validation"):
        raise MeojaxError(f"split must be 'train' or 'validation', got {split!r}")
    path = Path(dataset)
    cache = Path(cache) if cache is not None else path.with_name(f"reference_features_{split}_{clips}_s{seed}.npz")
    if not path.exists():
        raise MeojaxError(f"the FID_g reference set needs the dataset cache {path}, which is missing: build it with `{BUILD_COMMAND}`")
    stat = path.stat()
    fingerprint = f"{path.resolve()}:{stat.st_size}:{stat.st_mtime_ns}:v{FEATURES_VERSION}"
    if cache.exists():
        with np.load(cache) as d:
            if str(d["fingerprint"]) == fingerprint:
                return np.asarray(d["features"])
    ds = open_dataset(path, wanted_by="the FID_g reference set")
    pool = np.flatnonzero(~ds.validation if split == "train" else ds.validation)
    pool = pool[np.diff(ds.offsets)[pool] >= 2]
    chosen = np.sort(np.random.default_rng(seed).choice(pool, size=min(clips, len(pool)), replace=False))
    features = np.stack([geometric_features(_positions_of(ds, c), ds.fps) for c in chosen])
    cache.parent.mkdir(parents=True, exist_ok=True)
    tmp = cache.with_name(cache.name + ".tmp.npz")
    np.savez(tmp, features=features, names=np.array([ds.names[c] for c in chosen]), fingerprint=fingerprint)
    tmp.replace(cache)
    return features


def _positions_of(ds, c: int) -> np.ndarray:
    a, b = ds.offsets[c], ds.offsets[c + 1]
    return motion_positions(Motion(ds.root[a:b], ds.rotations[a:b], ds.fps))


@dataclasses.dataclass(frozen=True, eq=False)
class Segments:
    """Stretches of motion, each described by its geometric (32) and kinetic (66) features."""

    lengths: tuple[int, ...]
    geometric: np.ndarray
    """(S, 32)"""
    kinetic: np.ndarray
    """(S, 66)"""

    @staticmethod
    def of(stretches: Sequence[np.ndarray], fps: float) -> "Segments":
        """From (frames, 22, 3) joint positions, one per stretch."""
        if not stretches:
            return Segments((), np.zeros((0, len(GEOMETRIC_FEATURES))), np.zeros((0, len(KINETIC_FEATURE_NAMES))))
        return Segments(tuple(len(P) for P in stretches), np.stack([geometric_features(P, fps) for P in stretches]),
                        np.stack([kinetic_features(P, fps) for P in stretches]))

    @staticmethod
    def concat(parts: Sequence["Segments"]) -> "Segments":
        parts = [p for p in parts if p.lengths]
        if not parts:
            return Segments.of([], 1.0)
        return Segments(sum((p.lengths for p in parts), ()), np.concatenate([p.geometric for p in parts]),
                        np.concatenate([p.kinetic for p in parts]))


def reference_windows(lengths: Sequence[int], dataset: str | Path = DEFAULT_DATASET, *, per_length: int = WINDOWS_PER_SEGMENT,
                      split: str = "train", seed: int = 0) -> Segments:
    """Real windows of the dataset cache, `per_length` of each of `lengths` frames (a length
    repeated draws again), from clips of `split` longer than the window, drawn with `seed`: the
    reference of the transition-window figures. A function of the sorted lengths and the seed."""
    if split not in ("train", "validation"):
        raise MeojaxError(f"split must be 'train' or 'validation', got {split!r}")
    ds = open_dataset(dataset, wanted_by="the transition-window reference set")
    pool = np.flatnonzero(~ds.validation if split == "train" else ds.validation)
    sizes = np.diff(ds.offsets)
    rng = np.random.default_rng(seed)
    stretches = []
    for n in sorted(int(n) for n in lengths):
        longer = pool[sizes[pool] > n]
        if not len(longer):
            raise MeojaxError(f"no {split} clip of the dataset is longer than {n} frames, for a reference window of that length")
        for c in rng.choice(longer, size=per_length):
            s = ds.offsets[c] + rng.integers(0, sizes[c] - n + 1)
            stretches.append(motion_positions(Motion(ds.root[s : s + n], ds.rotations[s : s + n], ds.fps)))
    return Segments.of(stretches, ds.fps)

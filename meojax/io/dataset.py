"""A cached array dataset of retargeted clips: every clip's frames concatenated, with offsets, names
and a train/validation split by clip. Built by `experiments/build_dataset.py`."""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import tarfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..errors import MotionFormatError
from ..motion import Motion, resample
from .atomic import atomic_write_bytes
from .formats import load_bvh

DATASET_VERSION = 1


@dataclasses.dataclass(frozen=True)
class MotionDataset:
    """Clips on the canonical skeleton, concatenated along frames."""

    root: np.ndarray
    """(frames, 3) pelvis positions, metres."""
    rotations: np.ndarray
    """(frames, 22, 4) local joint rotations (w, x, y, z)."""
    offsets: np.ndarray
    """(clips + 1,) clip c spans frames offsets[c]:offsets[c + 1]."""
    names: tuple[str, ...]
    """Clip names (file names inside the tarballs)."""
    labels: tuple[str, ...]
    """Each clip's content/style label JSON, as written beside the BVH."""
    validation: np.ndarray
    """(clips,) bool, True for clips held out for validation."""
    fps: float
    """Frame rate of every clip."""

    @property
    def num_clips(self) -> int:
        return len(self.names)

    def clip(self, c: int) -> Motion:
        import jax.numpy as jnp

        a, b = self.offsets[c], self.offsets[c + 1]
        return Motion(jnp.asarray(self.root[a:b]), jnp.asarray(self.rotations[a:b]), self.fps)

    def save(self, path: Path) -> None:
        buf = io.BytesIO()
        np.savez(buf, version=DATASET_VERSION, root=self.root, rotations=self.rotations, offsets=self.offsets,
                 names=np.array(self.names), labels=np.array(self.labels), validation=self.validation, fps=self.fps)
        atomic_write_bytes(path, buf.getvalue())

    @staticmethod
    def open(path: str | Path) -> "MotionDataset":
        path = Path(path)
        if not path.exists():
            raise MotionFormatError(path, "no dataset here: build it with `python experiments/build_dataset.py`")
        d = np.load(path)
        if int(d["version"]) != DATASET_VERSION:
            raise MotionFormatError(path, f"dataset version {int(d['version'])}, expected {DATASET_VERSION}: rebuild it")
        return MotionDataset(d["root"], d["rotations"], d["offsets"], tuple(d["names"].tolist()), tuple(d["labels"].tolist()),
                             d["validation"], float(d["fps"]))


def is_validation(name: str, fraction: float) -> bool:
    """A stable split by clip name (the same clip is always on the same side)."""
    h = int(hashlib.sha1(Path(name).stem.encode()).hexdigest()[:8], 16)
    return h / 0xFFFFFFFF < fraction


def iter_bandai(bandai_dir: Path) -> Iterator[tuple[str, str, str]]:
    """(name, BVH text, label JSON text) of every clip in the Bandai tarballs, read in place."""
    for tar_path in sorted(Path(bandai_dir).glob("*.tar.gz")):
        with tarfile.open(tar_path) as tf:
            members = {m.name: m for m in tf.getmembers()}
            for name, m in members.items():
                if not name.endswith(".bvh"):
                    continue
                label = members.get(name[:-4] + ".json")
                label_text = tf.extractfile(label).read().decode() if label else "{}"
                yield name, tf.extractfile(m).read().decode(), label_text


def count_bandai(bandai_dir: Path) -> int:
    n = 0
    for tar_path in sorted(Path(bandai_dir).glob("*.tar.gz")):
        with tarfile.open(tar_path) as tf:
            n += sum(m.name.endswith(".bvh") for m in tf.getmembers())
    return n


def build(clips: Iterator[tuple[str, str, str]], *, fps: float, validation_fraction: float, progress=None) -> tuple[MotionDataset, list[dict]]:
    """Retarget every clip; returns the dataset and one report row per clip."""
    roots, rots, names, labels, val, rows = [], [], [], [], [], []
    for name, text, label in clips:
        motion, report = load_bvh(name, text=text)
        if abs(motion.fps - fps) > 1e-3:
            motion = resample(motion, fps)
        roots.append(np.asarray(motion.root, np.float32))
        rots.append(np.asarray(motion.rotations, np.float32))
        names.append(Path(name).name)
        labels.append(json.dumps(json.loads(label)))
        val.append(is_validation(name, validation_fraction))
        rows.append({"clip": Path(name).name, "frames": motion.num_frames, **dataclasses.asdict(report)})
        if progress is not None:
            progress.update(1)
    offsets = np.concatenate([[0], np.cumsum([r.shape[0] for r in roots])]).astype(np.int64)
    ds = MotionDataset(np.concatenate(roots), np.concatenate(rots), offsets, tuple(names), tuple(labels), np.array(val), fps)
    return ds, rows

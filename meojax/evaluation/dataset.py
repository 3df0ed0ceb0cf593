"""The dataset cache the evaluation reads: `bandai:` sources and the real clips of the reference sets."""

from __future__ import annotations

import difflib
from pathlib import Path

from ..errors import MeojaxError
from ..motion import Motion

DEFAULT_DATASET = Path("cache/bandai.npz")
"""The dataset cache `bandai:` sources and the reference set come from (relative to the working
directory, the repository root)."""
BUILD_COMMAND = "python experiments/build_dataset.py"


class BandaiClips:
    """The dataset cache, opened on first use."""

    def __init__(self, path: Path):
        self.path = path
        self._dataset = None
        self._index: dict[str, int] = {}

    def clip(self, name: str, wanted_by: Path) -> Motion:
        if self._dataset is None:
            self._dataset = open_dataset(self.path, wanted_by=f"{wanted_by} (a bandai: source)")
            self._index = {n: i for i, n in enumerate(self._dataset.names)}
        key = name if name in self._index else name + ".bvh"
        if key not in self._index:
            close = difflib.get_close_matches(name, list(self._index), n=3, cutoff=0.6)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise MeojaxError(f"{wanted_by}: no clip {name!r} in {self.path}{hint}")
        return self._dataset.clip(self._index[key])


def open_dataset(path: str | Path = DEFAULT_DATASET, *, wanted_by: str = "the evaluation"):
    """The `MotionDataset` cache, or a MeojaxError that says how to build it."""
    from ..io.dataset import MotionDataset

    path = Path(path)
    if not path.exists():
        raise MeojaxError(f"{wanted_by} needs the dataset cache {path}, which is missing: build it with `{BUILD_COMMAND}`")
    return MotionDataset.open(path)

"""The edit benchmark's format: a folder of `.meo` files, one (motion, program) pair each.

The header comments name the source motion and say the edit in words:

    # source: deepmimic:kick                  (or `bandai:<clip name>` from the dataset cache, or a path)
    # context: A person does a kick with the right leg.
    # instruction: "Can you get that kick higher?"
    load motion_0
    ...
    save motion_1
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..errors import MeojaxError
from ..motion import Motion
from .dataset import DEFAULT_DATASET, BandaiClips

STATEMENT_KINDS = ("rotate", "translate", "place", "fix", "speed", "pause", "mirror")
"""The statement kinds the figures are given for."""


@dataclasses.dataclass(frozen=True, eq=False)
class BenchmarkItem:
    """One (motion, program) pair of a benchmark."""

    name: str
    """The file's stem (`dm_kick_higher`)."""
    source_name: str
    """Where the motion comes from, as the header says: `deepmimic:kick`, `bandai:<clip>`, a path."""
    motion: Motion
    """The source motion the program edits (its `motion_0`)."""
    program_text: str
    """The whole `.meo` file, comments included."""
    instruction: str = ""
    """The edit in words (the `# instruction:` header), for a translator benchmark."""
    context: str = ""
    """What the source motion shows (the `# context:` header)."""


def read_header(text: str) -> dict[str, str]:
    """The `# key: value` comment lines at the top of a `.meo` file, before its first statement."""
    header: dict[str, str] = {}
    for line in text.splitlines():
        line = line.strip()
        if not line:
            continue
        if not line.startswith("#"):
            break
        key, sep, value = line[1:].partition(":")
        if sep and key.strip().isidentifier():
            header.setdefault(key.strip().lower(), value.strip().strip('"'))
    return header


def load_benchmark(folder: str | Path, *, dataset: str | Path = DEFAULT_DATASET, limit: int | None = None,
                   pattern: str = "*.meo") -> list[BenchmarkItem]:
    """Every `.meo` file of `folder` matching `pattern` (sorted by name; the first `limit` of them)
    with its source motion.

    A `bandai:<clip name>` source (with or without `.bvh`) is read from the dataset cache
    `dataset`, opened once and only if some pair needs it; `deepmimic:NAME` and paths go through
    `meojax.load` (a relative path is taken from the `.meo` file's folder). Raises MeojaxError for
    an empty folder, a file without a `# source:` line, an unknown clip, or a missing cache.
    """
    from ..io import load

    folder = Path(folder)
    files = sorted(f for f in folder.glob(pattern) if f.suffix == ".meo")
    if not files:
        raise MeojaxError(f"{folder}: no .meo files matching {pattern!r} here (a benchmark is a folder of programs with a `# source:` header)")
    if limit is not None:
        files = files[: max(int(limit), 0)]
    bandai = BandaiClips(Path(dataset))
    items = []
    for path in files:
        text = path.read_text()
        header = read_header(text)
        source = header.get("source")
        if not source:
            raise MeojaxError(f"{path}: no `# source: ...` comment naming the motion (e.g. `# source: deepmimic:kick`)")
        if source.startswith("bandai:"):
            motion = bandai.clip(source.removeprefix("bandai:").strip(), path)
        elif source.startswith("deepmimic:"):
            motion = load(source)
        else:
            p = Path(source)
            motion = load(p if p.is_absolute() or p.exists() else path.parent / p)
        items.append(BenchmarkItem(path.stem, source, motion, text, header.get("instruction", ""), header.get("context", "")))
    return items

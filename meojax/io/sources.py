"""Many motions named at once: files, folders and globs expanded into sources, and the file name
each source's output takes in a folder (`meojax edit SOURCE... -o DIR/`, `meojax eval --clips`,
the startup bench)."""

from __future__ import annotations

import glob
from collections import defaultdict
from pathlib import Path

from ..errors import MeojaxError

MOTION_SUFFIXES = (".bvh", ".npz")
"""The files a folder or a glob stands for."""


def is_many(items: list[str]) -> bool:
    """Whether sources name more than one motion, or might: several of them, a folder or a glob."""
    return len(items) > 1 or any(
        not s.startswith("deepmimic:") and (Path(s).is_dir() or (glob.has_magic(s) and not Path(s).exists())) for s in items)


def expand_sources(items: list[str]) -> list[str]:
    """Files, folders (their .bvh and .npz files, sorted) and globs -> sources, in order, once
    each. A name that is not there stays, to fail at reading with its own message."""
    out: list[str] = []
    for item in items:
        path = Path(item)
        if item.startswith("deepmimic:"):
            found = [item]
        elif path.is_dir():
            found = sorted(str(f) for f in path.iterdir() if f.is_file() and f.suffix.lower() in MOTION_SUFFIXES)
            if not found:
                raise MeojaxError(f"{item}: no .bvh or .npz files in this folder")
        elif glob.has_magic(item) and not path.exists():
            found = sorted(f for f in glob.glob(item) if Path(f).suffix.lower() in MOTION_SUFFIXES)
            if not found:
                raise MeojaxError(f"{item}: matches no .bvh or .npz file")
        else:
            found = [item]
        out += [f for f in found if f not in out]
    return out


def output_names(sources: list[str], suffix: str) -> list[str]:
    """One file name per source, after its own name (`deepmimic:kick` -> kick.bvh); a name that
    repeats gets -2, -3, ..."""
    names, seen = [], defaultdict(int)
    for s in sources:
        stem = s.split(":", 1)[1] if s.startswith("deepmimic:") else Path(s).stem
        seen[stem] += 1
        names.append(f"{stem}{'' if seen[stem] == 1 else f'-{seen[stem]}'}{suffix}")
    return names

"""Write a file whole or not at all: a temporary file beside it, then an atomic rename."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_target(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path beside `path` to write to; on success it becomes `path` (with an ordinary
    file's permissions), on any failure it is removed and `path` keeps what it held before.
    Creates `path`'s folder if needed."""
    from ..errors import NUL_IN_PATH, MeojaxError, printable, shown

    if "\x00" in str(path):  # which the file system would refuse with a bare ValueError
        raise MeojaxError(f"{shown(printable(path), 300)}: {NUL_IN_PATH}")
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise MeojaxError(f"{path}: cannot create the folder ({e.strerror})") from None
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a saved file should read like any other
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write `data` to `path`: `path` holds either its old content or all of `data`."""
    with atomic_target(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())

"""What the command line says it is doing, on stderr.

On a terminal, each step is one status line, rewritten as the work goes on and erased when it is
done; anywhere else (a pipe, a log file, CI) each step is a plain line. `quiet` says nothing. A
kernel compiled for the first time is announced (`meojax.kernels.on_compile`): that is the step a
user waits for the first time, and only the first time.

The announcements come from background threads too (kernels prepared ahead), so every write is
whole and under one lock, and `last_words`, the command's closing error, is the last thing it says: nothing
after it, nothing in the middle of it.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from typing import TextIO

_LOCK = threading.Lock()
"""Held for every write, so that no two threads' lines are ever mixed."""


class Progress:
    def __init__(self, stream: TextIO | None = None, *, quiet: bool = False):
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        self.live = not quiet and hasattr(self.stream, "isatty") and self.stream.isatty()
        self._status = ""
        self._done = False

    def _write(self, text: str) -> None:
        with _LOCK:
            if not self._done:
                self.stream.write(text)
                self.stream.flush()

    def last_words(self, text: str) -> None:
        """Write `text` (the command's error; even when quiet) whole, and nothing after it, from
        whatever thread."""
        with _LOCK:
            self._done = True
            self.stream.write(text)
            self.stream.flush()

    def say(self, text: str) -> None:
        """A line that stays (a plain line; on a terminal, above the status line)."""
        if self.quiet:
            return
        self._write("\r\x1b[K" + text + "\n" + self._status if self.live else text + "\n")

    @contextlib.contextmanager
    def step(self, text: str):
        """`with progress.step("infilling"):` shows "infilling ..." while the block runs."""
        if self.quiet:
            yield
            return
        previous = self._status
        self._status = f"{text} ..."
        self._write("\r\x1b[K" + self._status if self.live else self._status + "\n")
        try:
            yield
        finally:
            self._status = previous
            if self.live:
                self._write("\r\x1b[K" + previous)

    def bar(self, total: int, desc: str):
        """A tqdm progress bar for `total` items (on a terminal; off one, no bar: `say` the
        summary instead)."""
        from tqdm import tqdm

        return tqdm(total=total, desc=desc, file=self.stream, disable=not self.live, leave=False, unit="clip")

    def announce_compiles(self, cache: str) -> None:
        """Say "compiling ..." whenever a kernel is traced and compiled (`meojax.kernels`)."""
        from . import kernels

        kernels.on_compile(lambda what: self.say(f"compiling {what} (first time only, cached in {cache})"))

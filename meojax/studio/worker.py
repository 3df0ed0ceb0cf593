"""One step at a time: the studio runs each edit in a background thread and reports its stage, so the
page stays responsive and shows what it is waiting for.

A step is a function of a `say(stage)` callback. Its state is one of idle, running (with its
stage: translating, compiling a kernel the first time, editing), done (with its result) or failed
(with the one-line message of the `MeojaxError`; a failed step changed nothing, as a session
guarantees). Only one step runs at a time; asking for another meanwhile is refused.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from .. import kernels
from ..errors import MeojaxError


class Busy(MeojaxError):
    """A step is already running."""


def error_fields(error: BaseException) -> dict:
    """A user error as the API reports it: its first line, and every line (a program's problems)."""
    lines = str(error).splitlines() or [type(error).__name__]
    return {"error": " ".join(lines[0].split()), "errors": lines}


class Worker:
    def __init__(self):
        self._lock = threading.Lock()
        self._state: dict = {"state": "idle", "job": 0}
        self._thread: threading.Thread | None = None

    def state(self) -> dict:
        with self._lock:
            return dict(self._state)

    def start(self, what: str, step: Callable[[Callable[[str], None]], dict]) -> int:
        """Run `step(say)` in the background; returns its job number. Raises Busy."""
        with self._lock:
            if self._state["state"] == "running":
                raise Busy(f"still {self._state['stage']} ({self._state['what']}); wait for it to finish")
            job = self._state["job"] + 1
            self._state = {"state": "running", "job": job, "what": what, "stage": "starting",
                           "started": time.time()}
        self._thread = threading.Thread(target=self._run, args=(job, step), daemon=True, name=f"studio-{job}")
        self._thread.start()
        return job

    def wait(self, timeout: float | None = None) -> dict:
        """The state once the running step (if any) has finished."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
        return self.state()

    def _say(self, job: int, stage: str) -> None:
        with self._lock:
            if self._state["job"] == job:
                self._state["stage"] = stage

    def _run(self, job: int, step) -> None:
        say = lambda stage: self._say(job, stage)  # noqa: E731
        kernels.on_compile(lambda what: say(f"compiling {what} (the first time only)"))
        try:
            result = step(say)
        except MeojaxError as error:
            final = {"state": "failed", **error_fields(error)}
        except Exception as error:  # a bug: say so, and keep serving
            final = {"state": "failed", "error": f"internal error ({type(error).__name__}: {error}); please report it"}
        else:
            final = {"state": "done", "result": result}
        finally:
            kernels.on_compile(None)
        with self._lock:
            self._state = {**self._state, **final, "seconds": round(time.time() - self._state["started"], 3)}

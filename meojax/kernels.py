"""Compiled kernels kept across processes.

`jax.jit` traces and lowers a function again in every new process, and for the engine's kernels
(the diffusion sampler, the IK solves, the foot cleanup) that costs seconds: JAX's persistent
compilation cache only skips the last step, XLA's compile. A `kernel` is a jitted function that,
once `enable`d, also keeps what tracing and lowering produced: the first call for an argument
signature exports it (`jax.export`, StableHLO) into the kernel store, a later process deserialises
it and only loads the compiled code from the compilation cache beside it.

A signature is the kernel's name, the structure, shapes and dtypes of its arguments and its
static arguments, the platform, the JAX version and a fingerprint of meojax's own source, so
editing the code never runs a stale kernel; a kernel exported from new source replaces the old
one's file, and JAX's cache is kept under `CACHE_MAX_BYTES`.

The store is on by default, for the Python API and the command line alike, in one folder
(`default_directory`: $MEOJAX_CACHE_DIR, default ~/.cache/meojax), chosen when a kernel is first
needed (`enable_default`), so that a kernel compiled by `meojax edit` is loaded by `mj.apply` in
another process and the other way round. MEOJAX_COMPILE_CACHE=0 in the environment turns it off,
as does `disable()`; a JAX_COMPILATION_CACHE_DIR in the environment leaves JAX's cache to JAX (and
the store off). `enable(directory)` chooses another folder. Off, a kernel is plain `jax.jit`.
While the store is on, JAX's persistent compilation cache is in its folder for every program the
process compiles, not only meojax's.

Kernels are traced one at a time, in the order they were asked for, each compiling while the next
is traced (`_Turns`), and on the CPU they compile with `COMPILER_OPTIONS`.

A kernel about to be traced and compiled is announced through `logging` (logger
"meojax.kernels", level INFO) and the `on_compile` callback; `timings()` says how long each took.
A store write is atomic (a temporary file renamed), and `abandon()` lets a process end at once
without cutting one short: what a later process reads is a whole kernel or none.

Kernels take pytrees of arrays and return tuples or arrays (the store keeps the output structure
only for those); everything else about them is an ordinary jitted function.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import logging
import os
import sys
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np

CACHE_MAX_BYTES = 1 << 30
"""JAX's compilation cache beside the store is kept under this size (least recently used go)."""
COMPILER_OPTIONS = {"xla_cpu_use_fusion_emitters": False}
"""XLA options the kernels are compiled with on the CPU (`compiler_options`; a kernel may leave
them out for some calls, `Kernel.options`): XLA's loop emitters instead of its MLIR fusion
emitters, which compile the engine's hundreds of small fusions in a fraction of the time, the
kernels running as fast (docs/results.md, "Start-up")."""
log = logging.getLogger(__name__)
_STORE: Path | None = None
_CHOSEN = [False]
"""Whether the store was chosen in this process (`enable`, `disable`, or the default when a kernel
was first needed)."""
_CHOOSING = threading.Lock()
_WRITING = threading.Lock()
"""Held while a kernel is written to the store (`abandon` waits for it)."""
_ABANDONED = [False]
_SAVED: dict = {}
"""JAX settings as they were before `enable` changed them."""
_ENVIRON: dict = {}
"""The environment variables `enable` set before JAX was imported, as they were before."""
_LOCK = threading.Lock()
_POOL = ThreadPoolExecutor(max_workers=2, thread_name_prefix="meojax-kernels")
_PENDING: set[Future] = set()
"""Background preparations (`Kernel.prefetch`) started in this process."""
_ON_COMPILE: list = [None]
"""The callback `f(what)` run before a kernel is traced and compiled in this process (`on_compile`)."""
_TIMINGS: list[dict] = []
"""What each kernel prepared in this process cost (`timings`)."""


def default_directory() -> Path:
    """The store's folder unless `enable` names another: $MEOJAX_CACHE_DIR, default ~/.cache/meojax
    (the command line's and the Python API's alike)."""
    return Path(os.environ.get("MEOJAX_CACHE_DIR") or Path.home() / ".cache" / "meojax")


def enable_default() -> bool:
    """`enable(default_directory())`, unless the environment says otherwise: MEOJAX_COMPILE_CACHE=0
    turns the store off, and a JAX_COMPILATION_CACHE_DIR leaves JAX's cache to JAX (the store off
    too), as does a compilation cache the process gave JAX itself (`jax.config`). What the library
    does when a kernel is first needed, and the command line at its start. True when the store is on."""
    own_cache = "jax" in sys.modules and not _SAVED and sys.modules["jax"].config.jax_compilation_cache_dir
    if os.environ.get("MEOJAX_COMPILE_CACHE", "1") == "0" or os.environ.get("JAX_COMPILATION_CACHE_DIR") or own_cache:
        _CHOSEN[0] = True
        return False
    enable(default_directory())
    return True


def _active() -> Path | None:
    """The store, chosen by default the first time it is asked for."""
    if not _CHOSEN[0]:
        with _CHOOSING:
            if not _CHOSEN[0]:
                enable_default()
    return _STORE


def enable(directory: str | Path) -> None:
    """Keep exported kernels in `directory`/kernels and compiled code in `directory`/jax (JAX's
    persistent compilation cache). Before JAX is imported this only sets the environment JAX
    reads when it is, so that a command can fail on a bad argument without loading JAX."""
    global _STORE
    directory = Path(directory)
    _CHOSEN[0] = True
    settings = {"jax_compilation_cache_dir": str(directory / "jax"),
                "jax_persistent_cache_min_compile_time_secs": 0.0,  # the small kernels add up
                "jax_persistent_cache_min_entry_size_bytes": -1,
                "jax_compilation_cache_max_size": CACHE_MAX_BYTES}
    if "jax" in sys.modules:
        import jax

        from jax.experimental.compilation_cache import compilation_cache

        moved = jax.config.jax_compilation_cache_dir != settings["jax_compilation_cache_dir"]
        for name, value in settings.items():
            _SAVED.setdefault(name, getattr(jax.config, name))
            jax.config.update(name, value)
        if moved:  # JAX opens its cache once, with the settings of its first compile: open it again
            compilation_cache.reset_cache()
    else:
        for name, value in settings.items():
            _ENVIRON.setdefault(name.upper(), os.environ.get(name.upper()))
            os.environ[name.upper()] = str(value)
    _STORE = directory / "kernels"


def disable() -> None:
    """Stop keeping kernels (and put back the compilation-cache settings `enable` changed)."""
    global _STORE
    _STORE = None
    _CHOSEN[0] = True
    for name, value in _ENVIRON.items():  # set before JAX was imported (and read by it at its import, if it was since)
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value
    if _ENVIRON and "jax" in sys.modules:  # the cache's folder is what turns it on: give JAX back the one it had
        _SAVED.setdefault("jax_compilation_cache_dir", _ENVIRON["JAX_COMPILATION_CACHE_DIR"])
    _ENVIRON.clear()
    if _SAVED:
        import jax
        from jax.experimental.compilation_cache import compilation_cache

        for name, value in _SAVED.items():
            jax.config.update(name, value)
        _SAVED.clear()
        # JAX opens its cache once and keeps writing to it whatever the settings say after: forget it,
        # so a later compile does not write into a folder that may be gone (a test's, removed)
        compilation_cache.reset_cache()


def store() -> Path | None:
    """The folder exported kernels are kept in, or None when the store is off (asked before any
    kernel ran, this chooses the default: `enable_default`)."""
    return _active()


def on_compile(callback) -> None:
    """Call `callback(what)` (e.g. "the infill kernels for 64-frame clips") whenever a kernel is
    about to be traced and compiled, not when it is loaded from the store: how the command line
    says "compiling ...". One callback at a time; None: none. (Whatever the callback, it is also
    logged: logger "meojax.kernels", INFO.)"""
    _ON_COMPILE[0] = callback


def timings() -> list[dict]:
    """One row per kernel prepared through the store in this process, in the order they were
    ready: name, what (as `on_compile` says it), loaded (True: from the store, nothing traced),
    background (prepared ahead in a background thread, `Kernel.prefetch`, while other work ran),
    trace_lower_s (tracing and lowering, i.e. the export; 0 when loaded) and compile_s (XLA's
    compile, or loading it from JAX's cache)."""
    return [dict(row) for row in _TIMINGS]


@functools.cache
def _source_fingerprint() -> str:
    import jax

    root = Path(__file__).resolve().parent
    h = hashlib.sha256(jax.__version__.encode())
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


@functools.cache
def compiler_options() -> dict | None:
    """`COMPILER_OPTIONS` when the default backend is the CPU and this JAX's XLA knows them (a tiny
    program is compiled with them once to ask), else None: what every kernel is compiled with."""
    import jax

    if jax.default_backend() != "cpu":
        return None
    try:
        jax.jit(lambda x: x + 1).lower(np.float32(0)).compile(compiler_options=COMPILER_OPTIONS)
    except Exception:  # an XLA without these options: its defaults
        return None
    return dict(COMPILER_OPTIONS)


def _flatten(args):
    import jax

    leaves, treedef = jax.tree.flatten(args)
    return [l if hasattr(l, "dtype") else np.asarray(l) for l in leaves], treedef


def wait() -> None:
    """Wait for every kernel still being prepared in the background (so that a process may end
    without cutting a write to the store short). A failed preparation is not raised here: it
    was, or will be, raised by the call that needs it."""
    for pending in list(_PENDING):
        pending.exception()
    _PENDING.clear()


def abandon(timeout: float = 10.0) -> None:
    """For a process about to end without waiting for its background preparations (the command
    line after an error, `os._exit`): no write to the store starts after this, and one under way is
    finished first (a write takes milliseconds; a compile, which may take seconds, is not waited
    for), so that what a later process reads is whole. JAX's own cache writes its entries in place
    under its file lock: that is taken too, for the same reason."""
    _ABANDONED[0] = True
    _WRITING.acquire(timeout=timeout)
    if all(p.done() for p in _PENDING) or "jax" not in sys.modules:
        return
    try:
        from jax._src import compilation_cache

        lock = getattr(getattr(compilation_cache, "_cache", None), "lock", None)
        if lock is not None:
            lock.acquire(timeout=timeout)
    except Exception:  # another JAX, another cache: nothing to hold
        pass


class _Turns:
    """Kernels are traced and lowered one at a time, in the order they were asked for (`take`, in
    the asking thread): tracing holds the interpreter, so kernels traced side by side would all
    start compiling late, where in turn each compiles while the next is traced, and the ones
    prefetched first (the foot contact, the infill) are not held up by the keyframe kernel the
    edit then asks for at once."""

    WAIT_S = 10.0
    """A turn not come after this long is taken anyway (a safety net: turns are served in order)."""

    def __init__(self):
        self._taken, self._serving, self._finished, self._cond = 0, 0, set(), threading.Condition()

    def take(self) -> int:
        with self._cond:
            self._taken += 1
            return self._taken - 1

    @contextlib.contextmanager
    def turn(self, ticket: int):
        with self._cond:
            self._cond.wait_for(lambda: self._serving >= ticket, timeout=self.WAIT_S)
        try:
            yield
        finally:
            self.done(ticket)

    def done(self, ticket: int) -> None:
        """`ticket`'s turn is over (or given up): the next one's comes."""
        with self._cond:
            self._finished.add(ticket)
            while self._serving in self._finished:
                self._finished.discard(self._serving)
                self._serving += 1
            self._cond.notify_all()


_TURNS = _Turns()


def _settle(future: Future, fn, *args) -> None:
    try:
        future.set_result(fn(*args))
    except BaseException as e:  # handed to whoever waits for it
        future.set_exception(e)


class Kernel:
    """A jitted function whose traced and lowered form can outlive the process (see the module
    docstring). Call it as the function itself; `static_argnames` as in `jax.jit`. `label(*args)`
    says what it is for arguments shaped like `args` (leaves `jax.ShapeDtypeStruct`s);
    `options(*args, **static)` whether that call compiles with `compiler_options()` (default:
    every call)."""

    def __init__(self, fn, name: str, static_argnames: tuple[str, ...] = (), label=None, options=None):

        self.fn, self.name, self.static_argnames, self.label = fn, name, tuple(static_argnames), label
        self.options = options
        # jax.jit tells calls apart by their arguments' pytree structure, but JAX compares the
        # structures of two field-less dataclasses of different types as equal (their hashes
        # differ), so two such infillers could share one compiled program when their hashes met in
        # jit's table (one in-betweening baseline's answer was returned for another's, about one
        # process in ten). The structure's text names every type: it goes along as a static argument.
        def plain(*args, _structure, **kw):
            return fn(*args, **kw)

        plain.__name__ = plain.__qualname__ = fn.__name__  # the compiled program's name
        self._plain_fn, self._jit = plain, {}
        self._calls: dict = {}
        functools.update_wrapper(self, fn)

    def __call__(self, *args, **static):
        import jax

        if _active() is None:
            return self._plain(args, static)
        leaves, treedef = _flatten(args)
        if any(isinstance(l, jax.core.Tracer) or (isinstance(l, jax.Array) and len(l.sharding.device_set) > 1) for l in leaves):
            return self._plain(args, static)  # inside a trace, or sharded: exported kernels are for one device
        call = self._call_for(leaves, treedef, static)
        return call(*leaves)

    def _plain(self, args: tuple, static: dict):
        import jax

        # compiler options go to a top-level jit only, not to one called inside another's trace
        nested = any(isinstance(l, jax.core.Tracer) for l in jax.tree.leaves(args))
        options = None if nested else self._options(args, static)
        key = options is not None
        if key not in self._jit:  # made at the first call: the options depend on the backend
            self._jit[key] = jax.jit(self._plain_fn, static_argnames=(*self.static_argnames, "_structure"),
                                     compiler_options=options)
        return self._jit[key](*args, _structure=str(jax.tree.structure(args)), **static)

    def _options(self, args: tuple, static: dict) -> dict | None:
        return compiler_options() if self.options is None or self.options(*args, **static) else None

    def prefetch(self, *args, **static) -> None:
        """Start loading (or exporting and compiling) the kernel for arguments shaped like
        `args` in a background thread, so that it is ready when the call comes."""
        if _active() is None:
            return
        leaves, treedef = _flatten(args)
        self._call_for(leaves, treedef, static, wait=False)

    def _call_for(self, leaves, treedef, static, wait: bool = True):
        import jax

        signature = (treedef, tuple((tuple(l.shape), np.dtype(l.dtype)) for l in leaves), tuple(sorted(static.items())))
        key = (_STORE, signature)  # another store, another set of kernels
        mine = False
        with _LOCK:
            call = self._calls.get(key)
            if call is None:
                call, mine = Future(), True
                self._calls[key] = call
        if mine:  # prepared here when called, in the background when prefetched
            specs = [jax.ShapeDtypeStruct(l.shape, l.dtype) for l in leaves]
            ticket = _TURNS.take()
            work = functools.partial(_settle, call, self._prepare, ticket, signature, specs, treedef, static)
            if wait:
                work()
            else:
                try:
                    _PENDING.add(_POOL.submit(work))
                except RuntimeError:  # no background thread at the interpreter's exit: prepared when called
                    with _LOCK:
                        del self._calls[key]
                    _TURNS.done(ticket)
        if not wait:
            return None
        try:
            return call.result()
        except BaseException:
            with _LOCK:  # a failure is not kept: the next call tries again (and raises again)
                if self._calls.get(key) is call:
                    del self._calls[key]
            raise

    def _prepare(self, ticket, signature, specs, treedef, static):
        import jax

        with _TURNS.turn(ticket):  # traced in turn, compiled side by side (the turn ends whatever is raised)
            treedef_text, shapes, static_items = signature
            text = "\n".join([self.name, str(treedef_text), repr(shapes), repr(static_items), jax.default_backend(),
                              str(jax.config.jax_enable_x64)])
            stem = f"{self.name}-{hashlib.sha256(text.encode()).hexdigest()[:20]}"
            store = _STORE
            path = store / f"{stem}-{_source_fingerprint()}.jaxexport"
            exported, what, t0 = None, None, time.perf_counter()
            if path.exists():
                try:
                    exported = jax.export.deserialize(bytearray(path.read_bytes()))
                except Exception:  # a damaged or foreign file: export it again
                    exported = None
            if exported is None:
                what = self.label(*jax.tree.unflatten(treedef, specs)) if self.label else f"the {self.name} kernel"
                log.info("compiling %s (first time only, kept in %s)", what, store.parent)
                if _ON_COMPILE[0] is not None:
                    _ON_COMPILE[0](what)
                t0 = time.perf_counter()

                def flat(*xs):
                    return self.fn(*jax.tree.unflatten(treedef, xs), **static)

                exported = jax.export.export(jax.jit(flat))(*specs)
                try:
                    blob = exported.serialize()
                except (ValueError, TypeError):  # an output structure the store cannot keep
                    return lambda *xs: self._plain(jax.tree.unflatten(treedef, xs), static)
                from .io.atomic import atomic_write_bytes

                with _WRITING:  # whole or not at all, and never cut short by `abandon`
                    try:
                        if not _ABANDONED[0]:
                            atomic_write_bytes(path, bytes(blob))
                            for old in store.glob(f"{stem}-*.jaxexport"):  # the same kernel from other source: stale
                                if old != path:
                                    old.unlink(missing_ok=True)
                    except Exception:  # a read-only or full cache costs speed, not the edit
                        pass
            t1 = time.perf_counter()
            lowered = jax.jit(exported.call).lower(*specs)
        compiled = lowered.compile(self._options(jax.tree.unflatten(treedef, specs), static))
        _TIMINGS.append({"name": self.name, "what": what or f"the {self.name} kernel", "loaded": what is None,
                         "background": threading.current_thread().name.startswith("meojax-kernels"),
                         "trace_lower_s": round(t1 - t0, 3) if what is not None else 0.0,
                         "compile_s": round(time.perf_counter() - t1, 3)})
        return compiled


def kernel(name: str, static_argnames: tuple[str, ...] = (), label=None, options=None):
    """Decorator: `@kernel("engine.feet")` makes a `Kernel` of the function."""
    return lambda fn: Kernel(fn, name, static_argnames, label, options)

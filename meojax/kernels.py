"""Compiled kernels kept across processes.

`jax.jit` traces and lowers a function again in every new process, and for the engine's kernels
(the diffusion sampler, the IK solves, the foot cleanup) that costs seconds: JAX's persistent
compilation cache only skips the last step, XLA's compile. A `kernel` is a jitted function that,
once `enable`d, also keeps what tracing and lowering produced: the first call for an argument
signature exports it (`jax.export`, StableHLO) into the kernel store, a later process deserialises
it and only loads the compiled code from the compilation cache beside it.

A signature is the kernel's name, the structure, shapes and dtypes of its arguments and its
static arguments, the platform, the JAX version and a fingerprint of meojax's own source, so
editing the code never runs a stale kernel. Not enabled (the library's default), a kernel is plain
`jax.jit`. The command line enables it (`meojax.cli.main.use_compile_cache`), in
$MEOJAX_CACHE_DIR (default ~/.cache/meojax).

Kernels take pytrees of arrays and return tuples or arrays (the store keeps the output structure
only for those); everything else about them is an ordinary jitted function.
"""

from __future__ import annotations

import functools
import hashlib
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import jax
import numpy as np

_STORE: Path | None = None
_LOCK = threading.Lock()
_POOL = ThreadPoolExecutor(max_workers=2, thread_name_prefix="meojax-kernels")
_ON_COMPILE: list = [None]
"""The callback `f(what)` run before a kernel is traced and compiled in this process (`on_compile`)."""


def enable(directory: str | Path) -> None:
    """Keep exported kernels in `directory`/kernels and compiled code in `directory`/jax (JAX's
    persistent compilation cache)."""
    global _STORE
    directory = Path(directory)
    jax.config.update("jax_compilation_cache_dir", str(directory / "jax"))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)  # the small kernels add up
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
    _STORE = directory / "kernels"


def disable() -> None:
    global _STORE
    _STORE = None


def store() -> Path | None:
    """The folder exported kernels are kept in, or None when the store is off."""
    return _STORE


def on_compile(callback) -> None:
    """Call `callback(what)` (e.g. "the infill kernels for 64-frame clips") whenever a kernel is
    about to be traced and compiled, not when it is loaded from the store: how the command line
    says "compiling ...". One callback at a time; None: none."""
    _ON_COMPILE[0] = callback


@functools.cache
def _source_fingerprint() -> str:
    root = Path(__file__).resolve().parent
    h = hashlib.sha256(jax.__version__.encode())
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _flatten(args):
    leaves, treedef = jax.tree.flatten(args)
    return [l if hasattr(l, "dtype") else np.asarray(l) for l in leaves], treedef


class Kernel:
    """A jitted function whose traced and lowered form can outlive the process (see the module
    docstring). Call it as the function itself; `static_argnames` as in `jax.jit`. `label(*args)`
    says what it is for arguments shaped like `args` (leaves `jax.ShapeDtypeStruct`s)."""

    def __init__(self, fn, name: str, static_argnames: tuple[str, ...] = (), label=None):
        self.fn, self.name, self.static_argnames, self.label = fn, name, tuple(static_argnames), label
        self._jit = jax.jit(fn, static_argnames=static_argnames)
        self._calls: dict = {}
        functools.update_wrapper(self, fn)

    def __call__(self, *args, **static):
        if _STORE is None:
            return self._jit(*args, **static)
        leaves, treedef = _flatten(args)
        if any(isinstance(l, jax.core.Tracer) or (isinstance(l, jax.Array) and len(l.sharding.device_set) > 1) for l in leaves):
            return self._jit(*args, **static)  # inside a trace, or sharded: exported kernels are for one device
        call = self._call_for(leaves, treedef, static)
        return call(*leaves)

    def prefetch(self, *args, **static) -> None:
        """Start loading (or exporting and compiling) the kernel for arguments shaped like
        `args` in a background thread, so that it is ready when the call comes."""
        if _STORE is None:
            return
        leaves, treedef = _flatten(args)
        self._call_for(leaves, treedef, static, wait=False)

    def _call_for(self, leaves, treedef, static, wait: bool = True):
        signature = (treedef, tuple((tuple(l.shape), np.dtype(l.dtype)) for l in leaves), tuple(sorted(static.items())))
        with _LOCK:
            call = self._calls.get(signature)
            if call is None:  # prepared here when called, in the background when prefetched
                specs = [jax.ShapeDtypeStruct(l.shape, l.dtype) for l in leaves]
                call = Future()
                self._calls[signature] = call
                if wait:
                    call.set_result(self._prepare(signature, specs, treedef, static))
                else:
                    _POOL.submit(lambda: call.set_result(self._prepare(signature, specs, treedef, static)))
        if not wait:
            return None
        return call.result() if isinstance(call, Future) else call

    def _prepare(self, signature, specs, treedef, static):
        treedef_text, shapes, static_items = signature
        text = "\n".join([self.name, str(treedef_text), repr(shapes), repr(static_items), jax.default_backend(),
                          str(jax.config.jax_enable_x64), _source_fingerprint()])
        path = _STORE / f"{self.name}-{hashlib.sha256(text.encode()).hexdigest()[:24]}.jaxexport"
        exported = None
        if path.exists():
            try:
                exported = jax.export.deserialize(bytearray(path.read_bytes()))
            except Exception:  # a damaged or foreign file: export it again
                exported = None
        if exported is None:
            what = self.label(*jax.tree.unflatten(treedef, specs)) if self.label else f"the {self.name} kernel"
            if _ON_COMPILE[0] is not None:
                _ON_COMPILE[0](what)

            def flat(*xs):
                return self.fn(*jax.tree.unflatten(treedef, xs), **static)

            exported = jax.export.export(jax.jit(flat))(*specs)
            try:
                blob = exported.serialize()
            except (ValueError, TypeError):  # an output structure the store cannot keep
                return lambda *xs: self._jit(*jax.tree.unflatten(treedef, xs), **static)
            from .io._atomic import atomic_write_bytes

            try:
                atomic_write_bytes(path, bytes(blob))
            except Exception:  # a read-only or full cache costs speed, not the edit
                pass
        return jax.jit(exported.call).lower(*specs).compile()


def kernel(name: str, static_argnames: tuple[str, ...] = (), label=None):
    """Decorator: `@kernel("engine.feet")` makes a `Kernel` of the function."""
    return lambda fn: Kernel(fn, name, static_argnames, label)

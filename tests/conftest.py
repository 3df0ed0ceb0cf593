import os
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # tests import their shared helpers from _shared

# the CLI keeps compiled kernels in ~/.cache/meojax; the tests, which call it in-process, do not
os.environ.setdefault("MEOJAX_COMPILE_CACHE", "0")


def pytest_configure(config):
    """Set before JAX is imported and the workers start, so that all of them, and the processes
    tests start, inherit it: how XLA compiles, and a compilation cache that they share."""
    if hasattr(config, "workerinput"):
        return  # a worker: it inherited both
    # compiling, not running, is most of the suite's time: XLA's CPU backend without LLVM's
    # optimisation passes compiles in about half the time. The programs compute the same up to
    # rounding (an edit of the kick: rotations within 1e-5 of the optimised build's), and what a
    # test compares bit for bit is built the same way on both sides. Unless a level is chosen outside.
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_backend_optimization_level" not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} --xla_backend_optimization_level=0".strip()
    # JAX's persistent compilation cache in a folder of this run only (unless one is chosen
    # outside): many tests compile the same kernels
    if "JAX_COMPILATION_CACHE_DIR" in os.environ:
        return
    folder = tempfile.mkdtemp(prefix="meojax-tests-jax-")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = folder
    # every program, however small: the eager operations of many tests compile one each, in every
    # worker and subprocess, and add up
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "-1")
    config.add_cleanup(lambda: shutil.rmtree(folder, ignore_errors=True))


import pytest
from hypothesis import settings

# generated inputs are a function of the test, the same on every run: CI cannot fail on an input a
# run happened to draw (to search further, raise max_examples or load a profile without derandomize)
settings.register_profile("meojax", derandomize=True)
settings.load_profile("meojax")


@pytest.fixture(autouse=True)
def _no_kernel_store_left_on():
    """A test that turns the kernel store on (the CLI's `use_compile_cache`) leaves it off."""
    yield
    from meojax import kernels

    if kernels.store() is not None:
        kernels.disable()
    kernels.on_compile(None)

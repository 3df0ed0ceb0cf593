import os
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # tests import their shared helpers from _shared

# the CLI keeps compiled kernels in ~/.cache/meojax; the tests, which call it in-process, do not
os.environ.setdefault("MEOJAX_COMPILE_CACHE", "0")


def pytest_configure(config):
    """Compiled code is shared by the test workers, and the processes tests start, through JAX's
    persistent compilation cache in a folder of this run only: many tests compile the same
    kernels. Set here, before JAX is imported and the workers start, so all of them inherit it."""
    if hasattr(config, "workerinput") or "JAX_COMPILATION_CACHE_DIR" in os.environ:
        return  # a worker (it inherited the folder), or a cache chosen outside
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

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # tests import their shared helpers from _shared

# the CLI keeps compiled kernels in ~/.cache/meojax; the tests, which call it in-process, do not
os.environ.setdefault("MEOJAX_COMPILE_CACHE", "0")


def pytest_configure(config):
    """How XLA compiles in this run: set before JAX is imported and the workers start, so that
    all of them, and the processes tests start, inherit it."""
    if hasattr(config, "workerinput"):
        return  # a worker: it inherited it
    # compiling, not running, is most of the suite's time: XLA's CPU backend without LLVM's
    # optimisation passes compiles in about half the time. The programs compute the same up to
    # rounding (an edit of the kick: rotations within 1e-5 of the optimised build's), and what a
    # test compares bit for bit is built the same way on both sides. Unless a level is chosen outside.
    # (No JAX compilation cache shared by the run's processes: for the in-betweening programs
    # checked, its keys differed between processes, so the workers did not share entries.)
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_backend_optimization_level" not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} --xla_backend_optimization_level=0".strip()


import pytest
from hypothesis import settings

# generated inputs are a function of the test, the same on every run: CI cannot fail on an input a
# run happened to draw (to search further, raise max_examples or load a profile without derandomize)
settings.register_profile("meojax", derandomize=True)
settings.load_profile("meojax")


@pytest.fixture(autouse=True)
def _no_kernel_store_left_on():
    """A test that turns the kernel store on (the CLI's `use_compile_cache`) leaves it off, and no
    test leaves JAX a compilation cache (one JAX read from an environment a test set while JAX was
    first imported, say): the worker's later compiles would go on writing into a removed folder."""
    yield
    from meojax import kernels

    if kernels.store() is not None:
        kernels.disable()
    kernels.on_compile(None)
    if "jax" in sys.modules and sys.modules["jax"].config.jax_compilation_cache_dir:
        from jax.experimental.compilation_cache import compilation_cache

        sys.modules["jax"].config.update("jax_compilation_cache_dir", None)
        compilation_cache.reset_cache()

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
    config.add_cleanup(lambda: shutil.rmtree(folder, ignore_errors=True))


import pytest
from hypothesis import settings

# generated inputs are a function of the test, the same on every run: CI cannot fail on an input a
# run happened to draw (to search further, raise max_examples or load a profile without derandomize)
settings.register_profile("meojax", derandomize=True)
settings.load_profile("meojax")


HEAVY_FIRST = ("test_training.py", "test_engine_examples.py", "test_diffusion.py", "test_diffusion_groundwork.py",
               "test_engine_batch.py", "test_ik.py", "test_kernels.py", "test_engine.py", "test_offline_translator.py")
"""The modules that compile the most (their share of a run, largest first). The workers take whole
modules in collection order (`--dist loadfile`), so these go first and the light ones fill in
behind them: the workers finish together instead of one running a heavy module alone at the end."""


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(HEAVY_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: each module keeps its order


@pytest.fixture(autouse=True)
def _no_kernel_store_left_on():
    """A test that turns the kernel store on (the CLI's `use_compile_cache`) leaves it off."""
    yield
    from meojax import kernels

    if kernels.store() is not None:
        kernels.disable()
    kernels.on_compile(None)

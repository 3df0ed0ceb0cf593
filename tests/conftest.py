import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # tests import their shared helpers from _shared

# the CLI keeps compiled kernels in ~/.cache/meojax; the tests, which call it in-process, do not
os.environ.setdefault("MEOJAX_COMPILE_CACHE", "0")


import pytest


@pytest.fixture(autouse=True)
def _no_kernel_store_left_on():
    """A test that turns the kernel store on (the CLI's `use_compile_cache`) leaves it off."""
    yield
    from meojax import kernels

    if kernels.store() is not None:
        kernels.disable()
    kernels.on_compile(None)

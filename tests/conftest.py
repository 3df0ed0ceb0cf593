import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # tests import their shared helpers from _shared

# the CLI keeps compiled kernels in ~/.cache/meojax; the tests, which call it in-process, do not
os.environ.setdefault("MEOJAX_COMPILE_CACHE", "0")

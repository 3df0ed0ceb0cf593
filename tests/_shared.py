import os
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def need_data(*parts: str) -> Path:
    """The path under ../shared/data, or skip the test with the reason. `deepmimic` is the
    package's own copy of the clips (byte for byte the shared ones, test_deepmimic checks), so
    that tests of DeepMimic clips run wherever meojax is installed."""
    if parts[:1] == ("deepmimic",):
        from meojax.io.deepmimic import PACKAGE_DATA

        return PACKAGE_DATA.joinpath(*parts[1:])
    p = DATA.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"needs {p} (the shared motion data is not on this machine)")
    return p


def xla_flags(*extra: str) -> str:
    """XLA_FLAGS for a process a test starts: this run's (conftest's), less any device count, plus `extra`."""
    kept = [f for f in os.environ.get("XLA_FLAGS", "").split() if "host_platform_device_count" not in f]
    return " ".join(kept + list(extra))

"""The engines under evaluation: a name for the tables and the infill strategy each runs."""

from __future__ import annotations

import dataclasses

from ..errors import MeojaxError


@dataclasses.dataclass(frozen=True, eq=False)
class Engine:
    """An engine under evaluation: a name for the tables and the infill strategy `apply` runs."""

    name: str
    infill: object
    """An infill name `apply` accepts ("spline"), or an `Infiller`."""


def as_engines(infill) -> list[Engine]:
    """Engines from a name, an `Infiller`, an `Engine`, or a sequence of them (names must differ)."""
    specs = [infill] if isinstance(infill, (str, Engine)) or callable(infill) else list(infill)
    engines = []
    for spec in specs:
        if isinstance(spec, Engine):
            engines.append(spec)
        elif isinstance(spec, str):
            engines.append(Engine(spec, spec))
        else:
            engines.append(Engine(getattr(spec, "name", type(spec).__name__), spec))
    names = [e.name for e in engines]
    if not engines or len(set(names)) != len(names):
        raise MeojaxError(f"engines need distinct names, got {names}")
    return engines

"""Names a package imports on first use (PEP 562): `meojax` and `meojax.infill` use it so that
importing them loads no JAX."""

from __future__ import annotations

import importlib
import sys


def lazy_attributes(package: str, table: dict[str, str]):
    """`__getattr__` and `__dir__` for `package`: each name of `table` comes from the module
    (relative to `package`) it maps to, on first use, and is then a plain attribute; any other
    name is tried as a submodule (`mj.motion.mirror`)."""

    def __getattr__(name: str):
        module = table.get(name)
        if module is None:
            try:
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as e:
                if e.name != f"{package}.{name}":
                    raise
                raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module, package), name)
        vars(sys.modules[package])[name] = value  # the next lookup is a plain attribute
        return value

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(table))

    return __getattr__, __dir__

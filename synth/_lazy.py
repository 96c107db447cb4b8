"""Attributes of a package that import their module on first use (PEP 562), so that
reading the specs (``texsynth --help``) does not import every method."""
from __future__ import annotations

import importlib
import sys


def lazy_attributes(package: str, table: dict[str, tuple[str, str | None]]):
    """A module ``__getattr__`` for ``package``: ``name -> (relative module, attribute or None)``."""

    def __getattr__(name):
        if name not in table:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, attr = table[name]
        mod = importlib.import_module(module, package)
        value = mod if attr is None else getattr(mod, attr)
        setattr(sys.modules[package], name, value)
        return value

    return __getattr__

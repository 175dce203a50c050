"""Package names imported on first use (PEP 562), for a package ``__init__``."""
from __future__ import annotations

import importlib


def lazy_getattr(package: str, where: dict[str, str], namespace: dict):
    """A module ``__getattr__`` for ``package``: name -> the module it comes from (``where``,
    relative names), imported on first use and kept in ``namespace`` (the package's globals).
    """
    def __getattr__(name):
        try:
            module = where[name]
        except KeyError:
            raise AttributeError(f'module {package!r} has no attribute {name!r}') from None
        value = getattr(importlib.import_module(module, package), name)
        namespace[name] = value
        return value
    return __getattr__

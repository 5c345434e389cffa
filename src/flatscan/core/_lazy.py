"""Package exports imported on first use (PEP 562), so that ``import flatscan`` stays cheap.

A package lists ``{name: module}``; ``from package import name`` then imports
``module`` only when ``name`` is first asked for (numba, scipy and OpenCV load
with the stages that need them, not with ``flatscan --help``).
"""

from __future__ import annotations

import importlib

__all__ = ["lazy_exports"]


def lazy_exports(package: str, table: dict[str, str], namespace: dict):
    """The ``__getattr__`` and ``__dir__`` of a package exporting ``table`` (``{name: module}``) lazily.

    Examples
    --------
    >>> import flatscan
    >>> flatscan.ScanError.__module__
    'flatscan.errors'
    >>> "flatten_scan" in dir(flatscan)
    True
    """

    def __getattr__(name: str):
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value  # later lookups skip __getattr__
        return value

    def __dir__():
        return sorted({*namespace, *table})

    return __getattr__, __dir__

"""A frozen dataclass tree as a JSON document and back: the reader and writer under ``metrics.json``.

:func:`to_plain` gives the JSON-ready form of a dataclass tree; :func:`from_plain`
reads a document back into a dataclass class, checking every key and value
against the type hints and naming the key path of the first problem
(:class:`MetricsSchemaError`). The schema itself is :mod:`flatscan.outputs.metrics`.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from types import NoneType, UnionType

import numpy as np

__all__ = ["MetricsSchemaError", "from_plain", "to_plain"]


class MetricsSchemaError(ValueError):
    """A ``metrics.json`` document that does not follow this schema (the message names the key)."""


def to_plain(x):
    """The JSON-ready form: dataclasses to dicts, tuples and arrays to lists, NaN/inf to None."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: to_plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, dict):
        return {str(k): to_plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [to_plain(v) for v in (x.tolist() if isinstance(x, np.ndarray) else x)]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


_HINTS: dict = {}


def _hints(cls) -> dict:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def from_plain(cls, doc, path: str = ""):
    """The dataclass ``cls`` read from the plain document ``doc`` (nested dataclasses too).

    ``path`` is the key path of ``doc`` in the whole document (``""`` at
    its root, else ending in "."); it prefixes every message. Raises
    :class:`MetricsSchemaError` for a missing or unknown key or a value of
    the wrong kind.
    """
    where = path.rstrip(".") or "metrics.json"
    if not isinstance(doc, dict):
        raise MetricsSchemaError(f"{where}: expected a mapping, got {type(doc).__name__}")
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(doc) - set(names))
    if unknown:
        raise MetricsSchemaError(f"{where}: unknown key {unknown[0]!r} (expected one of {', '.join(names)})")
    hints = _hints(cls)
    kw = {}
    for name, f in names.items():
        if name not in doc:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise MetricsSchemaError(f"{path}{name}: missing")
            continue
        kw[name] = _value(hints[name], doc[name], f"{path}{name}")
    return cls(**kw)


def _value(hint, v, path: str):
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, UnionType):
        if v is None:
            if NoneType in args:
                return None
            raise MetricsSchemaError(f"{path}: expected a value, got null")
        hint = next(a for a in args if a is not NoneType)
        return _value(hint, v, path)
    if v is None and hint is not typing.Any:
        raise MetricsSchemaError(f"{path}: expected a value, got null")
    if dataclasses.is_dataclass(hint):
        return from_plain(hint, v, path + ".")
    if typing.get_origin(hint) is tuple:
        if not isinstance(v, list):
            raise MetricsSchemaError(f"{path}: expected a list, got {type(v).__name__}")
        if args and dataclasses.is_dataclass(args[0]):  # a tuple of sections (the atlas's charts)
            return tuple(from_plain(args[0], x, f"{path}[{i}].") for i, x in enumerate(v))
        return tuple(v)
    if hint is float:
        if v is None or isinstance(v, bool) or not isinstance(v, (int, float)):
            raise MetricsSchemaError(f"{path}: expected a number, got {v!r}")
        return float(v)
    if hint in (int, bool, str, dict):
        if not isinstance(v, hint) or (hint is int and isinstance(v, bool)):
            raise MetricsSchemaError(f"{path}: expected {hint.__name__}, got {type(v).__name__}")
    return v

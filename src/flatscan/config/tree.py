"""Parse YAML into a frozen dataclass tree, driven by each field's type and ``metadata``.

One parser serves every config tree of flatscan (the pipeline's
:class:`~flatscan.core.settings.Settings`, a mesh file's
:class:`~flatscan.config.mesh_options.MeshOptions`, the sidecar
:class:`~flatscan.sources.range.sidecar.Sidecar`, a batch's
:class:`~flatscan.batch.config.ExecutorConfig`, a sequence's
:class:`~flatscan.sequence.config.AlignOptions`): a nested dataclass is a
YAML mapping, checked for unknown keys (with did-you-mean); a leaf is checked
by its annotated type (``int``, ``float``, ``bool``, ``str``, ``Path``,
``tuple[...]``, ``X | None``) and by the field's metadata:

``min`` / ``max``
    Bounds of a number, or of each item of a tuple.
``positive`` / ``allow_inf``
    A number > 0 / ``.inf`` accepted.
``choices`` / ``all``
    Accepted strings (of each item of a ``tuple[str, ...]``); with ``all``, the
    item ``all`` stands for every choice and the result keeps their order.
``none``
    YAML values that mean None besides null (``auto``, ``0``).
``broadcast`` / ``expected``
    One scalar stands for every item of a fixed-length tuple / how a message
    describes a value of the wrong shape.
``parse`` / ``dump``
    ``parse(value, path, problems, line) -> value or None`` for a field no type
    describes (a union of a name and a number ...), and its inverse for saving.

``switch``
    ``true`` / ``false`` for an optional field: on with this value (a nested
    tree: its defaults) / off (None), as ``cleanup: {smooth: true}``.
``inline``
    A nested tree whose keys sit at its parent's level (a sidecar's
    real-capture keys in ``Sidecar.extra``).
``yaml``
    False: not a key of the file (set by the caller through ``given``).

A field without a default, or with ``required`` in its metadata (a default for
code, none for a file), is a required key ("required key is missing"); a
tree with required keys is built only when all of them are valid (else
:func:`parse_tree` gives None). A node type may check its values together
with a ``_tree_check(node, raw, path, problems, line)`` static method (a
rule over two keys, an odd window size), returning the node or None.

Every problem goes to the :class:`~flatscan.config.schema.Problems` collector with
its dotted key path and line, so a file's problems are all reported together.
``Path`` fields resolve against ``base_dir`` (the folder of the config giving them).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import types
import typing
from pathlib import Path
from typing import Any

from flatscan.config.schema import (
    Problems, as_bool, as_choice, as_int, as_number, as_str, check_keys, describe, describe_list, join, line_of,
)

__all__ = ["parse_tree", "tree_to_dict", "tree_keys"]

_BAD = object()  # a leaf with a problem (recorded): keep the base value
_KEEP = object()  # null for a field that cannot be None: the base value stays


@functools.lru_cache(maxsize=None)
def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def _yaml_fields(cls) -> list:
    return [f for f in dataclasses.fields(cls) if f.metadata.get("yaml", True)]


def tree_keys(cls) -> list[str]:
    """The YAML keys of a dataclass tree node, in field order (an ``inline`` node's keys in its place)."""
    keys = []
    for f in _yaml_fields(cls):
        keys += tree_keys(_hints(cls)[f.name]) if f.metadata.get("inline") else [f.name]
    return keys


def _required(cls) -> list[str]:
    """The keys without a default: required."""
    return [f.name for f in _yaml_fields(cls) if f.metadata.get("required")
            or (f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING)]


def _split_optional(tp) -> tuple[Any, bool]:
    """``(X, True)`` for ``X | None``; ``(tp, False)`` otherwise."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) < len(typing.get_args(tp)):
            return (args[0] if len(args) == 1 else typing.Union[tuple(args)]), True
    return tp, False


def _plain_scalar(v: Any) -> Any:
    # numpy scalars from the Python API behave as their Python values
    if type(v).__module__ == "numpy" and hasattr(v, "item") and getattr(v, "ndim", 1) == 0:
        return v.item()
    return v


def _means_none(v: Any, meta: dict) -> bool:
    return any(type(v) is type(n) and v == n for n in meta.get("none", ()))


def _scalar(tp, meta: dict, v: Any, path: str, problems: Problems, line: int, base_dir: Path | None):
    """One scalar leaf by its type; ``_BAD`` when a problem was recorded."""
    if tp is bool:
        out = as_bool(v, path, problems, line)
    elif tp is int:
        out = as_int(v, path, problems, line, minimum=meta.get("min"), maximum=meta.get("max"))
    elif tp is float:
        out = as_number(v, path, problems, line, positive=meta.get("positive", False), minimum=meta.get("min"),
                        maximum=meta.get("max"), allow_inf=meta.get("allow_inf", False))
    elif tp is str:
        out = (as_choice(v, meta["choices"], path, problems, line) if "choices" in meta
               else as_str(v, path, problems, line))
    elif tp is Path:
        if isinstance(v, os.PathLike):
            v = os.fspath(v)
        out = as_str(v, path, problems, line)
        if out is not None:
            out = (base_dir / out) if base_dir is not None else Path(out)
    else:  # pragma: no cover -- a field type the parser does not know is a programming error
        raise TypeError(f"{path}: no parser for the field type {tp!r}")
    return _BAD if out is None else out


def _accepts(tp, v: Any) -> bool:
    """Whether ``v`` is a scalar of type ``tp`` (for ``broadcast``)."""
    if tp is int:
        return type(v) is int
    if tp is float:
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    return isinstance(v, tp)


def _expected_list(items: tuple, meta: dict) -> str:
    if "expected" in meta:
        return meta["expected"]
    if len(items) == 2 and items[1] is Ellipsis:
        return "a list"
    return f"a list of {len(items)} values"


def _tuple(tp, meta: dict, v: Any, path: str, problems: Problems, line: int, base_dir: Path | None):
    items = typing.get_args(tp)
    variadic = len(items) == 2 and items[1] is Ellipsis
    if not variadic and meta.get("broadcast") and _accepts(items[0], v):
        v = [v] * len(items)
    if not isinstance(v, list) or (variadic and not v) or (not variadic and len(v) != len(items)):
        problems.add(path, f"expected {_expected_list(items, meta)}, got {describe_list(v)}", line)
        return _BAD
    choices = meta.get("choices")
    if variadic and choices is not None and meta.get("all"):
        meta = {**meta, "choices": ("all", *choices)}
    out, bad = [], False
    for i, item in enumerate(v):
        kind = items[0] if variadic else items[i]
        r = _scalar(kind, meta, _plain_scalar(item), join(path, i), problems, line_of(v, i) or line, base_dir)
        bad |= r is _BAD
        out.append(r)
    if bad:
        return _BAD
    if variadic and choices is not None and meta.get("all"):
        names = set(choices) if "all" in out else set(out)
        return tuple(c for c in choices if c in names)
    return tuple(out)


def _leaf(tp, meta: dict, v: Any, path: str, problems: Problems, line: int, base_dir: Path | None):
    """A leaf value (not a nested tree); ``_BAD`` when a problem was recorded."""
    tp, optional = _split_optional(tp)
    v = _plain_scalar(v)
    if v is None:  # null: None where the field may be None, else the base value stays
        return None if optional else _KEEP
    if _means_none(v, meta):
        return None
    if "switch" in meta and isinstance(v, bool):
        return (tp() if dataclasses.is_dataclass(tp) else meta["switch"]) if v else None
    if "parse" in meta:
        out = meta["parse"](v, path, problems, line)
        return _BAD if out is None else out
    if dataclasses.is_dataclass(tp):  # an optional nested tree
        out = parse_tree(tp, v, problems, prefix=path, line=line, base_dir=base_dir)
        return _BAD if out is None else out
    if typing.get_origin(tp) is tuple:
        return _tuple(tp, meta, v, path, problems, line, base_dir)
    return _scalar(tp, meta, v, path, problems, line, base_dir)


def parse_tree(cls, raw: Any, problems: Problems, *, prefix: str = "", line: int = 0, base: Any = None,
               base_dir: Path | None = None, only_known: bool = False, given: dict | None = None):
    """Validate a YAML mapping into the dataclass ``cls`` (a tree of frozen dataclasses).

    Parameters
    ----------
    cls : dataclass type
        The tree's node type; nested dataclass fields are nested mappings.
    raw : mapping or None
        Parsed YAML (:func:`flatscan.config.loader.load_yaml` keeps lines for messages).
        None gives ``base`` unchanged.
    problems : Problems
        Collector: every problem with its dotted key path and line. A key with a
        problem keeps its ``base`` value.
    prefix : str
        Dotted path of ``raw`` (``defaults``, ``scans[2].mesh_options``).
    line : int
        Line of ``raw`` itself, for a problem with ``raw`` as a whole.
    base : cls instance, optional
        Values for the keys ``raw`` does not give (``cls()`` otherwise).
    base_dir : Path, optional
        Folder that relative ``Path`` fields resolve against; left relative otherwise.
    only_known : bool
        Look only at ``cls``'s keys and leave the others to the caller (a scan
        entry mixes settings with its own keys); otherwise unknown keys are problems.
    given : dict, optional
        Values of the fields that are not keys of the file (``yaml: False``),
        for a tree built without ``base``.

    Returns
    -------
    cls instance or None
        None for a tree with required keys when one of them is missing or
        invalid, or any of its keys has a problem.
    """
    required = [k for k in _required(cls) if k not in (given or {})] if base is None else []
    if base is None and not required:
        base = cls()
    if raw is None and base is not None:
        return base
    names = tree_keys(cls)
    n0 = len(problems.items) if base is None else 0  # problems of a tree built from nothing
    if only_known:
        if not isinstance(raw, dict):
            return base
    elif not check_keys(raw, names, prefix, problems, required=required, line=line):
        return base
    hints = _hints(cls)
    upd = {}
    for f in _yaml_fields(cls):
        tp = hints[f.name]
        below = None if base is None else getattr(base, f.name)
        if f.metadata.get("inline"):
            upd[f.name] = parse_tree(tp, raw, problems, prefix=prefix, line=line, base=below, base_dir=base_dir,
                                     only_known=True)
            continue
        if f.name not in raw:
            continue
        value, path, ln = raw[f.name], join(prefix, f.name), line_of(raw, f.name) or line
        if dataclasses.is_dataclass(tp):
            out = parse_tree(tp, value, problems, prefix=path, line=ln, base=below, base_dir=base_dir)
            if out is not None:
                upd[f.name] = out
            continue
        out = _leaf(tp, f.metadata, value, path, problems, ln, base_dir)
        if out is not _BAD and out is not _KEEP:
            upd[f.name] = out
    if base is not None:
        node = dataclasses.replace(base, **upd)
    elif len(problems.items) > n0 or any(k not in upd for k in required):
        return None  # a tree with required keys is built only when they are all valid
    else:
        node = cls(**{**(given or {}), **upd})
    check = getattr(cls, "_tree_check", None)
    return node if check is None else check(node, raw, prefix, problems, line)


def _dump(value: Any, meta: dict, omit_none: bool = False) -> Any:
    if "dump" in meta:
        return meta["dump"](value)
    if value is None:
        named = [n for n in meta.get("none", ()) if isinstance(n, str)]
        return named[0] if named else None
    if dataclasses.is_dataclass(value):
        return tree_to_dict(value, omit_none=omit_none)
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, tuple):
        return [_dump(v, {}) for v in value]
    return value


def tree_to_dict(node: Any, *, omit_none: bool = False) -> dict:
    """The YAML form of a dataclass tree (paths as strings, tuples as lists); parses back to ``node``.

    ``omit_none`` leaves out the keys whose value is None (a sidecar written
    back lists only what it sets).
    """
    out = {}
    for f in _yaml_fields(type(node)):
        value = getattr(node, f.name)
        if f.metadata.get("inline"):
            out.update(tree_to_dict(value, omit_none=omit_none))
        elif not (omit_none and value is None):
            out[f.name] = _dump(value, f.metadata, omit_none)
    return out

"""YAML loading for flatscan's configs and sidecars.

PyYAML implements YAML 1.1, which has traps for a configuration file:

* ``1e-3`` is not a float (1.1 wants ``1.0e-3``): we resolve YAML 1.2 floats;
* ``yes``/``no``/``on``/``off`` become booleans: only ``true``/``false`` do here,
  so ``method: no`` stays the string ``"no"``;
* duplicate keys pass silently, the last one winning: here they are an error;
* ``010`` is octal and ``1_000`` an int: we keep YAML 1.2 integers;
* a deeply nested document (``[[[[...]]]]`` 5000 deep) overflows Python's stack
  in PyYAML's recursive composer: nesting is limited to :data:`MAX_DEPTH` levels.

Mappings and sequences come back as :class:`MarkedDict` and :class:`MarkedList`,
plain ``dict``/``list`` subclasses that remember the line of each key/item, so
a validator can say *where* a problem is.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml

__all__ = ["MarkedDict", "MarkedList", "load_yaml", "loads_yaml", "YamlError", "MAX_DEPTH", "MAX_BYTES"]

# Deepest nesting of mappings and lists accepted; flatscan's own files are a few levels deep.
MAX_DEPTH = 64
# Largest YAML file read: a batch of thousands of inline sidecars is well under a megabyte.
MAX_BYTES = 16 * 1024 * 1024


class YamlError(ValueError):
    """The file is not valid YAML, or has duplicate keys."""


class MarkedDict(dict):
    """A dict that knows the 1-based line of itself and of each key."""

    line: int = 0
    lines: dict

    def line_of(self, key) -> int:
        return self.lines.get(key, self.line)


class MarkedList(list):
    """A list that knows the 1-based line of itself and of each item."""

    line: int = 0
    lines: list

    def line_of(self, index: int) -> int:
        return self.lines[index] if 0 <= index < len(self.lines) else self.line


class _Loader(yaml.SafeLoader):
    _depth = 0

    def compose_node(self, parent, index):
        # PyYAML composes (and constructs) recursively: refuse a depth that would exhaust the stack
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise YamlError(f"line {mark.line + 1}: nested more than {MAX_DEPTH} levels deep "
                                "(lists or mappings inside each other); a flatscan file needs a few")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


# Drop YAML 1.1 implicit resolvers for bool/int/float and install YAML 1.2 core ones.
_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag not in (
        "tag:yaml.org,2002:bool", "tag:yaml.org,2002:float", "tag:yaml.org,2002:int")]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:int", re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"), list("-+0123456789"))
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
               r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))


def _construct_int(loader, node):
    text = loader.construct_scalar(node)
    if text.startswith(("0o", "0x")):
        return int(text, 0)
    return int(text, 10)


def _construct_float(loader, node):
    text = loader.construct_scalar(node).lower()
    if text.endswith(("inf", "nan")):
        sign = -1.0 if text.startswith("-") else 1.0
        return sign * float("inf") if "inf" in text else float("nan")
    return float(text)


def _construct_mapping(loader, node):
    loader.flatten_mapping(node)
    out = MarkedDict()
    out.line = node.start_mark.line + 1
    out.lines = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise YamlError(f"line {key_node.start_mark.line + 1}: a mapping key must be a plain value") from None
        if key in out:
            raise YamlError(
                f"line {key_node.start_mark.line + 1}: duplicate key {key!r} "
                f"(first given on line {out.lines[key]})")
        out[key] = loader.construct_object(value_node, deep=True)
        out.lines[key] = key_node.start_mark.line + 1
    return out


def _construct_sequence(loader, node):
    out = MarkedList(loader.construct_object(child, deep=True) for child in node.value)
    out.line = node.start_mark.line + 1
    out.lines = [child.start_mark.line + 1 for child in node.value]
    return out


_Loader.add_constructor("tag:yaml.org,2002:int", _construct_int)
_Loader.add_constructor("tag:yaml.org,2002:float", _construct_float)
_Loader.add_constructor("tag:yaml.org,2002:map", _construct_mapping)
_Loader.add_constructor("tag:yaml.org,2002:seq", _construct_sequence)


def loads_yaml(text: str, *, source: str = "<string>") -> Any:
    """Parse YAML text with flatscan's rules (see the module docstring).

    Raises
    ------
    YamlError
        With ``source`` and the line of the problem in the message.
    """
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 -- a SafeLoader subclass
    except YamlError as exc:
        raise YamlError(f"{source}: {exc}") from None
    except RecursionError:  # pragma: no cover -- MAX_DEPTH keeps the composer well within the stack
        raise YamlError(f"{source}: nested too deeply to parse") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise YamlError(f"{source}: {where}invalid YAML: {problem}") from None


def _read_text(path: Path) -> str:
    """The text of a regular file: a FIFO, device or folder is refused without waiting on it."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # opening a FIFO for reading would block
    except FileNotFoundError:
        raise YamlError(f"{path}: file not found") from None
    except OSError as exc:
        raise YamlError(f"{path}: cannot read ({exc.strerror})") from None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a folder" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode)
                    else "a device or socket")
            raise YamlError(f"{path}: not a regular file ({kind}); only regular files are read")
        if st.st_size > MAX_BYTES:
            raise YamlError(f"{path}: {st.st_size:,} bytes, more than a YAML config or sidecar holds "
                            f"(at most {MAX_BYTES:,}); is it the right file?")
        try:
            data = f.read(MAX_BYTES + 1)
        except OSError as exc:
            raise YamlError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise YamlError(f"{path}: not a UTF-8 text file") from None


def summary(text: str, limit: int = 40) -> str:
    """``a text of N characters starting '...'``: a file's text in a message, never echoed whole."""
    words = " ".join(text.split())
    start = words if len(words) <= limit else words[:limit - 3] + "..."
    return f"a text of {len(text)} characters starting {start!r}"


def load_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file with flatscan's rules.

    Every flatscan file (batch, sequence and settings configs, sidecars) is a
    mapping: a document that is one plain text (``/etc/passwd``, a secrets
    file) is refused here with a summary of it, never echoed.

    Raises
    ------
    YamlError
        When the file is missing, not a regular file (a FIFO is refused, not
        waited on), larger than :data:`MAX_BYTES`, unreadable, not UTF-8, not
        valid YAML or a plain text; the message names the file.
    """
    path = Path(path)
    text = _read_text(path)
    doc = loads_yaml(text, source=str(path))
    if isinstance(doc, str):
        raise YamlError(f"{path}: expected a mapping of keys (a YAML config), got {summary(text)}")
    return doc

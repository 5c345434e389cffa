"""Validation helpers that collect every problem, with its path and line.

Validators take the value, its dotted path (``scans[2].camera.fx``) and a
:class:`Problems` collector; they return the converted value or ``None`` and
record what is wrong, so a file's problems are all reported together.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from typing import Any, Iterable

from flatscan.config.loader import MarkedDict, MarkedList, summary

__all__ = [
    "ConfigError", "Problem", "Problems", "check_keys", "as_number", "as_int", "as_bool",
    "as_str", "as_choice", "as_number_list", "describe",
]


@dataclass(frozen=True)
class Problem:
    """One validation problem."""

    path: str
    message: str
    line: int = 0

    def format(self, source: str) -> str:
        where = f"{source}:{self.line}" if self.line else source
        return f"{where}: {self.path}: {self.message}" if self.path else f"{where}: {self.message}"


class ConfigError(ValueError):
    """A config or sidecar has problems; ``problems`` lists them all."""

    def __init__(self, source: str, problems: Iterable[Problem]):
        self.source = str(source)
        self.problems = list(problems)
        super().__init__("\n".join(p.format(self.source) for p in self.problems))


@dataclass
class Problems:
    """Collector of problems for one source file."""

    source: str
    items: list[Problem] = field(default_factory=list)

    def add(self, path: str, message: str, line: int = 0) -> None:
        self.items.append(Problem(path, message, line))

    def raise_if_any(self) -> None:
        if self.items:
            raise ConfigError(self.source, self.items)

    def __bool__(self) -> bool:
        return bool(self.items)


def describe(value: Any) -> str:
    """Short description of a bad value for messages: ``'abc'``, ``true``, a list."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "nothing (null)"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str) and len(value) > 60:  # a file's text (a link to /etc/passwd ...): never whole
        return summary(value)
    return repr(value)


def describe_list(value: Any) -> str:
    """:func:`describe`, a list by its length (where a list was expected: "got a list" would not say why)."""
    if isinstance(value, list):
        return f"a list of {len(value)} item{'s' if len(value) != 1 else ''}" if value else "an empty list"
    return describe(value)


def join(path: str, key: Any) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def line_of(parent: Any, key: Any) -> int:
    if isinstance(parent, (MarkedDict, MarkedList)):
        return parent.line_of(key)
    return 0


def check_keys(mapping: Any, allowed: Iterable[str], path: str, problems: Problems,
               *, required: Iterable[str] = (), line: int = 0) -> bool:
    """Check that ``mapping`` is a mapping with only ``allowed`` keys.

    Unknown keys name the closest valid key; missing required keys are
    reported. Returns False when ``mapping`` is not a mapping at all.
    """
    allowed = list(allowed)
    if not isinstance(mapping, dict):
        problems.add(path, f"expected a mapping, got {describe(mapping)}",
                     getattr(mapping, "line", 0) or line)
        return False
    for key in mapping:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
            hint = f" (did you mean `{close[0]}`?)" if close else f" (valid keys: {', '.join(sorted(allowed))})"
            problems.add(join(path, key), f"unknown key{hint}", line_of(mapping, key))
    for key in required:
        if key not in mapping:
            problems.add(join(path, key), "required key is missing", getattr(mapping, "line", 0))
    return True


def as_number(value: Any, path: str, problems: Problems, line: int = 0, *,
              positive: bool = False, minimum: float | None = None,
              maximum: float | None = None, allow_inf: bool = False) -> float | None:
    """A real number (ints accepted, booleans and strings refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "a positive number" if positive else "a number"
        problems.add(path, f"expected {kind}, got {describe(value)}", line)
        return None
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        problems.add(path, f"expected a finite number, got {value}", line)
        return None
    if positive and not value > 0:
        problems.add(path, f"expected a positive number, got {value:g}", line)
        return None
    if minimum is not None and value < minimum:
        problems.add(path, f"expected a number >= {minimum:g}, got {value:g}", line)
        return None
    if maximum is not None and value > maximum:
        problems.add(path, f"expected a number <= {maximum:g}, got {value:g}", line)
        return None
    return value


def as_int(value: Any, path: str, problems: Problems, line: int = 0, *,
           minimum: int | None = None, maximum: int | None = None) -> int | None:
    """An integer (booleans and floats refused)."""
    if isinstance(value, bool) or not isinstance(value, int):
        problems.add(path, f"expected an integer, got {describe(value)}", line)
        return None
    if minimum is not None and value < minimum:
        problems.add(path, f"expected an integer >= {minimum}, got {value}", line)
        return None
    if maximum is not None and value > maximum:
        problems.add(path, f"expected an integer <= {maximum}, got {value}", line)
        return None
    return int(value)


def as_bool(value: Any, path: str, problems: Problems, line: int = 0) -> bool | None:
    if not isinstance(value, bool):
        problems.add(path, f"expected true or false, got {describe(value)}", line)
        return None
    return value


def as_str(value: Any, path: str, problems: Problems, line: int = 0) -> str | None:
    if not isinstance(value, str) or not value:
        problems.add(path, f"expected a non-empty string, got {describe(value)}", line)
        return None
    return value


def as_choice(value: Any, choices: Iterable[str], path: str, problems: Problems,
              line: int = 0) -> str | None:
    choices = list(choices)
    if not isinstance(value, str) or value not in choices:
        opts = ", ".join(f"`{c}`" for c in choices)
        hint = ""
        if isinstance(value, str):
            close = difflib.get_close_matches(value, choices, n=1, cutoff=0.6)
            hint = f" (did you mean `{close[0]}`?)" if close else ""
        problems.add(path, f"expected one of {opts}, got {describe(value)}{hint}", line)
        return None
    return value


def as_number_list(value: Any, length: int, path: str, problems: Problems, line: int = 0,
                   *, positive: bool = False) -> list[float] | None:
    """A list of exactly ``length`` numbers."""
    if not isinstance(value, list) or len(value) != length:
        problems.add(path, f"expected a list of {length} numbers, got {describe(value)}", line)
        return None
    out = []
    for i, item in enumerate(value):
        num = as_number(item, join(path, i), problems, line_of(value, i) or line, positive=positive)
        if num is None:
            return None
        out.append(num)
    return out

"""The packages' lazy ``_EXPORTS`` tables, checked as the import-linter contract cannot check them.

A table maps a public name to the module that defines it and is imported on first
use (:func:`flatscan.core._lazy.lazy_exports`): the module is a string, so
``lint-imports`` never sees the import. Here every entry must resolve (the module
imports and holds the name; a function or class by its ``__module__``: the module
itself, or a module inside the package it names) and
the module must be one the exporting package may import under the layers of
``pyproject.toml`` (its own package, or a layer below its own; never a sibling).
"""

from __future__ import annotations

import importlib
import inspect
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("flatscan", "flatscan.core", "flatscan.outputs", "flatscan.sources", "flatscan.sequence")


def layers() -> list[list[str]]:
    """The layers of the import contract, top first, each a list of its sibling packages."""
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    (contract,) = [c for c in conf["tool"]["importlinter"]["contracts"] if c["type"] == "layers"]
    return [[p.strip() for p in layer.split("|")] for layer in contract["layers"]]


def _inside(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def home(module: str, table: list[list[str]]) -> tuple[int, str] | None:
    """(layer index, sibling package) of ``module``, or None when no layer holds it (the root package)."""
    for k, layer in enumerate(table):
        for pkg in layer:
            if _inside(module, pkg):
                return k, pkg
    return None


def may_import(importer: str, module: str, table: list[list[str]]) -> bool:
    """Whether ``importer`` may import ``module`` under the layers ``table``."""
    a, b = home(importer, table), home(module, table)
    if a is None:  # the root package's facade sits above every layer
        return True
    if b is None:
        return False
    if a[1] == b[1]:  # inside one package
        return True
    return b[0] > a[0]  # a lower layer; a sibling (same layer, another package) is not


def test_the_layer_rule_itself():
    table = [["flatscan.cli"], ["flatscan.batch", "flatscan.compare"], ["flatscan.run"], ["flatscan.core"]]
    assert may_import("flatscan.batch", "flatscan.core.mesh", table)
    assert may_import("flatscan.batch", "flatscan.batch.sources", table)
    assert not may_import("flatscan.batch", "flatscan.compare.run", table)  # sibling
    assert not may_import("flatscan.core", "flatscan.run", table)  # upwards
    assert not may_import("flatscan.run", "flatscan.unlisted", table)
    assert may_import("flatscan", "flatscan.cli", table)


@pytest.mark.parametrize("package", PACKAGES)
def test_every_lazy_export_resolves_to_the_module_it_names_and_respects_the_layers(package):
    table = layers()
    exports = importlib.import_module(package)._EXPORTS
    assert exports, package
    problems = []
    for name, module in exports.items():
        if not may_import(package, module, table):
            problems.append(f"{name}: {package} may not import {module} (import contract in pyproject.toml)")
            continue
        try:
            value = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError) as exc:
            problems.append(f"{name}: {module}: {exc}")
            continue
        if (inspect.isclass(value) or inspect.isfunction(value)) and not _inside(value.__module__, module):
            problems.append(f"{name}: defined in {value.__module__}, the table names {module}")
        if getattr(importlib.import_module(package), name) is not value:
            problems.append(f"{name}: {package}.{name} is not {module}.{name}")
    assert not problems, "\n".join(problems)


def test_every_package_with_a_table_is_checked():
    found = {".".join(p.relative_to(ROOT / "src").parent.parts) for p in (ROOT / "src" / "flatscan").rglob("__init__.py")
             if "_EXPORTS" in p.read_text(encoding="utf-8")}
    assert found == set(PACKAGES)

"""The public API: every name in ``flatscan.__all__`` has an Examples section, and each runs as written."""

from __future__ import annotations

import doctest
import importlib

import pytest

import flatscan

PUBLIC = [n for n in flatscan.__all__ if n != "__version__"]
# Entry points of the layers below the top level whose examples are documentation too.
MODULES = ["flatscan.core.flatten", "flatscan.core.geodesic.make", "flatscan.core._lazy"]


def test_the_public_names_are_the_entry_points():
    assert {"process_scan", "process_mesh_file", "flatten_scan", "flatten", "Surface", "Flattening",
            "GeodesicSolver", "ScanError", "Settings", "settings_from"} <= set(PUBLIC)
    assert set(PUBLIC) <= set(dir(flatscan))
    with pytest.raises(AttributeError, match="module 'flatscan' has no attribute 'nothing'"):
        flatscan.nothing  # noqa: B018


@pytest.mark.parametrize("name", PUBLIC)
def test_each_public_name_has_examples_that_run(name):
    obj = getattr(flatscan, name)
    assert "Examples\n    --------" in (obj.__doc__ or ""), f"{name} has no Examples section"
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    globs = dict(vars(importlib.import_module(obj.__module__)))  # as doctest.testmod runs them
    tests = [t for t in finder.find(obj, name, globs=globs) if t.examples]
    assert tests, name
    for t in tests:
        runner.run(t)
    assert runner.summarize(verbose=False).failed == 0


@pytest.mark.parametrize("module", MODULES)
def test_module_examples(module):
    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0

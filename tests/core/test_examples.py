"""The Examples sections of the core's entry points run as written."""

from __future__ import annotations

import doctest

import pytest

import flatscan.core.flatten
import flatscan.core.geodesic.make


@pytest.mark.parametrize("module", [flatscan.core.flatten, flatscan.core.geodesic.make])
def test_examples(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0

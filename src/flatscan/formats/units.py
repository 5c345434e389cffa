"""Length units of input files: the one table lives in :mod:`flatscan.core.units` (config and formats both read it)."""

from __future__ import annotations

from flatscan.core import UNITS, metres_per_unit

__all__ = ["UNITS", "metres_per_unit"]

"""flatscan against baseline parameterisations (the paper's Fig. 13).

* :mod:`flatscan.compare.baselines` -- Tutte/Floater-style fixed-boundary
  maps, LSCM and ARAP through libigl, fitted to the surface like flatscan's
  flattenings;
* :mod:`flatscan.compare.run` -- every method on one mesh, measured the same
  way (no I/O);
* :mod:`flatscan.compare.figure` -- the side-by-side figure;
* :mod:`flatscan.compare.scan` -- one scan folder in, ``compare.csv``,
  ``compare.json`` and ``compare.png`` out (or one mesh file in,
  ``compare.csv`` and ``compare.json`` out);
* :mod:`flatscan.compare.atlas` -- a mesh file's map (an atlas for a
  closed surface or handles) against xatlas, both measured the same way.

Command line: ``flatscan compare SCAN --out OUT`` or ``flatscan compare MESH --out OUT``
(:mod:`flatscan.cli.compare`).
"""

from __future__ import annotations

from flatscan.compare.baselines import BASELINES, fit_to_surface, flatten_arap, flatten_lscm, flatten_tutte
from flatscan.compare.run import (
    COLUMNS, FLATSCAN_METHODS, METHODS, Comparison, MethodResult, compare_methods, comparison_rows, format_table,
)
from flatscan.compare.scan import compare_scan

__all__ = [
    "BASELINES",
    "COLUMNS",
    "FLATSCAN_METHODS",
    "METHODS",
    "Comparison",
    "MethodResult",
    "compare_methods",
    "compare_scan",
    "comparison_rows",
    "fit_to_surface",
    "flatten_arap",
    "flatten_lscm",
    "flatten_tutte",
    "format_table",
]

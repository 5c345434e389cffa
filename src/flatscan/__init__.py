"""flatscan: texture mapping of range-image scans by surface flattening.

The method is Zigelman, Kimmel and Kiryati, "Texture mapping using surface
flattening via multi-dimensional scaling": geodesic distances by fast marching
on the triangulated scan (Section II), flattening by classical scaling
(Section IV) and mapping of texture between surface and plane (Sections V-VI).

Coordinate frames used throughout the package:

* ``(row, col)`` -- pixel indices of the range image, row 0 at the top;
* ``(u, v)`` -- the grid parameterisation, ``u = col`` and ``v = row``;
* ``x, y, z`` -- metres in the scanner frame (camera looks along +z);
* ``(s, t)`` -- the flat plane produced by the flattening, metres.

The public entry points (imported on first use, so ``import flatscan`` is
cheap):

* :func:`process_scan` -- flatten a range-capture scan folder into an output folder;
* :func:`process_mesh_file` -- flatten an OBJ/PLY mesh file;
* :func:`flatten_scan` -- either of the two, by the kind of source;
* :func:`flatten` -- the core: a :class:`Surface` in, a :class:`Flattening` out;
* :class:`Surface`, :class:`Grid`, :class:`Flattening`, :class:`Settings`,
  :func:`settings_from` -- the core's data;
* :class:`GeodesicSolver`, :func:`make_solver` -- geodesic distances;
* :class:`ScanError` -- a scan that failed (names the scan and the stage).
"""

from flatscan.core._lazy import lazy_exports

__version__ = "0.1.0"

_EXPORTS = {
    "process_scan": "flatscan.run",
    "process_mesh_file": "flatscan.run",
    "flatten_scan": "flatscan.run",
    "flatten": "flatscan.core.flatten",
    "Flattening": "flatscan.core.flatten",
    "Surface": "flatscan.core.surface",
    "Grid": "flatscan.core.surface",
    "Settings": "flatscan.core.settings",
    "settings_from": "flatscan.config.settings",
    "GeodesicSolver": "flatscan.core.geodesic.solver",
    "make_solver": "flatscan.core.geodesic.make",
    "ScanError": "flatscan.errors",
}
__all__ = [*_EXPORTS, "__version__"]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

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
"""

from flatscan.errors import ScanError

__all__ = ["ScanError", "__version__"]
__version__ = "0.1.0"

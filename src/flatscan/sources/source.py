"""A scan to run, as its front end: :func:`as_source` turns what a caller names into one.

Both front ends have the same two steps, the pipeline's ``read`` and ``mesh``
stages (:func:`flatscan.run.flatten_scan`): ``source.read()`` reads the files,
``source.surface(raw, settings)`` makes the :class:`~flatscan.core.surface.Surface`.
This is the one place that tells a range capture from a mesh file by what the
caller gave.
"""

from __future__ import annotations

from pathlib import Path

from flatscan.sources.mesh import MeshSource
from flatscan.sources.mesh.meshfile import MESH_SUFFIXES
from flatscan.sources.range.sidecar import Sidecar
from flatscan.sources.range.surface import RangeSource

__all__ = ["as_source"]


def as_source(source) -> RangeSource | MeshSource:
    """The front end of a scan.

    Parameters
    ----------
    source : RangeSource, MeshSource, Sidecar, str or Path
        A range capture (its sidecar, scan folder or ``scan.yaml``) or a mesh
        file (a :class:`MeshSource`, or the path of an ``.obj`` / ``.ply``,
        taken with default options).

    Returns
    -------
    RangeSource or MeshSource

    Raises
    ------
    TypeError
        For anything else.
    """
    if isinstance(source, (RangeSource, MeshSource)):
        return source
    if isinstance(source, Sidecar):
        return RangeSource(source)
    if isinstance(source, (str, Path)):
        p = Path(source)
        if p.suffix.lower() in MESH_SUFFIXES and not p.is_dir():
            return MeshSource(p, p.name)
        return RangeSource(p)
    raise TypeError(f"source: expected a RangeSource, MeshSource, Sidecar or path, got {type(source).__name__}")

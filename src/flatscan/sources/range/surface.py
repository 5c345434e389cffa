"""Range captures as a :class:`~flatscan.core.surface.Surface`: the range front end.

sidecar -> capture (:func:`flatscan.sources.range.capture.capture_from_sidecar`: the
readers, the sidecar's clean-up filters) -> grid mesh
(:func:`flatscan.core.mesh.triangulate_grid`: cut at depth jumps, largest
edge-connected component kept, no pinch vertex) -> :class:`Surface` with its pixel :class:`Grid` and the
capture's texture as its colours (registered to the grid, so every vertex's
texture position is its own pixel).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flatscan.core import triangulate_grid
from flatscan.core import CaptureInfo, Cleaning, Colors, Grid, Surface
from flatscan.sources.range.capture import Capture
from flatscan.sources.range.capture import capture_from_sidecar
from flatscan.sources.range.sidecar import Sidecar, read_sidecar

__all__ = ["RangeSource", "capture_info", "surface_from_capture"]

# Fewer kept vertices than this cannot hold a landmark grid worth flattening.
_MIN_VERTICES = 9


@dataclass(frozen=True)
class RangeSource:
    """A range capture as a scan to run: its validated sidecar (or its folder / ``scan.yaml``).

    The counterpart of a :class:`~flatscan.sources.mesh.MeshSource`:
    :meth:`read` is the pipeline's ``read`` stage and :meth:`surface` its
    ``mesh`` stage.

    Attributes
    ----------
    sidecar : Sidecar or Path
    """

    sidecar: Sidecar | Path

    @property
    def name(self) -> str:
        sc = self.sidecar
        return sc.name if isinstance(sc, Sidecar) else Path(sc).name

    def read(self) -> Capture:
        """The capture: the sidecar (read when a path) and the files it names."""
        sc = self.sidecar if isinstance(self.sidecar, Sidecar) else read_sidecar(self.sidecar)
        return capture_from_sidecar(sc)

    def surface(self, cap: Capture, settings) -> Surface:
        """The capture triangulated (:func:`surface_from_capture`, ``settings.mesh.jump_factor``)."""
        return surface_from_capture(cap, jump_factor=settings.mesh.jump_factor)


def capture_info(cap: Capture) -> CaptureInfo:
    """The capture's description (``metrics.json``'s ``grid.capture``): grid, valid pixels, depth range, files."""
    return CaptureInfo(grid=tuple(int(x) for x in cap.shape), valid_pixels=int(cap.mask.sum()),
                       depth_range_m=(float(np.nanmin(cap.depth)), float(np.nanmax(cap.depth))),
                       footprint_median_m=float(np.nanmedian(cap.footprint)),
                       range_kind=cap.meta.get("range_kind"), texture_kind=cap.meta.get("texture_kind", "image"),
                       texture_coverage=cap.meta.get("texture_coverage"),
                       invalid_counts=cap.meta.get("invalid_counts"), resolved_paths=cap.meta.get("resolved_paths"))


def surface_from_capture(cap: Capture, *, jump_factor: float = 5.0) -> Surface:
    """Triangulate a capture's grid into a :class:`Surface` (paper Section II: the range image as a mesh).

    Parameters
    ----------
    cap : Capture
        x/y/z metres on the ``(row, col)`` grid, its mask, texture and
        footprint.
    jump_factor : float, keyword-only
        Depth-jump rule of :func:`flatscan.core.mesh.triangulate_grid`
        (``settings.mesh.jump_factor``).

    Returns
    -------
    Surface
        ``F`` counter-clockwise in ``(u, v)`` (the package winding); colours
        the capture's texture at each vertex's own pixel, sampled where
        ``mask & texture_mask``; ``info`` the capture's :class:`CaptureInfo`.

    Raises
    ------
    ValueError
        When the kept component has fewer than 9 vertices.
    """
    mesh = triangulate_grid(cap.points, cap.mask, footprint=cap.footprint, jump_factor=jump_factor)
    if mesh.n_vertices < _MIN_VERTICES:
        raise ValueError(f"the kept component has only {mesh.n_vertices} vertices")
    tmask = cap.mask if cap.texture_mask is None else (cap.mask & cap.texture_mask)
    colors = Colors(texture=cap.texture, texture_mask=tmask, vertex_rc=mesh.vertex_pixel.astype(np.float64))
    dropped = tuple(int(s) for s in mesh.component_sizes[1:])
    msgs = []
    if mesh.cut_triangles:
        msgs.append(f"{mesh.cut_triangles} triangles cut at depth jumps")
    if dropped:
        msgs.append(f"{len(mesh.component_sizes)} components: kept the largest, {mesh.n_vertices} vertices")
    if mesh.nonmanifold_vertices:
        msgs.append(f"{mesh.nonmanifold_vertices} non-manifold vertices (triangle fans touching at one pixel) "
                    f"resolved: {mesh.hinged_pieces} hinged pieces ({mesh.hinged_triangles} triangles) and "
                    f"{mesh.fan_triangles} triangles of smaller fans dropped")
    cleaning = Cleaning(depth_jump_triangles=int(mesh.cut_triangles), dropped_component_sizes=dropped,
                        nonmanifold_vertices=mesh.nonmanifold_vertices, hinged_pieces=mesh.hinged_pieces,
                        hinged_triangles=mesh.hinged_triangles, fan_triangles=mesh.fan_triangles,
                        messages=tuple(msgs), details={"filters": cap.meta.get("cleanup")})
    grid = Grid(mesh.vertex_pixel, mesh.pixel_vertex, footprint=cap.footprint, jump_factor=jump_factor)
    return Surface(name=cap.name, V=mesh.V, F=mesh.F, colors=colors, grid=grid, cleaning=cleaning,
                   info=capture_info(cap))

"""A coarser level of a range-image grid mesh, for the geodesics of large captures.

The paper flattens a sparse set of landmarks (25 x 25 on a sub-grid of the
range image, Section IV) and fills in the rest of the surface by
interpolation in the (u, v) plane (Section VI). Only the geodesic distances
need the mesh itself, and fast marching costs O(n log n) per landmark on n
vertices: on a megapixel capture that is minutes and an ``(L, n)`` distance
matrix of gigabytes. The multi-resolution path therefore measures the
geodesics on a *coarser level of the same capture*: every ``step``-th pixel
along rows and columns of the kept mesh's valid pixels, triangulated with the
same rules as the full grid (:func:`flatscan.core.mesh.triangulate_grid`: split
along the shorter 3D diagonal, depth-jump cut, largest component), so the
distances are still measured on the scanned surface, sampled ``step`` pixels
apart. The full-resolution vertices then get their (s, t) from that level
(:func:`flatscan.core.interpolate.multires.upsample_st`).

Frames: the coarse level's :class:`~flatscan.core.mesh.GridMesh` lives on the
lattice, its ``vertex_pixel`` and ``pixel_vertex`` are in lattice indices
``(i, j)``; lattice node ``(i, j)`` is full-resolution pixel
``(row, col) = origin + step * (i, j)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatscan.core.mesh.triangulate import GridMesh, triangulate_grid

__all__ = ["CoarseLevel", "coarse_level", "coarse_step"]


@dataclass(frozen=True, eq=False)
class CoarseLevel:
    """A decimated grid mesh and its place on the full-resolution grid.

    Attributes
    ----------
    mesh : GridMesh
        The coarse mesh; ``V`` x/y/z metres (a subset of the full mesh's
        vertices), ``F`` counter-clockwise in the lattice's (u, v),
        ``vertex_pixel`` / ``pixel_vertex`` in lattice ``(i, j)`` indices.
    step : int
        Pixels between neighbouring lattice nodes (``k >= 1``).
    origin : tuple of int
        Full-resolution ``(row, col)`` of lattice node ``(0, 0)``.
    fine_vertex : ndarray, shape (nc,), int64
        Full-resolution vertex id of each coarse vertex.
    """

    mesh: GridMesh
    step: int
    origin: tuple[int, int]
    fine_vertex: np.ndarray

    @property
    def pixel(self) -> np.ndarray:
        """Full-resolution ``(row, col)`` of each coarse vertex, shape (nc, 2), int64."""
        return np.asarray(self.origin, np.int64) + self.step * self.mesh.vertex_pixel

    def to_pixels(self, ij: np.ndarray) -> np.ndarray:
        """Lattice ``(i, j)`` (any float/int array ``(..., 2)``) to full-resolution ``(row, col)``."""
        return np.asarray(self.origin, np.float64) + self.step * np.asarray(ij, np.float64)


def _check_max_vertices(max_vertices) -> int:
    if isinstance(max_vertices, bool) or not isinstance(max_vertices, (int, np.integer)) or max_vertices < 1:
        raise ValueError(f"max_vertices: expected a positive integer, got {max_vertices!r}")
    return int(max_vertices)


def _origin(mask: np.ndarray, step: int = 1) -> tuple[int, int]:
    """Lattice origin centred in the valid pixels' bounding box.

    The ``(extent - 1) % step`` pixels the lattice cannot reach are split
    between both ends, so the coarse level is not biased towards one side
    (its landmark sub-grid, laid over the lattice's own bounding box, then
    shares its centre with the full-resolution one).
    """
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    r0 = rows[0] + ((rows[-1] - rows[0]) % step) // 2
    c0 = cols[0] + ((cols[-1] - cols[0]) % step) // 2
    return int(r0), int(c0)


def coarse_step(mask: np.ndarray, max_vertices: int, *, origin: tuple[int, int] | None = None) -> int:
    """Smallest lattice step that leaves at most ``max_vertices`` valid nodes.

    Parameters
    ----------
    mask : ndarray, shape (H, W), bool
        Valid pixels (e.g. ``mesh.pixel_vertex >= 0``).
    max_vertices : int
        Upper bound on the valid lattice nodes, hence on the coarse mesh's
        vertices (triangulation only drops nodes).
    origin : (int, int), optional, keyword-only
        Full-resolution ``(row, col)`` of lattice node ``(0, 0)``; default:
        centred in the valid pixels' bounding box for each tried step.

    Returns
    -------
    int
        ``k >= 1``, the smallest with ``mask[r0::k, c0::k].sum() <= max_vertices``.

    Raises
    ------
    ValueError
        If ``mask`` is not a 2-D array with a valid pixel, or
        ``max_vertices`` is not a positive integer.
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2 or not mask.any():
        raise ValueError(f"mask: expected a 2-D boolean array with a valid pixel, got shape {mask.shape}")
    max_vertices = _check_max_vertices(max_vertices)
    k = 1
    while True:
        r0, c0 = _origin(mask, k) if origin is None else (int(origin[0]), int(origin[1]))
        if int(np.count_nonzero(mask[r0::k, c0::k])) <= max_vertices:
            return k
        k += 1


def coarse_level(mesh: GridMesh, *, max_vertices: int | None = None, step: int | None = None,
                 footprint: np.ndarray | None = None, jump_factor: float = 5.0) -> CoarseLevel:
    """Decimate a grid mesh to every ``step``-th pixel and triangulate it again.

    The lattice is centred in the bounding box of the mesh's vertex pixels
    (the ``(extent - 1) % step`` pixels it cannot reach are split between
    both ends). Its nodes are the full mesh's vertices found there
    (pixels of the kept component only); they are triangulated by
    :func:`flatscan.core.mesh.triangulate_grid` on the ``step``-times coarser grid
    with the same depth-jump rule, keeping the largest component.

    Parameters
    ----------
    mesh : GridMesh
        The full-resolution mesh.
    max_vertices : int, optional, keyword-only
        Choose ``step`` as the smallest giving at most this many valid
        lattice nodes (:func:`coarse_step`).
    step : int, optional, keyword-only
        The lattice step, instead of ``max_vertices`` (exactly one of the two).
    footprint : ndarray, shape (H, W), float64, optional, keyword-only
        Full-resolution pixel footprint in metres (as given to
        :func:`flatscan.core.mesh.triangulate_grid`); a lattice node's footprint
        is ``step`` times its pixel's. Estimated on the coarse grid when
        omitted.
    jump_factor : float, keyword-only
        Depth-jump rule of :func:`flatscan.core.mesh.triangulate_grid`.

    Returns
    -------
    CoarseLevel

    Raises
    ------
    ValueError
        If neither or both of ``max_vertices`` and ``step`` are given, either
        is not a positive integer, ``footprint`` has the wrong shape, or no
        triangle survives on the coarse grid (``step`` too large).
    """
    if not isinstance(mesh, GridMesh):
        raise ValueError(f"mesh: expected a GridMesh, got {type(mesh).__name__}")
    if (max_vertices is None) == (step is None):
        raise ValueError("max_vertices, step: give exactly one of them")
    on = mesh.pixel_vertex >= 0
    if step is None:
        step = coarse_step(on, max_vertices)
    elif isinstance(step, bool) or not isinstance(step, (int, np.integer)) or step < 1:
        raise ValueError(f"step: expected a positive integer, got {step!r}")
    k = int(step)
    r0, c0 = _origin(on, k)
    pv = mesh.pixel_vertex[r0::k, c0::k]
    node_on = pv >= 0
    points = np.full(pv.shape + (3,), np.nan)
    points[node_on] = mesh.V[pv[node_on]]
    fp = None
    if footprint is not None:
        footprint = np.asarray(footprint, dtype=np.float64)
        if footprint.shape != mesh.shape:
            raise ValueError(f"footprint: expected shape {mesh.shape}, got {footprint.shape}")
        fp = footprint[r0::k, c0::k] * k
    try:
        coarse = triangulate_grid(points, node_on, footprint=fp, jump_factor=jump_factor)
    except ValueError as exc:
        raise ValueError(f"step: no coarse triangle survives at step {k} ({exc})") from exc
    ij = coarse.vertex_pixel
    fine = pv[ij[:, 0], ij[:, 1]].astype(np.int64)
    return CoarseLevel(mesh=coarse, step=k, origin=(int(r0), int(c0)), fine_vertex=fine)

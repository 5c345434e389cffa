"""What a surface was made from: the typed record each front end attaches to its :class:`Surface`.

A range capture's front end fills a :class:`CaptureInfo`, a mesh file's a
:class:`MeshFileInfo`; the core carries the record untouched (it reads no
file and asks only ``surface.grid is not None``), and the outputs write it
as ``metrics.json``'s ``grid.capture`` or ``mesh_file`` section
(:mod:`flatscan.outputs.metrics` uses these classes as its schema). Every
field is JSON-ready: numbers, strings, tuples and plain dicts.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CaptureInfo", "MeshFileInfo"]


@dataclass(frozen=True)
class CaptureInfo:
    """A range capture as read: its grid, valid pixels, depth range, footprint and files.

    Attributes
    ----------
    grid : tuple of int
        ``(H, W)`` of the range grid, after the ROI crop.
    valid_pixels : int
        Pixels valid after the sidecar's ``invalid:`` rules and its steps.
    depth_range_m : tuple of float
        Nearest and farthest valid depth, metres.
    footprint_median_m : float or None
        Median surface size of a pixel, metres.
    range_kind, texture_kind : str or None
        What the range file held (``exr``, ``points`` ...) and where the
        colour came from (``image``, ``shading`` ...).
    texture_coverage : float or None
        Share of the valid pixels whose colour is known (a separate colour camera).
    invalid_counts : dict or None
        Pixels each ``invalid:`` rule dropped, by rule name.
    resolved_paths : dict or None
        The range (and texture) files as resolved (links followed).
    """

    grid: tuple[int, ...]
    valid_pixels: int
    depth_range_m: tuple[float | None, ...]
    footprint_median_m: float | None
    range_kind: str | None = None
    texture_kind: str | None = None
    texture_coverage: float | None = None
    invalid_counts: dict | None = None
    resolved_paths: dict | None = None


@dataclass(frozen=True)
class MeshFileInfo:
    """A mesh file as read: the file, its counts and units, its options and the clean-up report.

    ``orientation`` is the one field the front end cannot know: the outputs
    fill it from the flattening (:func:`flatscan.outputs.assemble.metrics_document`).
    """

    file: str
    format: str
    vertices: int  # as stored in the file
    triangles: int
    polygons: int
    units_m: float
    texture: str | None = None
    has_uv: bool = False
    has_vertex_colors: bool = False
    notes: tuple[str, ...] = ()
    resolved_paths: dict | None = None  # the mesh, its .mtl and texture files as resolved (links followed)
    cut_plane: tuple[float, ...] | None = None  # (nx, ny, nz, offset): triangles with n . centroid < offset are removed
    orientation: dict | None = None
    options: dict | None = None
    clean_report: dict | None = None
    method: str = "farthest-point landmarks, classical scaling, landmark MDS (paper Section VI, Fig. 12)"

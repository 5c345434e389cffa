"""The ``surface``, ``cleaning`` and ``grid`` sections of a scan's ``metrics.json``, one map or an atlas alike."""

from __future__ import annotations

from flatscan.core import Settings, Surface
from flatscan.core.flatten import Flattening
from flatscan.outputs import metrics as M

__all__ = ["grid_sections", "shared_sections"]


def shared_sections(surface: Surface, settings: Settings, q, flat: Flattening | None = None) -> dict:
    """The ``surface`` and ``cleaning`` sections, and a capture's ``grid`` (one map or an atlas alike)."""
    grid = surface.grid is not None
    cl = surface.cleaning
    details = cl.details if not grid else {}
    surf = M.SurfaceCounts(vertices=surface.n_vertices, triangles=surface.n_triangles,
                           components=1 + len(cl.dropped_component_sizes),
                           dropped_component_sizes=tuple(int(c) for c in cl.dropped_component_sizes[:49]),
                           boundary_loops=details.get("boundary_loops", q.boundary_loops),
                           nonmanifold_vertices=details.get("nonmanifold_vertices", 0))
    cleaning = M.Cleaning(dropped_components=len(cl.dropped_component_sizes),
                          depth_jump_triangles=cl.depth_jump_triangles,
                          filters=cl.details.get("filters") if grid else None,
                          cut_plane_triangles=cl.cut_plane_triangles, nonmanifold_edges=details.get("nonmanifold_edges"),
                          nonmanifold_triangles=cl.nonmanifold_triangles, degenerate_triangles=cl.degenerate_triangles,
                          duplicate_triangles=cl.duplicate_triangles, unreferenced_vertices=cl.unreferenced_vertices,
                          inconsistent_edges=details.get("inconsistent_edges"),
                          nonmanifold_vertices=cl.nonmanifold_vertices, hinged_pieces=cl.hinged_pieces,
                          hinged_triangles=cl.hinged_triangles, fan_triangles=cl.fan_triangles)
    out = dict(surface=surf, cleaning=cleaning)
    if grid:
        out.update(grid_sections(surface, flat, settings))
    return out


def grid_sections(surface: Surface, flat: Flattening | None, settings: Settings) -> dict:
    """Range captures: grid landmarks and the ``grid`` section (capture, geodesic level); an atlas (no
    ``flat``): the ``grid`` section alone."""
    c = surface.source
    capture = M.CaptureInfo(grid=tuple(c["grid"]), valid_pixels=c["valid_pixels"],
                            depth_range_m=tuple(c["depth_range_m"]), footprint_median_m=c["footprint_median_m"],
                            range_kind=c["range_kind"], texture_kind=c["texture_kind"],
                            texture_coverage=c["texture_coverage"], invalid_counts=c.get("invalid_counts"),
                            resolved_paths=c.get("resolved_paths"))
    if flat is None:
        return dict(grid=M.Grid(capture=capture))
    lm, level = flat.landmarks, flat.level
    return dict(
        landmarks=M.LandmarkInfo(count=lm.k, kind="grid", grid=tuple(lm.grid_shape),
                                 missing_nodes=int((lm.node_vertex < 0).sum())),
        grid=M.Grid(capture=capture, geodesic_level=None if level is None else M.GeodesicLevelInfo(
            step=level.step, origin_pixel=tuple(level.origin), vertices=level.mesh.n_vertices,
            triangles=level.mesh.n_triangles, max_vertices=settings.geodesic.max_vertices,
            grid=tuple(level.mesh.shape))))

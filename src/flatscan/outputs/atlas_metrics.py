"""The ``atlas`` section of ``metrics.json`` (part of the schema, :mod:`flatscan.outputs.metrics`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["AtlasInfo", "AtlasChart"]


@dataclass(frozen=True)
class AtlasChart:
    """One chart of an atlas (:func:`flatscan.core.atlas.build.build_atlas`)."""

    chart: int  # its id: the value of its texels in chart_ids.png is chart + 1
    triangles: int
    vertices: int
    area_share: float  # of the surface area
    method: str  # "flatten" (geodesic MDS + the refinement) or "plane" (a planar chart projected exactly)
    stretch_l2: float | None  # Sander's L2 stretch of the chart, after its best scale
    stress1: float | None  # the refinement's Stress-1 over the chart's landmark -> vertex geodesics
    flips: int  # flipped or collapsed triangles


@dataclass(frozen=True)
class AtlasInfo:
    """Surfaces that are no disk: the atlas's charts, seams and packing, per chart and in total."""

    reason: str  # why an atlas and not one map (closed, handles, a scene, a map over the bound, atlas.mode)
    charts: int
    seam_length_share: float  # seam edges' length over all edges' length (each edge counted once)
    utilization: float  # flat chart area over the atlas's w x h texels
    stretch_l2: float | None  # Sander's L2 stretch of the whole atlas after the best global scale
    stress1: float | None  # area-weighted RMS of the charts' Stress-1
    flips: int  # flipped or collapsed triangles, all charts
    overlap_texels: int  # texels whose centre two triangles cover
    area_kept: float  # share of the surface area mapped with non-zero flat area
    size: tuple[int, ...]  # (h, w) texels
    gutter: int  # texels between charts
    pixel_size_m: float
    packer: str = "xatlas"
    per_chart: tuple[AtlasChart, ...] = ()

"""Settings of every stage, as frozen dataclasses shaped like the YAML (no parsing here).

The tree mirrors the YAML keys one to one (``settings.geodesic.max_vertices`` is
``geodesic: {max_vertices: ...}``); :mod:`flatscan.config.settings` parses YAML into it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Settings", "MeshSettings", "LandmarkSettings", "GeodesicSettings", "SmacofSettings",
           "TextureSettings", "ChessboardSettings", "MetricsSettings", "QualitySettings", "OUTPUTS", "MIN_LEVEL_VERTICES"]

# Smallest non-zero ``geodesic.max_vertices`` accepted from YAML (a coarser level cannot hold a
# landmark grid worth flattening).
MIN_LEVEL_VERTICES = 100

OUTPUTS = ("flat_texture", "chessboard_overlay", "flat_chessboard", "st_map", "mesh", "landmarks",
           "metrics", "geodesic_vs_flat", "distortion")


@dataclass(frozen=True)
class MeshSettings:
    jump_factor: float = 5.0


@dataclass(frozen=True)
class TextureSettings:
    pixel_size: float | None = None  # metres per flat-texture pixel; None = auto
    scale: float = 1.0  # multiplies the auto pixel size
    max_size: int = 4096  # cap on the flat texture's larger side (pixels)


@dataclass(frozen=True)
class ChessboardSettings:
    square: float = 0.01  # metres
    image: Path | None = None  # a user image used as the flat texture instead


@dataclass(frozen=True)
class LandmarkSettings:
    grid: tuple[int, int] = (25, 25)  # landmark sub-grid (rows, cols) in (u, v)


@dataclass(frozen=True)
class GeodesicSettings:
    method: str = "fmm"  # fmm (fast marching) or dijkstra (edge graph)
    # Multi-resolution path: when the kept mesh has more vertices, the geodesics and the landmark
    # flattening run on a decimated grid of at most this many vertices (None = never).
    max_vertices: int | None = 60000


@dataclass(frozen=True)
class SmacofSettings:
    max_iter: int = 300
    tol: float = 1e-6


@dataclass(frozen=True)
class MetricsSettings:
    pair_samples: int = 20000  # vertex pairs of the Stress-1 sample
    seed: int = 0  # seed of that sample


@dataclass(frozen=True)
class QualitySettings:
    """Thresholds of the quality verdict (:func:`flatscan.outputs.quality.assess`); above them: a warning."""

    max_foldover_fraction: float = 0.05  # of the triangles flipped in (s, t)
    max_collapsed_area_fraction: float = 0.01  # of the surface area in collapsed triangles
    collapse_ratio: float = 1e-3  # a triangle is collapsed below this flat / surface area (after the global scale)
    max_inner_loop_ratio: float = 0.5  # longest inner boundary loop / outer loop length
    min_spectrum_share: float = 0.7  # share of the two kept classical-scaling eigenvalues


@dataclass(frozen=True)
class Settings:
    """Options of every pipeline stage, one field per top-level YAML key."""

    mesh: MeshSettings = field(default_factory=MeshSettings)
    landmarks: LandmarkSettings = field(default_factory=LandmarkSettings)
    geodesic: GeodesicSettings = field(default_factory=GeodesicSettings)
    interpolation: str = "landmark"
    refine: str = "none"
    smacof: SmacofSettings = field(default_factory=SmacofSettings)
    texture: TextureSettings = field(default_factory=TextureSettings)
    chessboard: ChessboardSettings = field(default_factory=ChessboardSettings)
    metrics: MetricsSettings = field(default_factory=MetricsSettings)
    quality: QualitySettings = field(default_factory=QualitySettings)
    outputs: tuple[str, ...] = OUTPUTS

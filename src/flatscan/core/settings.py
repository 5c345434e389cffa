"""Settings of every stage, as frozen dataclasses shaped like the YAML (no parsing here).

The tree mirrors the YAML keys one to one (``settings.geodesic.max_vertices`` is
``geodesic: {max_vertices: ...}``); :mod:`flatscan.config.settings` parses YAML into it
generically, from each field's type and its ``metadata``:

* ``min`` / ``max``: bounds of a number (of each item of a tuple);
* ``positive``: a number > 0; ``allow_inf``: ``.inf`` accepted;
* ``choices``: the accepted strings (of each item of a ``tuple[str, ...]``); ``all``: the item
  ``all`` stands for every choice;
* ``none``: YAML values that mean None besides null (``auto``, ``0``);
* ``broadcast``: one scalar stands for every item of a fixed-length tuple;
* ``expected``: how a message describes the value when its shape is wrong.

``Path`` fields are resolved against the folder of the config that gives them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Settings", "MeshSettings", "LandmarkSettings", "GeodesicSettings", "SmacofSettings",
           "InjectiveSettings", "AtlasSettings", "TextureSettings", "ChessboardSettings", "MetricsSettings", "QualitySettings", "OUTPUTS", "MIN_LEVEL_VERTICES"]

# Smallest non-zero ``geodesic.max_vertices`` accepted from YAML (a coarser level cannot hold a
# landmark grid worth flattening).
MIN_LEVEL_VERTICES = 100

OUTPUTS = ("flat_texture", "chessboard_overlay", "flat_chessboard", "st_map", "mesh", "landmarks",
           "metrics", "geodesic_vs_flat", "distortion", "chart_ids", "atlas_seams")


@dataclass(frozen=True)
class MeshSettings:
    jump_factor: float = field(default=5.0, metadata={"positive": True, "allow_inf": True})


@dataclass(frozen=True)
class TextureSettings:
    # metres per flat-texture pixel; None = auto
    pixel_size: float | None = field(default=None, metadata={"positive": True, "none": ("auto",)})
    scale: float = field(default=1.0, metadata={"positive": True})  # multiplies the auto pixel size
    # cap on the flat texture's larger side (pixels)
    max_size: int = field(default=4096, metadata={"min": 16, "max": 65536})


@dataclass(frozen=True)
class ChessboardSettings:
    square: float = field(default=0.01, metadata={"positive": True})  # metres
    # a user image used as the flat texture instead (relative to the config's folder)
    image: Path | None = None


@dataclass(frozen=True)
class LandmarkSettings:
    # landmark sub-grid (rows, cols) in (u, v); one integer n means (n, n)
    grid: tuple[int, int] = field(default=(25, 25), metadata={"min": 2, "max": 200, "broadcast": True,
                                                               "expected": "an integer or [rows, cols]"})
    # farthest-point landmarks of a surface without a pixel grid (a mesh file); at most its vertices
    count: int = field(default=625, metadata={"min": 3})


@dataclass(frozen=True)
class GeodesicSettings:
    method: str = field(default="fmm", metadata={"choices": ("fmm", "dijkstra")})  # fast marching or edge graph
    # Multi-resolution path: when the kept mesh has more vertices, the geodesics and the landmark
    # flattening run on a decimated grid of at most this many vertices (None = never).
    max_vertices: int | None = field(default=60000, metadata={"min": MIN_LEVEL_VERTICES, "none": (0,)})


@dataclass(frozen=True)
class SmacofSettings:
    max_iter: int = field(default=300, metadata={"min": 1})
    tol: float = field(default=1e-6, metadata={"positive": True})


@dataclass(frozen=True)
class InjectiveSettings:
    """Options of ``refine: injective`` (:func:`flatscan.core.refine.refine_injective`)."""

    mu: float = field(default=0.4, metadata={"positive": True})  # weight of the distortion barrier
    max_iter: int = field(default=300, metadata={"min": 1})
    # relative energy change to stop at: the Newton steps of a range scene end in a linear crawl (projected
    # Hessians), the OpenNI frame at 1e-6 took 56 steps where 1e-5 stops at 34, Stress-1 0.13900 -> 0.13893
    tol: float = field(default=1e-5, metadata={"positive": True})
    # landmark rows of the stress term (farthest-point subset when there are more)
    max_landmarks: int = field(default=64, metadata={"min": 3})
    seed: int = field(default=0, metadata={"min": 0})  # seed of that subset
    # Surfaces with more vertices are refined on their geodesic level, then upsampled and unfolded
    # locally; without a level under the limit they are not refined (the quality verdict says so):
    # a full-resolution refinement of a 130,000-vertex capture takes a minute on two cores (null: no limit).
    max_vertices: int | None = field(default=100000, metadata={"min": 3})
    # a triangle over this many times the median area of its neighbours (a chord across a curved border)
    # stays in the barrier without weight (core.refine.weights); null: none (an atlas chart's triangles)
    outlier_area: float | None = field(default=10.0, metadata={"min": 1.0})
    # the free boundary kept from running over itself: "guard" (only steps that would add a crossing to a
    # start without one are refused) or "barrier" (the start's crossings uncurled locally, then a boundary
    # barrier, core.refine.boundary: 0 overlaps on 5 of the 6 captures of configs/real.yaml that had some,
    # at 1.3-3.7 times the refine seconds; benchmarks/boundary.py)
    boundary: str = field(default="guard", metadata={"choices": ("guard", "barrier")})


@dataclass(frozen=True)
class MetricsSettings:
    pair_samples: int = field(default=20000, metadata={"min": 10})  # vertex pairs of the Stress-1 sample
    seed: int = field(default=0, metadata={"min": 0})  # seed of that sample


@dataclass(frozen=True)
class QualitySettings:
    """Thresholds of the quality verdict (:func:`flatscan.outputs.quality.assess`); above them: a warning."""

    max_foldover_fraction: float = field(default=0.05, metadata={"positive": True})  # of the triangles flipped in (s, t)
    # of the surface area in collapsed triangles
    max_collapsed_area_fraction: float = field(default=0.01, metadata={"positive": True})
    # a triangle is collapsed below this flat / surface area (after the global scale)
    collapse_ratio: float = field(default=1e-3, metadata={"positive": True})
    max_inner_loop_ratio: float = field(default=0.5, metadata={"positive": True})  # longest inner boundary loop / outer loop length
    min_spectrum_share: float = field(default=0.7, metadata={"positive": True, "max": 1.0})  # share of the two kept classical-scaling eigenvalues
    # of the surface's vertices in the components the clean-up dropped (the largest is flattened)
    max_dropped_fraction: float = field(default=0.05, metadata={"min": 0.0, "max": 1.0})


@dataclass(frozen=True)
class AtlasSettings:
    """Options of the atlas (:func:`flatscan.core.atlas.build.build_atlas`) a surface gets when it is no disk."""

    # auto: an atlas when the surface is closed, has handles, fails the inner-loop rule, or its one map
    # folds or exceeds disk_max_stretch; always; never (one map, the paper's, whatever the surface)
    mode: str = field(default="auto", metadata={"choices": ("auto", "always", "never")})
    disk_max_stretch: float = field(default=1.5, metadata={"min": 1.0})  # Sander L2 bound of a disk's one map
    max_stretch: float = field(default=1.003, metadata={"min": 1.0})  # Sander L2 bound of every chart's map
    max_curvature: float = field(default=4.0, metadata={"min": 0.0})  # steradians a merged chart may hold
    sharp_angle_deg: float = field(default=60.0, metadata={"positive": True, "max": 180.0})  # creases are seams
    gutter: int = field(default=2, metadata={"min": 0, "max": 256})  # texels between charts
    chart_landmarks: int = field(default=32, metadata={"min": 3})  # farthest-point landmarks per chart
    # auto: a surface that could be one map (a disk by its topology: the inner-loop rule, a fold, the stretch
    # bound) gets an atlas only up to this many vertices; a full-frame range scene (130k-270k) took 3-7 min
    # as an atlas against 20-50 s as one map. Closed surfaces and handles get an atlas at any size.
    max_vertices: int = field(default=60_000, metadata={"min": 1})


@dataclass(frozen=True)
class Settings:
    """Options of every pipeline stage, one field per top-level YAML key.

    Examples
    --------
    >>> from flatscan import Settings
    >>> s = Settings()
    >>> s.landmarks.grid, s.geodesic.method, s.interpolation
    ((25, 25), 'fmm', 'landmark')
    """

    mesh: MeshSettings = field(default_factory=MeshSettings)
    landmarks: LandmarkSettings = field(default_factory=LandmarkSettings)
    geodesic: GeodesicSettings = field(default_factory=GeodesicSettings)
    interpolation: str = field(default="landmark", metadata={"choices": ("landmark", "bilinear")})
    # injective (default): a fold-free map after interpolation; none: the paper's exact method;
    # smacof: stress majorization of the landmark layout
    refine: str = field(default="injective", metadata={"choices": ("none", "smacof", "injective")})
    smacof: SmacofSettings = field(default_factory=SmacofSettings)
    injective: InjectiveSettings = field(default_factory=InjectiveSettings)
    texture: TextureSettings = field(default_factory=TextureSettings)
    chessboard: ChessboardSettings = field(default_factory=ChessboardSettings)
    metrics: MetricsSettings = field(default_factory=MetricsSettings)
    quality: QualitySettings = field(default_factory=QualitySettings)
    atlas: AtlasSettings = field(default_factory=AtlasSettings)
    # output names; "all" stands for every one (kept in the order of OUTPUTS)
    outputs: tuple[str, ...] = field(default=OUTPUTS, metadata={"choices": OUTPUTS, "all": True,
                                                               "expected": "a list of output names"})

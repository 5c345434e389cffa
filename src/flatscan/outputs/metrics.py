"""The schema of ``metrics.json``: a dataclass tree written with a ``schema_version``.

Sections shared by both inputs (``summary``, ``surface``, ``cleaning``,
``landmarks``, ``mds``, ``stress1``, ``distortion``, ``texture``,
``quality``, ``settings``, ``seconds``), one section only a range capture
has (``grid``: the capture and the geodesic level) and one only a mesh file
has (``mesh_file``: the file, its units, the cut plane, the clean-up report,
the orientation rule). A key that does not apply to an input is ``null``.
The two input records (:class:`~flatscan.core.provenance.CaptureInfo`,
:class:`~flatscan.core.provenance.MeshFileInfo`) are the front ends' own,
carried by the surface.
``sequence`` is filled only for a frame of ``flatscan sequence`` (its motion
into the sequence reference's (s, t) plane and its own canvas before it).

:meth:`Metrics.to_dict` gives the JSON-ready document; :meth:`Metrics.from_dict`
reads one back, refusing another ``schema_version`` or an unknown key with a
message that names it. The README's "metrics.json" section lists the keys.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from flatscan.outputs.doctree import MetricsSchemaError, from_plain, to_plain

from flatscan.core.provenance import CaptureInfo, MeshFileInfo
from flatscan.outputs.atlas_metrics import AtlasInfo, AtlasChart

__all__ = ["SCHEMA_VERSION", "Metrics", "Summary", "SurfaceCounts", "CleaningCounts", "LandmarkInfo", "Smacof",
           "Refinement", "Mds", "Stress1", "Distortion", "TextureInfo", "Quality", "CaptureInfo", "GeodesicLevelInfo",
           "GridInfo", "MeshFileInfo", "SequenceAlignment", "AtlasInfo", "AtlasChart", "MetricsSchemaError"]

#: Version of the layout below; version 1 is the unversioned dictionary of flatscan before the schema.
SCHEMA_VERSION = 3

#: What each earlier version lacks, for the message that refuses it.
_CHANGES = {2: "version 3 added the 'sequence' section (a sequence frame's motion into the reference plane; "
               "null for a single scan), the 'atlas' section, mds.refinement.boundary_overlaps, "
               "quality.dropped_fraction and mesh_file.resolved_paths"}


@dataclass(frozen=True)
class Summary:
    """The key figures of a scan: a batch's ``summary.csv`` row (one column per key)."""

    scan: str
    input: str  # "range" (a capture on a pixel grid) or "mesh" (a mesh file)
    n_vertices: int
    n_triangles: int
    n_landmarks: int
    stress1_landmarks: float | None
    stress1_pairs: float | None
    spectrum_share: float | None
    negative_mass: float | None
    foldovers: int
    flat_texture_size: tuple[int, ...]
    quality: str = "ok"  # "ok", "warning" or "atlas"
    quality_reasons: str = ""  # the reasons, "; "-joined
    geodesic_step: int | None = None  # range captures: pixels between geodesic-level vertices
    seconds: float | None = None  # the whole scan

    def to_dict(self) -> dict:
        d = to_plain(self)
        if d["geodesic_step"] is None:  # grid-only column: absent for a mesh file, as before the schema
            del d["geodesic_step"]
        return d


@dataclass(frozen=True)
class SurfaceCounts:
    """The surface that was flattened (after clean-up)."""

    vertices: int
    triangles: int
    components: int  # connected components found; the largest is kept
    dropped_component_sizes: tuple[int, ...] = ()  # vertex counts of the others (at most 50)
    boundary_loops: int | None = None
    nonmanifold_vertices: int | None = None


@dataclass(frozen=True)
class CleaningCounts:
    """What clean-up removed. Each input fills its own keys; the others are null.

    Range captures: ``depth_jump_triangles`` (triangles cut at depth jumps)
    and ``filters`` (the sidecar's ``cleanup:`` filters with their counts).
    Mesh files: the rest (from :class:`flatscan.core.mesh.checks.MeshReport`).
    Both: ``dropped_components`` and the non-manifold vertices resolved
    (``nonmanifold_vertices``, ``hinged_pieces``, ``hinged_triangles``,
    ``fan_triangles``: :mod:`flatscan.core.mesh.manifold`).
    """

    dropped_components: int = 0
    depth_jump_triangles: int | None = None
    filters: dict | None = None
    cut_plane_triangles: int | None = None
    nonmanifold_edges: int | None = None
    nonmanifold_triangles: int | None = None
    degenerate_triangles: int | None = None
    duplicate_triangles: int | None = None
    unreferenced_vertices: int | None = None
    inconsistent_edges: int | None = None
    nonmanifold_vertices: int | None = None  # both: vertices where triangle fans met, resolved
    hinged_pieces: int | None = None  # both: pieces that shared only a vertex with the kept one, dropped
    hinged_triangles: int | None = None  # their triangles
    fan_triangles: int | None = None  # both: triangles of the smaller fans at a pinch vertex, dropped


@dataclass(frozen=True)
class LandmarkInfo:
    count: int
    kind: str  # "grid" (range captures) or "farthest points" (mesh files)
    grid: tuple[int, ...] | None = None
    missing_nodes: int | None = None
    start_vertex: int | None = None  # file vertex of the first farthest point
    covering_radius_m: float | None = None


@dataclass(frozen=True)
class Smacof:
    stress1_before: float | None
    stress1_after: float | None
    iterations: int
    converged: bool


@dataclass(frozen=True)
class Refinement:
    """``refine: injective`` (:func:`flatscan.core.refine.refine_injective`): the map made fold-free."""

    method: str  # "injective"
    start: str  # "given", "repaired" (locally), "untangled", "tutte" or "none" (no fold-free start found)
    iterations: int  # untangling included
    untangle_iterations: int
    stress1_before: float | None  # over the refinement's landmark -> vertex pairs, metric scale
    stress1_after: float | None
    fold_free: bool  # no flipped and no collapsed triangle
    folded_triangles: int  # flipped or collapsed triangles left (0 when fold_free)
    converged: bool
    reason: str  # why it stopped, or why no fold-free map was reached
    landmarks: int  # landmark rows of the stress term
    seconds: float | None = None
    on: str = "mesh"  # "mesh", or "geodesic level": refined there, then upsampled (and its folds unfolded locally)
    vertices: int | None = None  # vertices of the mesh the refinement ran on
    # pairs of boundary edges that cross in (s, t): 0 with fold_free is a globally injective map
    boundary_overlaps: int | None = None


@dataclass(frozen=True)
class Mds:
    eigenvalues: tuple[float, ...]
    spectrum_share: float | None  # share of the two kept eigenvalues in the absolute spectrum
    negative_mass: float | None
    refine: str
    smacof: Smacof | None = None
    refinement: Refinement | None = None


@dataclass(frozen=True)
class Stress1:
    """Kruskal's Stress-1 of flat against geodesic distances.

    ``*_pairs`` at metric scale (the flat distances as they are, metres);
    ``*_pairs_best_scale`` after the least-squares scale of the flat
    distances (null when not measured).
    """

    landmark_pairs: float | None
    vertex_pairs: float | None
    vertex_pairs_count: int
    seed: int
    landmark_pairs_best_scale: float | None = None
    vertex_pairs_best_scale: float | None = None
    vertex_pairs_on: str = "mesh"  # "mesh" or "geodesic level"


@dataclass(frozen=True)
class Distortion:
    """:func:`flatscan.core.metrics.distortion_summary`, with untrustworthy stretch figures flagged.

    ``stretch_l2`` / ``stretch_linf`` are null when not finite or dominated
    by collapsed triangles (flat area below ``quality.collapse_ratio`` of the
    surface area); ``stretch_note`` then says which, and
    ``stretch_l2_uncollapsed`` is the L2 norm over the other triangles.
    """

    stretch_l2: float | None
    stretch_linf: float | None
    area_distortion_mean: float | None
    area_distortion_p95: float | None
    angle_distortion_mean_deg: float | None
    angle_distortion_p95_deg: float | None
    conformal_mean: float | None
    conformal_p95: float | None
    foldovers: int
    scale: float | None
    n_triangles: int
    n_degenerate: int
    collapsed_triangles: int = 0
    collapsed_area_fraction: float = 0.0
    stretch_l2_uncollapsed: float | None = None
    stretch_note: str | None = None


@dataclass(frozen=True)
class TextureInfo:
    source: str  # "capture", "texture", "vertex_colors" or "shading"
    pixel_size_m: float
    size: tuple[int, ...]
    bounds_st_m: tuple[float, ...]
    foldover_triangles: int


@dataclass(frozen=True)
class Quality:
    """The verdict on a flattening (:func:`flatscan.outputs.quality.assess`)."""

    verdict: str  # "ok", "warning", or "atlas" (no disk: an atlas of fold-free charts, see the atlas section)
    reasons: tuple[str, ...] = ()
    foldover_fraction: float | None = None
    collapsed_area_fraction: float | None = None
    non_orientable: bool | None = None
    boundary_loops: int | None = None
    inner_loop_ratio: float | None = None  # longest inner boundary loop / outer loop length
    spectrum_share: float | None = None
    dropped_fraction: float | None = None  # of the vertices, in components the clean-up dropped


@dataclass(frozen=True)
class GeodesicLevelInfo:
    step: int
    origin_pixel: tuple[int, ...]
    vertices: int
    triangles: int
    max_vertices: int | None
    grid: tuple[int, ...]


@dataclass(frozen=True)
class GridInfo:
    """Range captures only: the capture and the coarse level the geodesics ran on (null: the mesh itself)."""

    capture: CaptureInfo
    geodesic_level: GeodesicLevelInfo | None = None


@dataclass(frozen=True)
class SequenceAlignment:
    """A frame of ``flatscan sequence`` only: its motion into the reference frame's (s, t) plane.

    The frame's files are rewritten in the reference's plane
    (:func:`flatscan.sequence.rewrite.rewrite_frame`): ``texture`` then
    describes the common canvas, and this section keeps the frame's own
    canvas (``own_bounds_st_m`` as (s0, t0, s1, t1) metres, ``own_size`` as
    (rows, cols)) and the motion ``st_ref = R(angle_deg) st_own +
    shift_st_m`` (plus the dense residual of ``residual_st.exr`` when
    ``residual`` is true).
    """

    reference: str  # the reference frame's name
    angle_deg: float
    shift_st_m: tuple[float, ...]  # (ds, dt) metres
    residual: bool
    status: str  # "reference", "ok" or "low_ecc"
    ecc_before: float | None
    ecc_after: float | None
    own_bounds_st_m: tuple[float, ...]
    own_size: tuple[int, ...]
    rule: str = "st_ref = R(angle) st_own + shift (+ dense residual when residual is true)"


@dataclass(frozen=True)
class Metrics:
    """The whole ``metrics.json`` of one scan."""

    summary: Summary
    surface: SurfaceCounts
    cleaning: CleaningCounts
    landmarks: LandmarkInfo
    mds: Mds
    stress1: Stress1
    distortion: Distortion
    texture: TextureInfo
    quality: Quality
    settings: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)
    grid: GridInfo | None = None
    mesh_file: MeshFileInfo | None = None
    sequence: SequenceAlignment | None = None
    atlas: AtlasInfo | None = None  # surfaces that are no disk (quality verdict "atlas")
    schema_version: int = SCHEMA_VERSION

    def __post_init__(self):
        if self.summary.input not in ("range", "mesh"):
            raise ValueError(f"summary.input: expected 'range' or 'mesh', got {self.summary.input!r}")
        if (self.grid is None) == (self.summary.input == "range"):
            raise ValueError("grid: a range capture has a grid section and a mesh file has none")
        if (self.mesh_file is None) == (self.summary.input == "mesh"):
            raise ValueError("mesh_file: a mesh file has a mesh_file section and a range capture has none")

    @property
    def input(self) -> str:
        """``"range"`` or ``"mesh"``."""
        return self.summary.input

    def to_dict(self) -> dict:
        """The JSON-ready document (``schema_version`` first; NaN/inf become null)."""
        d = {"schema_version": self.schema_version}
        for f in dataclasses.fields(self):
            if f.name != "schema_version":
                v = getattr(self, f.name)
                d[f.name] = v.to_dict() if isinstance(v, Summary) else to_plain(v)
        return d

    @classmethod
    def from_dict(cls, doc) -> Metrics:
        """Read a document written by :meth:`to_dict`.

        Raises
        ------
        MetricsSchemaError
            For another ``schema_version`` (or none: a file written before
            the schema), a missing or unknown key, or a value of the wrong
            kind, naming its key path.
        """
        if not isinstance(doc, dict):
            raise MetricsSchemaError(f"expected a JSON object, got {type(doc).__name__}")
        version = doc.get("schema_version")
        if version is None:
            raise MetricsSchemaError("no schema_version: written by a flatscan older than the metrics schema "
                                     f"(version 1); this flatscan reads version {SCHEMA_VERSION}, run the scan again")
        if version != SCHEMA_VERSION:
            change = f" ({_CHANGES[version]})" if isinstance(version, int) and version in _CHANGES else ""
            raise MetricsSchemaError(f"schema_version {version!r} is not supported; this flatscan reads "
                                     f"version {SCHEMA_VERSION}{change}; run the scan again")
        try:
            return from_plain(cls, doc, "")
        except (TypeError, ValueError) as exc:
            if isinstance(exc, MetricsSchemaError):
                raise
            raise MetricsSchemaError(str(exc)) from None

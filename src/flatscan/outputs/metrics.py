"""The schema of ``metrics.json``: a dataclass tree written with a ``schema_version``.

Sections shared by both inputs (``summary``, ``surface``, ``cleaning``,
``landmarks``, ``mds``, ``stress1``, ``distortion``, ``texture``,
``quality``, ``settings``, ``seconds``), one section only a range capture
has (``grid``: the capture and the geodesic level) and one only a mesh file
has (``mesh_file``: the file, its units, the cut plane, the clean-up report,
the orientation rule). A key that does not apply to an input is ``null``.

:meth:`Metrics.to_dict` gives the JSON-ready document; :meth:`Metrics.from_dict`
reads one back, refusing another ``schema_version`` or an unknown key with a
message that names it. The README's "metrics.json" section lists the keys.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from types import NoneType, UnionType

import numpy as np

from flatscan.outputs.atlas_metrics import Atlas, AtlasChart

__all__ = ["SCHEMA_VERSION", "Metrics", "Summary", "SurfaceCounts", "Cleaning", "LandmarkInfo", "Smacof",
           "Refinement", "Mds", "Stress1", "Distortion", "TextureInfo", "Quality", "CaptureInfo", "GeodesicLevelInfo", "Grid",
           "MeshFile", "Atlas", "AtlasChart", "MetricsSchemaError"]

#: Version of the layout below; version 1 is the unversioned dictionary of flatscan before the schema.
SCHEMA_VERSION = 2


class MetricsSchemaError(ValueError):
    """A ``metrics.json`` document that does not follow this schema (the message names the key)."""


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
        d = _plain(self)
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
class Cleaning:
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
    start: str  # "given", "untangled", "tutte" or "none" (no fold-free start found)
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


@dataclass(frozen=True)
class CaptureInfo:
    grid: tuple[int, ...]
    valid_pixels: int
    depth_range_m: tuple[float | None, ...]
    footprint_median_m: float | None
    range_kind: str | None = None
    texture_kind: str | None = None
    texture_coverage: dict | None = None
    invalid_counts: dict | None = None  # pixels each ``invalid:`` rule dropped, by rule name
    resolved_paths: dict | None = None  # the range (and texture) files as resolved (links followed)


@dataclass(frozen=True)
class GeodesicLevelInfo:
    step: int
    origin_pixel: tuple[int, ...]
    vertices: int
    triangles: int
    max_vertices: int | None
    grid: tuple[int, ...]


@dataclass(frozen=True)
class Grid:
    """Range captures only: the capture and the coarse level the geodesics ran on (null: the mesh itself)."""

    capture: CaptureInfo
    geodesic_level: GeodesicLevelInfo | None = None


@dataclass(frozen=True)
class MeshFile:
    """Mesh files only: the file as read, its units, its options and the clean-up report."""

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
    cut_plane: tuple[float, ...] | None = None  # (nx, ny, nz, offset): triangles with n . centroid < offset are removed
    orientation: dict | None = None
    options: dict | None = None
    clean_report: dict | None = None
    method: str = "farthest-point landmarks, classical scaling, landmark MDS (paper Section VI, Fig. 12)"


@dataclass(frozen=True)
class Metrics:
    """The whole ``metrics.json`` of one scan."""

    summary: Summary
    surface: SurfaceCounts
    cleaning: Cleaning
    landmarks: LandmarkInfo
    mds: Mds
    stress1: Stress1
    distortion: Distortion
    texture: TextureInfo
    quality: Quality
    settings: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)
    grid: Grid | None = None
    mesh_file: MeshFile | None = None
    atlas: Atlas | None = None  # surfaces that are no disk (quality verdict "atlas")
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
                d[f.name] = v.to_dict() if isinstance(v, Summary) else _plain(v)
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
            raise MetricsSchemaError(f"schema_version {version!r} is not supported; this flatscan reads "
                                     f"version {SCHEMA_VERSION}")
        try:
            return _build(cls, doc, "")
        except (TypeError, ValueError) as exc:
            if isinstance(exc, MetricsSchemaError):
                raise
            raise MetricsSchemaError(str(exc)) from None


# --- plain form and back -------------------------------------------------------------------------

def _plain(x):
    """JSON-ready form: dataclasses to dicts, tuples and arrays to lists, NaN/inf to None."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v) for v in (x.tolist() if isinstance(x, np.ndarray) else x)]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


_HINTS: dict = {}


def _hints(cls) -> dict:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _build(cls, doc, path: str):
    where = path.rstrip(".") or "metrics.json"
    if not isinstance(doc, dict):
        raise MetricsSchemaError(f"{where}: expected a mapping, got {type(doc).__name__}")
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(doc) - set(names))
    if unknown:
        raise MetricsSchemaError(f"{where}: unknown key {unknown[0]!r} (expected one of {', '.join(names)})")
    hints = _hints(cls)
    kw = {}
    for name, f in names.items():
        if name not in doc:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise MetricsSchemaError(f"{path}{name}: missing")
            continue
        kw[name] = _value(hints[name], doc[name], f"{path}{name}")
    return cls(**kw)


def _value(hint, v, path: str):
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, UnionType):
        if v is None:
            if NoneType in args:
                return None
            raise MetricsSchemaError(f"{path}: expected a value, got null")
        hint = next(a for a in args if a is not NoneType)
        return _value(hint, v, path)
    if v is None and hint is not typing.Any:
        raise MetricsSchemaError(f"{path}: expected a value, got null")
    if dataclasses.is_dataclass(hint):
        return _build(hint, v, path + ".")
    if typing.get_origin(hint) is tuple:
        if not isinstance(v, list):
            raise MetricsSchemaError(f"{path}: expected a list, got {type(v).__name__}")
        if args and dataclasses.is_dataclass(args[0]):
            return tuple(_build(args[0], x, f"{path}[{i}].") for i, x in enumerate(v))
        return tuple(v)
    if hint is float:
        if v is None or isinstance(v, bool) or not isinstance(v, (int, float)):
            raise MetricsSchemaError(f"{path}: expected a number, got {v!r}")
        return float(v)
    if hint in (int, bool, str, dict):
        if not isinstance(v, hint) or (hint is int and isinstance(v, bool)):
            raise MetricsSchemaError(f"{path}: expected {hint.__name__}, got {type(v).__name__}")
    return v

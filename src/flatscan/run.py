"""One scan end to end: a source in, its outputs and ``metrics.json`` out (both inputs, one path).

:func:`flatten_scan` runs the stages, timing each (:class:`StageClock`) and
naming the one that failed in a :class:`~flatscan.errors.ScanError`:

1. ``read``: the capture (:func:`flatscan.sources.range.surface.read_range`) or
   the mesh file (:func:`flatscan.sources.mesh.read_mesh_source`);
2. ``mesh``: the front end's clean-up into a :class:`~flatscan.core.surface.Surface`
   (:func:`~flatscan.sources.range.surface.surface_from_capture`,
   :func:`~flatscan.sources.mesh.surface_from_mesh_file`), and the coarse
   geodesic level of a large grid (``coarse_mesh``);
3. ``geodesic``: the solver (:func:`flatscan.core.geodesic.make_solver`) and the
   flattening (:func:`flatscan.core.flatten.flatten`; paper Sections II, IV, VI);
4. ``metrics``: distortion, quality, Stress-1 at metric and best scale;
5. ``texture``: every image (:func:`flatscan.core.texture.stage.texture_stage`),
   made on a thread while stage 4 measures (the two are independent; each
   keeps its own wall seconds, so theirs overlap);
6. ``outputs``: the catalog's files (:func:`flatscan.outputs.writer.write_outputs`),
   then ``metrics.json`` (:mod:`flatscan.outputs.metrics`), last so it holds
   the output time.

The vertex-pair Stress-1 is sampled on the mesh the geodesics ran on (the
coarse level of a large grid, whose vertices are surface vertices, measured
with their final (s, t)), since its reference distances need geodesics from
up to 64 sources over the whole surface.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path
from typing import Callable

import numpy as np

from flatscan.clock import StageClock, timed
from flatscan.config.mesh_options import mesh_options_to_dict, parse_mesh_options
from flatscan.config.settings import settings_to_dict
from flatscan.core.flatten import Flattening, flatten, geodesic_level
from flatscan.core import make_solver
from flatscan.core._threads import compute_threads
from flatscan.core import sample_pairs_stress
from flatscan.core import Settings
from flatscan.core import Surface
from flatscan.core import TextureImages, texture_stage
from flatscan.core.atlas.decide import atlas_reason, map_reason
from flatscan.errors import ScanError
from flatscan.outputs import metrics as M
from flatscan.run_atlas import flatten_atlas
from flatscan.run_sections import shared_sections
from flatscan.sources import MeshInput, MeshSource, read_mesh_source, surface_from_mesh_file
from flatscan.sources import Sidecar
from flatscan.sources import RangeSource, read_range, surface_from_capture

__all__ = ["STAGES", "MeshSource", "RangeSource", "StageClock", "flatten_scan", "process_mesh_file",
           "process_scan", "process_source"]

# Stages reported to a progress callback, in order (geodesic covers the flattening too).
STAGES = ("read", "mesh", "geodesic", "metrics", "texture", "outputs")


def _typed(source):
    """A :class:`RangeSource` or :class:`MeshSource` for any accepted ``source``."""
    from flatscan.sources import MESH_SUFFIXES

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


def _surface(source, settings: Settings, clock: StageClock):
    """Stages read and mesh: the surface, the front end's record (Capture or MeshInput), the level."""
    clock.start("read")
    raw = read_range(source) if isinstance(source, RangeSource) else read_mesh_source(source)
    clock.stop()
    clock.start("mesh")
    if isinstance(source, RangeSource):
        surface, record = surface_from_capture(raw, jump_factor=settings.mesh.jump_factor), raw
    else:
        surface, record = surface_from_mesh_file(raw, source.options, name=source.name,
                                                 closed="error" if settings.atlas.mode == "never" else "keep")
    clock.stop()
    level = None
    if surface.grid is not None:
        clock.start("mesh", report=False)
        level = geodesic_level(surface, settings)
        clock.stop("coarse_mesh")
    return surface, record, level


def _board_image(settings: Settings):
    if settings.chessboard.image is None:
        return None
    from flatscan.formats.images import read_color

    return read_color(settings.chessboard.image)


def flatten_scan(source, out_dir, settings: Settings = Settings(), *,
                 progress: Callable[[str], None] | None = None) -> dict:
    """Flatten one scan -- a range capture or a mesh file -- and write its outputs into ``out_dir``.

    Parameters
    ----------
    source : RangeSource, MeshSource, Sidecar, str or Path
        A range capture (its sidecar, scan folder or ``scan.yaml``) or a
        mesh file (a :class:`MeshSource` with its options, or the path of an
        ``.obj`` / ``.ply`` with default options).
    out_dir : str or Path
        An existing folder (the caller makes it atomic, see
        :func:`flatscan.outputs.files.atomic_output_dir`).
    settings : Settings
    progress : callable, optional, keyword-only
        Called with each stage's name (:data:`STAGES`) as it starts. When it
        has an ``advance(done, total)`` method (as
        :class:`flatscan.cli.progress.Progress`), the geodesic stage reports
        the landmarks solved so far through it.

    Returns
    -------
    dict
        The ``summary`` section of ``metrics.json`` (a batch's summary row).

    Raises
    ------
    ScanError
        Naming the scan, the stage that failed and why.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from flatscan import ScanError, flatten_scan, settings_from, synthetic
    >>> tmp = Path(tempfile.mkdtemp())
    >>> scan = synthetic.write_scan_folder(synthetic.sinsin(16), tmp / "sinsin")
    >>> (tmp / "out").mkdir()
    >>> fast = settings_from({"landmarks": {"grid": [4, 4]}, "outputs": ["metrics", "landmarks"]})
    >>> flatten_scan(scan, tmp / "out", fast)["geodesic_step"]
    1
    >>> sorted(p.name for p in (tmp / "out").iterdir())
    ['landmarks.json', 'metrics.json']
    >>> try:
    ...     flatten_scan(tmp / "missing", tmp / "out", fast)
    ... except ScanError as exc:
    ...     print(exc.stage, "--", exc.cause)
    read -- ...missing: scan folder not found
    """
    out_dir = Path(out_dir)
    clock = StageClock(progress)
    name = str(getattr(source, "name", None) or (Path(source).name if isinstance(source, (str, Path)) else source))
    try:
        source = _typed(source)
        name = source.name
        if isinstance(source, MeshSource):
            source = dataclasses.replace(source, options=parse_mesh_options(source.options))
        surface, record, level = _surface(source, settings, clock)
        name = surface.name
        if (why := atlas_reason(surface, settings)) is not None:  # no one disk: an atlas (flatscan.run_atlas)
            return flatten_atlas(surface, record, out_dir, settings, clock, why, board_image=_board_image(settings),
                                 shared=partial(shared_sections, surface, settings))
        clock.start("geodesic")
        geo = surface if level is None else level.mesh  # the mesh the geodesics run on
        _check_budget(geo.n_vertices, record, settings)
        solver = make_solver(settings.geodesic.method, geo.V, geo.F)
        clock.stop("geodesic_setup")
        clock.start("flatten", report=False)
        n_lm = min(record.options.landmarks, surface.n_vertices) if isinstance(record, MeshInput) else None
        flat = flatten(surface, settings, solver, level=level, n_landmarks=n_lm,
                       advance=getattr(progress, "advance", None))
        clock.seconds.update(flat.seconds)
        if (why := map_reason(surface, flat.ST, settings)) is not None:  # one map, not good enough: an atlas
            return flatten_atlas(surface, record, out_dir, settings, clock, why, board_image=_board_image(settings),
                                 shared=partial(shared_sections, surface, settings))

        # Stages metrics and texture side by side: independent (both read the flattening only), and
        # neither keeps both cores busy all the time (Python between kernels, single-threaded image
        # passes). Each stage's seconds are its own wall time, so the two overlap (``total`` does not).
        # With one core to use (a batch worker's share) they run in turn.
        clock.start("texture", report=False)
        board = _board_image(settings)  # a bad image is the texture stage's error
        side = compute_threads() > 1
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="flatscan-texture") as pool:
            clock.start("metrics")
            make_images = partial(timed, texture_stage, surface, flat.ST, settings, board_image=board)
            texture = pool.submit(make_images) if side else None
            stress = _pair_stress(flat, solver, settings)
            flat = _without_distances(flat)  # their last reader: freed before the measures and images peak
            sections = _measure(surface, flat, settings, stress)
            clock.stop()
            clock.start("texture")
            tex, seconds = texture.result() if side else make_images()
            clock.record("texture", seconds)
        metrics = _metrics(surface, record, flat, tex, sections, settings, clock.seconds)

        clock.start("outputs")
        from flatscan.outputs import write_metrics, write_outputs

        write_outputs(out_dir, _output_data(surface, record, flat, tex), settings)
        clock.stop()
        clock.total()
        summary = dataclasses.replace(metrics["summary"], seconds=clock.seconds["total"])
        write_metrics(out_dir, M.Metrics(**{**metrics, "summary": summary}), settings)
        return summary.to_dict()
    except ScanError:
        raise
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 -- any failure of one scan is reported, not raised raw
        raise ScanError(name, clock.stage, exc) from exc


def _without_distances(flat: Flattening) -> Flattening:
    """``flat`` and its coarse level's flattening with ``D`` dropped (an empty (k, 0) array): once the pair
    sample (:func:`_pair_stress`) has read them, 190 MB at a megapixel need not be held while the images peak."""
    none = np.zeros((len(flat.D), 0))
    coarse = None if flat.coarse is None else dataclasses.replace(flat.coarse, D=none)
    return dataclasses.replace(flat, D=none, coarse=coarse)


def _check_budget(n_geo: int, record, settings: Settings) -> None:
    """Refuse, before any fast marching, a landmark set whose distances cannot fit in memory."""
    from flatscan.core.budget import check_flattening_fits

    if isinstance(record, MeshInput):
        k, what = record.options.landmarks, f"mesh_options.landmarks {record.options.landmarks}"
    else:
        k, what = int(np.prod(settings.landmarks.grid)), "landmarks.grid [{}, {}]".format(*settings.landmarks.grid)
    check_flattening_fits(n_geo, k, what)


def _pair_stress(flat: Flattening, solver, settings: Settings):
    """The ``stress1`` section: landmark pairs, and vertex pairs sampled on the mesh the geodesics ran on."""
    from flatscan.outputs import stress_section

    st_geo = flat.ST if flat.level is None else flat.ST[flat.level.fine_vertex]
    lm_geo = flat.landmarks if flat.coarse is None else flat.coarse.landmarks  # flat.D's rows: sources from them
    pairs = sample_pairs_stress(lambda src: solver.distances(src, allow_unreachable=True), st_geo,
                                count=settings.metrics.pair_samples, n_sources=int(min(len(st_geo) - 1, 64)),
                                seed=settings.metrics.seed, known=(lm_geo.vertex, flat.D))
    return stress_section(flat.D_landmarks, flat.X, pairs, st_geo, seed=settings.metrics.seed,
                          on="mesh" if flat.level is None else "geodesic level")


def _measure(surface: Surface, flat: Flattening, settings: Settings, stress) -> dict:
    """The ``mds``, ``stress1``, ``distortion`` and ``quality`` sections (stage metrics)."""
    from flatscan.outputs import measure, mds_section, refinement_section, refinement_warning

    refinement = refinement_section(flat.refinement, surface.F, flat.seconds.get("refine"))
    mds = mds_section(flat.scaling, flat.refined, settings.refine, refinement)
    warning = refinement_warning(refinement)
    distortion, quality = measure(surface.V, surface.F, flat.ST, spectrum_share=mds.spectrum_share,
                                  settings=settings.quality, extra_reasons=() if warning is None else (warning,))
    return dict(mds=mds, stress1=stress, distortion=distortion, quality=quality)


def _metrics(surface: Surface, record, flat: Flattening, tex: TextureImages, sections: dict, settings: Settings,
             seconds: dict) -> dict:
    """Every section of :class:`flatscan.outputs.metrics.Metrics` but the final seconds."""
    from flatscan.outputs import summary_section

    grid = surface.grid is not None
    q = sections["quality"]
    summary = summary_section(surface.name, "range" if grid else "mesh", surface.n_vertices, surface.n_triangles,
                              n_landmarks=flat.landmarks.k, stress=sections["stress1"], mds=sections["mds"],
                              foldovers=tex.raster.n_foldovers, texture_size=tex.raster.size, quality=q,
                              geodesic_step=(1 if flat.level is None else flat.level.step) if grid else None)
    shared = shared_sections(surface, settings, q, flat=flat)
    texture = M.TextureInfo(source=tex.source, pixel_size_m=tex.pixel, size=tuple(tex.raster.size),
                            bounds_st_m=tuple(tex.bounds), foldover_triangles=int(tex.raster.n_foldovers))
    out = dict(summary=summary, texture=texture, settings=settings_to_dict(settings), seconds=seconds, **sections,
               **shared)
    if not grid:
        out.update(_mesh_sections(surface, record, flat))
    return out


def _mesh_sections(surface: Surface, record: MeshInput, flat: Flattening) -> dict:
    """Mesh files: farthest-point landmarks and the ``mesh_file`` section."""
    lm, src, opts = flat.landmarks, surface.source, record.options
    cut = None if opts.cut_plane is None else (*map(float, opts.cut_plane[0]), float(opts.cut_plane[1]))
    return dict(
        landmarks=M.LandmarkInfo(count=lm.k, kind="farthest points", start_vertex=int(record.vertex_file[lm.start]),
                                 covering_radius_m=float(lm.radius[-1])),
        mesh_file=M.MeshFile(
            file=src["file"], format=src["format"], vertices=src["vertices"], triangles=src["triangles"],
            polygons=src["polygons"], units_m=float(src["units_m"]), texture=src["texture"], has_uv=src["has_uv"],
            has_vertex_colors=src["has_vertex_colors"], notes=tuple(src["notes"]), cut_plane=cut,
            orientation={"rule": flat.orientation.rule, "mirrored_from_classical": flat.orientation.mirrored,
                         "positive_area_fraction": flat.positive_fraction},
            options=mesh_options_to_dict(opts), clean_report=dict(surface.cleaning.details)))


def _output_data(surface: Surface, record, flat: Flattening, tex: TextureImages):
    """The :class:`~flatscan.outputs.data.OutputData` of a flattened scan (the writer's one input)."""
    from flatscan.core import texcoords
    from flatscan.outputs import OutputData, fig5_pairs, grid_landmarks_document, point_landmarks_document

    VT = texcoords(flat.ST, tex.bounds)
    lm = flat.landmarks
    delta, d = fig5_pairs(flat.D_landmarks, flat.X)
    common = dict(VT=VT, flat_rgba=tex.flat_rgba, board_rgba=tex.board_rgba, fig5_geodesic=delta, fig5_flat=d,
                  distortion_map=tex.area_map, distortion_background=tex.area_background,
                  overlay=tex.overlay, st_map=tex.st_map)
    if surface.grid is not None:
        # F is counter-clockwise in (u, v) with v down, i.e. its normals point away from the
        # scanner; OBJ viewers expect normals towards the viewer, so the winding is reversed.
        return OutputData(
            V=surface.V, F=surface.F[:, [0, 2, 1]],
            landmarks=grid_landmarks_document(lm.grid_shape, lm.node, lm.vertex, lm.pixel, flat.X, lm.node_vertex),
            distortion_label="|log(flat area / surface area)| (mean of the triangles at each pixel)", **common)
    vf = record.vertex_file
    return OutputData(
        V=record.V_file, F=record.F_file,
        landmarks=point_landmarks_document(vf[lm.vertex], record.file.V[vf[lm.vertex]], flat.X, lm.radius),
        distortion_label="|log(flat area / surface area)| per triangle, in the flat (s, t) image",
        ply_properties={"s": VT[:, 0], "t": VT[:, 1], "flat_s": flat.ST[:, 0], "flat_t": flat.ST[:, 1],
                        "source_vertex": vf.astype(np.float64)},
        ply_comment=("flatscan: s, t = texture coordinates into flat_texture.png (v up); "
                     "flat_s, flat_t = flat position in metres; source_vertex = vertex index in the input"),
        **common)


# --- the names the CLI and the batch call (until they call flatten_scan) -------------------------

def process_scan(sidecar, out_dir, settings: Settings = Settings(), *,
                 progress: Callable[[str], None] | None = None) -> dict:
    """Flatten one range capture (its :class:`Sidecar`, scan folder or ``scan.yaml``); see :func:`flatten_scan`.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from flatscan import process_scan, settings_from, synthetic
    >>> tmp = Path(tempfile.mkdtemp())
    >>> scan = synthetic.write_scan_folder(synthetic.cylinder(20), tmp / "cyl")  # range.exr, texture.png, scan.yaml
    >>> (tmp / "out").mkdir()
    >>> fast = settings_from({"landmarks": {"grid": [5, 5]}, "outputs": ["metrics"]})
    >>> summary = process_scan(scan, tmp / "out", fast)
    >>> summary["n_vertices"], summary["n_landmarks"], summary["input"]
    (400, 25, 'range')
    >>> sorted(p.name for p in (tmp / "out").iterdir())
    ['metrics.json']
    """
    src = sidecar if isinstance(sidecar, RangeSource) else RangeSource(sidecar if isinstance(sidecar, Sidecar)
                                                                        else Path(sidecar))
    return flatten_scan(src, out_dir, settings, progress=progress)


def process_mesh_file(path, out_dir, settings: Settings = Settings(), *, mesh_options=None, name: str | None = None,
                      progress: Callable[[str], None] | None = None) -> dict:
    """Flatten one OBJ/PLY mesh file with ``mesh_options`` (see :func:`flatscan.config.mesh_options.parse_mesh_options`).

    ``name`` is the scan's name in the summary and in errors (default: the
    file name). See :func:`flatten_scan`.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from flatscan import process_mesh_file, settings_from, synthetic
    >>> from flatscan.sources.mesh.meshfile import write_ply
    >>> tmp = Path(tempfile.mkdtemp())
    >>> cap = synthetic.mesh_sphere_cap(h=0.02)  # a jittered Delaunay mesh of a 50-degree cap
    >>> write_ply(tmp / "cap.ply", cap.V, cap.F[:, [0, 2, 1]])  # the file's winding: the package's reversed
    >>> (tmp / "out").mkdir()
    >>> summary = process_mesh_file(tmp / "cap.ply", tmp / "out", settings_from({"outputs": ["metrics"]}),
    ...                             mesh_options={"landmarks": 12})
    >>> summary["input"], summary["n_landmarks"], summary["n_vertices"] == len(cap.V)
    ('mesh', 12, True)
    """
    path = Path(path)
    name = str(name) if name is not None else path.name
    try:
        opts = parse_mesh_options(mesh_options)
    except Exception as exc:  # noqa: BLE001 -- reported like any failure of the scan
        raise ScanError(name, "read", exc) from exc
    return flatten_scan(MeshSource(path, name, opts), out_dir, settings, progress=progress)


def process_source(source, out_dir, settings: Settings = Settings(), *, progress=None) -> dict:
    """Flatten a batch scan: a :class:`MeshSource` or a range capture (sidecar / folder); see :func:`flatten_scan`.

    A range capture goes through the module's :func:`process_scan` (looked up at call time, so a
    test hook that replaces ``flatscan.run.process_scan`` sees every range scan of a batch).
    """
    if isinstance(source, MeshSource):
        return flatten_scan(source, out_dir, settings, progress=progress)
    return process_scan(source, out_dir, settings, progress=progress)

"""One scan end to end: a source in, its outputs and ``metrics.json`` out (both inputs, one path).

:func:`flatten_scan` is read -> flatten -> measure -> write, the same for
both inputs: each front end (:class:`~flatscan.sources.range.RangeSource`,
:class:`~flatscan.sources.mesh.MeshSource`) reads its files and makes a
:class:`~flatscan.core.surface.Surface` that carries what the outputs need
(its :class:`~flatscan.core.provenance.CaptureInfo` or
:class:`~flatscan.core.provenance.MeshFileInfo`, a mesh file's vertex map).
Each stage is timed (:class:`StageClock`) and the one that failed is named
in a :class:`~flatscan.errors.ScanError`:

1. ``read``: ``source.read()``, the capture or the mesh file as read;
2. ``mesh``: ``source.surface(...)``, the front end's clean-up into a
   :class:`~flatscan.core.surface.Surface`, and the coarse geodesic level of
   a large grid (``coarse_mesh``);
3. ``geodesic``: the solver (:func:`flatscan.core.geodesic.make_solver`) and the
   flattening (:func:`flatscan.core.flatten.flatten`; paper Sections II, IV, VI);
4. ``metrics``: distortion, quality, Stress-1 at metric and best scale;
5. ``texture``: every image (:func:`flatscan.core.texture.stage.texture_stage`),
   made on a thread while stage 4 measures (the two are independent; each
   keeps its own wall seconds, so theirs overlap);
6. ``outputs``: the catalog's files (:func:`flatscan.outputs.writer.write_outputs`
   of :func:`flatscan.outputs.assemble.output_data`), then ``metrics.json``
   (:func:`flatscan.outputs.assemble.metrics_document`), last so it holds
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
from flatscan.core.flatten import Flattening, flatten, geodesic_level
from flatscan.core import make_solver
from flatscan.core._threads import compute_threads
from flatscan.core import sample_pairs_stress
from flatscan.core import Settings
from flatscan.core import Surface
from flatscan.core import texture_stage
from flatscan.core.atlas.decide import atlas_reason, map_reason
from flatscan.errors import ScanError
from flatscan.run_atlas import flatten_atlas
from flatscan.sources import MeshSource, RangeSource, as_source

__all__ = ["STAGES", "MeshSource", "RangeSource", "StageClock", "flatten_scan", "process_mesh_file",
           "process_scan"]

# Stages reported to a progress callback, in order (geodesic covers the flattening too).
STAGES = ("read", "mesh", "geodesic", "metrics", "texture", "outputs")


def _surface(source: RangeSource | MeshSource, settings: Settings, clock: StageClock):
    """Stages read and mesh: the front end's :class:`Surface`, and the coarse geodesic level of a large grid."""
    clock.start("read")
    raw = source.read()
    clock.stop()
    clock.start("mesh")
    surface = source.surface(raw, settings)
    clock.stop()
    level = None
    if surface.grid is not None:
        clock.start("mesh", report=False)
        level = geodesic_level(surface, settings)
        clock.stop("coarse_mesh")
    return surface, level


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
        source = as_source(source)
        name = source.name
        surface, level = _surface(source, settings, clock)  # read
        name = surface.name
        if (why := atlas_reason(surface, settings)) is not None:  # no one disk: an atlas (flatscan.run_atlas)
            return flatten_atlas(surface, out_dir, settings, clock, why, board_image=_board_image(settings))

        clock.start("geodesic")  # flatten
        geo = surface if level is None else level.mesh  # the mesh the geodesics run on
        _check_budget(geo.n_vertices, surface, settings)
        solver = make_solver(settings.geodesic.method, geo.V, geo.F)
        clock.stop("geodesic_setup")
        clock.start("flatten", report=False)
        flat = flatten(surface, settings, solver, level=level, advance=getattr(progress, "advance", None))
        clock.seconds.update(flat.seconds)
        if (why := map_reason(surface, flat.ST, settings)) is not None:  # one map, not good enough: an atlas
            return flatten_atlas(surface, out_dir, settings, clock, why, board_image=_board_image(settings))

        # Measure, and the images: stages metrics and texture side by side, independent (both read the
        # flattening only), and neither keeps both cores busy all the time (Python between kernels,
        # single-threaded image passes). Each stage's seconds are its own wall time, so the two overlap
        # (``total`` does not). With one core to use (a batch worker's share) they run in turn.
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

        from flatscan.outputs import metrics_document, output_data, write_metrics, write_outputs

        metrics = metrics_document(surface, flat, tex, sections, settings, clock.seconds)
        clock.start("outputs")  # write
        write_outputs(out_dir, output_data(surface, flat, tex), settings)
        clock.stop()
        clock.total()
        metrics = dataclasses.replace(metrics, summary=dataclasses.replace(metrics.summary,
                                                                           seconds=clock.seconds["total"]))
        write_metrics(out_dir, metrics, settings)
        return metrics.summary.to_dict()
    except ScanError:
        raise
    except Exception as exc:  # noqa: BLE001 -- any failure of one scan is reported, not raised raw
        raise ScanError(name, clock.stage, exc) from exc


def _without_distances(flat: Flattening) -> Flattening:
    """``flat`` and its coarse level's flattening with ``D`` dropped (an empty (k, 0) array): once the pair
    sample (:func:`_pair_stress`) has read them, 190 MB at a megapixel need not be held while the images peak."""
    none = np.zeros((len(flat.D), 0))
    coarse = None if flat.coarse is None else dataclasses.replace(flat.coarse, D=none)
    return dataclasses.replace(flat, D=none, coarse=coarse)


def _check_budget(n_geo: int, surface: Surface, settings: Settings) -> None:
    """Refuse, before any fast marching, a landmark set whose distances cannot fit in memory."""
    from flatscan.core.budget import check_flattening_fits

    if surface.grid is None:
        k, what = settings.landmarks.count, f"landmarks.count {settings.landmarks.count}"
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
    reasons = surface.warnings + (() if warning is None else (warning,))  # missing files first
    distortion, quality = measure(surface.V, surface.F, flat.ST, spectrum_share=mds.spectrum_share,
                                  settings=settings.quality, extra_reasons=reasons,
                                  dropped_sizes=surface.cleaning.dropped_component_sizes)
    return dict(mds=mds, stress1=stress, distortion=distortion, quality=quality)


# --- one input kind each (the CLI, a sequence's frames) ---------------------------------------------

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
    src = sidecar if isinstance(sidecar, RangeSource) else RangeSource(sidecar)
    return flatten_scan(src, out_dir, settings, progress=progress)


def process_mesh_file(path, out_dir, settings: Settings = Settings(), *, mesh_options=None, name: str | None = None,
                      progress: Callable[[str], None] | None = None, allow_outside_paths: bool = False) -> dict:
    """Flatten one OBJ/PLY mesh file with ``mesh_options`` (see :func:`flatscan.config.mesh_options.parse_mesh_options`).

    ``name`` is the scan's name in the summary and in errors (default: the file name); ``allow_outside_paths``
    lets its ``mtllib`` / ``map_Kd`` / ``TextureFile`` names leave its folder. See :func:`flatten_scan`.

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
    >>> fast = settings_from({"landmarks": {"count": 12}, "outputs": ["metrics"]})
    >>> summary = process_mesh_file(tmp / "cap.ply", tmp / "out", fast, mesh_options={"units": "m"})
    >>> summary["input"], summary["n_landmarks"], summary["n_vertices"] == len(cap.V)
    ('mesh', 12, True)
    """
    path = Path(path)
    name = str(name) if name is not None else path.name
    from flatscan.config.mesh_options import parse_mesh_options

    try:
        opts = parse_mesh_options(mesh_options)
    except Exception as exc:  # noqa: BLE001 -- reported like any failure of the scan
        raise ScanError(name, "read", exc) from exc
    return flatten_scan(MeshSource(path, name, opts, allow_outside_paths), out_dir, settings, progress=progress)

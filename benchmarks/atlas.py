"""Atlases of closed and holed meshes: flatscan's (:func:`flatscan.core.atlas.build.build_atlas`) against xatlas.

``python benchmarks/atlas.py [--only NAME ...]`` runs both on every mesh, in
this process, one after the other:

* ``flatscan``: what ``flatscan flatten`` does by default -- one map of a
  disk (625 farthest-point landmarks), or an atlas when the surface is no
  disk (or its one map folds or is over ``atlas.disk_max_stretch``): charts
  grown and merged under the curvature budget, each flattened by geodesic
  MDS + the injective refinement, packed by xatlas's packer;
* ``xatlas``: ``xatlas.Atlas.add_mesh`` + ``generate()`` with its default
  chart and pack options (its own charts, parametrisation and packing).

The meshes (no download: each is made in code or read from ``../shared/scans``):

* ``sphere``: trimesh's icosphere, 4 subdivisions (2,562 vertices; genus 0);
* ``blob``: an icosphere of 5 subdivisions pushed in and out by three
  low-frequency waves (10,242 vertices, genus 0; the 10k-vertex target);
* ``capsule``, ``capped-cylinder``: trimesh's capsule and cylinder (genus 0;
  the cylinder with sharp rims);
* ``jittered-sphere``: an icosphere of 4 subdivisions with every vertex moved
  along the surface by up to a third of an edge (irregular triangles);
* ``torus``: trimesh's torus, 96 x 32 sections (genus 1);
* ``realsense-face``: the RealSense face mesh of ``../shared/scans`` (18,722
  vertices, holes at the nose; its largest component after flatscan's mesh
  clean-up; skipped when absent).

Measures, the same function for both outputs (a map ``(x, y)`` in texels of
every atlas vertex, triangles into them, and the 3D vertex of each):
seconds; charts (connected pieces of the map); Sander's L2 stretch after the
best global scale; utilization (flat triangle area over the atlas's
``w x h`` texels); flips (triangles whose orientation opposes the majority
of their chart: folds); texels covered by two triangles; the share of the
surface area kept (triangles of non-zero flat area).

Timings on a shared machine are noisy: read the ratio in the same run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCANS = ROOT.parent / "shared" / "scans"


def _blob(sub: int = 5):
    import trimesh

    m = trimesh.creation.icosphere(sub)
    P = np.asarray(m.vertices)
    x, y, z = P.T
    r = 1.0 + 0.18 * np.sin(3 * x + 1) * np.cos(2 * y) + 0.12 * np.sin(4 * z + 0.5 * x) + 0.08 * np.cos(5 * y * z)
    return P * r[:, None], np.asarray(m.faces)


def _jittered():
    import trimesh

    m = trimesh.creation.icosphere(4)
    P = np.asarray(m.vertices)
    rng = np.random.default_rng(1)
    e = np.mean(m.edges_unique_length)
    Q = P + rng.uniform(-1, 1, P.shape) * e / 3
    return Q / np.linalg.norm(Q, axis=1, keepdims=True), np.asarray(m.faces)


def meshes() -> dict:
    """name -> callable returning ``(V, F)``, F counter-clockwise seen from outside (the files' winding)."""
    import trimesh

    def tm(m):
        return lambda: (np.asarray(m().vertices, float), np.asarray(m().faces, np.int64))

    out = {
        "sphere": tm(lambda: trimesh.creation.icosphere(4)),
        "blob": _blob,
        "capsule": tm(lambda: trimesh.creation.capsule(height=1.5, radius=0.5, count=[48, 48])),
        "capped-cylinder": tm(lambda: trimesh.creation.cylinder(0.5, 2.0, sections=96)),
        "jittered-sphere": _jittered,
        "torus": tm(lambda: trimesh.creation.torus(1.0, 0.35, major_sections=96, minor_sections=32)),
    }
    face = SCANS / "realsense-face-mesh" / "realsense_face3_sf2_deep_input.obj"
    if face.is_file():
        def _face():  # flatscan's mesh clean-up (the largest component), in metres, the file's winding
            from flatscan.sources.mesh.meshfile import read_mesh
            from flatscan.sources.mesh.surface import surface_from_mesh_file

            surface, _ = surface_from_mesh_file(read_mesh(face), {"units": "mm"})
            return surface.V, surface.F[:, [0, 2, 1]]
        out["realsense-face"] = _face
    return out


def _charts_of(F: np.ndarray, n: int) -> np.ndarray:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    m = len(F)
    r = np.repeat(np.arange(m), 3)
    G = coo_matrix((np.ones(3 * m), (r, F.ravel())), shape=(m, n)).tocsr()
    _, lab = connected_components(G @ G.T, directed=False)
    return lab


def measure(P: np.ndarray, F: np.ndarray, XY: np.ndarray, size) -> dict:
    """The figures of one atlas: ``P`` (N, 3) 3D position of each atlas vertex, ``XY`` (N, 2) texels."""
    from flatscan.core.atlas.overlap import texel_cover_counts
    from flatscan.core.geometry import signed_areas
    from flatscan.core.metrics.distortion import triangle_distortion

    chart = _charts_of(F, len(XY))
    sa = signed_areas(XY, F)
    maj = np.sign(np.bincount(chart, weights=sa))
    flips = int(((np.sign(sa) * maj[chart]) < 0).sum())
    # L2 with every chart in the package orientation (a mirrored chart is not a fold)
    XYo = XY.copy()
    vchart = np.zeros(len(XY), np.int64)
    vchart[F.ravel()] = np.repeat(chart, 3)
    XYo[maj[vchart] < 0, 1] *= -1
    d = triangle_distortion(P, F, XYo, orientation="majority")
    ok = d.valid
    A = d.area_surface[ok]
    l2 = float(np.sqrt(np.sum(A * d.stretch_l2[ok] ** 2) / np.sum(A)))
    cover = texel_cover_counts(XY, F, size)
    A3 = d.area_surface
    kept = float(A3[np.abs(sa) > 0].sum() / A3.sum())
    return dict(charts=int(chart.max()) + 1, l2=l2, util=float(np.abs(sa).sum() / np.prod(size)), flips=flips,
                overlap=int((cover > 1).sum()), kept=kept, size=tuple(size))


def run_flatscan(V: np.ndarray, F: np.ndarray) -> tuple[dict, float]:
    """flatscan's default: an atlas when the surface is no disk (or its one map is not good enough), else one map."""
    from flatscan.core import Settings, Surface
    from flatscan.core.atlas.build import build_atlas
    from flatscan.core.atlas.decide import atlas_reason, map_reason
    from flatscan.core.flatten import flatten
    from flatscan.core.texture.raster import flat_bounds, raster_size, resolution_from_areas, surface_and_flat_areas

    s = Settings()
    surface = Surface("bench", V, F[:, [0, 2, 1]])
    t0 = time.perf_counter()
    if atlas_reason(surface, s) is None:
        flat = flatten(surface, s, n_landmarks=min(625, len(V)))
        if map_reason(surface, flat.ST, s) is None:
            sec = time.perf_counter() - t0
            pixel = resolution_from_areas(*surface_and_flat_areas(surface.V, surface.F, flat.ST))
            b = flat_bounds(flat.ST, pad=2 * pixel, pixel=pixel)
            h, w = raster_size(b, pixel)
            XY = (flat.ST - [b[0], b[1]]) * [w / (b[2] - b[0]), h / (b[3] - b[1])]
            return measure(V, surface.F, XY, (h, w)), sec
    at = build_atlas(surface, s)
    sec = time.perf_counter() - t0
    return measure(V[at.vertex], at.F, at.ST / at.pixel, at.size), sec


def run_xatlas(V: np.ndarray, F: np.ndarray) -> tuple[dict, float]:
    import xatlas

    t0 = time.perf_counter()
    a = xatlas.Atlas()
    a.add_mesh(V.astype(np.float32), F.astype(np.uint32))
    a.generate()
    vmap, idx, uv = a.get_mesh(0)
    sec = time.perf_counter() - t0
    XY = uv.astype(np.float64) * [a.width, a.height]
    # xatlas's faces keep the input winding (outward CCW); the package's is the reverse
    return measure(V[vmap.astype(np.int64)], idx.astype(np.int64)[:, [0, 2, 1]], XY, (a.height, a.width)), sec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None)
    args = ap.parse_args(argv)
    # numba's one-time loading paid before any clock (both sides then start warm)
    run_flatscan(*_blob(2))
    print(f"{'mesh':16s} {'verts':>6s} {'method':9s} {'sec':>6s} {'charts':>6s} {'L2':>7s} {'util':>5s} "
          f"{'flips':>5s} {'overlap':>7s} {'kept':>6s}  size")
    for name, make in meshes().items():
        if args.only and name not in args.only:
            continue
        V, F = make()
        for method, fn in (("flatscan", run_flatscan), ("xatlas", run_xatlas)):
            r, sec = fn(V, F)
            print(f"{name:16s} {len(V):6d} {method:9s} {sec:6.2f} {r['charts']:6d} {r['l2']:7.4f} {r['util']:5.2f} "
                  f"{r['flips']:5d} {r['overlap']:7d} {r['kept']:6.1%}  {r['size'][1]}x{r['size'][0]}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

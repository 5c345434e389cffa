"""Atlases of closed and holed meshes: flatscan's (:func:`flatscan.core.atlas.build.build_atlas`) against xatlas.

``python benchmarks/atlas.py [--only NAME ...] [--mesh PATH ...]`` runs both on every mesh, in
this process, one after the other:

* ``flatscan``: what ``flatscan flatten`` does by default -- one map of a
  disk (625 farthest-point landmarks), or an atlas when the surface is no
  disk (or its one map folds or is over ``atlas.disk_max_stretch``): charts
  grown and merged under the curvature budget, each flattened by geodesic
  MDS + the injective refinement, packed by xatlas's packer;
* ``xatlas``: ``xatlas.Atlas.add_mesh`` + ``generate()`` with its default
  chart and pack options (its own charts, parametrisation and packing).

The meshes (no download: each is made in code or read from ``../shared/scans``; ``--mesh PATH`` adds a
file of your own, e.g. libigl's tutorial data ``cow.off``, ``bunny.off``, ``fertility.off`` (genus 4)):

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

Measures, the same function for both outputs
(:func:`flatscan.compare.atlas.measure_atlas`, as ``flatscan compare MESH`` prints them):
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

            surface = surface_from_mesh_file(read_mesh(face), {"units": "mm"})
            return surface.V, surface.F[:, [0, 2, 1]]
        out["realsense-face"] = _face
    return out


def mesh_file(path: Path):
    """A callable returning ``(V, F)`` of a mesh file as trimesh reads it (any format it knows: OBJ, OFF, PLY,
    STL ...; vertices as stored, unmerged), F as in the file."""
    def load():
        import trimesh

        m = trimesh.load(path, process=False, force="mesh")
        return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)
    return load


def run(method: str, V: np.ndarray, F: np.ndarray) -> dict:
    """One method on ``(V, F)`` (F outward counter-clockwise: the files' winding), by
    :mod:`flatscan.compare.atlas` (the rows of ``flatscan compare MESH``)."""
    from flatscan.compare.atlas import flatscan_map, measure_atlas, xatlas_map
    from flatscan.core import Settings, Surface

    surface = Surface("bench", V, F[:, [0, 2, 1]])
    tm = flatscan_map(surface, Settings()) if method == "flatscan" else xatlas_map(surface)
    return measure_atlas(surface.V, tm)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, metavar="NAME",
                    help="run only these meshes (the built-in names, or a --mesh file's stem)")
    ap.add_argument("--mesh", action="append", default=[], type=Path, metavar="PATH",
                    help="a mesh file to add to the table (repeatable; any format trimesh reads, e.g. libigl's "
                         "tutorial data or alecjacobson/common-3d-test-models, never copied into the repository)")
    args = ap.parse_args(argv)
    todo = meshes()
    for p in args.mesh:
        if not p.is_file():
            ap.error(f"--mesh {p}: no such file")
        todo[p.stem] = mesh_file(p)
    # numba's one-time loading paid before any clock (both sides then start warm)
    run("flatscan", *_blob(2))
    print(f"{'mesh':16s} {'verts':>6s} {'method':9s} {'sec':>6s} {'charts':>6s} {'L2':>7s} {'util':>5s} "
          f"{'flips':>5s} {'overlap':>7s} {'kept':>6s}  size")
    for name, make in todo.items():
        if args.only and name not in args.only:
            continue
        V, F = make()
        for method in ("flatscan", "xatlas"):
            r = run(method, V, F)
            print(f"{name:16s} {len(V):6d} {method:9s} {r['seconds']:6.2f} {r['charts']:6d} {r['stretch_l2']:7.4f} "
                  f"{r['utilization']:5.3f} {r['flips']:5d} {r['texels_twice']:7d} {r['area_kept']:6.1%}  "
                  f"{r['width']}x{r['height']}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

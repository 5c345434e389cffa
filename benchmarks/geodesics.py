"""Benchmark: flatscan's fast marching against scipy's edge-graph Dijkstra.

For each surface and grid size N (N x N vertices) the 625 landmarks of the
25 x 25 (u, v) sub-grid are used as sources, as in the paper (Section IV).
Printed per row:

* seconds for all 625 sources to all vertices, flatscan on all threads, flatscan
  on one thread and Dijkstra (scipy, one thread), run in the same process on
  the same mesh, and the ratios flatscan / Dijkstra (timed in interleaved
  batches of sources so that all see the same load from other processes; the
  one-thread ratio is the per-core comparison, which the load of other
  processes on a shared machine skews less);
* per-source time and its growth relative to n log n (1.00 = grows exactly
  as n log n from the smallest N; below 1 is better), wall time on all
  threads and CPU time (``time.thread_time``) on one thread; the CPU-time
  ratio and growth do not count the time the thread waits for a core, so
  they hold on a machine other processes load;
* mean and max relative error of landmark-to-landmark distances against the
  exact reference: exact polyhedral geodesics (``pygeodesic``, the MMP
  algorithm) from a few landmarks on sin x sin y and the face, cached in
  ``benchmarks/.cache/``; analytic distances on the plane, the cylinder and
  the sphere cap.

Run from the repository root::

    python benchmarks/geodesics.py                    # default, a few minutes
    python benchmarks/geodesics.py --rebuild-exact    # recompute the exact cache
    python benchmarks/geodesics.py --exact-max-n 400  # exact reference at N=400 too (slow)
    python benchmarks/geodesics.py --compile-time     # first-call compile time
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from flatscan import synthetic
from flatscan.core.geodesic import GeodesicSolver, dijkstra_distances
from flatscan.core.geodesic import _fmm

CACHE = Path(__file__).resolve().parent / ".cache"

# ---------------------------------------------------------------- the surfaces (N x N grids)


def _tilted_plane(N: int, extent: float = 0.3):
    """A plane tilted 30 degrees about the x axis; geodesic distance = Euclidean distance."""
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    return synthetic.grid_plane(N, N, pitch=extent / (N - 1), rotation=np.array([[1, 0, 0], [0, c, -s], [0, s, c]]))


def _cylinder(N: int, radius: float = 0.1, angle: float = 0.9 * np.pi, height: float = 0.3):
    """``angle`` radians of a cylinder (axis along y); distance = distance in the unrolled plane."""
    return synthetic.grid_cylinder(N, N, radius=radius, ds=radius * angle / (N - 1), dt=height / (N - 1),
                                   s0=-radius * angle / 2)


# name -> N -> synthetic.AnalyticSurface (``mesh``, ``V``, ``F``, ``distance`` exact or None)
SURFACES = {
    "sinsin": lambda N: synthetic.grid_sinsin(N, extent=0.3, amplitude=1.0),  # the paper's Fig. 11
    "face": synthetic.grid_face,  # a face-like relief, 0.20 m x 0.25 m
    "plane": _tilted_plane,
    "cylinder": _cylinder,
    "sphere_cap": lambda N: synthetic.grid_sphere_cap(N, N, radius=0.15, sampling="disc", half_angle=np.pi / 3),
}


def landmarks(mesh, k: int = 25) -> np.ndarray:
    """Vertex indices of the ``k x k`` landmark sub-grid (rows/cols ``round(linspace(0, N - 1, k))``)."""
    H, W = mesh.shape
    r = np.round(np.linspace(0, H - 1, k)).astype(int)
    c = np.round(np.linspace(0, W - 1, k)).astype(int)
    idx = mesh.pixel_vertex[np.ix_(r, c)].ravel()
    return idx[idx >= 0]

# ---------------------------------------------------------------- exact cache

_ALG = None


def _exact_init(V, F):
    global _ALG
    import pygeodesic.geodesic as pg

    _ALG = pg.PyGeodesicAlgorithmExact(V, F)


def _exact_one(args):
    s, targets = args
    d, _ = _ALG.geodesicDistances(np.array([s], dtype=np.int32), np.asarray(targets, dtype=np.int32))
    return d


def _mesh_hash(V, F) -> str:
    h = hashlib.sha1()
    h.update(np.ascontiguousarray(V).tobytes())
    h.update(np.ascontiguousarray(F).tobytes())
    return h.hexdigest()


def exact_reference(surf, lm, n_side, *, rebuild=False, workers=2):
    """Exact polyhedral distances from an n_side x n_side subset of landmarks.

    Returns (row indices into lm of the sources, (k, len(lm)) distances).
    Cached in benchmarks/.cache/, rebuilt when missing, stale or asked.
    """
    N = surf.mesh.shape[0]
    rows = np.round(np.linspace(0, 24, n_side)).astype(int)
    pick = (rows[:, None] * 25 + rows[None, :]).ravel()
    src = lm[pick]
    key = _mesh_hash(surf.V, surf.F)
    path = CACHE / f"exact_{surf.name}_N{N}_k{len(src)}.npz"
    if path.exists() and not rebuild:
        z = np.load(path)
        if str(z["mesh_hash"]) == key and np.array_equal(z["src"], src) and np.array_equal(z["lm"], lm):
            return pick, z["E"]
    t0 = time.perf_counter()
    print(f"  building exact reference {path.name}: {len(src)} pygeodesic solves ...", flush=True)
    V = np.ascontiguousarray(surf.V, np.float64)
    F = np.ascontiguousarray(surf.F, np.int32)
    with ProcessPoolExecutor(max_workers=workers, initializer=_exact_init, initargs=(V, F)) as pool:
        E = np.stack(list(pool.map(_exact_one, [(int(s), lm) for s in src])))
    CACHE.mkdir(exist_ok=True)
    np.savez_compressed(path, E=E, src=src, lm=lm, mesh_hash=key)
    print(f"  ... done in {time.perf_counter() - t0:.0f} s", flush=True)
    return pick, E


# ---------------------------------------------------------------- measuring


def rel_errors(D, E):
    m = E > 0
    r = np.abs(D[m] - E[m]) / E[m]
    return 100 * r.mean(), 100 * r.max()


def run_case(surf, args, exact_n):
    lm = landmarks(surf.mesh)
    n = surf.mesh.n_vertices
    t0 = time.perf_counter()
    solver = GeodesicSolver(surf.V, surf.F)
    t_build = time.perf_counter() - t0
    solver.distances(lm[:2], workers=args.workers)  # warm (compiled code is cached on disk)
    # Interleave the two methods batch by batch so both see the same load
    # from other processes on the machine; each total covers all sources.
    D = np.empty((len(lm), len(lm)))
    Dd = np.empty((len(lm), len(lm)))
    t_fmm = t_one = t_dij = c_one = c_dij = 0.0
    for b in np.array_split(np.arange(len(lm)), args.batches):
        t0 = time.perf_counter()
        D[b] = solver.distances(lm[b], workers=args.workers)[:, lm]
        t_fmm += time.perf_counter() - t0
        if not args.no_single:
            t0, c0 = time.perf_counter(), time.thread_time()
            D1 = solver.distances(lm[b], workers=1)[:, lm]  # runs in this thread
            t_one += time.perf_counter() - t0
            c_one += time.thread_time() - c0
            assert np.array_equal(D1, D[b])  # threads change nothing
        t0, c0 = time.perf_counter(), time.thread_time()
        Dd[b] = dijkstra_distances(surf.V, surf.F, lm[b])[:, lm]
        t_dij += time.perf_counter() - t0
        c_dij += time.thread_time() - c0
    row = dict(surface=surf.name, N=surf.mesh.shape[0], n=n, L=len(lm), build=t_build, fmm=t_fmm, dij=t_dij,
               one=t_one if not args.no_single else np.nan, cpu_one=c_one if not args.no_single else np.nan,
               cpu_dij=c_dij)
    if surf.distance is not None:
        E = surf.distance(lm, lm)
        row["ref"] = "analytic"
        row["err"] = rel_errors(D, E)
        row["err_dij"] = rel_errors(Dd, E)
    elif exact_n:
        pick, E = exact_reference(surf, lm, exact_n, rebuild=args.rebuild_exact)
        row["ref"] = f"exact x{len(pick)}"
        row["err"] = rel_errors(D[pick], E)
        row["err_dij"] = rel_errors(Dd[pick], E)
    else:
        row["ref"] = "-"
    if args.compare_parallel:
        src = lm
        out = np.empty((len(src), n))
        reached = np.empty(len(src), np.int64)
        ind = solver.tables
        _fmm.march_parallel(src[:2], out[:2], reached[:2], 2, *ind)
        t0 = time.perf_counter()
        _fmm.march_parallel(src, out, reached, os.cpu_count() or 1, *ind)
        row["prange"] = time.perf_counter() - t0
    return row


HEADER = (
    f"{'surface':<11}{'N':>5}{'n':>8}{'build s':>8}{'fmm s':>7}{'1-thr':>7}{'dijk s':>7}{'ratio':>6}{'1-thr':>6}"
    f"{'cpu':>6}{'ms/src':>7}{'growth':>7}{'cpu':>6}  {'fmm err mean/max %':>19}  {'dijk err mean/max %':>20}  ref"
)


def print_row(row, base):
    per = 1e3 * row["fmm"] / row["L"]
    cpu = row["cpu_one"] / row["L"]
    nlogn = row["n"] * np.log(row["n"])
    if row["surface"] not in base:
        base[row["surface"]] = (per / nlogn, cpu / nlogn)
    growth = per / nlogn / base[row["surface"]][0]
    growth_cpu = cpu / nlogn / base[row["surface"]][1]
    err = "{:8.4f} / {:7.4f}".format(*row["err"]) if "err" in row else f"{'-':>19}"
    errd = "{:8.3f} / {:8.3f}".format(*row["err_dij"]) if "err_dij" in row else f"{'-':>20}"
    line = (
        f"{row['surface']:<11}{row['N']:>5}{row['n']:>8}{row['build']:>8.2f}{row['fmm']:>7.2f}{row['one']:>7.2f}"
        f"{row['dij']:>7.2f}{row['fmm'] / row['dij']:>6.2f}{row['one'] / row['dij']:>6.2f}"
        f"{row['cpu_one'] / row['cpu_dij']:>6.2f}{per:>7.2f}{growth:>7.2f}{growth_cpu:>6.2f}"
        f"  {err:>19}  {errd:>20}  {row['ref']}"
    )
    if "prange" in row:
        line += f"  (prange {row['prange']:.2f} s)"
    print(line, flush=True)


_COMPILE_CASES = {
    "geodesic (stencils + march)": (
        "import numpy as np; from flatscan.core.geodesic import GeodesicSolver;"
        "V = np.array([[0,0,0],[1,0,0],[0,1,0],[1,1,0.]]); F = np.array([[0,1,2],[1,3,2]])",
        "GeodesicSolver(V, F).distances([0, 1])"),
    "triangulate_grid": (
        "import numpy as np; from flatscan.core.mesh import triangulate_grid;"
        "P = np.random.rand(5, 5, 3); m = np.ones((5, 5), bool)",
        "triangulate_grid(P, m)"),
    "texture scan conversion": (
        "import numpy as np; from flatscan.core.texture import rasterize;"
        "ST = np.array([[0., 0.], [3., 0.], [0., 3.]]); F = np.array([[0, 1, 2]]); A = np.ones((3, 1))",
        "rasterize(ST, F, A, bounds=(0.0, 0.0, 4.0, 4.0), size=(4, 4))"),
    "OBJ body": (
        "import numpy as np; from flatscan.formats.obj import obj_body;"
        "V = np.random.rand(4, 3); F = np.array([[0, 1, 2]]); VT = np.random.rand(4, 2)",
        "obj_body(V, F, VT)"),
}


def compile_time():
    """Time the first call in a fresh process with an empty numba cache, then with the cache."""
    code = ("import time; {setup}; t1 = time.perf_counter(); {call}; print(f'{{time.perf_counter() - t1:.2f}}')")
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        total = [0.0, 0.0]
        for name, (setup, call) in _COMPILE_CASES.items():
            c = code.format(setup=setup, call=call)
            cold = subprocess.run([sys.executable, "-c", c], env=env, capture_output=True, text=True, check=True)
            warm = subprocess.run([sys.executable, "-c", c], env=env, capture_output=True, text=True, check=True)
            total[0] += float(cold.stdout)
            total[1] += float(warm.stdout)
            print(f"{name:<28s} first call with an empty numba cache: {cold.stdout.strip():>5s} s; "
                  f"with the cache: {warm.stdout.strip():>5s} s (fresh process each, load {_load()})")
        print(f"{'total':<28s} {total[0]:.1f} s to compile, {total[1]:.1f} s to load from the cache "
              "(each process pays numba's own start-up once)")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[100, 200, 400], help="grid sizes N")
    p.add_argument("--analytic-sizes", type=int, nargs="+", default=[100, 200], help="N for plane/cylinder/cap")
    p.add_argument("--exact-side", type=int, default=4, help="exact sources: a k x k subset of the landmarks")
    p.add_argument("--exact-max-n", type=int, default=200, help="largest N with an exact reference")
    p.add_argument("--rebuild-exact", action="store_true", help="recompute the cached exact references")
    p.add_argument("--batches", type=int, default=5, help="interleaved timing batches of sources")
    p.add_argument("--workers", type=int, default=None, help="flatscan threads (default: all cores)")
    p.add_argument("--no-single", action="store_true", help="skip the single-thread fast marching timing")
    p.add_argument("--compare-parallel", action="store_true", help="also time the numba prange variant")
    p.add_argument("--compile-time", action="store_true", help="measure the first-call compile time and exit")
    args = p.parse_args(argv)
    if args.compile_time:
        compile_time()
        return
    print(f"cores: {os.cpu_count()}, sources: 25 x 25 landmark sub-grid; load average {_load()} at start")
    print("ratio: fast marching on all threads / scipy Dijkstra (one thread), wall; 1-thr: fast marching on one "
          "thread / Dijkstra, wall; cpu: the same in CPU seconds of the thread (insensitive to time lost to other "
          "processes); growth: per-source time / n log n against the smallest N, wall on all threads and CPU on one")
    print(HEADER)
    base = {}
    for name in ("sinsin", "face"):
        for N in args.sizes:
            surf = SURFACES[name](N)
            exact_n = args.exact_side if N <= args.exact_max_n else 0
            print_row(run_case(surf, args, exact_n), base)
    for name in ("plane", "cylinder", "sphere_cap"):
        for N in args.analytic_sizes:
            print_row(run_case(SURFACES[name](N), args, 0), base)
    print(f"load average {_load()} at the end")


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


if __name__ == "__main__":
    main()

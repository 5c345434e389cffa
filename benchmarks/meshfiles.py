"""Mesh-file reading: the polygon triangulation against the bare triangle fan, and the clean-up's repairs.

Prints, for an all-quad grid of ``--side`` x ``--side`` vertices (every quad
convex: the fan is kept, so this is the cost of the check alone), the seconds
of :func:`flatscan.formats.objread.fan_triangles` and of
:func:`flatscan.formats.objread.polygon_triangles` (fan check, ear clipping
where needed), best of ``--repeat``; then the seconds of
:func:`flatscan.core.mesh.clean_mesh` on the same triangles as they are, with
an unwelded seam, and with every third triangle reversed.

    python benchmarks/meshfiles.py [--side 700] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def best(f, repeat):
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return min(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--side", type=int, default=700)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    from flatscan.core import clean_mesh
    from flatscan.formats.objread import fan_triangles, polygon_triangles
    from tests.sources.mesh.planes import plane_grid, seamed_plane, triangles

    V, quads, _ = plane_grid(a.side, a.side)
    fan = best(lambda: fan_triangles(quads), a.repeat)
    tri = best(lambda: polygon_triangles(V, quads, []), a.repeat)
    print(f"{len(quads)} quads: fan_triangles {fan:.3f} s, polygon_triangles {tri:.3f} s (ratio {tri / fan:.2f})")
    F = np.array(triangles(quads))
    Vs, Fs = seamed_plane(a.side, a.side, a.side // 2)
    Fr = F.copy()
    Fr[::3] = Fr[::3][:, [0, 2, 1]]
    for name, (VV, FF) in {"as is": (V, F), "unwelded seam": (Vs, np.array(Fs)),
                           "every third reversed": (V, Fr)}.items():
        t = best(lambda: clean_mesh(VV, FF), a.repeat)
        rep = clean_mesh(VV, FF).report
        print(f"clean_mesh {name:21s} {t:.3f} s: kept {rep.kept_vertices} of {len(VV)} vertices, "
              f"welded {rep.welded_vertices}, reoriented {rep.reoriented_triangles}, loops {rep.boundary_loops}")


if __name__ == "__main__":
    main()

"""Memory the flattening will need, estimated before any of it is allocated.

The landmark-to-vertex distances ``D`` (Section II) are the one array whose
size the user sets directly: ``k`` landmarks (a ``landmarks.grid`` of
``rows x cols`` nodes, or a mesh file's landmark count) times the ``n``
vertices the geodesics run on, float64. Landmark MDS (Section IV) and the
classical scaling of the ``k x k`` block add a few more such arrays. A
``landmarks: {grid: [200, 200]}`` on a 40,000-vertex scan asks for 40,000
rows of 40,000 distances; it is refused up front rather than failing after
minutes of fast marching.
"""

from __future__ import annotations

import os

__all__ = ["available_bytes", "budget_problem", "check_flattening_fits", "flattening_bytes"]

_F64 = 8


def flattening_bytes(n_vertices: int, n_landmarks: int) -> int:
    """Estimated peak bytes of the geodesic and MDS stages.

    Parameters
    ----------
    n_vertices : int
        Vertices of the mesh the geodesics run on (the coarse level on the
        multi-resolution path).
    n_landmarks : int
        Landmarks ``k`` (an upper bound is fine: grid nodes may go missing).

    Returns
    -------
    int
        ``D`` (k, n) and one same-sized temporary of landmark MDS, plus the
        (k, k) distance, double-centred and eigenvector work arrays.
    """
    if n_vertices < 0 or n_landmarks < 0:
        raise ValueError(f"n_vertices, n_landmarks: expected counts >= 0, got {n_vertices}, {n_landmarks}")
    k, n = int(n_landmarks), int(n_vertices)
    return 2 * k * n * _F64 + 4 * k * k * _F64


def budget_problem(need: int, available: int | None, what: str) -> str | None:
    """A message when ``need`` bytes exceed ``available`` bytes (None: fits, or nothing known)."""
    if available is None or need <= available:
        return None
    return (f"{what} needs about {need / 2**30:.1f} GiB of memory, more than the {available / 2**30:.1f} GiB "
            "available on this machine")


def available_bytes() -> int | None:
    """Memory this process may still take (``MemAvailable`` on Linux; None where unknown)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_flattening_fits(n_vertices: int, n_landmarks: int, what: str) -> None:
    """Raise ValueError, naming ``what`` and the estimate, when the flattening cannot fit in memory."""
    k = min(int(n_landmarks), int(n_vertices))
    msg = budget_problem(flattening_bytes(n_vertices, k), available_bytes(),
                         f"{what} ({k} landmarks x {n_vertices} vertices of geodesic distances)")
    if msg:
        raise ValueError(msg + "; use fewer landmarks")

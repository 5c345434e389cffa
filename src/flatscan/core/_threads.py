"""How many threads a compute stage may use."""

from __future__ import annotations

import os

__all__ = ["available_cores", "compute_threads"]


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity, else the CPU count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def compute_threads() -> int:
    """Threads for flatscan's own thread pools (geodesic sources, OBJ formatting).

    The available cores, capped by ``NUMBA_NUM_THREADS`` when it is set (a
    batch worker sets it to its share of the cores, so parallel scans do not
    oversubscribe the machine).
    """
    n = available_cores()
    cap = os.environ.get("NUMBA_NUM_THREADS", "")
    if cap.isdigit() and int(cap) > 0:
        n = min(n, int(cap))
    return n

"""How many threads a compute stage may use, and a compiled pass split over them."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from itertools import pairwise

__all__ = ["available_cores", "compute_threads", "in_ranges", "one_blas_thread", "range_workers"]

_CONTROLLER = []  # threadpoolctl's controller, made once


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


def range_workers(items: int, minimum: int) -> int:
    """Threads for a pass over ``items`` independent items: the compute threads (at most 4), 1 below ``minimum``.

    A pool costs about 1 ms, so small passes stay on the calling thread.
    """
    return min(compute_threads(), 4) if items >= minimum else 1


def in_ranges(kernel, n: int, *args, workers: int) -> None:
    """``kernel(*args, lo, hi)`` over ``0:n`` in ``workers`` contiguous ranges, on threads when ``workers > 1``.

    ``kernel`` must release the GIL (numba's ``nogil``) and treat each range
    on its own, so the result does not depend on the split.
    """
    if workers <= 1:
        kernel(*args, 0, n)
        return
    cuts = [n * j // workers for j in range(workers + 1)]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for f in [pool.submit(kernel, *args, lo, hi) for lo, hi in pairwise(cuts)]:
            f.result()


def one_blas_thread():
    """A context in which BLAS runs on one thread (``threadpoolctl``'s ``limit(limits=1, user_api="blas")``).

    The thread-pool controller is made once: ``threadpool_limits`` makes a new
    one on every call, reading the process's loaded libraries each time (3.0 s
    of the 843 calls that an atlas of 281 charts made, on the libigl cow).
    Code made of vector operations needs it: OpenBLAS threads on a 77k-vector
    ``dot`` took 7.6 ms against 15 us on one thread on a loaded 2-core machine
    (the refinement's conjugate gradients).
    """
    if not _CONTROLLER:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER.append(ThreadpoolController())
    return _CONTROLLER[0].limit(limits=1, user_api="blas")

"""When a surface gets an atlas instead of one map (``atlas.mode: auto``).

One map of the whole surface is the paper's (and the single-disk path's)
result; it needs a disk. :func:`atlas_reason` says, before any flattening,
that the surface is no disk -- closed, with handles (genus above 0), or a
disk whose longest inner boundary loop is more than
``quality.max_inner_loop_ratio`` of the outer one (a tube, or a full-frame
scene: the quality verdict's inner-loop rule), or a disk holding more
Gaussian curvature than a hemisphere (a closed surface with small holes,
such as a scanned bunny: its one map could only be very distorted).
:func:`map_reason` says,
after the one map is made, that it is not good enough: the injective
refinement left folded triangles, or its Sander L2 stretch exceeds
``atlas.disk_max_stretch``. (A fold-free one map whose boundary crosses
itself is kept: a face scan's map does so over a few texels at its rim, and
a face is better as one chart.) Either gives the reason the atlas records;
None keeps the one map, exactly as the single-disk path makes it.

With ``refine: none`` (the paper's exact method) only a surface that has no
one map at all (closed, or with handles) gets an atlas; ``atlas.mode:
always`` gives every surface one, ``never`` none.
"""

from __future__ import annotations

import numpy as np

from flatscan.core.geometry import folded_triangles
from flatscan.core.mesh.topology import boundary_loops, edges
from flatscan.core.settings import Settings
from flatscan.core.surface import Surface

__all__ = ["atlas_reason", "map_reason", "genus"]


def genus(F: np.ndarray, n_loops: int, table=None) -> int:
    """Genus of an orientable edge-manifold mesh from its Euler characteristic and boundary loops.

    ``table``: :func:`flatscan.core.mesh.topology.edges` of ``F`` when the caller has it.
    """
    F = np.asarray(F, np.int64)
    table = table or edges(F)
    used = np.zeros(int(F.max()) + 1 if len(F) else 0, bool)
    used[F.ravel()] = True  # (np.unique over a megapixel mesh's corners: 0.6 s)
    chi = int(used.sum()) - len(table.E) + len(F)
    return max((2 - chi - int(n_loops)) // 2, 0)


def atlas_reason(surface: Surface, settings: Settings = Settings()) -> str | None:
    """Why the surface cannot be one disk (module docstring), or None.

    Parameters
    ----------
    surface : Surface
    settings : Settings
        ``atlas.mode``, ``refine`` and ``quality.max_inner_loop_ratio``.

    Returns
    -------
    str or None
    """
    mode = settings.atlas.mode
    if mode == "never":
        return None
    if mode == "always":
        return "atlas.mode: always"
    table = edges(surface.F, surface.n_vertices)
    loops = boundary_loops(surface.F, table=table)
    g = genus(surface.F, len(loops), table)
    if not loops:
        return f"a closed surface of genus {g} (no boundary): no one disk"
    if g > 0:
        return f"genus {g} (handles): no one disk"
    if settings.refine == "none" or surface.n_vertices > settings.atlas.max_vertices:
        return None  # a disk by its topology: one map (over atlas.max_vertices an atlas costs minutes)
    if (why := _nearly_closed(surface)) is not None:
        return why
    if len(loops) < 2:
        return None
    V = surface.V
    lengths = sorted((float(np.linalg.norm(V[lp] - V[np.roll(lp, -1)], axis=1).sum()) for lp in loops), reverse=True)
    ratio = lengths[1] / lengths[0] if lengths[0] > 0 else 0.0
    limit = settings.quality.max_inner_loop_ratio
    if ratio > limit:
        return (f"{len(loops)} boundary loops, the longest inner one {100 * ratio:.0f} % of the outer "
                f"(limit {100 * limit:g} %): a tube or a scene, no one disk")
    return None


def _nearly_closed(surface: Surface) -> str | None:
    """A disk holding more Gaussian curvature than a hemisphere (2 pi sr): a closed surface with small holes."""
    from flatscan.core.atlas.segment import vertex_defects

    k = float(vertex_defects(surface.V, surface.F, signed=True).sum())
    if k > 2 * np.pi:
        return (f"it holds {k:.2f} sr of Gaussian curvature, more than a hemisphere (2 pi): a closed surface "
                "with holes, no one disk")
    return None


def map_reason(surface: Surface, ST: np.ndarray, settings: Settings = Settings()) -> str | None:
    """Why the surface's one map is not kept (folds left, or L2 stretch over the bound), or None.

    Only with ``atlas.mode: auto``, ``refine: injective`` (the fold-free
    promise) and at most ``atlas.max_vertices`` vertices; the paper's own
    map (``refine: none``) is always kept.
    """
    if settings.atlas.mode != "auto" or settings.refine != "injective" or surface.n_vertices > settings.atlas.max_vertices:
        return None
    folded = len(folded_triangles(ST, surface.F))
    if folded:
        return f"its one map folds {folded} triangles after the injective refinement"
    from flatscan.core.metrics.distortion import triangle_distortion

    d = triangle_distortion(surface.V, surface.F, ST)
    ok = d.valid
    A = d.area_surface[ok]
    l2 = float(np.sqrt(np.sum(A * d.stretch_l2[ok] ** 2) / np.sum(A)))
    bound = settings.atlas.disk_max_stretch
    if not l2 <= bound:
        return f"its one map has L2 stretch {l2:.3f}, above atlas.disk_max_stretch {bound:g}"
    return None

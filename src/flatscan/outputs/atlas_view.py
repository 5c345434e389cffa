"""Pictures of an atlas: the chart of every texel, and the seams drawn on the shaded surface.

:func:`chart_id_image` gives each texel of the atlas its chart (``chart + 1``,
0 off the charts; a 16-bit PNG). :func:`seams_view` renders the surface from
the front and from the back (orthographic, looking along ``-z`` and ``+z``
with ``y`` up, a z-buffer per pixel), shaded grey by its normals, with the
seams -- neighbouring pixels of different charts at the same depth -- drawn
in red; hidden seams are not drawn.

Frames: ``V`` x/y/z metres; images ``(row, col)``, row 0 at the top.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["chart_id_image", "seams_view"]

_SEAM_RGB = (0.85, 0.1, 0.1)


def chart_id_image(triangle: np.ndarray, chart: np.ndarray) -> np.ndarray:
    """``chart + 1`` of the triangle painting each texel, 0 where none does; shape (h, w), uint16.

    Parameters
    ----------
    triangle : ndarray, shape (h, w), int64
        The atlas raster's triangle per texel (-1 off the charts;
        :class:`flatscan.core.texture.raster.Raster`).
    chart : ndarray, shape (m,), int64
        Chart of each triangle.
    """
    ids = np.zeros(triangle.shape, np.uint16)
    on = triangle >= 0
    ids[on] = (np.asarray(chart)[triangle[on]] + 1).astype(np.uint16)
    return ids


@njit(cache=True)
def _zbuffer(XY, Z, F, h, w, depth, owner):
    for f in range(F.shape[0]):
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        x0, y0, x1, y1, x2, y2 = XY[a, 0], XY[a, 1], XY[b, 0], XY[b, 1], XY[c, 0], XY[c, 1]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if area == 0.0:
            continue
        c0 = max(int(np.floor(min(x0, x1, x2))), 0)
        c1 = min(int(np.ceil(max(x0, x1, x2))), w - 1)
        r0 = max(int(np.floor(min(y0, y1, y2))), 0)
        r1 = min(int(np.ceil(max(y0, y1, y2))), h - 1)
        for r in range(r0, r1 + 1):
            py = r + 0.5
            for col in range(c0, c1 + 1):
                px = col + 0.5
                l0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) / area
                l1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) / area
                l2 = 1.0 - l0 - l1
                if l0 < 0 or l1 < 0 or l2 < 0:
                    continue
                z = l0 * Z[a] + l1 * Z[b] + l2 * Z[c]
                if z > depth[r, col]:
                    depth[r, col] = z
                    owner[r, col] = f


def _render(V, F, chart, sign, size):
    """One view: grey shading and red seams, (size, w, 3) float in [0, 1] (white background)."""
    x, y, z = V[:, 0] * sign, V[:, 1], V[:, 2] * sign  # the back view: turned half round the y axis
    lo = np.array([x.min(), y.min()])
    ext = max(float(np.ptp(x)), float(np.ptp(y)), 1e-12)
    scale = (size - 8) / ext
    XY = np.stack([(x - lo[0]) * scale + 4, (y.max() - y) * scale + 4], axis=1)
    h, w = size, int(np.ceil(np.ptp(x) * scale)) + 8
    depth = np.full((h, w), -1e300)  # finite: differences of two background pixels stay defined
    owner = np.full((h, w), -1, np.int64)
    _zbuffer(np.ascontiguousarray(XY), np.ascontiguousarray(z), np.ascontiguousarray(F, np.int64), h, w, depth, owner)
    from flatscan.core.geometry import face_normals

    N = face_normals(np.stack([x, y, z], 1), F)
    N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    shade = 0.25 + 0.75 * np.abs(N[:, 2])
    on = owner >= 0
    img = np.ones((h, w, 3))
    img[on] = (0.35 + 0.6 * shade[owner[on]])[:, None]
    cid = np.where(on, np.asarray(chart)[np.maximum(owner, 0)], -1)
    tol = 3.0 / scale
    seam = np.zeros((h, w), bool)
    for dr, dc in ((0, 1), (1, 0)):
        a, b = cid[:h - dr, :w - dc], cid[dr:, dc:]
        near = np.abs(depth[:h - dr, :w - dc] - depth[dr:, dc:]) < tol
        s = (a >= 0) & (b >= 0) & (a != b) & near
        seam[:h - dr, :w - dc] |= s
        seam[dr:, dc:] |= s
    img[seam] = _SEAM_RGB
    return img


def seams_view(V: np.ndarray, F: np.ndarray, chart: np.ndarray, *, size: int = 480) -> np.ndarray:
    """The surface from the front and the back, shaded, its seams in red; (size, w, 3) float in [0, 1].

    Parameters
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres (x right, y up seen from the front, looking along -z).
    F : ndarray, shape (m, 3), int64
    chart : ndarray, shape (m,), int64
        Chart of each triangle.
    size : int, keyword-only
        Height of each view, pixels.
    """
    V = np.asarray(V, np.float64)
    front = _render(V, F, chart, 1.0, size)
    back = _render(V, F, chart, -1.0, size)
    gap = np.ones((size, 8, 3))
    return np.concatenate([front, gap, back], axis=1)

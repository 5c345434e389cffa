"""Deterministic orientation of a flattening: the same surface always gives the same picture.

Classical scaling (paper Section IV) fixes the flat map only up to a rigid
motion and a mirror. Two rules remove that freedom:

* :func:`orient` -- with a (u, v) grid (range images): s along u (columns),
  t along v (rows), never mirrored relative to (u, v), the landmarks'
  centroid at the origin;
* :func:`orient_general` -- without a grid (mesh files, Section VI Fig. 12):
  never mirrored relative to the faces' winding, s along the surface's x
  axis or aligned with the mesh's own texture layout, the area-weighted
  centroid at the origin.

Frames: ``X``/``ST`` are ``(s, t)`` metres with t drawn downwards; ``uv`` is
``(col, row)`` pixels; ``V`` is x/y/z metres. Winding: the package's, see
:mod:`flatscan.core.geometry`.
"""

from __future__ import annotations

import numpy as np

from flatscan.core.geometry import check_faces, check_flat, signed_areas, vertex_areas

__all__ = ["orient", "orient_general"]


def orient(X, uv) -> np.ndarray:
    """Rotate (or un-mirror) a flattening so that s follows u and t follows v.

    Deterministic orientation of a 2D flattening, so the same scan always
    gives the same picture: the result is ``(X - mean(X)) R`` with ``R``
    orthogonal, chosen as follows.

    1. The mirror test: the least-squares affine map ``(u, v) -> X`` has a
       2x2 Jacobian ``A``; ``det A < 0`` means ``X`` is mirrored relative to
       (u, v).
    2. ``R`` is the orthogonal Procrustes solution aligning the centred ``X``
       to the centred ``uv`` (scale ignored), restricted to rotations when
       ``X`` is not mirrored and to reflections when it is (Kabsch), so the
       result is never mirrored: the Jacobian of ``(u, v) -> (s, t)`` has a
       positive determinant, s runs roughly along u (columns, rightwards) and
       t roughly along v (rows, downwards in the capture), and a triangle
       that is counter-clockwise in (u, v) keeps positive signed area in
       (s, t).

    The centroid of the landmarks becomes the (s, t) origin. The result does
    not depend on any rotation, reflection or translation applied to ``X``
    beforehand.

    Parameters
    ----------
    X : array_like, shape (k, 2), float64
        Flat landmark positions (s, t), e.g. ``ClassicalScaling.X`` or a
        SMACOF refinement.
    uv : array_like, shape (k, 2), float64
        ``(u, v) = (col, row)`` pixel position of each landmark
        (``Landmarks.uv``).

    Returns
    -------
    ndarray, shape (k, 2), float64
        Oriented (s, t) positions.

    Raises
    ------
    ValueError
        If the shapes disagree, the values are not finite, or the landmarks
        are collinear in (u, v) or in ``X``.
    """
    X = np.asarray(X, dtype=np.float64)
    uv = np.asarray(uv, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != 2:
        raise ValueError(f"X: expected shape (k, 2), got {X.shape}")
    if uv.shape != X.shape:
        raise ValueError(f"uv: expected shape {X.shape}, got {uv.shape}")
    if not (np.isfinite(X).all() and np.isfinite(uv).all()):
        raise ValueError("X, uv: expected finite values")
    Xc = X - X.mean(axis=0)
    Uc = uv - uv.mean(axis=0)
    # Mirror test by the affine Jacobian of (u, v) -> X.
    A, *_ = np.linalg.lstsq(Uc, Xc, rcond=None)
    det_a = np.linalg.det(A)
    ref = max(np.abs(A).max() ** 2, np.finfo(float).tiny)
    if not abs(det_a) > 1e-12 * ref or np.linalg.matrix_rank(Uc) < 2:
        raise ValueError("uv: the landmarks are collinear in (u, v) or in X; cannot orient")
    want = 1.0 if det_a > 0 else -1.0
    U, _, Vt = np.linalg.svd(Xc.T @ Uc)
    d = want * np.sign(np.linalg.det(U) * np.linalg.det(Vt))
    R = U @ np.diag([1.0, d]) @ Vt
    return Xc @ R


def orient_general(ST, V, F, *, align_to=None) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic orientation of a flattening that has no (u, v) grid.

    Returns ``centre, T`` so that ``(ST - centre) @ T`` is the oriented
    flattening, with ``T`` orthogonal, chosen as follows:

    1. *Centre*: the area-weighted centroid of the vertices (vertex weight =
       a third of the 3D area of its triangles), so the result does not
       depend on how finely a region is triangulated.
    2. *No mirror relative to the faces*: if the signed ``(s, t)`` areas of
       ``F`` sum to a negative number, ``t`` is negated first. When ``F`` is
       consistently wound, the majority of triangles then has positive
       signed area (in the package convention: counter-clockwise with ``t``
       drawn downwards, see the module docstring).
    3. *Rotation* (never a reflection):

       * default: ``+s`` along the direction of the flat plane in which the
         surface's x coordinate grows fastest (the area-weighted
         least-squares gradient of x over ``(s, t)``); if x hardly varies
         over the surface (gradient under a quarter of the largest of the
         x, y, z gradients) y is used, then z. A scan in a camera frame
         (x to the right) then shows up as the camera saw it.
       * ``align_to`` given: the rotation that best aligns the flattening
         with those reference positions (weighted orthogonal Procrustes
         restricted to rotations), e.g. a mesh's texture coordinates in
         pixels ``(col, row)``, so the flat texture looks like the mesh's
         own texture.

    The result does not depend on any rotation, reflection or translation
    of ``ST`` beforehand, nor on the vertex order.

    Parameters
    ----------
    ST : array_like, shape (n, 2), float64
        Flat positions (any orientation), units of ``V``.
    V : array_like, shape (n, 3), float64
        Vertex positions, x/y/z.
    F : array_like, shape (m, 3), int64
        Triangles in the package convention.
    align_to : array_like, shape (n, 2), float64, optional, keyword-only
        Reference 2D positions in a frame whose orientation matches
        ``(s, t)`` (x right, y down, e.g. texture ``(col, row)``).

    Returns
    -------
    centre : ndarray, shape (2,), float64
    T : ndarray, shape (2, 2), float64
        Orthogonal.

    Raises
    ------
    ValueError
        On shapes that disagree, or a flattening of zero area.
    """
    ST = check_flat(ST)
    V = np.asarray(V, dtype=np.float64)
    if V.shape != (len(ST), 3):
        raise ValueError(f"V: expected shape ({len(ST)}, 3), got {V.shape}")
    F = check_faces(F, len(V))
    w = vertex_areas(V, F)
    if not w.sum() > 0:
        raise ValueError("V: the surface has zero area")
    w = w / w.sum()
    centre = w @ ST
    Y = ST - centre
    total = float(signed_areas(ST, F).sum())
    if total == 0.0:
        raise ValueError("ST: the flattening has zero signed area; cannot orient")
    M = np.eye(2) if total > 0 else np.diag([1.0, -1.0])
    Y = Y @ M
    theta = _rotation_angle(Y, V, w, align_to, ST.shape)
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, s], [-s, c]])
    return centre, M @ R


def _rotation_angle(Y: np.ndarray, V: np.ndarray, w: np.ndarray, align_to, shape) -> float:
    """The rotation of :func:`orient_general` rule 3: towards ``align_to``, else s along x (or y, z)."""
    if align_to is not None:
        P = np.asarray(align_to, dtype=np.float64)
        if P.shape != shape:
            raise ValueError(f"align_to: expected shape {shape}, got {P.shape}")
        P = P - w @ P
        H = (Y * w[:, None]).T @ P
        return float(np.arctan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1]))
    A = np.hstack([Y, np.ones((len(Y), 1))]) * np.sqrt(w)[:, None]
    G, *_ = np.linalg.lstsq(A, (V - w @ V) * np.sqrt(w)[:, None], rcond=None)
    g = G[:2].T  # (3, 2): flat gradient of x, y and z
    norms = np.linalg.norm(g, axis=1)
    axis = int(np.flatnonzero(norms >= 0.25 * norms.max())[0])
    return float(np.arctan2(-g[axis, 1], g[axis, 0]))

"""Rigid registration of one range surface to another in 3D: coarse start, then robust point-to-plane ICP.

The frames of a sequence (or the views of a multi-view capture) are range
surfaces of one mostly rigid object, each seeing its own part of it. This
module finds the motion ``x_ref = R x + t`` (x/y/z metres, the reference
capture's camera frame) that carries a frame's surface onto the reference's:

1. a coarse start (:func:`coarse_from_features`): SIFT keypoints of the two
   colour images (OpenCV), matched with Lowe's ratio test, lifted to 3D by
   the range and filtered by a RANSAC rigid fit (scikit-image's
   :func:`~skimage.measure.ransac` with a 3D
   :class:`~skimage.transform.EuclideanTransform`, Umeyama's estimate);
   without texture or enough matches, the centroids are aligned;
2. point-to-plane ICP (:func:`icp_point_to_plane`; Chen & Medioni 1992, the
   linearised Gauss-Newton step of Low 2004), robust to partial overlap:
   closest points on the reference's vertices by a KD-tree (SciPy), pairs
   dropped when the reference point is on its boundary (Turk & Levoy 1994:
   the closest point to a part the reference does not see lies on its
   edge), when the normals differ by more than ``max_angle_deg`` or the
   distance exceeds a bound that shrinks with the fit; the rest weighted by
   Tukey's biweight of the point-to-plane residual (scale from its MAD).

Why a SciPy ICP and not Open3D's ``registration_icp``: the same algorithm
(point-to-plane, a robust kernel) in ~80 lines on the KD-tree SciPy already
gives the package, against a ~400 MB wheel and its dependencies in every
install (CI installs ``.[test]`` under a time limit); trimesh's
``registration.icp`` is point-to-point only, without a robust kernel.

The residual reported (:attr:`Registration.rms_m`) is the RMS point-to-plane
distance over the inlier pairs of the final iteration, metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Rigid3", "Registration", "Target", "target", "vertex_normals", "boundary_vertices", "fit_rigid", "icp_point_to_plane",
           "coarse_from_features", "register_surface"]


@dataclass(frozen=True, eq=False)
class Rigid3:
    """A rigid motion of x/y/z metres: ``x_ref = R x + t``.

    Attributes
    ----------
    R : ndarray, shape (3, 3), float64
        A rotation (orthonormal, determinant +1).
    t : ndarray, shape (3,), float64
        Metres.
    """

    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    t: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        R = np.asarray(self.R, np.float64)
        t = np.asarray(self.t, np.float64).reshape(-1)
        if R.shape != (3, 3) or t.shape != (3,):
            raise ValueError(f"R, t: expected shapes (3, 3) and (3,), got {R.shape} and {t.shape}")
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ValueError("R: expected a rotation matrix (orthonormal, determinant +1)")
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "t", t)

    def apply(self, X: np.ndarray) -> np.ndarray:
        """``R x + t`` for points ``X`` of shape (n, 3)."""
        return np.asarray(X, np.float64) @ self.R.T + self.t

    def rotate(self, N: np.ndarray) -> np.ndarray:
        """``R n`` for directions ``N`` of shape (n, 3)."""
        return np.asarray(N, np.float64) @ self.R.T

    def compose(self, other: "Rigid3") -> "Rigid3":
        """``self`` after ``other``: ``x -> R_s (R_o x + t_o) + t_s``."""
        return Rigid3(self.R @ other.R, self.R @ other.t + self.t)

    def inverse(self) -> "Rigid3":
        return Rigid3(self.R.T, -self.R.T @ self.t)

    @property
    def angle_deg(self) -> float:
        """The rotation's angle about its axis, degrees in [0, 180] (from the rotation vector: exact near 0)."""
        from scipy.spatial.transform import Rotation

        return float(np.degrees(np.linalg.norm(Rotation.from_matrix(self.R).as_rotvec())))

    @property
    def axis(self) -> np.ndarray:
        """The rotation's unit axis (right-hand rule with :attr:`angle_deg`); (0, 0, 1) for no rotation."""
        from scipy.spatial.transform import Rotation

        v = Rotation.from_matrix(self.R).as_rotvec()
        n = np.linalg.norm(v)
        return v / n if n > 1e-12 else np.array([0.0, 0.0, 1.0])

    @classmethod
    def from_rotvec(cls, rotvec, t=(0.0, 0.0, 0.0)) -> "Rigid3":
        """From a rotation vector (axis times angle, radians) and a translation."""
        from scipy.spatial.transform import Rotation

        return cls(Rotation.from_rotvec(np.asarray(rotvec, np.float64)).as_matrix(), t)


@dataclass(frozen=True, eq=False)
class Registration:
    """The result of :func:`register_surface`.

    Attributes
    ----------
    motion : Rigid3
        Frame -> reference.
    rms_m : float
        RMS point-to-plane distance of the final inlier pairs, metres.
    inlier_fraction : float
        Share of the sampled frame points that ended as inlier pairs (the
        overlap the fit rests on).
    iterations : int
    coarse : str
        Where ICP started: ``"features"``, ``"neighbour"`` (the next frame's motion), ``"centroids"`` or ``"given"``.
    converged : bool
        The last step moved less than the tolerances.
    """

    motion: Rigid3
    rms_m: float
    inlier_fraction: float
    iterations: int
    coarse: str
    converged: bool


@dataclass(frozen=True, eq=False)
class Target:
    """A reference surface prepared once for many registrations and closest-point queries (:func:`target`).

    Attributes
    ----------
    V, F : ndarray
        The surface, x/y/z metres.
    N : ndarray, shape (n, 3), float64
        Unit vertex normals.
    boundary : ndarray, shape (n,), bool
        Vertices on a boundary loop.
    tree : scipy.spatial.cKDTree
        Of ``V``.
    """

    V: np.ndarray
    F: np.ndarray
    N: np.ndarray
    boundary: np.ndarray
    tree: object


def target(V: np.ndarray, F: np.ndarray) -> Target:
    """A :class:`Target` of the surface ``(V, F)``."""
    from scipy.spatial import cKDTree

    V, F = np.asarray(V, np.float64), np.asarray(F, np.int64)
    return Target(V=V, F=F, N=vertex_normals(V, F), boundary=boundary_vertices(F, len(V)), tree=cKDTree(V))


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (following the winding of ``F``), shape (n, 3); 0 on unused vertices."""
    from flatscan.core.geometry import face_normals

    fn = face_normals(V, F)
    idx = np.asarray(F, np.int64).ravel()
    N = np.stack([np.bincount(idx, np.repeat(fn[:, d], 3), minlength=len(V)) for d in range(3)], 1)
    n = np.linalg.norm(N, axis=1, keepdims=True)
    return np.divide(N, n, out=np.zeros_like(N), where=n > 0)


def boundary_vertices(F: np.ndarray, n: int) -> np.ndarray:
    """Boolean mask (n,) of the vertices on a boundary loop of the triangle mesh ``F``."""
    from flatscan.core.mesh.topology import boundary_edges

    mask = np.zeros(n, bool)
    mask[np.asarray(boundary_edges(F, n)).ravel()] = True
    return mask


def fit_rigid(P: np.ndarray, Q: np.ndarray, w: np.ndarray | None = None) -> Rigid3:
    """Least-squares rigid motion carrying points ``P`` onto ``Q`` (both (n, 3)), optionally weighted (Kabsch)."""
    P, Q = np.asarray(P, np.float64), np.asarray(Q, np.float64)
    if P.shape != Q.shape or P.ndim != 2 or P.shape[1] != 3 or len(P) < 3:
        raise ValueError(f"P, Q: expected two (n >= 3, 3) arrays, got {P.shape} and {Q.shape}")
    w = np.ones(len(P)) if w is None else np.asarray(w, np.float64)
    w = w / w.sum()
    cp, cq = w @ P, w @ Q
    H = ((P - cp) * w[:, None]).T @ (Q - cq)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0])
    R = Vt.T @ D @ U.T
    return Rigid3(R, cq - R @ cp)


def _tukey(r: np.ndarray, c: float) -> np.ndarray:
    u = np.clip(np.abs(r) / c, 0.0, 1.0)
    return (1.0 - u * u) ** 2


def icp_point_to_plane(P: np.ndarray, NP: np.ndarray, Q: np.ndarray, NQ: np.ndarray, *, init: Rigid3 | None = None,
                       q_boundary: np.ndarray | None = None, max_iter: int = 60, max_dist: float = 0.03,
                       min_dist: float = 0.002, max_angle_deg: float = 60.0, tol_rad: float = 1e-7,
                       tol_m: float = 1e-8, tree=None) -> tuple[Rigid3, float, float, int, bool]:
    """Robust point-to-plane ICP of points ``P`` (normals ``NP``) onto ``Q`` (normals ``NQ``).

    Parameters
    ----------
    P, NP : ndarray, shape (n, 3), float64
        The moving points (x/y/z metres) and their unit normals.
    Q, NQ : ndarray, shape (m, 3), float64
        The fixed points and their unit normals.
    init : Rigid3, optional, keyword-only
        Start (identity by default).
    q_boundary : ndarray, shape (m,), bool, optional, keyword-only
        Fixed points on the surface's boundary: pairs onto them are dropped.
    max_iter : int, keyword-only
    max_dist, min_dist : float, keyword-only
        The distance gate starts at ``max_dist`` and shrinks to
        ``max(min_dist, 3 x`` the robust residual scale ``)`` as the fit improves, metres.
    max_angle_deg : float, keyword-only
        Largest angle between paired normals.
    tol_rad, tol_m : float, keyword-only
        Stop when a step turns less than ``tol_rad`` and moves less than ``tol_m``.
    tree : scipy.spatial.cKDTree, optional, keyword-only
        A KD-tree of ``Q`` built already.

    Returns
    -------
    (Rigid3, rms_m, inlier_fraction, iterations, converged)

    Raises
    ------
    ValueError
        If fewer than 6 pairs survive the gates (no overlap).
    """
    from scipy.spatial import cKDTree

    P, NP, Q, NQ = (np.asarray(a, np.float64) for a in (P, NP, Q, NQ))
    if len(P) < 6 or len(Q) < 6:
        raise ValueError(f"P, Q: expected at least 6 points each, got {len(P)} and {len(Q)}")
    tree = cKDTree(Q) if tree is None else tree
    cur = Rigid3() if init is None else init
    cos_max = math.cos(math.radians(max_angle_deg))
    gate, rms, frac, converged = max_dist, float("nan"), 0.0, False
    it = 0
    for it in range(1, max_iter + 1):
        X, NX = cur.apply(P), cur.rotate(NP)
        d, j = tree.query(X, distance_upper_bound=gate)
        ok = np.isfinite(d)
        j = np.where(ok, j, 0)
        ok &= (NX * NQ[j]).sum(1) > cos_max
        if q_boundary is not None:
            ok &= ~q_boundary[j]
        if ok.sum() < 6:
            raise ValueError(f"too little overlap to register ({int(ok.sum())} point pairs within {gate * 1e3:.1f} mm)")
        x, q, n = X[ok], Q[j[ok]], NQ[j[ok]]
        r = ((x - q) * n).sum(1)
        scale = max(1.4826 * float(np.median(np.abs(r - np.median(r)))), 1e-5)
        w = _tukey(r, 4.685 * scale)
        A = np.hstack([np.cross(x, n), n])  # d r / d (omega, dt) for x -> x + omega x x + dt
        Aw = A * w[:, None]
        H = Aw.T @ A + 1e-12 * np.eye(6)
        step = np.linalg.solve(H, -Aw.T @ r)
        cur = Rigid3.from_rotvec(step[:3], step[3:]).compose(cur)
        rms = float(np.sqrt(np.sum(w * r * r) / max(np.sum(w), 1e-12)))
        frac = float(np.sum(w > 0) / len(P))
        gate = max(min_dist, min(gate, 3.0 * (np.sqrt(np.mean(d[ok] ** 2)) + 3 * scale)))
        if np.linalg.norm(step[:3]) < tol_rad and np.linalg.norm(step[3:]) < tol_m:
            converged = True
            break
    return cur, rms, frac, it, converged


def coarse_from_features(img_a: np.ndarray, xyz_a: np.ndarray, img_b: np.ndarray, xyz_b: np.ndarray, *,
                         ratio: float = 0.8, threshold: float = 0.01, seed: int = 0) -> Rigid3 | None:
    """A rigid start from SIFT matches between two colour images with a 3D point per pixel.

    Parameters
    ----------
    img_a, img_b : ndarray, shape (H, W, 3), uint8
        The frames' colour images, (row, col) pixels.
    xyz_a, xyz_b : ndarray, shape (H, W, 3), float64
        The surface point (x/y/z metres) each pixel of the image sees; NaN
        where none.
    ratio : float, keyword-only
        Lowe's ratio test.
    threshold : float, keyword-only
        RANSAC inlier distance, metres.

    Returns
    -------
    Rigid3 or None
        ``b -> a`` (``x_a = R x_b + t``), or None with fewer than 8 inlier matches.
    """
    import cv2
    from skimage.measure import ransac
    from skimage.transform import EuclideanTransform

    sift = cv2.SIFT_create()
    pts, des = [], []
    for img in (img_a, img_b):
        g = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2GRAY)
        kp, d = sift.detectAndCompute(g, None)
        pts.append(np.array([k.pt for k in kp], np.float64).reshape(-1, 2))
        des.append(d)
    if des[0] is None or des[1] is None or len(des[0]) < 8 or len(des[1]) < 8:
        return None
    knn = cv2.BFMatcher(cv2.NORM_L2).knnMatch(des[1], des[0], k=2)
    good = [m[0] for m in knn if len(m) == 2 and m[0].distance < ratio * m[1].distance]
    if len(good) < 8:
        return None

    def lift(xyz, p):
        rc = np.round(p[:, ::-1]).astype(int)
        rc[:, 0] = rc[:, 0].clip(0, xyz.shape[0] - 1)
        rc[:, 1] = rc[:, 1].clip(0, xyz.shape[1] - 1)
        return xyz[rc[:, 0], rc[:, 1]]

    Xb = lift(xyz_b, pts[1][[m.queryIdx for m in good]])
    Xa = lift(xyz_a, pts[0][[m.trainIdx for m in good]])
    ok = np.isfinite(Xa).all(1) & np.isfinite(Xb).all(1)
    if ok.sum() < 8:
        return None
    model, inl = ransac((Xb[ok], Xa[ok]), EuclideanTransform, min_samples=3,
                        residual_threshold=threshold, max_trials=500, rng=seed)
    if model is None or inl is None or inl.sum() < 8:
        return None
    return fit_rigid(Xb[ok][inl], Xa[ok][inl])


def _sample(n: int, k: int, seed: int = 0) -> np.ndarray:
    if n <= k:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, k, replace=False))


def register_surface(V: np.ndarray, F: np.ndarray, V_ref: np.ndarray | Target, F_ref: np.ndarray | None = None, *,
                     init: Rigid3 | None = None, coarse: str = "centroids", sample: int = 6000,
                     max_dist: float = 0.03, seed: int = 0) -> Registration:
    """Register a surface ``(V, F)`` onto a reference surface ``(V_ref, F_ref)`` (see the module docstring).

    Parameters
    ----------
    V, F : ndarray, shapes (n, 3) float64 and (m, 3) int64
        The frame's surface, x/y/z metres.
    V_ref, F_ref : ndarray
        The reference's (or a :class:`Target` of it as ``V_ref``, ``F_ref`` None).
    init : Rigid3, optional, keyword-only
        A coarse start (from features or given poses); without one the
        centroids are aligned.
    coarse : str, keyword-only
        What ``init`` came from (recorded in the result).
    sample : int, keyword-only
        Frame points used by ICP (a random subset with a fixed ``seed``).
    max_dist : float, keyword-only
        The first iterations' distance gate, metres.

    Returns
    -------
    Registration

    Raises
    ------
    ValueError
        When the surfaces do not overlap enough to register.
    """
    tg = V_ref if isinstance(V_ref, Target) else target(V_ref, F_ref)
    V = np.asarray(V, np.float64)
    N = vertex_normals(V, F)
    if init is None:
        init, coarse = Rigid3(np.eye(3), tg.V.mean(0) - V.mean(0)), "centroids"
    keep = np.flatnonzero(np.linalg.norm(N, axis=1) > 0)
    idx = keep[_sample(len(keep), sample, seed)]
    motion, rms, frac, it, conv = icp_point_to_plane(
        V[idx], N[idx], tg.V, tg.N, init=init, q_boundary=tg.boundary, max_dist=max_dist, tree=tg.tree)
    return Registration(motion=motion, rms_m=rms, inlier_fraction=frac, iterations=it, coarse=coarse, converged=conv)

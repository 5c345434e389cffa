"""3D registration: rigid motions, Kabsch, robust point-to-plane ICP on analytic and real surfaces."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan import synthetic
from flatscan.sequence import register as rg


def _crop(V, F, keep):
    """The sub-mesh of the vertices ``keep`` (bool) and the triangles all of whose corners are kept."""
    new = -np.ones(len(V), np.int64)
    new[keep] = np.arange(keep.sum())
    return V[keep], new[F[keep[F].all(1)]]


def _errors(got: rg.Rigid3, truth: rg.Rigid3, X=None) -> tuple[float, float]:
    """Angle (deg) of ``got`` after the inverse of ``truth``, and how far it leaves the points ``X`` (RMS, m).

    The points are the object's (a translation error at the camera's origin, 0.9 m away, would count
    the angle's error a second time); without ``X``, the translation of the error motion.
    """
    e = got.compose(truth.inverse())
    if X is None:
        return e.angle_deg, float(np.linalg.norm(e.t))
    return e.angle_deg, float(np.sqrt(np.mean(np.sum((e.apply(X) - X) ** 2, 1))))


TRUTH = rg.Rigid3.from_rotvec(np.radians(8.0) * np.array([0.3, 0.9, 0.1]) / np.linalg.norm([0.3, 0.9, 0.1]),
                              [0.012, -0.006, 0.02])


def test_rigid3_angle_axis_inverse_and_validation():
    m = rg.Rigid3.from_rotvec(np.radians(30.0) * np.array([0.0, 0.6, 0.8]), [0.1, 0.2, 0.3])
    assert m.angle_deg == pytest.approx(30.0, abs=1e-12)
    np.testing.assert_allclose(m.axis, [0.0, 0.6, 0.8], atol=1e-12)
    ident = m.compose(m.inverse())
    assert ident.angle_deg == pytest.approx(0.0, abs=1e-6) and np.abs(ident.t).max() < 1e-15
    X = np.random.default_rng(0).normal(size=(5, 3))
    np.testing.assert_allclose(m.inverse().apply(m.apply(X)), X, atol=1e-14)
    with pytest.raises(ValueError, match="R: expected a rotation matrix"):
        rg.Rigid3(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match=r"R, t: expected shapes \(3, 3\) and \(3,\)"):
        rg.Rigid3(np.eye(3), [0.0, 0.0])


def test_fit_rigid_recovers_a_known_motion_exactly():
    P = np.random.default_rng(1).normal(size=(40, 3))
    got = rg.fit_rigid(P, TRUTH.apply(P))
    a, t = _errors(got, TRUTH)
    assert a < 1e-6 and t < 1e-14
    with pytest.raises(ValueError, match=r"P, Q: expected two \(n >= 3, 3\) arrays"):
        rg.fit_rigid(P[:2], P[:2])


def test_icp_recovers_a_motion_of_a_partial_copy_of_sinsin():
    """sin x sin y has no symmetry: a copy moved by 8 degrees and 24 mm, a third of it cut off, goes back."""
    s = synthetic.grid_sinsin(60, extent=0.2, amplitude=1.0)
    keep = s.V[:, 0] > 0.07
    Vm, Fm = _crop(TRUTH.inverse().apply(s.V), s.F, keep)
    reg = rg.register_surface(Vm, Fm, s.V, s.F)
    a, t = _errors(reg.motion, TRUTH)
    print(f"\nsinsin: {reg.iterations} iterations, RMS {reg.rms_m:.2e} m, error {a:.2e} deg, {t:.2e} m")
    assert reg.converged and a < 1e-4 and t < 1e-7 and reg.rms_m < 1e-7
    assert reg.coarse == "centroids" and reg.inlier_fraction > 0.9


def test_icp_without_overlap_names_the_problem():
    s = synthetic.grid_sinsin(20, extent=0.2)
    far = s.V + [1.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="too little overlap to register"):
        rg.register_surface(far, s.F, s.V, s.F, init=rg.Rigid3(), coarse="given")


@pytest.fixture(scope="module")
def kinect():
    from tests.conftest import REPO, SHARED_SCANS

    if not (SHARED_SCANS / "biwi-kinect-face").is_dir():
        pytest.skip("../shared/scans/biwi-kinect-face is not present")
    from flatscan.sequence.config import load_sequence_config
    from flatscan.sources import RangeSource, surface_from_capture

    cfg = load_sequence_config(REPO / "configs" / "sequence" / "biwi.yaml")
    caps = [RangeSource(f).read() for f in cfg.frames]
    return caps, [surface_from_capture(c) for c in caps]


def test_a_known_rigid_motion_of_a_real_capture_is_recovered(kinect):
    """The issue's target: a Kinect face moved by a known motion (with 0.5 mm of noise on the moved copy and
    the left quarter of it cut away) is brought back within 0.1 degree and 0.1 mm."""
    _, surfs = kinect
    s = surfs[0]
    col = s.grid.vertex_pixel[:, 1]
    Vm, Fm = _crop(TRUTH.inverse().apply(s.V), s.F, col > np.percentile(col, 25))
    Vm = Vm + np.random.default_rng(2).normal(0.0, 0.0005, Vm.shape)
    reg = rg.register_surface(Vm, Fm, s.V, s.F)
    a, t = _errors(reg.motion, TRUTH, s.V)
    print(f"\nKinect frame 0, moved by {TRUTH.angle_deg:.1f} deg and {np.linalg.norm(TRUTH.t) * 1e3:.1f} mm: "
          f"error {a:.4f} deg, {t * 1e3:.4f} mm RMS over the face; ICP RMS {reg.rms_m * 1e3:.3f} mm, {reg.iterations} iterations")
    assert a < 0.1 and t < 1e-4
    assert 0.3e-3 < reg.rms_m < 0.7e-3  # the noise's own RMS along the normal (0.5 mm), not more


def test_the_two_real_frames_register_with_a_small_residual(kinect):
    caps, surfs = kinect
    reg = rg.register_surface(surfs[1].V, surfs[1].F, surfs[0].V, surfs[0].F)
    print(f"\nKinect 2 -> 0: {reg.motion.angle_deg:.3f} deg, t {np.round(reg.motion.t * 1e3, 3)} mm, "
          f"RMS {reg.rms_m * 1e3:.3f} mm, inliers {reg.inlier_fraction:.3f}")
    assert reg.converged and reg.rms_m < 1.5e-3 and reg.inlier_fraction > 0.8
    assert reg.motion.angle_deg < 3.0 and np.linalg.norm(reg.motion.t) < 0.01  # she barely moved


def test_features_give_a_start_near_the_truth_on_a_turning_head():
    """Two views of the synthetic head 15 degrees apart: SIFT on the colour, lifted to 3D, RANSAC."""
    poses = [(0, 0, 0, 0, 0, 0), (0, 15, 0, 0.01, 0, 0.02)]
    a, b = synthetic.face_sequence(poses, rows=120, cols=108, head=True)

    def points(scan, f):
        H, W = scan.depth.shape
        r, c = np.mgrid[0:H, 0:W].astype(np.float64)
        z = np.where(scan.depth > 0, scan.depth, np.nan)
        return np.stack([(c - (W - 1) / 2) * z / f, (r - (H - 1) / 2) * z / f, z], -1)

    f = 2.2 * 120
    got = rg.coarse_from_features(a.scan.texture, points(a.scan, f), b.scan.texture, points(b.scan, f))
    # truth: x_cam = R_i Q + T_i, so b -> a is R_a R_b^T (x - T_b) + T_a
    from flatscan.synthetic.sequences import _rotation

    Ra, Rb = _rotation(*poses[0][:3]), _rotation(*poses[1][:3])
    Ta, Tb = np.array([0, 0, 0.6]), np.array([0.01, 0, 0.62])
    truth = rg.Rigid3(Ra @ Rb.T, Ta - Ra @ Rb.T @ Tb)
    assert got is not None
    ang, t = _errors(got, truth, np.array([[0.0, 0.0, 0.55]]))
    print(f"\nfeature start: error {ang:.3f} deg, {t * 1e3:.2f} mm")
    assert ang < 2.0 and t < 0.005

"""Rigid alignment of flat textures: known rotations and shifts of one textured disc."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.sequence import align as al
from flatscan.synthetic import _skin_texture

PIX = 1e-3  # metres per canvas pixel
SIZE = (160, 170)
BOUNDS = (-0.085, -0.080, 0.085, 0.080)  # 170 x 160 pixels of 1 mm


def disc_texture(rigid: al.RigidST, *, radius=0.06, residual=None) -> np.ndarray:
    """A textured disc painted in its own plane, drawn on the canvas after ``rigid`` (frame -> canvas)."""
    C = al.canvas_centers(BOUNDS, SIZE)
    own = al.reference_to_frame(C, rigid, residual)  # the frame point each canvas pixel shows
    rgb = _skin_texture(own[..., 0], own[..., 1] * 1.3)
    inside = (own[..., 0] / radius) ** 2 + (own[..., 1] / (1.25 * radius)) ** 2 < 1
    out = np.zeros(SIZE + (4,), np.uint8)
    out[inside, :3] = np.round(rgb[inside] * 255).astype(np.uint8)
    out[inside, 3] = 255
    return out


def test_rigid_round_trip_and_warp_conversion():
    rg = al.RigidST(17.0, (0.004, -0.007))
    st = np.random.default_rng(0).uniform(-0.05, 0.05, (50, 2))
    back = al.reference_to_frame(al.frame_to_reference(st, rg), rg)
    np.testing.assert_allclose(back, st, atol=1e-15)
    # The canvas warp of that motion (ref pixel -> frame pixel), converted back to (s, t).
    A = rg.R.T
    o = np.array(BOUNDS[:2]) + PIX / 2
    b = (A @ (o - np.asarray(rg.shift)) - o) / PIX
    W = np.hstack([A, b[:, None]])
    got = al.rigid_from_warp(W, BOUNDS, SIZE)
    assert got.angle_deg == pytest.approx(17.0, abs=1e-12)
    np.testing.assert_allclose(got.shift, rg.shift, atol=1e-15)


def test_residual_round_trip():
    d = np.zeros(SIZE + (2,), np.float32)
    C = al.canvas_centers(BOUNDS, SIZE)
    d[..., 0] = 1.5 * PIX * np.sin(C[..., 1] / 0.03)
    d[..., 1] = -1.0 * PIX * np.cos(C[..., 0] / 0.04)
    res = al.Residual(d=d, bounds=BOUNDS, size=SIZE)
    rg = al.RigidST(-8.0, (0.002, 0.001))
    st = np.random.default_rng(1).uniform(-0.05, 0.05, (200, 2))
    np.testing.assert_allclose(al.reference_to_frame(al.frame_to_reference(st, rg, res), rg, res), st, atol=1e-9)


@pytest.mark.parametrize("angle, shift", [(0.0, (0.0, 0.0)), (12.0, (0.005, -0.003)), (-25.0, (-0.004, 0.006)),
                                          (40.0, (0.002, 0.002)), (170.0, (0.0, 0.003))])
def test_align_rigid_recovers_a_known_motion(angle, shift):
    ref = disc_texture(al.RigidST())
    # A frame whose plane is turned: st_ref = R(angle) st_frame + shift, so the canvas shows the
    # disc moved by the inverse motion.
    truth = al.RigidST(angle, shift)
    inv_R = truth.R.T
    inv = al.RigidST(-angle, tuple(-(inv_R @ np.asarray(shift))))
    frame = disc_texture(inv)
    fit = al.align_rigid(ref, frame)
    got = al.rigid_from_warp(fit.warp, BOUNDS, SIZE)
    assert got.angle_deg == pytest.approx(angle, abs=0.1)
    np.testing.assert_allclose(got.shift, shift, atol=0.2 * PIX)
    assert fit.ecc_after > 0.98
    if angle:
        assert fit.ecc_before < 0.5 < fit.ecc_after


def test_angle_candidates_hold_the_rotation():
    ref = disc_texture(al.RigidST())
    frame = disc_texture(al.RigidST(-23.0, (0.01, -0.01)))  # the canvas shows it turned by -23 degrees
    T, Tm = al.gray_and_mask(ref)
    I, Im = al.gray_and_mask(frame)
    cands = al.angle_candidates(T, Tm, I, Im)
    assert min(abs(((c - 23.0) + 90) % 180 - 90) for c in cands) <= 1.0


def test_residual_flow_recovers_a_smooth_warp_and_is_bounded():
    ref = disc_texture(al.RigidST())
    C = al.canvas_centers(BOUNDS, SIZE)
    d = np.zeros(SIZE + (2,), np.float32)
    d[..., 0] = 1.2 * PIX * np.sin(C[..., 1] / 0.025)
    d[..., 1] = 0.8 * PIX * np.cos(C[..., 0] / 0.03)
    truth = al.Residual(d=d, bounds=BOUNDS, size=SIZE)
    # The frame shows the point ref(x) at x - d(x) (to first order): st_frame = st_ref + d.
    warped = disc_texture(al.RigidST(), residual=None)
    own = al.reference_to_frame(C, al.RigidST(), truth)
    rgb = _skin_texture(own[..., 0], own[..., 1] * 1.3)
    warped[..., :3] = np.where(warped[..., 3:] > 0, np.round(rgb * 255), 0).astype(np.uint8)
    res = al.residual_flow(warped, ref, BOUNDS, sigma=3.0, max_px=3.0)
    inner = al._erode(ref[..., 3] > 0, 12)
    err = np.linalg.norm(res.d[inner] - d[inner], axis=-1) / PIX
    assert np.sqrt(np.mean(err ** 2)) < 0.35  # pixels; the warp itself is up to 1.4 px
    tight = al.residual_flow(warped, ref, BOUNDS, sigma=3.0, max_px=0.5)
    assert np.linalg.norm(tight.d, axis=-1).max() / PIX <= 0.5 + 1e-6


def test_masked_ecc_is_affine_invariant_and_checks_coverage():
    rng = np.random.default_rng(3)
    a = rng.random((40, 40))
    m = np.ones((40, 40), bool)
    assert al.masked_ecc(a, 0.5 * a + 0.2, m) == pytest.approx(1.0)
    assert al.masked_ecc(a, -a, m) == pytest.approx(-1.0)
    assert np.isnan(al.masked_ecc(a, a, np.zeros_like(m)))


def test_align_rigid_messages():
    ref = disc_texture(al.RigidST())
    with pytest.raises(ValueError, match=r"rgba: expected the reference's canvas \(160, 170\), got \(10, 10\)"):
        al.align_rigid(ref, np.zeros((10, 10, 4), np.uint8))
    with pytest.raises(ValueError, match=r"rgba: too little coverage to align \(\d+ and 0 pixels\)"):
        al.align_rigid(ref, np.zeros_like(ref))
    with pytest.raises(ValueError, match=r"rgba: expected an \(h, w, 4\) uint8 image"):
        al.gray_and_mask(np.zeros((5, 5, 3), np.uint8))

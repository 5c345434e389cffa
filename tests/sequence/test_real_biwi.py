"""The real Biwi Kinect frames 0 and 2 (../shared/scans/biwi-kinect-face) as a sequence.

Through ``configs/sequence/biwi.yaml`` (inline sidecars with the calibrated
colour camera, as in ``configs/real.yaml``). Skipped when the shared scans
are absent.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from flatscan.sequence import align as al
from flatscan.sequence.config import load_sequence_config
from flatscan.sequence.rewrite import read_rgba
from flatscan.sequence.run import flatten_sequence
from tests.conftest import REPO


@pytest.fixture(scope="module")
def biwi(tmp_path_factory):
    from tests.conftest import SHARED_SCANS

    if not (SHARED_SCANS / "biwi-kinect-face").is_dir():
        pytest.skip("../shared/scans/biwi-kinect-face is not present")
    cfg = load_sequence_config(REPO / "configs" / "sequence" / "biwi.yaml")
    assert [f.range.resolve() for f in cfg.frames] == [
        (SHARED_SCANS / "biwi-kinect-face" / "depth" / f"frame_0000{k}.png").resolve() for k in (0, 2)]
    out = tmp_path_factory.mktemp("biwi") / "out"
    return flatten_sequence(cfg.frames, out, cfg.settings, reference=cfg.reference, **cfg.align), out


def _sharpness(img, mask):
    g = cv2.cvtColor(img[..., :3], cv2.COLOR_RGB2GRAY).astype(np.float64)
    return float(cv2.Laplacian(g, cv2.CV_64F)[mask].var())


def test_biwi_frames_align(biwi):
    result, out = biwi
    ref, other = result["rows"]
    print(f"\nBiwi frame 2 -> 0: angle {other['angle_deg']:.3f} deg, shift ({other['shift_s_m'] * 1e3:.3f}, "
          f"{other['shift_t_m'] * 1e3:.3f}) mm, ECC before {other['ecc_before']:.4f}, rigid {other['ecc_rigid']:.4f}, "
          f"after {other['ecc_after']:.4f}")
    assert ref["status"] == "reference" and other["status"] == "ok"
    assert other["ecc_after"] >= other["ecc_rigid"] >= other["ecc_before"] - 1e-9
    assert other["ecc_after"] > 0.95
    seq = out / "sequence"
    a, b = (read_rgba(seq / "aligned" / f"{r['frame']}.png") for r in (ref, other))
    mean = read_rgba(seq / "mean.png")
    both = cv2.erode(((a[..., 3] > 0) & (b[..., 3] > 0)).astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    sa, sb, sm = (_sharpness(x, both) for x in (a, b, mean))
    print(f"Laplacian variance on the common region: frame 0 {sa:.1f}, frame 2 {sb:.1f}, mean {sm:.1f}")
    assert sm > 0.85 * 0.5 * (sa + sb)  # the mean is as sharp as its frames: no ghosting


def test_a_known_turn_of_a_real_flat_texture_is_recovered(biwi):
    result, out = biwi
    seq = out / "sequence"
    ref = read_rgba(seq / "aligned" / "biwi-face-0.png")
    bounds, size = result["canvas"]["bounds_st_m"], tuple(result["canvas"]["size"])
    truth = al.RigidST(9.0, (0.004, -0.003))
    own = al.reference_to_frame(al.canvas_centers(bounds, size), al.RigidST(-9.0, tuple(-(truth.R.T @ (0.004, -0.003)))))
    turned = al.resample_rgba(ref, bounds, own)
    fit = al.align_rigid(ref, turned)
    got = al.rigid_from_warp(fit.warp, bounds, size)
    print(f"\nknown turn 9 deg, (4, -3) mm -> {got.angle_deg:.3f} deg, ({got.shift[0] * 1e3:.3f}, {got.shift[1] * 1e3:.3f})"
          f" mm; ECC {fit.ecc_before:.3f} -> {fit.ecc_after:.3f}")
    assert got.angle_deg == pytest.approx(9.0, abs=0.3)
    np.testing.assert_allclose(got.shift, truth.shift, atol=0.5e-3)


def test_the_real_frames_read_back_through_the_schema(biwi):
    from flatscan.outputs import read_metrics

    result, out = biwi
    for row in result["rows"]:
        m = read_metrics(out / row["frame"])  # a registered colour camera's texture_coverage is a share
        assert 0.9 < m.grid.capture.texture_coverage <= 1.0
        assert m.sequence.reference == "biwi-face-0" and m.sequence.status == row["status"]
        assert m.texture.bounds_st_m == pytest.approx(result["canvas"]["bounds_st_m"])

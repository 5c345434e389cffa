"""A deep head turning -20..+20 degrees in 5 frames (colour painted on the surface): one (s, t) for all frames.

The issue's case: each view sees another part of the head, so the frames' own
flattenings differ by more than a rigid motion of the plane. With the 3D
registration every frame's pixels take the reference's (s, t) of the surface
point they see. The truth: each capture pixel of
:func:`flatscan.synthetic.face_sequence` knows the head point it sees.
"""

from __future__ import annotations

import dataclasses
import json

import cv2
import numpy as np
import pytest

from flatscan import synthetic
from flatscan.config.settings import Settings
from flatscan.sequence.outputs import CSV_COLUMNS
from flatscan.sequence.register import Rigid3
from flatscan.sequence.rewrite import read_rgba
from flatscan.sequence.run import flatten_sequence
from flatscan.synthetic.sequences import _rotation
from tests.sequence.truth import pixel_size, st_map, texel_rms

YAW = (-20, -10, 0, 10, 20)
POSES = [(0, a, 0, 0, 0, 0) for a in YAW]
SETTINGS = dataclasses.replace(Settings(), outputs=("flat_texture", "st_map", "mesh", "metrics"))
REF = 2


@pytest.fixture(scope="module")
def turning(tmp_path_factory):
    root = tmp_path_factory.mktemp("turn")
    frames = synthetic.face_sequence(POSES, rows=150, cols=135, head=True)
    folders = synthetic.write_sequence_folder(frames, root / "in")
    return frames, root / "out", flatten_sequence(folders, root / "out", SETTINGS, reference=REF)


def _lap(img, mask):
    g = cv2.cvtColor(img[..., :3], cv2.COLOR_RGB2GRAY).astype(np.float64)
    return float(cv2.Laplacian(g, cv2.CV_64F)[mask].var())


def test_every_frame_aligns_and_the_mean_keeps_the_detail(turning):
    _, out, result = turning
    rows = result["rows"]
    print("\nECC after alignment:", " ".join(f"{r['ecc_after']:.3f}" for r in rows))
    assert [r["status"] for r in rows] == ["ok", "ok", "reference", "ok", "ok"]
    assert min(r["ecc_after"] for r in rows) >= 0.9
    seq = out / "sequence"
    imgs = [read_rgba(seq / "aligned" / f"{r['frame']}.png") for r in rows]
    allc = cv2.erode(np.all([i[..., 3] > 127 for i in imgs], 0).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    ratio = _lap(read_rgba(seq / "mean.png"), allc) / _lap(imgs[REF], allc)
    print(f"the mean keeps {ratio:.3f} of the reference's fine detail on {int(allc.sum())} texels")
    assert allc.sum() > 2000 and ratio >= 0.8


def test_the_head_turns_are_recovered(turning):
    """x_cam = R_i Q + T_i (head point Q), so frame i -> reference is R_r R_i^T (x - T_i) + T_r."""
    _, _, result = turning
    T = np.array([0.0, 0.0, 0.6])
    for yaw, r in zip(YAW, result["rows"]):
        if r["status"] == "reference":
            assert r.get("rot_angle_deg") is None
            continue
        Rr, Ri = _rotation(0, 0, 0), _rotation(0, yaw, 0)
        truth = Rigid3(Rr @ Ri.T, T - Rr @ Ri.T @ T)
        R = Rigid3.from_rotvec(np.radians(r["rot_angle_deg"]) * np.array([r["rot_axis_x"], r["rot_axis_y"],
                                                                           r["rot_axis_z"]]),
                               [r["tx_m"], r["ty_m"], r["tz_m"]])
        e = R.compose(truth.inverse())
        moved = np.linalg.norm(e.apply([[0.0, 0.0, 0.55]]) - [0.0, 0.0, 0.55])  # at the head
        print(f"\n{r['frame']}: turn {r['rot_angle_deg']:.3f} deg (truth {abs(yaw)}), error {e.angle_deg:.4f} deg, "
              f"{moved * 1e3:.4f} mm at the head; ICP RMS {r['icp_rms_mm']:.4f} mm, matched {r['matched']:.3f}")
        assert e.angle_deg < 0.1 and moved < 1e-4
        assert r["icp_rms_mm"] < 0.1 and r["matched"] > 0.8


def test_every_frame_gives_a_head_point_one_st(turning):
    frames, out, result = turning
    names = [r["frame"] for r in result["rows"]]
    p = pixel_size(out / names[REF])
    rms, n = texel_rms([f.head_xy for f in frames], [st_map(out / n) for n in names], REF, p, erode=2)
    print(f"\ntexel RMS against the reference at {n} head points all frames see: "
          + " ".join(f"{x:.3f}" for x in rms))
    assert n > 2000 and max(rms) < 0.5


def test_outputs_of_the_registration(turning):
    _, out, result = turning
    seq = out / "sequence"
    header = (seq / "alignment.csv").read_text().splitlines()[0].split(",")
    assert header == list(CSV_COLUMNS)
    for col in ("rot_angle_deg", "rot_axis_x", "tx_m", "icp_rms_mm"):
        assert col in header
    meta = json.loads((seq / "sequence.json").read_text())
    assert meta["registration_scale_mm"] >= 0.5
    for r in result["rows"]:
        if r["status"] == "reference":
            assert not (seq / "registration" / f"{r['frame']}.exr").exists()
            continue
        from flatscan.formats.images import read_exr_channels

        d = read_exr_channels(seq / "registration" / f"{r['frame']}.exr", ["D"])["D"]
        assert d.shape == tuple(result["canvas"]["size"])
        assert np.isfinite(d).sum() > 2000 and np.nanmax(d) < 1e-3  # metres: a registered surface, noise-free
        assert (seq / "registration" / f"{r['frame']}.png").is_file()
    page = (seq / "index.html").read_text()
    assert "registration_sheet.png" in page and "ICP RMS (mm)" in page
    # one flattening: the reference's with the settings' 25 x 25 grid of landmarks (the nodes on the
    # surface); the others' own only shapes what the reference does not see, with at most FRAME_LANDMARKS
    from flatscan.sequence.run import FRAME_LANDMARKS

    counts = [json.loads((out / r["frame"] / "metrics.json").read_text())["landmarks"]["count"]
              for r in result["rows"]]
    small = FRAME_LANDMARKS[0] * FRAME_LANDMARKS[1]
    assert counts[REF] > 2 * small and all(c <= small for k, c in enumerate(counts) if k != REF)


def test_a_turn_of_40_degrees_from_the_first_frame(tmp_path):
    """Reference the first frame (-20 degrees): the last is 40 degrees away, too far for the colour features
    alone; ICP also starts from its neighbour's motion (the frame registered before it)."""
    frames = synthetic.face_sequence([(0, a, 0, 0, 0, 0) for a in (-20, 0, 20)], rows=110, cols=99, head=True)
    folders = synthetic.write_sequence_folder(frames, tmp_path / "in")
    rows = flatten_sequence(folders, tmp_path / "out", SETTINGS, reference=0, residual=False)["rows"]
    print("\n" + ", ".join(f"{r['frame']}: {r.get('rot_angle_deg') or 0:.3f} deg from {r.get('coarse')}, "
                           f"ECC {r['ecc_after']:.3f}" for r in rows))
    assert [r["status"] for r in rows] == ["reference", "ok", "ok"]
    assert rows[1]["rot_angle_deg"] == pytest.approx(20.0, abs=0.1) and rows[2]["rot_angle_deg"] == pytest.approx(40.0, abs=0.1)
    assert min(r["ecc_after"] for r in rows) > 0.9

"""A synthetic capture sequence end to end: one textured face, several head poses, one camera.

The truth: every capture pixel of :func:`flatscan.synthetic.face_sequence`
knows the head point it sees, so the (s, t) every frame gives one head point
can be compared across frames, in texels of the common canvas.
"""

from __future__ import annotations

import dataclasses
import json

import cv2
import numpy as np
import pytest

from flatscan import synthetic
from flatscan.config.settings import Settings
from flatscan.formats.images import read_color
from flatscan.sequence import align as al
from flatscan.sequence.outputs import CSV_COLUMNS
from flatscan.sequence.rewrite import read_residual, read_rgba
from flatscan.sequence.run import flatten_sequence
from flatscan.core.texture import st_to_pixel
from tests.sequence.truth import pixel_size, st_map, texel_rms

SETTINGS = dataclasses.replace(Settings(), outputs=("flat_texture", "flat_chessboard", "st_map", "mesh", "metrics",
                                                    "landmarks"))
# Rotations up to +-20 degrees about each axis and translations of a few cm.
POSES = [(0, 0, 0, 0, 0, 0), (10, -15, 12, 0.02, -0.01, 0.03), (0, 0, 20, 0, 0, 0),
         (-15, 20, -8, -0.02, 0.02, -0.02), (20, 10, -20, 0.01, 0.03, 0.02)]
ROLLS = [0, 10, -15, 20]  # in-plane only (about the optical axis), with small shifts


@pytest.fixture(scope="module")
def posed(tmp_path_factory):
    root = tmp_path_factory.mktemp("posed")
    frames = synthetic.face_sequence(POSES, rows=140, cols=120)
    folders = synthetic.write_sequence_folder(frames, root / "in")
    result = flatten_sequence(folders, root / "out", SETTINGS)
    return frames, root / "out", result


@pytest.fixture(scope="module")
def rolled(tmp_path_factory):
    root = tmp_path_factory.mktemp("rolled")
    poses = [(0, 0, r, 0.01 * k, -0.005 * k, 0) for k, r in enumerate(ROLLS)]
    folders = synthetic.write_sequence_folder(synthetic.face_sequence(poses, rows=120, cols=110), root / "in")
    return flatten_sequence(folders, root / "out", SETTINGS, residual=False)


def _own_st(folder, st):
    """Undo the frame's motion (metrics.json's sequence section and its residual)."""
    m = json.loads((folder / "metrics.json").read_text())["sequence"]
    rg = al.RigidST(m["angle_deg"], tuple(m["shift_st_m"]))
    out = np.full_like(st, np.nan)
    ok = np.isfinite(st).all(-1)
    out[ok] = al.reference_to_frame(st[ok], rg, read_residual(folder))
    return out


def test_aligned_maps_agree_to_a_texel(posed):
    frames, out, result = posed
    names = [r["frame"] for r in result["rows"]]
    assert [r["status"] for r in result["rows"]] == ["reference"] + ["ok"] * 4
    after = [st_map(out / n) for n in names]
    before = [_own_st(out / n, st) for n, st in zip(names, after)]
    p = pixel_size(out / names[0])
    heads = [f.head_xy for f in frames]
    rms_before, n_before = texel_rms(heads, before, 0, p)
    rms_after, n_after = texel_rms(heads, after, 0, p)
    print(f"\ntexel RMS against the reference over {n_after} common points ({p * 1e3:.3f} mm texels)")
    print("  before alignment:", " ".join(f"{x:.2f}" for x in rms_before[1:]))
    print("  after alignment: ", " ".join(f"{x:.3f}" for x in rms_after[1:]))
    assert n_after == n_before > 3000
    assert max(rms_after) < 1.0
    assert min(rms_before[1:]) > 5.0  # each frame's own plane is far from the reference's


def test_rewritten_files_are_consistent(posed):
    _, out, result = posed
    canvas = result["canvas"]
    for row in result["rows"]:
        folder = out / row["frame"]
        tex = json.loads((folder / "metrics.json").read_text())["texture"]
        assert tex["bounds_st_m"] == pytest.approx(canvas["bounds_st_m"]) and tex["size"] == canvas["size"]
        # The flat texture at a capture pixel's (s, t) shows that pixel's colour.
        st = st_map(folder)
        ok = np.isfinite(st).all(-1)
        flat = read_rgba(folder / "flat_texture.png")
        rc = st_to_pixel(st[ok], tex["bounds_st_m"], tex["size"]).astype(np.float32)
        got = cv2.remap(flat[..., :3].astype(np.float32) / 255, rc[:, 1:2], rc[:, 0:1], cv2.INTER_LINEAR)[:, 0]
        alpha = cv2.remap(flat[..., 3].astype(np.float32), rc[:, 1:2], rc[:, 0:1], cv2.INTER_NEAREST)[:, 0]
        cap = read_color(out.parent / "in" / row["frame"] / "texture.png")[ok]
        good = alpha > 0
        assert good.mean() > 0.95
        assert np.median(np.abs(got[good] - cap[good])) < 0.03
        # mesh.obj's vt are the same (s, t) as st_map (one per mesh vertex = valid pixel).
        lines = (folder / "mesh.obj").read_text().splitlines()
        vt = np.array([ln.split()[1:3] for ln in lines if ln.startswith("vt ")], float)
        s0, t0, s1, t1 = tex["bounds_st_m"]
        st_vt = np.stack([s0 + vt[:, 0] * (s1 - s0), t0 + (1 - vt[:, 1]) * (t1 - t0)], 1)
        from scipy.spatial import cKDTree

        assert st_vt.shape == st[ok].shape
        dist, _ = cKDTree(st[ok]).query(st_vt)
        assert dist.max() < 2e-6  # metres: vt has 7 decimals, the EXR float32
        lm = json.loads((folder / "landmarks.json").read_text())
        for x in lm["landmarks"][:20]:
            r, c = x["pixel"]
            np.testing.assert_allclose(x["st"], st[r, c], atol=1e-6)


def test_sequence_outputs(posed):
    _, out, result = posed
    seq = out / "sequence"
    for name in ("mean.png", "median.png", "count.png", "count_map.png", "contact_sheet.png", "aligned.mp4",
                 "alignment.csv", "sequence.json", "index.html"):
        assert (seq / name).is_file(), name
    lines = (seq / "alignment.csv").read_text().splitlines()
    assert lines[0].split(",") == list(CSV_COLUMNS) and len(lines) == 1 + len(POSES)
    cap = cv2.VideoCapture(str(seq / "aligned.mp4"))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    assert n == len(POSES)
    count = cv2.imread(str(seq / "count.png"), cv2.IMREAD_UNCHANGED)
    assert count.max() == len(POSES) and tuple(count.shape) == tuple(result["canvas"]["size"])
    # Where every frame covers a texel, the mean is close to each aligned frame (no ghosting).
    mean = read_rgba(seq / "mean.png")[..., :3].astype(float)
    full = cv2.erode((count == len(POSES)).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    for r in result["rows"]:
        img = read_rgba(seq / "aligned" / f"{r['frame']}.png")[..., :3].astype(float)
        assert np.median(np.abs(img[full] - mean[full])) < 6.0
    page = (seq / "index.html").read_text()
    for ref in ("contact_sheet.png", "mean.png", "median.png", "aligned.mp4", "frame_004"):
        assert ref in page


def test_in_plane_rotation_is_recovered(rolled):
    rows = rolled["rows"]
    print("\nroll (deg) -> recovered angle (deg):",
          ", ".join(f"{r:+d} -> {row['angle_deg']:+.2f}" for r, row in zip(ROLLS, rows)))
    for r, row in zip(ROLLS, rows):
        assert row["status"] in ("reference", "ok")
        # The head turned by +r about the optical axis turns its flat map by +r; back is -r.
        assert row["angle_deg"] == pytest.approx(-r, abs=1.0)
    assert all(r["residual_flow_mean_px"] is None for r in rows)  # rigid only

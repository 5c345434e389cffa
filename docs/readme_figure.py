"""Make ``docs/face_result.png``, the README's first picture: ``python docs/readme_figure.py``.

A real capture: frame 0 of the Biwi Kinect Head Pose Database (person 01, a
Microsoft Kinect v1 at ~0.9 m; ``../shared/scans/biwi-kinect-face``, its
SOURCE.md gives the origin and licence), read exactly as ``flatscan run
configs/real.yaml`` reads it (the inline sidecar of its ``biwi-face-0`` entry:
depth in mm, the colour from the separate, calibrated RGB camera, the head's
region and the clean-up filters). It is flattened twice, with ``refine: none``
(the paper's exact method) and with the default ``refine: injective``, and the
figure shows, left to right: the capture's colour on the depth grid, the
10 mm chessboard mapped back onto it, the two flat textures (foldover pixels
tinted magenta, as flatscan writes them) and the paper's Fig. 5 scatter of
geodesic against flat distance. The figures of both runs are printed.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parent / "configs" / "real.yaml"
SCAN = "biwi-face-0"


def _rgb(path: Path) -> np.ndarray:
    """A PNG written by flatscan as float RGB(A) in [0, 1] (matplotlib's order)."""
    from flatscan.formats.images import read_image

    im = read_image(path)
    return im[..., [2, 1, 0] + ([3] if im.shape[2] == 4 else [])].astype(np.float32) / 255.0


def _figures(out: Path) -> str:
    m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    return (f"refine {m['mds']['refine']}: Stress-1 {m['stress1']['vertex_pairs']:.4f} (vertex pairs), "
            f"{m['distortion']['foldovers']} flipped triangles, {m['texture']['foldover_triangles']} foldover "
            f"triangles in the texture, area distortion {m['distortion']['area_distortion_mean']:.4f}")


def _folds(obj: Path, size) -> np.ndarray:
    """(x, y) texture pixels of the centres of the triangles flipped in ``obj``'s texture coordinates."""
    from flatscan.core.geometry import flipped_triangles, signed_areas

    vt, faces = [], []
    for line in obj.read_text(encoding="utf-8").splitlines():
        if line.startswith("vt "):
            vt.append(line.split()[1:3])
        elif line.startswith("f "):
            faces.append([int(c.split("/")[1]) - 1 for c in line.split()[1:4]])
    VT, F = np.asarray(vt, np.float64), np.asarray(faces, np.int64)
    area = signed_areas(VT, F)
    flipped = flipped_triangles(area * np.sign(np.median(area)))  # against the map's own winding
    c = VT[F[flipped]].mean(axis=1)
    h, w = size
    return np.stack([c[:, 0] * w - 0.5, (1.0 - c[:, 1]) * h - 0.5], axis=1)  # vt: v up, origin bottom left


def main() -> Path:
    from flatscan.batch.config import load_batch_config
    from flatscan.run import process_scan
    from flatscan.sources.range import capture_from_sidecar

    jobs = {job.name: job for job in load_batch_config(CONFIG).scans}
    if SCAN not in jobs or not Path(jobs[SCAN].source.range).is_file():
        sys.exit(f"{CONFIG}: the {SCAN!r} capture is not present (../shared/scans/biwi-kinect-face)")
    job = jobs[SCAN]
    with tempfile.TemporaryDirectory() as t:
        runs = {}
        for refine in ("none", "injective"):
            out = Path(t) / refine
            out.mkdir()
            process_scan(job.source, out, dataclasses.replace(job.settings, refine=refine))
            print(_figures(out))
            runs[refine] = {name: _rgb(out / name) for name in
                            ("chessboard_overlay.png", "flat_texture.png", "geodesic_vs_flat.png")}
            runs[refine]["folds"] = _folds(out / "mesh.obj", runs[refine]["flat_texture.png"].shape[:2])
    cap = capture_from_sidecar(job.source)  # the capture as the run read it, on its (row, col) grid
    capture = np.dstack([np.clip(cap.texture, 0, 1), cap.mask.astype(np.float32)])  # clear off the surface
    none, injective = runs["none"], runs["injective"]
    panels = [(capture, "Kinect capture (colour on the depth grid)", None),
              (injective["chessboard_overlay.png"], "10 mm chessboard mapped back", None),
              (none["flat_texture.png"], f"flat texture, refine: none (the paper)\n{len(none['folds'])} flipped "
               "triangles ringed", none["folds"]),
              (injective["flat_texture.png"], f"flat texture, default (refine: injective)\n"
               f"{len(injective['folds'])} flipped triangles", injective["folds"]),
              (injective["geodesic_vs_flat.png"], "geodesic vs flat distance (Fig. 5)", None)]
    fig = Figure(figsize=(16, 3.8), dpi=100)
    for k, (im, title, folds) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1)
        ax.imshow(im, interpolation="nearest" if k < 4 else "antialiased")
        if folds is not None and len(folds):
            ax.scatter(folds[:, 0], folds[:, 1], s=30, facecolors="none", edgecolors="magenta", linewidths=0.7)
        ax.set_title(title, fontsize=10)
        ax.axis("off")
    fig.tight_layout()
    path = HERE / "face_result.png"
    fig.savefig(path)
    return path


if __name__ == "__main__":
    print(main())

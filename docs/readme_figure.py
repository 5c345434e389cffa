"""Make ``docs/face_result.png`` for the README: ``python docs/readme_figure.py``.

Flattens the sample face and shows, left to right: the capture's texture, the
10 mm chessboard mapped back onto the capture, the flat texture and the
geodesic-vs-flat distance scatter (the paper's Figs. 3, 5 and 8).
"""

import tempfile
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from flatscan.sources.range import read_capture
from flatscan.formats.images import read_image
from flatscan.run import process_scan

HERE = Path(__file__).resolve().parent
SCAN = HERE.parent / "scans" / "face"

if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as t:
        process_scan(SCAN, Path(t))
        imgs = [read_capture(SCAN).texture]
        for name in ("chessboard_overlay.png", "flat_texture.png", "geodesic_vs_flat.png"):
            im = read_image(Path(t) / name)
            im = im[..., [2, 1, 0] + ([3] if im.shape[2] == 4 else [])]
            imgs.append(im.astype(np.float32) / 255.0)
    fig = Figure(figsize=(12, 3.3), dpi=100)
    titles = ["capture texture", "10 mm chessboard mapped back", "flat texture (s, t)", "geodesic vs flat distance"]
    for k, (im, title) in enumerate(zip(imgs, titles)):
        ax = fig.add_subplot(1, 4, k + 1)
        ax.imshow(im)
        ax.set_title(title, fontsize=10)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(HERE / "face_result.png")
    print(HERE / "face_result.png")

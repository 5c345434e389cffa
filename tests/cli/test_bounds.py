"""Issue 25, item 8: texture.max_size is a bound on the flat images, never passed by the padding."""

from __future__ import annotations

import json

import pytest

from flatscan.cli import main
from flatscan.formats.images import read_image


@pytest.mark.parametrize("max_size, pixel", [(16, "auto"), (40, 1e-5), (100, 1e-5)])
def test_the_flat_images_stay_within_max_size(cyl, tmp_path, max_size, pixel):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(f"outputs: [metrics, flat_texture, flat_chessboard]\nmetrics: {{pair_samples: 200}}\n"
                   f"texture: {{max_size: {max_size}, pixel_size: {pixel}}}\n")
    out = tmp_path / "out"
    assert main(["flatten", str(cyl), "--out", str(out), "--config", str(cfg), "--landmarks", "5"]) == 0
    size = json.loads((out / "metrics.json").read_text())["texture"]["size"]
    assert max(size) == max_size  # at the bound (the capture asks for more), not 4 pixels past it
    for name in ("flat_texture.png", "flat_chessboard.png"):
        assert read_image(out / name).shape[:2] == tuple(size)

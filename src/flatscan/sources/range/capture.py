"""The ``Capture``: one scan's range grid, mask and texture, as read from disk."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Capture"]


@dataclass(frozen=True, eq=False)
class Capture:
    """A textured range image on a regular (u, v) grid.

    Attributes
    ----------
    name : str
        Scan name (the scan folder's name unless the sidecar says otherwise).
    points : ndarray, shape (H, W, 3), float64
        x/y/z in metres for each ``(row, col)`` pixel, NaN where invalid.
    mask : ndarray, shape (H, W), bool
        Valid pixels (all invalid rules applied).
    texture : ndarray, shape (H, W, 3), float32
        RGB colour in [0, 1] registered to the range grid; mid-grey when the
        scan has no texture.
    footprint : ndarray, shape (H, W), float64
        Surface size of one pixel in metres (``z / f`` for a pinhole camera,
        the pitch for an orthographic grid, estimated for point grids), NaN
        where invalid.
    meta : dict
        Provenance: source files, range kind, camera, units, ROI offset
        ``(row0, col0)`` of the crop in the original frame, and any other
        facts a reader learned.
    texture_mask : ndarray, shape (H, W), bool, optional
        Pixels whose colour is known (False where a separate colour camera
        could not see the point). ``None`` means all valid pixels.
    """

    name: str
    points: np.ndarray
    mask: np.ndarray
    texture: np.ndarray
    footprint: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    texture_mask: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(H, W)``."""
        return self.mask.shape

    @property
    def depth(self) -> np.ndarray:
        """z in metres, shape (H, W), NaN where invalid."""
        return np.where(self.mask, self.points[..., 2], np.nan)

    @property
    def source(self) -> Path | None:
        s = self.meta.get("scan_dir")
        return Path(s) if s else None

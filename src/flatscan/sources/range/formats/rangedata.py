"""What a range reader returns: a depth image or a point grid on the (row, col) grid, in metres."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["RangeData"]


@dataclass(frozen=True, eq=False)
class RangeData:
    """What a range file holds, on its (row, col) grid.

    Exactly one of ``depth`` and ``points`` is set.

    Attributes
    ----------
    depth : ndarray, shape (H, W), float64, optional
        Depth in metres (z, or distance along the ray for ``depth_is: ray``);
        invalid samples as stored (0 or NaN).
    points : ndarray, shape (H, W, 3), float64, optional
        x/y/z in metres; NaN where there is no sample.
    color : ndarray, shape (H, W, 3), float32, optional
        RGB in [0, 1] when the range file carries colour itself.
    meta : dict
    """

    depth: np.ndarray | None = None
    points: np.ndarray | None = None
    color: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.depth if self.depth is not None else self.points).shape[:2]

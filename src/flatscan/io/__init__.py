"""Stage 1: captures in (range grids, textures, sidecars) and results out."""

from flatscan.io.capture import Capture

__all__ = ["Capture"]

"""Stage 1: captures in (range grids, textures, sidecars) and results out."""

from flatscan.io.capture import Capture
from flatscan.io.read import backproject, capture_from_sidecar, read_capture
from flatscan.io.sidecar import Orthographic, Pinhole, Sidecar, read_sidecar

__all__ = ["Capture", "Orthographic", "Pinhole", "Sidecar", "backproject", "capture_from_sidecar",
           "read_capture", "read_sidecar"]

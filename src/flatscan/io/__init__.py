"""Stage 1: captures in (range grids, textures, sidecars) and results out."""

from flatscan.io.capture import Capture
from flatscan.io.read import backproject, capture_from_sidecar, read_capture
from flatscan.io.sidecar import Orthographic, Pinhole, Sidecar, read_sidecar

# Range kinds (range-grid PLY, organized PCD, grid OBJ), sidecar keys (texture_camera,
# depth_window, cleanup) and capture hooks contributed by the input stages.
from flatscan.io import extensions as _extensions  # noqa: E402,F401  (registers on import)

__all__ = ["Capture", "Orthographic", "Pinhole", "Sidecar", "backproject", "capture_from_sidecar",
           "read_capture", "read_sidecar"]

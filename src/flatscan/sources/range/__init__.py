"""Stage 1: captures in (range grids, textures, sidecars) and results out."""

from flatscan.sources.range.capture import Capture
from flatscan.sources.range.read import backproject, capture_from_sidecar, read_capture
from flatscan.sources.range.sidecar import Orthographic, Pinhole, Sidecar, read_sidecar

# Range kinds (range-grid PLY, organized PCD, grid OBJ), sidecar keys (texture_camera,
# depth_window, cleanup) and capture hooks contributed by the input stages.
from flatscan.sources.range import extensions as _extensions  # noqa: E402,F401  (registers on import)

__all__ = ["Capture", "Orthographic", "Pinhole", "Sidecar", "backproject", "capture_from_sidecar",
           "read_capture", "read_sidecar"]

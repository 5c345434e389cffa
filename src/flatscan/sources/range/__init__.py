"""The range-capture front end: sidecar -> files -> capture -> clean-up steps.

The range formats are an explicit table (:data:`~flatscan.sources.range.range.RANGE_READERS`),
the real-capture sidecar keys too (:data:`~flatscan.sources.range.sidecar_keys.EXTRA_KEYS`,
typed as :class:`~flatscan.sources.range.sidecar_keys.SidecarExtras`), and the
steps after reading are :data:`~flatscan.sources.range.steps.CAPTURE_STEPS`;
nothing registers itself on import.
"""

from flatscan.sources.range.backproject import backproject
from flatscan.sources.range.capture import Capture
from flatscan.sources.range.headers import check_capture_headers
from flatscan.sources.range.read import capture_from_sidecar, read_capture
from flatscan.sources.range.sidecar import Orthographic, Pinhole, Sidecar, read_sidecar

__all__ = ["Capture", "Orthographic", "Pinhole", "Sidecar", "backproject", "capture_from_sidecar",
           "check_capture_headers", "read_capture", "read_sidecar"]

"""The range-capture front end: sidecar -> files -> capture -> surface.

One module per step of the path, each named for it:

* :mod:`~flatscan.sources.range.sidecar`: ``scan.yaml`` validated into a
  :class:`Sidecar` (its real-capture keys typed in
  :mod:`~flatscan.sources.range.sidecar_keys`);
* :mod:`~flatscan.sources.range.formats`: one module per range-file format and
  the table that picks one by extension (:data:`~flatscan.sources.range.formats.RANGE_READERS`);
* :mod:`~flatscan.sources.range.camera`: the camera models and back-projection;
* :mod:`~flatscan.sources.range.capture`: the files read into a :class:`Capture`
  (validity mask, back-projection, texture), then
  :mod:`~flatscan.sources.range.capture_steps` (:data:`~flatscan.sources.range.capture_steps.CAPTURE_STEPS`:
  colour from a separate camera, :mod:`~flatscan.sources.range.texture_camera`; the depth
  window; the clean-up filters of :mod:`~flatscan.sources.range.cleanup`);
* :mod:`~flatscan.sources.range.surface`: the capture triangulated into the
  core's ``Surface`` (:class:`RangeSource`, the pipeline's front end);
* :mod:`~flatscan.sources.range.headers`: the same files checked from their
  headers alone (``flatscan validate``).

Nothing registers itself on import.
"""

from flatscan.sources.range.camera import Orthographic, Pinhole, backproject
from flatscan.sources.range.capture import Capture, capture_from_sidecar, read_capture
from flatscan.sources.range.headers import check_capture_headers
from flatscan.sources.range.sidecar import Sidecar, read_sidecar
from flatscan.sources.range.surface import RangeSource

__all__ = ["Capture", "Orthographic", "Pinhole", "RangeSource", "Sidecar", "backproject", "capture_from_sidecar",
           "check_capture_headers", "read_capture", "read_sidecar"]

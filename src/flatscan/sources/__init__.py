"""Front ends: range captures and mesh files, each turned into the core's ``Surface``.

What the other layers use is exported here (imported on first use).
"""

from flatscan.core._lazy import lazy_exports

_EXPORTS = {
    "as_source": "flatscan.sources.source",
    "MeshSource": "flatscan.sources.mesh",
    "surface_from_mesh_file": "flatscan.sources.mesh",
    "MESH_SUFFIXES": "flatscan.sources.mesh.meshfile",
    "capture_from_sidecar": "flatscan.sources.range",
    "check_capture_headers": "flatscan.sources.range",
    "read_capture": "flatscan.sources.range",
    "read_sidecar": "flatscan.sources.range",
    "Sidecar": "flatscan.sources.range",
    "Orthographic": "flatscan.sources.range.camera",
    "parse_sidecar": "flatscan.sources.range.sidecar",
    "Pinhole": "flatscan.sources.range.camera",
    "SIDECAR_NAME": "flatscan.sources.range.sidecar",
    "sidecar_to_yaml": "flatscan.sources.range.sidecar",
    "RangeSource": "flatscan.sources.range.surface",
    "surface_from_capture": "flatscan.sources.range.surface",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

"""Results out: the output catalog, its writer, metrics.json and the figures.

What the other layers use is exported here (imported on first use).
"""

from flatscan.core._lazy import lazy_exports

_EXPORTS = {
    "metrics_document": "flatscan.outputs.assemble",
    "output_data": "flatscan.outputs.assemble",
    "FIGURES": "flatscan.outputs.catalog",
    "fig5_pairs": "flatscan.outputs.data",
    "grid_landmarks_document": "flatscan.outputs.data",
    "OutputData": "flatscan.outputs.data",
    "point_landmarks_document": "flatscan.outputs.data",
    "atomic_output_dir": "flatscan.outputs.files",
    "check_output_target": "flatscan.outputs.files",
    "disk_full_message": "flatscan.outputs.files",
    "OutputTargetError": "flatscan.outputs.files",
    "remove_stale": "flatscan.outputs.files",
    "TMP_PREFIX": "flatscan.outputs.files",
    "write_json": "flatscan.outputs.files",
    "write_marker": "flatscan.outputs.files",
    "write_text": "flatscan.formats.atomic",
    "Metrics": "flatscan.outputs.metrics",
    "MetricsSchemaError": "flatscan.outputs.doctree",
    "SequenceAlignment": "flatscan.outputs.metrics",
    "mds_section": "flatscan.outputs.sections",
    "measure": "flatscan.outputs.sections",
    "refinement_section": "flatscan.outputs.sections",
    "refinement_warning": "flatscan.outputs.sections",
    "stress_section": "flatscan.outputs.sections",
    "summary_section": "flatscan.outputs.sections",
    "METRICS_JSON": "flatscan.outputs.writer",
    "read_metrics": "flatscan.outputs.writer",
    "write_metrics": "flatscan.outputs.writer",
    "write_outputs": "flatscan.outputs.writer",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

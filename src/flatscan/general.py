"""Compatibility module: the general-mesh pipeline now lives in :mod:`flatscan.run` and :mod:`flatscan.sources.mesh`.

Kept only for the callers that still import it (the batch runner, ``flatscan
flatten``) until they import :mod:`flatscan.run`; then it goes.
"""

from __future__ import annotations

from flatscan.core.settings import Settings
from flatscan.run import MeshSource, process_mesh_file

__all__ = ["MeshSource", "process_mesh_file", "process_source"]


def process_source(source, out_dir, settings: Settings = Settings(), *, progress=None) -> dict:
    """:func:`flatscan.run.process_source`, with the range path looked up in :mod:`flatscan.pipeline`
    at call time (the batch tests' process hooks replace ``flatscan.pipeline.process_scan``)."""
    if isinstance(source, MeshSource):
        return process_mesh_file(source.path, out_dir, settings, mesh_options=source.options, name=source.name,
                                 progress=progress)
    import flatscan.pipeline

    return flatscan.pipeline.process_scan(source, out_dir, settings, progress=progress)

"""The one output writer of both inputs: the catalog's files from an :class:`OutputData`.

:func:`write_outputs` writes every output the settings ask for except
``metrics.json``; :func:`write_metrics` writes that one last, so that the
``seconds`` it records include the output stage itself. :func:`read_metrics`
reads it back: whatever edits a scan's metrics afterwards (a sequence
rewriting its frames) goes through these two and the schema.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from flatscan.outputs.catalog import entry, selected
from flatscan.outputs.data import OutputData
from flatscan.outputs.metrics import Metrics

__all__ = ["METRICS_JSON", "OutputData", "read_metrics", "write_metrics", "write_outputs"]

#: The file of the catalog's ``metrics`` output.
METRICS_JSON = entry("metrics").files[0]


def write_outputs(out_dir, data: OutputData, settings) -> list[str]:
    """Write the outputs ``settings.outputs`` names (and those they imply) into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        An existing folder (the caller makes it atomic, see
        :func:`flatscan.outputs.files.atomic_output_dir`).
    data : OutputData
        The arrays of one flattened scan, range capture or mesh file alike.
    settings : Settings
        Only ``settings.outputs`` is read (names of
        :data:`flatscan.outputs.catalog.CATALOG`).

    Returns
    -------
    list of str
        The files written, relative to ``out_dir``, in catalog order
        (``metrics.json`` is not among them: see :func:`write_metrics`).
        An output whose ``needs`` are missing from ``data`` (no overlay, no
        st map) is skipped.

    Raises
    ------
    TypeError
        If ``data`` is not an :class:`OutputData`.
    ValueError
        If ``settings.outputs`` names an unknown output.
    """
    if not isinstance(data, OutputData):
        raise TypeError(f"data: expected an OutputData, got {type(data).__name__}")
    out = Path(out_dir)
    todo = [e for e in selected(settings.outputs) if all(getattr(data, need) is not None for need in e.needs)]
    files: dict[str, list[str]] = {}
    # The entries that release the GIL (the OBJ) run in a thread while the figures draw; leaving the
    # `with` waits for it, so nothing is still writing when an error propagates.
    with ThreadPoolExecutor(max_workers=1) as pool:
        beside = {e.name: pool.submit(e.writer, out, data) for e in todo if e.beside}
        for e in todo:
            if not e.beside:
                files[e.name] = e.writer(out, data)
        for name, fut in beside.items():
            files[name] = fut.result()
    return [f for e in todo for f in files[e.name]]


def write_metrics(out_dir, metrics: Metrics, settings=None) -> list[str]:
    """Write ``metrics.json`` through the schema, when ``settings.outputs`` asks for it.

    Parameters
    ----------
    out_dir : str or Path
    metrics : Metrics
        Written through :meth:`~flatscan.outputs.metrics.Metrics.to_dict`.
    settings : Settings or None
        Only ``settings.outputs`` is read; None writes the file (an edit of
        one that was written, see :func:`read_metrics`).

    Returns
    -------
    list of str
        ``["metrics.json"]`` or ``[]``.

    Raises
    ------
    TypeError
        If ``metrics`` is not a :class:`~flatscan.outputs.metrics.Metrics`.
    """
    if not isinstance(metrics, Metrics):
        raise TypeError(f"metrics: expected a Metrics, got {type(metrics).__name__}")
    if settings is not None and "metrics" not in settings.outputs:
        return []
    from flatscan.outputs.files import write_json

    write_json(Path(out_dir) / METRICS_JSON, metrics.to_dict())
    return [METRICS_JSON]


def read_metrics(folder) -> Metrics:
    """The ``metrics.json`` of a scan's output folder, read through the schema.

    Raises
    ------
    MetricsSchemaError
        If the document does not follow the schema (the message starts with
        the file's path and names the key).
    OSError, json.JSONDecodeError
        If the file cannot be read or is not JSON.
    """
    import json

    from flatscan.outputs.doctree import MetricsSchemaError

    path = Path(folder) / METRICS_JSON
    try:
        return Metrics.from_dict(json.loads(path.read_text(encoding="utf-8")))
    except MetricsSchemaError as exc:
        raise MetricsSchemaError(f"{path}: {exc}") from None

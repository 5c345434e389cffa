"""The one output writer of both inputs: the catalog's files from an :class:`OutputData`.

:func:`write_outputs` writes every output the settings ask for except
``metrics.json``; :func:`write_metrics` writes that one last, so that the
``seconds`` it records include the output stage itself.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from flatscan.outputs.catalog import selected
from flatscan.outputs.data import OutputData

__all__ = ["OutputData", "write_metrics", "write_outputs"]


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


def write_metrics(out_dir, metrics, settings) -> list[str]:
    """Write ``metrics.json`` when ``settings.outputs`` asks for it.

    Parameters
    ----------
    out_dir : str or Path
    metrics : Metrics or dict
        A :class:`flatscan.outputs.metrics.Metrics` (written through its
        ``to_dict()``) or an already plain mapping.
    settings : Settings

    Returns
    -------
    list of str
        ``["metrics.json"]`` or ``[]``.
    """
    if "metrics" not in settings.outputs:
        return []
    from flatscan.outputs.files import write_json

    doc = metrics.to_dict() if hasattr(metrics, "to_dict") else dict(metrics)
    write_json(Path(out_dir) / "metrics.json", doc)
    return ["metrics.json"]

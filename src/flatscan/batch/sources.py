"""What a batch scan reads: a range capture or a mesh file, as one typed union.

A scan entry of a batch config is either a range capture -- a validated
:class:`~flatscan.sources.range.sidecar.Sidecar` -- or a mesh file with its
``mesh_options:`` (a :class:`~flatscan.sources.mesh.MeshSource`). Everything in the batch that
depends on the kind (the saved ``config.yaml``, the input files hashed for
resume, ``flatscan validate``'s header checks) dispatches here with
:func:`is_mesh`, never by probing attributes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Union

from flatscan.config.mesh_options import mesh_options_to_dict
from flatscan.config.settings import Settings
from flatscan.sources import MeshSource
from flatscan.sources import Sidecar, sidecar_to_yaml

__all__ = ["ScanSource", "ScanJob", "is_mesh", "source_to_dict", "scan_inputs", "plain"]

ScanSource = Union[Sidecar, MeshSource]


def is_mesh(source: ScanSource) -> bool:
    """Whether a scan source is a mesh file (else a range capture)."""
    return isinstance(source, MeshSource)


@dataclass(frozen=True)
class ScanJob:
    """One scan of a batch: its validated source and resolved settings.

    Attributes
    ----------
    name : str
        Output folder name under the output root; unique in the batch.
    folder : Path
        The scan folder (absolute); the sidecar's relative paths resolve here
        (a mesh file's folder for a mesh file).
    source : Sidecar or MeshSource
        A range capture's sidecar, with per-scan overrides merged in, or a mesh
        file with its ``mesh_options:``; ``source.name == name``.
    settings : Settings
        ``defaults:`` with the entry's overrides on top.
    entry : int
        Index of the ``scans:`` entry that named this scan (a glob names several).
    inline : bool
        Whether the sidecar is given inline in the batch file.
    """

    name: str
    folder: Path
    source: ScanSource
    settings: Settings
    entry: int
    inline: bool = False


def plain(x: Any, paths: dict | None = None, where: str = "") -> Any:
    """JSON/YAML-ready copy of a value; ``Path`` values are noted in ``paths`` by their key path."""
    if isinstance(x, Path):
        if paths is not None:
            paths[where] = x
        return str(x)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: plain(getattr(x, f.name), paths, f"{where}.{f.name}") for f in dataclasses.fields(x)}
    if isinstance(x, dict):
        return {str(k): plain(v, paths, f"{where}.{k}") for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v, paths, f"{where}[{i}]") for i, v in enumerate(x)]
    if isinstance(x, (bool, int, float, str)) or x is None:
        return x
    if hasattr(x, "tolist"):  # numpy arrays and scalars
        return x.tolist()
    return repr(x)


def source_to_dict(source: ScanSource) -> dict:
    """The source as written in ``config.yaml``, with absolute paths (what was used).

    A range capture gives its ``scan.yaml`` mapping
    (:func:`~flatscan.sources.range.sidecar.sidecar_to_yaml`, the generic
    writer of the sidecar's dataclass tree); a mesh file its batch entry
    ``{name, path, mesh_options: {...}}``.
    """
    if is_mesh(source):
        return {"name": source.name, "path": str(source.path), "mesh_options": mesh_options_to_dict(source.options)}
    return sidecar_to_yaml(source)


def scan_inputs(job: ScanJob) -> dict[str, Path]:
    """The files a scan reads: ``{role: path}``.

    Roles: ``range`` or ``mesh``, ``texture``, ``chessboard_image`` and, for a
    range capture, ``extra.KEY`` for each file a sidecar extension names.
    """
    src = job.source
    files: dict[str, Path] = {}
    if is_mesh(src):
        files["mesh"] = src.path
        tex = src.options.texture
        if tex is not None:
            files["texture"] = tex if tex.is_absolute() else src.path.parent / tex
    else:
        files["range"] = src.range
        if src.texture is not None:
            files["texture"] = src.texture
    if job.settings.chessboard.image is not None:
        files["chessboard_image"] = job.settings.chessboard.image
    if not is_mesh(src):
        extra: dict[str, Path] = {}
        plain(src.extra, extra, "extra")
        files.update(extra)
    return files

"""The sequence config (YAML) and the frames of a sequence folder.

.. code-block:: yaml

    sequence: captures/frame_*          # a folder (its scan sub-folders), a glob of scan folders
                                        # (in name order), or a list of frames:
    #  - path: ../shared/scans/biwi-kinect-face   # a scan folder ...
    #    name: biwi-face-0                        # ... its name (default: the folder's)
    #    sidecar: {range: depth/frame_00000.png, ...}   # ... an inline sidecar (else its scan.yaml)
    reference: 0                        # index or name of the reference frame (default the first)
    out: ../out/sequence                # OUT (``--out`` overrides)
    defaults: {landmarks: {grid: 25}}   # pipeline settings for every frame (as a batch's defaults)
    align: {register: 3d, residual: true, residual_sigma: 4.0, residual_max_px: 3.0, min_ecc: 0.5, fps: 5}

``align.register``: ``3d`` (default) registers every frame's surface to the
reference's and gives it the reference's (s, t) through 3D
(:mod:`flatscan.sequence.align3d`); ``2d`` aligns the frames' own flat
textures by a rigid motion of the plane (:mod:`flatscan.sequence.align`).
``align.poses``: a Stanford ``.conf`` file (relative to the config) placing
the frames -- the views of a multi-view capture -- in one world frame
(:mod:`flatscan.sequence.poses`); ICP starts from those poses.

The same keys make a batch entry (:func:`parse_sequence_jobs`): a mapping
with ``sequence:`` in a batch config's ``scans:`` list, with ``name:``
(default: the last folder of ``sequence:`` before any glob), ``reference:``,
``align:`` and any settings key over the batch's ``defaults:``; it runs into
``OUT/<name>/``.

.. code-block:: yaml

    scans:
      - ../scans/*/
      - {sequence: ../captures/turn/frame_*, name: turn, reference: 2, align: {residual: false}}

Relative paths are relative to the config file. Problems are reported all
together as ``file:line: key: message``.
"""

from __future__ import annotations

import dataclasses
import glob
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flatscan.config.loader import load_yaml
from flatscan.config.schema import Problems, as_str, check_keys, describe, line_of
from flatscan.config.settings import SETTINGS_KEYS, Settings, parse_settings
from flatscan.config.tree import parse_tree, tree_to_dict
from flatscan.sources import MESH_SUFFIXES, SIDECAR_NAME, parse_sidecar

__all__ = ["AlignOptions", "SequenceConfig", "SequenceJob", "load_sequence_config", "parse_sequence_config", "parse_sequence_entry",
           "parse_sequence_jobs", "frames_in_folder", "ALIGN_DEFAULTS", "SEQUENCE_ENTRY_KEYS"]



def _check_align(node, raw, path, problems, line):
    if node.poses is not None and not node.poses.is_file():
        problems.add(f"{path}.poses" if path else "poses", f"{node.poses}: poses file not found",
                     line_of(raw, "poses"))
        return dataclasses.replace(node, poses=None)
    return node


@dataclass(frozen=True)
class AlignOptions:
    """``align:``, how the frames are aligned to the reference (a dataclass tree read by config/tree.py)."""

    register: str = field(default="3d", metadata={"choices": ("3d", "2d")})  # 3d: ICP, then one (s, t); 2d: flat textures
    poses: Path | None = None  # a Stanford-style .conf of the frames' known poses (ICP starts there)
    residual: bool = True  # a residual flow after the rigid alignment
    residual_sigma: float = field(default=4.0, metadata={"positive": True})  # its smoothing, pixels
    residual_max_px: float = field(default=3.0, metadata={"positive": True})  # its largest shift, pixels
    min_ecc: float = field(default=0.5, metadata={"min": 0.0, "max": 1.0})  # a frame aligned worse is reported
    fps: float = field(default=5.0, metadata={"positive": True})  # of the written animation

    _tree_check = staticmethod(_check_align)


#: ``align:`` with its defaults, as the mapping the sequence run reads.
ALIGN_DEFAULTS = tree_to_dict(AlignOptions())


@dataclass(frozen=True)
class SequenceConfig:
    """A validated sequence config: frames (sidecars or scan folders) in order and the run's options."""

    path: Path
    frames: list
    reference: int | str = 0
    out: Path | None = None
    settings: Settings = field(default_factory=Settings)
    align: dict = field(default_factory=lambda: dict(ALIGN_DEFAULTS))


def frames_in_folder(folder: str | Path) -> list[Path]:
    """The scan sub-folders (holding ``scan.yaml``) of a sequence folder, in name order.

    Raises
    ------
    FileNotFoundError
        If ``folder`` does not exist.
    ValueError
        If it holds no scan sub-folder (a single scan folder names the cause).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: sequence folder not found")
    subs = sorted((p for p in folder.iterdir() if p.is_dir() and (p / SIDECAR_NAME).is_file()), key=lambda p: p.name)
    if not subs:
        hint = (" (it is one scan: a sequence folder holds one scan folder per frame)"
                if (folder / SIDECAR_NAME).is_file() else "")
        raise ValueError(f"{folder}: no scan sub-folders with a {SIDECAR_NAME}{hint}")
    return subs


# What a mesh file given as a frame is told: the alignment works on range captures' (u, v) grids.
MESH_FRAMES = ("sequence frames are range captures (scan folders with a scan.yaml), mesh files are not supported "
               "as frames: flatten each with `flatscan flatten MESH --out ...` or list them under a batch's `scans:`")


def _frames_from_string(value: str, base: Path, problems: Problems, line: int) -> list:
    p = base / value
    if p.is_dir() and not (p / SIDECAR_NAME).is_file():
        try:
            return frames_in_folder(p)
        except ValueError as exc:
            problems.add("sequence", str(exc), line)
            return []
    hits = sorted((Path(x) for x in glob.glob(str(p))), key=lambda q: (str(q.parent), q.name))
    scans = [h for h in hits if h.is_dir() and (h / SIDECAR_NAME).is_file()]
    meshes = [h for h in hits if h.is_file() and h.suffix.lower() in MESH_SUFFIXES]
    if not scans and meshes:
        problems.add("sequence", f"{value!r} matches {len(meshes)} mesh file{'s' if len(meshes) > 1 else ''} "
                                 f"({meshes[0].name}{', ...' if len(meshes) > 1 else ''}); {MESH_FRAMES}", line)
    elif not scans:
        problems.add("sequence", f"{value!r} matches no scan folder (a folder with {SIDECAR_NAME})", line)
    return scans


def _frame_entry(i: int, item: Any, base: Path, source: str, problems: Problems, line: int):
    path = f"sequence[{i}]"
    if isinstance(item, str):
        item = {"path": item}
    if not check_keys(item, ["path", "name", "sidecar"], path, problems, required=["path"], line=line):
        return None
    folder_s = as_str(item["path"], f"{path}.path", problems, line_of(item, "path"))
    if folder_s is None:
        return None
    folder = base / folder_s
    name = as_str(item["name"], f"{path}.name", problems, line_of(item, "name")) if "name" in item else None
    if folder.is_file() and folder.suffix.lower() in MESH_SUFFIXES:
        problems.add(f"{path}.path", f"{folder} is a mesh file; {MESH_FRAMES}", line_of(item, "path"))
        return None
    if "sidecar" not in item:
        if not (folder / SIDECAR_NAME).is_file():
            problems.add(f"{path}.path", f"{folder} has no {SIDECAR_NAME} (add one, or give an inline `sidecar:`)",
                         line_of(item, "path"))
            return None
        return folder if name is None else _named(folder, name)
    if not folder.is_dir():
        problems.add(f"{path}.path", f"with an inline `sidecar:`, `path` must be a folder; {folder} is not one",
                     line_of(item, "path"))
        return None
    raw = item["sidecar"]
    if not isinstance(raw, dict):
        problems.add(f"{path}.sidecar", f"expected a mapping of sidecar keys, got {describe(raw)}",
                     line_of(item, "sidecar"))
        return None
    local = Problems(source)
    sc = parse_sidecar(raw, folder / f"{SIDECAR_NAME} (inline in {Path(source).name})", problems=local)
    for p in local.items:
        problems.add(f"{path}.sidecar.{p.path}" if p.path else f"{path}.sidecar", p.message,
                     p.line or line_of(item, "sidecar"))
    if sc is None:
        return None
    return dataclasses.replace(sc, name=name) if name else sc


@dataclass(frozen=True)
class _Named:
    """A scan folder run under another name (``name:`` of a list entry without an inline sidecar)."""

    path: Path
    name: str

    def __fspath__(self) -> str:
        return str(self.path)


def _named(folder: Path, name: str):
    from flatscan.sources import read_sidecar

    try:
        return dataclasses.replace(read_sidecar(folder), name=name)
    except (ValueError, OSError):
        return _Named(folder, name)  # its error is reported when the frame is flattened


def _align(raw: Any, problems: Problems, line: int, base: Path = Path(".")) -> dict:
    node = parse_tree(AlignOptions, raw, problems, prefix="align", line=line, base_dir=base)
    return {**tree_to_dict(node), "poses": node.poses}  # the poses file as the Path the run reads


def _check_reference(ref, frames, problems: Problems, line: int) -> None:
    from flatscan.sequence.run import SequenceError, frame_names, resolve_reference

    try:
        resolve_reference(ref, frame_names(frames))
    except SequenceError as exc:
        path, _, msg = str(exc).partition(": ")
        problems.add("reference" if path == "reference" else "sequence", msg, line)


def parse_sequence_entry(raw: Any, base: Path, source: str, problems: Problems, *, prefix: str = "") -> tuple:
    """``(frames, reference, align)`` of a mapping's ``sequence:``, ``reference:`` and ``align:`` keys.

    The one parser of a sequence, in a sequence config (``prefix=""``) and in
    a batch's ``scans:`` entry (``prefix="scans[3]."``); problems are added
    to ``problems`` as ``prefix + key``.
    """
    local = Problems(source)
    seq, ln = raw["sequence"], line_of(raw, "sequence")
    frames = []
    if isinstance(seq, str):
        frames = _frames_from_string(seq, base, local, ln)
    elif isinstance(seq, list) and seq:
        frames = [_frame_entry(i, it, base, source, local, line_of(seq, i) or ln) for i, it in enumerate(seq)]
    else:
        local.add("sequence", f"expected a folder, a glob or a list of frames, got {describe(seq)}", ln)
    frames = [f for f in frames if f is not None]
    ref = raw.get("reference", 0)
    if isinstance(ref, bool) or not isinstance(ref, (int, str)):
        local.add("reference", f"expected a frame index or name, got {describe(ref)}", line_of(raw, "reference"))
        ref = 0
    elif frames and not local.items:
        _check_reference(ref, frames, local, line_of(raw, "reference") or ln)
    align = _align(raw.get("align"), local, line_of(raw, "align"), base)
    for p in local.items:
        problems.add(prefix + p.path if p.path else prefix.rstrip("."), p.message, p.line)
    return frames, ref, align


@dataclass(frozen=True)
class SequenceJob:
    """A batch's sequence entry: its frames run into ``OUT/<name>/`` (:func:`flatscan.sequence.run.flatten_sequence`)."""

    name: str
    frames: tuple
    reference: int | str
    settings: Settings
    align: dict
    entry: int = 0
    line: int = 0


#: Keys of a batch's sequence entry (besides the settings keys, which override the batch's `defaults:`).
SEQUENCE_ENTRY_KEYS = ["sequence", "name", "reference", "align"]


def _default_name(seq: Any) -> str | None:
    """A ``sequence:`` string's name: its last folder before any glob (``captures/frame_*`` -> ``captures``)."""
    if not isinstance(seq, str) or not seq:
        return None
    parts = Path(seq).parts
    stop = next((k for k, x in enumerate(parts) if any(c in x for c in "*?[")), len(parts))
    name = parts[stop - 1] if stop else None
    return None if name in (None, ".", "..", "/") else name


def parse_sequence_jobs(scans: Any, base: Path, source: str, problems: Problems, defaults: Settings) -> list:
    """The sequence entries of a batch's ``scans:`` list (mappings with a ``sequence:`` key), in order.

    Every other entry is the batch's (:func:`flatscan.batch.entries.resolve_jobs`).
    """
    jobs = []
    if not isinstance(scans, list):
        return jobs
    for i, item in enumerate(scans):
        if not (isinstance(item, dict) and "sequence" in item):
            continue
        p, ln = f"scans[{i}]", getattr(item, "line", 0) or line_of(scans, i)
        if not check_keys(item, SEQUENCE_ENTRY_KEYS + list(SETTINGS_KEYS), p, problems, line=ln):
            continue
        name = (as_str(item["name"], f"{p}.name", problems, line_of(item, "name")) if "name" in item
                else _default_name(item["sequence"]))
        if name is None and "name" not in item:
            problems.add(f"{p}.name", "required: the output folder OUT/<name>/ (no folder name in `sequence:` to default to)", ln)
        settings = parse_settings(item, problems, prefix=p, base_dir=base, base=defaults)
        frames, ref, align = parse_sequence_entry(item, base, source, problems, prefix=f"{p}.")
        if name is not None:
            jobs.append(SequenceJob(name=name, frames=tuple(frames), reference=ref, settings=settings, align=align,
                                    entry=i, line=ln))
    return jobs


def parse_sequence_config(raw: Any, path: str | Path, *, out: str | Path | None = None) -> SequenceConfig:
    """Validate a parsed sequence config (see the module docstring).

    Raises
    ------
    flatscan.config.schema.ConfigError
        Listing every problem as ``file:line: key: message``.
    """
    path = Path(path)
    base = path.parent
    problems = Problems(str(path))
    if not check_keys(raw, ["sequence", "reference", "out", "defaults", "align"], "", problems,
                      required=["sequence"]) or "sequence" not in raw:
        problems.raise_if_any()
    frames, ref, align = parse_sequence_entry(raw, base, str(path), problems)
    settings = parse_tree(Settings, raw.get("defaults"), problems, prefix="defaults", line=line_of(raw, "defaults"),
                          base_dir=base)
    out_dir = Path(out) if out is not None else None
    if out_dir is None and raw.get("out") is not None:
        o = as_str(raw["out"], "out", problems, line_of(raw, "out"))
        out_dir = base / o if o else None
    problems.raise_if_any()
    return SequenceConfig(path=path, frames=frames, reference=ref, out=out_dir, settings=settings, align=align)


def load_sequence_config(path: str | Path, *, out: str | Path | None = None) -> SequenceConfig:
    """Read and validate a sequence config file (:func:`parse_sequence_config`)."""
    raw = load_yaml(path)
    if raw is None:
        raw = {}
    return parse_sequence_config(raw, path, out=out)

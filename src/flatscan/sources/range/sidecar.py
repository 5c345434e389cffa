"""The scan sidecar ``scan.yaml``: what a capture's files are and how to read them.

Example::

    range: depth.png          # EXR depth / X,Y,Z point grid, or 16-bit PNG/TIFF depth
    depth_scale: 0.001        # file units to metres (mm here); EXR default 1.0
    texture: color.png        # optional 8/16-bit PNG/JPEG/TIFF colour, same grid
    camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5}   # or {pixel_pitch: [dx, dy]}
    invalid: {zero: true, min_depth: 0.3, max_depth: 2.0}
    roi: {rows: [100, 380], cols: [200, 440]}          # half-open pixel ranges
    max_pixels: 100000000     # largest image (pixels) read; larger ones are refused from their header

``range:`` and ``texture:`` must lie inside the scan folder (no ``../``, no
absolute path, no symlink out of it) unless the caller passes
``allow_outside_paths=True`` (the batch config's ``allow_outside_paths: true``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flatscan.config.loader import load_yaml
from flatscan.config.schema import Problems, as_int, as_number, as_number_list, check_keys, join, line_of
from flatscan.config.tree import parse_tree, tree_keys, tree_to_dict
from flatscan.formats.headers import DEFAULT_MAX_PIXELS, excerpt, require_regular_file
from flatscan.sources.range.camera import Orthographic, Pinhole
from flatscan.sources.range.sidecar_keys import EXTRA_KEYS, SidecarExtras

__all__ = ["OUTSIDE_HINT_BATCH", "OUTSIDE_HINT_FOLDER", "Sidecar", "Pinhole", "Orthographic", "InvalidRules", "Roi",
           "read_sidecar", "parse_sidecar", "sidecar_to_yaml", "SIDECAR_NAME", "KEYS"]

SIDECAR_NAME = "scan.yaml"


@dataclass(frozen=True)
class InvalidRules:
    """Rules that together make the validity mask (depths in metres)."""

    zero: bool = True
    min_depth: float | None = field(default=None, metadata={"min": 0.0})
    max_depth: float | None = field(default=None, metadata={"positive": True})

    @staticmethod
    def _tree_check(node, raw, path, problems, line):
        lo, hi = node.min_depth, node.max_depth
        if lo is not None and hi is not None and lo >= hi:
            problems.add(path, f"min_depth ({lo:g}) must be smaller than max_depth ({hi:g})", line)
        return node


@dataclass(frozen=True)
class Roi:
    """Half-open pixel rectangle ``rows[0] <= row < rows[1]``, same for cols."""

    row0: int
    row1: int
    col0: int
    col1: int


def _camera(raw, path, problems, line=0):
    """``camera:``: pinhole ``{fx, fy, cx, cy}`` or orthographic ``{pixel_pitch: [dx, dy]}``."""
    if not check_keys(raw, ["fx", "fy", "cx", "cy", "pixel_pitch"], path, problems, line=line):
        return None
    if "pixel_pitch" in raw:
        if set(raw) - {"pixel_pitch"}:
            problems.add(path, "give either pinhole intrinsics {fx, fy, cx, cy} or pixel_pitch, not both",
                         raw.line)
            return None
        pitch = as_number_list(raw["pixel_pitch"], 2, join(path, "pixel_pitch"), problems,
                               line_of(raw, "pixel_pitch"), positive=True)
        return Orthographic(*pitch) if pitch else None
    missing = [k for k in ("fx", "fy", "cx", "cy") if k not in raw]
    if missing:
        problems.add(path, f"pinhole intrinsics need fx, fy, cx, cy (missing {', '.join(missing)})"
                     " or give pixel_pitch: [dx, dy]", raw.line)
        return None
    vals = {}
    for k in ("fx", "fy", "cx", "cy"):
        vals[k] = as_number(raw[k], join(path, k), problems, line_of(raw, k), positive=k in ("fx", "fy"))
    return None if None in vals.values() else Pinhole(**vals)


def _dump_camera(cam):
    if isinstance(cam, Orthographic):
        return {"pixel_pitch": [cam.dx, cam.dy]}
    return None if cam is None else {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy}


def _roi(raw, path, problems, line=0):
    """``roi: {rows: [start, stop], cols: [start, stop]}``."""
    if not check_keys(raw, ["rows", "cols"], path, problems, required=["rows", "cols"], line=line):
        return None
    out = []
    for k in ("rows", "cols"):
        v = raw.get(k)
        if v is None:
            return None
        p = join(path, k)
        if not isinstance(v, list) or len(v) != 2:
            problems.add(p, f"expected [start, stop], got {v!r}", line_of(raw, k))
            return None
        a = as_int(v[0], f"{p}[0]", problems, line_of(raw, k), minimum=0)
        b = as_int(v[1], f"{p}[1]", problems, line_of(raw, k), minimum=1)
        if a is None or b is None:
            return None
        if b <= a:
            problems.add(p, f"stop ({b}) must be larger than start ({a})", line_of(raw, k))
            return None
        out += [a, b]
    return Roi(*out)


def _dump_roi(roi):
    return None if roi is None else {"rows": [roi.row0, roi.row1], "cols": [roi.col0, roi.col1]}


@dataclass(frozen=True, kw_only=True)
class Sidecar:
    """A validated ``scan.yaml``, one field per key (the real-capture keys in ``extra``).

    The dataclass is the schema: :func:`parse_sidecar` reads it with the
    generic parser (:func:`flatscan.config.tree.parse_tree`), every default
    and bound written once here, and :func:`sidecar_to_yaml` writes it back.
    File paths are resolved against the sidecar's folder; ``name`` defaults
    to the folder's name.
    """

    path: Path = field(metadata={"yaml": False})  # the sidecar file
    name: str
    range: Path
    texture: Path | None = None
    channel: str | None = None
    depth_scale: float | None = field(default=None, metadata={"positive": True})
    max_pixels: int = field(default=DEFAULT_MAX_PIXELS, metadata={"min": 1})
    depth_is: str = field(default="z", metadata={"choices": ("z", "ray")})
    camera: Pinhole | Orthographic | None = field(default=None, metadata={"parse": _camera, "dump": _dump_camera})
    invalid: InvalidRules = field(default_factory=InvalidRules)
    roi: Roi | None = field(default=None, metadata={"parse": _roi, "dump": _dump_roi})
    extra: SidecarExtras = field(default_factory=SidecarExtras, metadata={"inline": True})


#: The sidecar's own keys (the real-capture keys are :data:`~flatscan.sources.range.sidecar_keys.EXTRA_KEYS`).
KEYS = [k for k in tree_keys(Sidecar) if k not in EXTRA_KEYS]


def sidecar_to_yaml(sc: Sidecar) -> dict:
    """The sidecar as a ``scan.yaml`` mapping (absolute paths; the keys it sets): parses back to ``sc``."""
    return tree_to_dict(sc, omit_none=True)


# What the refusal of a path outside the scan folder tells the user to do, by who reads the sidecar:
# a batch config has the switch; a scan folder read on its own (flatten, inspect, compare) has none.
OUTSIDE_HINT_BATCH = "set `allow_outside_paths: true` in the batch config to read it"
OUTSIDE_HINT_FOLDER = ("copy the file into the scan folder, or run the scan from a batch config with "
                       "`allow_outside_paths: true` (the command line has no such flag)")


def _inside(base: Path, rel: str, key: str, problems: Problems, line: int, allow: bool,
            hint: str = OUTSIDE_HINT_BATCH) -> Path:
    """``base / rel``; a problem when it leaves ``base`` (``../``, absolute, symlink) and ``allow`` is off."""
    p = base / rel
    if not allow:
        real, root = os.path.realpath(p), os.path.realpath(base)
        if os.path.commonpath([real, root]) != root:
            problems.add(key, f"{rel} leaves the scan folder {base} (it resolves to {real}); {hint}", line)
    return p


def parse_sidecar(raw: Any, path: Path, *, problems: Problems | None = None,
                  allow_outside_paths: bool = False, outside_hint: str = OUTSIDE_HINT_BATCH) -> Sidecar | None:
    """Validate a parsed sidecar mapping into a :class:`Sidecar`.

    Parameters
    ----------
    raw : mapping
        The parsed YAML.
    path : Path
        The sidecar file (its folder resolves relative file names).
    problems : Problems, optional
        Collector to add to; when omitted, problems raise a ``ConfigError``.
    allow_outside_paths : bool, keyword-only
        Accept ``range:``/``texture:`` paths that leave the scan folder.
    outside_hint : str, keyword-only
        What the refusal of such a path advises (default: the batch
        config's switch, :data:`OUTSIDE_HINT_BATCH`).

    Returns
    -------
    Sidecar or None
        None when problems were collected into a caller's ``problems``.
    """
    path = Path(path)
    own = problems is None
    problems = problems if problems is not None else Problems(str(path))
    base = path.parent
    if isinstance(raw, str) and len(raw) > 60:  # e.g. a symlink to some text file: quote a few words only
        problems.add("", f"expected a mapping of sidecar keys (range:, camera: ...), got a text of "
                         f"{len(raw)} characters starting {excerpt(raw, 40)!r}")
        problems.raise_if_any() if own else None
        return None
    n0 = len(problems.items)
    sc = parse_tree(Sidecar, raw, problems, base_dir=base, given={"path": path, "name": base.name})
    if sc is not None and sc.depth_is == "ray" and isinstance(sc.camera, Orthographic):  # parallel rays: depth is z
        problems.add("depth_is", "`ray` needs a pinhole camera {fx, fy, cx, cy}; an orthographic camera's "
                                 "rays are parallel to z (use `depth_is: z`)", line_of(raw, "depth_is"))
    if isinstance(raw, dict):
        for k in ("range", "texture"):
            if isinstance(raw.get(k), str) and raw[k]:
                _inside(base, raw[k], k, problems, line_of(raw, k), allow_outside_paths, outside_hint)
    if len(problems.items) > n0:
        if own:
            problems.raise_if_any()
        return None
    return sc


def read_sidecar(scan: str | Path, *, allow_outside_paths: bool = False) -> Sidecar:
    """Read and validate a scan's sidecar.

    Parameters
    ----------
    scan : str or Path
        The scan folder (holding ``scan.yaml``) or the sidecar file itself
        (a regular file: a FIFO or device is refused unopened).
    allow_outside_paths : bool, keyword-only
        Accept ``range:``/``texture:`` outside the scan folder.

    Raises
    ------
    ValueError
        ``YamlError`` or ``ConfigError`` naming the file, the line and the key;
        a sidecar that is not a regular file or links out of its folder.
    """
    scan = Path(scan)
    path = scan / SIDECAR_NAME if scan.is_dir() else scan
    if not path.exists():
        if not scan.exists():
            raise FileNotFoundError(f"{scan}: scan folder not found")
        raise FileNotFoundError(f"{path}: sidecar not found (a scan folder needs a {SIDECAR_NAME})")
    require_regular_file(path)
    real, root = os.path.realpath(path), os.path.realpath(path.parent)
    if not allow_outside_paths and os.path.commonpath([real, root]) != root:
        raise ValueError(f"{path}: the sidecar is a link to a file outside its scan folder; "
                         f"{OUTSIDE_HINT_FOLDER}")
    raw = load_yaml(path)
    return parse_sidecar(raw, path, allow_outside_paths=allow_outside_paths, outside_hint=OUTSIDE_HINT_FOLDER)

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
from flatscan.config.schema import (
    Problems, as_bool, as_choice, as_int, as_number, as_number_list, as_str, check_keys,
    join, line_of,
)
from flatscan.formats.headers import DEFAULT_MAX_PIXELS, excerpt, require_regular_file
from flatscan.sources.range.sidecar_keys import EXTRA_KEYS, SidecarExtras

__all__ = ["OUTSIDE_HINT_BATCH", "OUTSIDE_HINT_FOLDER", "Sidecar", "Pinhole", "Orthographic", "InvalidRules", "Roi", "read_sidecar",
           "parse_sidecar", "SIDECAR_NAME"]

SIDECAR_NAME = "scan.yaml"


@dataclass(frozen=True)
class Pinhole:
    """Pinhole intrinsics in pixels; ``(cx, cy)`` in (col, row) of the full frame."""

    fx: float
    fy: float
    cx: float
    cy: float


@dataclass(frozen=True)
class Orthographic:
    """Orthographic range image: ``dx`` metres per column, ``dy`` per row."""

    dx: float
    dy: float


@dataclass(frozen=True)
class InvalidRules:
    """Rules that together make the validity mask (depths in metres)."""

    zero: bool = True
    min_depth: float | None = None
    max_depth: float | None = None


@dataclass(frozen=True)
class Roi:
    """Half-open pixel rectangle ``rows[0] <= row < rows[1]``, same for cols."""

    row0: int
    row1: int
    col0: int
    col1: int


@dataclass(frozen=True)
class Sidecar:
    """A validated ``scan.yaml``; file paths are resolved against its folder."""

    path: Path
    name: str
    range: Path
    texture: Path | None = None
    channel: str | None = None
    depth_scale: float | None = None
    depth_is: str = "z"
    camera: Pinhole | Orthographic | None = None
    invalid: InvalidRules = field(default_factory=InvalidRules)
    roi: Roi | None = None
    extra: SidecarExtras = field(default_factory=SidecarExtras)
    max_pixels: int = DEFAULT_MAX_PIXELS


KEYS = ["name", "range", "texture", "channel", "depth_scale", "depth_is", "camera",
        "invalid", "roi", "max_pixels"]


def _camera(raw, path, problems, line=0):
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


def _invalid(raw, path, problems, line=0):
    if not check_keys(raw, ["zero", "min_depth", "max_depth"], path, problems, line=line):
        return InvalidRules()
    zero = as_bool(raw.get("zero", True), join(path, "zero"), problems, line_of(raw, "zero"))
    lo = hi = None
    if raw.get("min_depth") is not None:
        lo = as_number(raw["min_depth"], join(path, "min_depth"), problems, line_of(raw, "min_depth"),
                       minimum=0.0)
    if raw.get("max_depth") is not None:
        hi = as_number(raw["max_depth"], join(path, "max_depth"), problems, line_of(raw, "max_depth"),
                       positive=True)
    if lo is not None and hi is not None and lo >= hi:
        problems.add(path, f"min_depth ({lo:g}) must be smaller than max_depth ({hi:g})", raw.line)
    return InvalidRules(zero=bool(zero) if zero is not None else True, min_depth=lo, max_depth=hi)


def _roi(raw, path, problems, line=0):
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
    if not check_keys(raw, KEYS + list(EXTRA_KEYS), "", problems, required=["range"]):
        problems.raise_if_any() if own else None
        return None
    name = raw.get("name", base.name)
    name = as_str(name, "name", problems, line_of(raw, "name")) or base.name
    rng = as_str(raw.get("range"), "range", problems, line_of(raw, "range")) if "range" in raw else None
    tex = None
    if raw.get("texture") is not None:
        tex = as_str(raw["texture"], "texture", problems, line_of(raw, "texture"))
    channel = None
    if raw.get("channel") is not None:
        channel = as_str(raw["channel"], "channel", problems, line_of(raw, "channel"))
    scale = None
    if raw.get("depth_scale") is not None:
        scale = as_number(raw["depth_scale"], "depth_scale", problems, line_of(raw, "depth_scale"),
                          positive=True)
    max_pixels = DEFAULT_MAX_PIXELS
    if raw.get("max_pixels") is not None:
        max_pixels = as_int(raw["max_pixels"], "max_pixels", problems, line_of(raw, "max_pixels"), minimum=1)
    depth_is = as_choice(raw.get("depth_is", "z"), ["z", "ray"], "depth_is", problems,
                         line_of(raw, "depth_is")) or "z"
    camera = _camera(raw["camera"], "camera", problems, line_of(raw, "camera")) if raw.get("camera") is not None else None
    if depth_is == "ray" and isinstance(camera, Orthographic):  # parallel rays: depth along one is z
        problems.add("depth_is", "`ray` needs a pinhole camera {fx, fy, cx, cy}; an orthographic camera's "
                                 "rays are parallel to z (use `depth_is: z`)", line_of(raw, "depth_is"))
    invalid = _invalid(raw["invalid"], "invalid", problems, line_of(raw, "invalid")) if raw.get("invalid") is not None else InvalidRules()
    roi = _roi(raw["roi"], "roi", problems, line_of(raw, "roi")) if raw.get("roi") is not None else None
    extra = {key: validator(raw[key], key, problems, line_of(raw, key))
             for key, validator in EXTRA_KEYS.items() if raw.get(key) is not None}
    paths = {k: _inside(base, v, k, problems, line_of(raw, k), allow_outside_paths, outside_hint)
             for k, v in (("range", rng), ("texture", tex)) if v}
    if problems:
        if own:
            problems.raise_if_any()
        return None
    return Sidecar(
        path=path, name=name, range=paths["range"], texture=paths.get("texture"),
        channel=channel, depth_scale=scale, depth_is=depth_is, camera=camera,
        invalid=invalid, roi=roi, extra=SidecarExtras(**extra), max_pixels=max_pixels,
    )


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

"""Sidecar keys of the real-capture steps: colour from a separate camera, depth window, clean-up.

:data:`EXTRA_KEYS` maps each key of ``scan.yaml`` to its
``validator(value, path, problems, line)``; the results are the typed fields
of :class:`SidecarExtras` (``Sidecar.extra``). The table is written out here;
nothing registers itself.

The keys defined in this module::

    texture_camera:              # colour from a separate, calibrated camera
      fx: 517.679                #   colour intrinsics in pixels of the texture image,
      fy: 517.679                #   (cx, cy) in (col, row), pixel centres on integers
      cx: 320.0
      cy: 240.5
      R: [[0.99995, 0.00432, 0.00929], [-0.00446, 0.99988, 0.01504], [-0.00923, -0.01509, 0.99984]]
      T: [-24.0198, 5.8896, -13.2308]   # X_color = R X_depth + T
      units: mm                  #   units of T (required): m, cm, mm, um, in or ft
      occlusion_tolerance: 0.01  #   metres a point may lie behind the colour z-buffer (default 0.01)

    depth_window:                # keep a slab behind the nearest surface (face out of a torso)
      width: 0.25                #   metres kept behind the nearest surface
      near_percentile: 1.0       #   the nearest surface is this percentile of valid depth (default 1)

    cleanup:                     # each filter off unless given; `true` takes its defaults
      median_outlier: {size: 5, threshold: 0.01}   # window (odd, pixels); metres from the median
      min_island: 200            # drop 8-connected valid regions smaller than this many pixels
      fill_holes: {max_area: 30} # fill enclosed invalid regions up to this many pixels
      smooth: {sigma: 1.0, depth_sigma: 0.01}      # Gaussian sigma in pixels; edge-stop in metres
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from flatscan.config.schema import (
    Problems, as_choice, as_int, as_number, as_number_list, check_keys, describe, join, line_of,
)
from flatscan.formats.units import UNITS

__all__ = ["EXTRA_KEYS", "SidecarExtras", "TextureCamera", "DepthWindow", "Cleanup", "MedianOutlier",
           "FillHoles", "Smooth", "parse_texture_camera", "parse_depth_window", "parse_cleanup"]


@dataclass(frozen=True)
class TextureCamera:
    """A colour camera beside the depth sensor.

    Attributes
    ----------
    fx, fy, cx, cy : float
        Pinhole intrinsics of the colour image in pixels; ``(cx, cy)`` in
        (col, row), integer positions are pixel centres.
    R : ndarray, shape (3, 3), float64
        Rotation, depth frame to colour frame: ``X_color = R X_depth + T``.
    T : ndarray, shape (3,), float64
        Translation in metres (converted from ``units``).
    units : str
        The units ``T`` was given in (``mm`` or ``m``).
    occlusion_tolerance : float
        Metres a point may lie behind the nearest point seen along its colour
        ray and still count as visible.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    R: np.ndarray
    T: np.ndarray
    units: str = "m"
    occlusion_tolerance: float = 0.01


@dataclass(frozen=True)
class DepthWindow:
    """Keep depths in ``[near, near + width]``, ``near`` a low percentile of depth (metres)."""

    width: float
    near_percentile: float = 1.0


@dataclass(frozen=True)
class MedianOutlier:
    """Drop pixels further than ``threshold`` metres from their ``size`` x ``size`` valid median."""

    size: int = 5
    threshold: float = 0.01


@dataclass(frozen=True)
class FillHoles:
    """Fill enclosed invalid regions of at most ``max_area`` pixels."""

    max_area: int = 30


@dataclass(frozen=True)
class Smooth:
    """Edge-stopping Gaussian smoothing of depth over valid pixels."""

    sigma: float = 1.0
    depth_sigma: float = 0.01


@dataclass(frozen=True)
class Cleanup:
    """Which clean-up filters run (None = off), in the order listed."""

    median_outlier: MedianOutlier | None = None
    min_island: int | None = None
    fill_holes: FillHoles | None = None
    smooth: Smooth | None = None


def _rotation(raw, path, problems, line):
    if (not isinstance(raw, list) or len(raw) != 3
            or not all(isinstance(r, list) and len(r) == 3 for r in raw)):
        problems.add(path, f"expected a 3x3 list of rows [[r11, r12, r13], ...], got {describe(raw)}", line)
        return None
    rows = []
    for i, r in enumerate(raw):
        vals = as_number_list(r, 3, join(path, i), problems, line_of(raw, i) or line)
        if vals is None:
            return None
        rows.append(vals)
    R = np.array(rows, dtype=np.float64)
    err = float(np.abs(R @ R.T - np.eye(3)).max())
    if err > 1e-3:
        problems.add(path, f"not a rotation: R R^T differs from the identity by {err:.3g} (tolerance 0.001)",
                     line)
        return None
    if np.linalg.det(R) < 0:
        problems.add(path, "not a rotation: det(R) is negative (a reflection)", line)
        return None
    return R


def parse_texture_camera(raw, path: str, problems: Problems, line: int = 0) -> TextureCamera | None:
    """Validate ``texture_camera:`` (see the module docstring)."""
    keys = ["fx", "fy", "cx", "cy", "R", "T", "units", "occlusion_tolerance"]
    n0 = len(problems.items)
    if not check_keys(raw, keys, path, problems, required=keys[:7], line=line):
        return None
    vals = {}
    for k in ("fx", "fy", "cx", "cy"):
        if k in raw:
            vals[k] = as_number(raw[k], join(path, k), problems, line_of(raw, k), positive=k in ("fx", "fy"))
    R = _rotation(raw["R"], join(path, "R"), problems, line_of(raw, "R")) if "R" in raw else None
    T = as_number_list(raw["T"], 3, join(path, "T"), problems, line_of(raw, "T")) if "T" in raw else None
    units = as_choice(raw["units"], list(UNITS), join(path, "units"), problems,
                      line_of(raw, "units")) if "units" in raw else None
    tol = 0.01
    if raw.get("occlusion_tolerance") is not None:
        tol = as_number(raw["occlusion_tolerance"], join(path, "occlusion_tolerance"), problems,
                        line_of(raw, "occlusion_tolerance"), positive=True)
    if len(problems.items) > n0:
        return None
    return TextureCamera(**vals, R=R, T=np.array(T) * UNITS[units], units=units, occlusion_tolerance=tol)


def parse_depth_window(raw, path: str, problems: Problems, line: int = 0) -> DepthWindow | None:
    """Validate ``depth_window:`` (see the module docstring)."""
    n0 = len(problems.items)
    if not check_keys(raw, ["width", "near_percentile"], path, problems, required=["width"], line=line):
        return None
    if "width" not in raw:
        return None
    width = as_number(raw["width"], join(path, "width"), problems, line_of(raw, "width"), positive=True)
    pct = 1.0
    if raw.get("near_percentile") is not None:
        pct = as_number(raw["near_percentile"], join(path, "near_percentile"), problems,
                        line_of(raw, "near_percentile"), minimum=0.0, maximum=50.0)
    if len(problems.items) > n0:
        return None
    return DepthWindow(width=width, near_percentile=pct)


def _section(raw, key, path, problems, allowed):
    """``true`` -> {} (defaults), ``false``/null -> None (off), else a checked mapping."""
    value = raw.get(key)
    p = join(path, key)
    if value is None or value is False:
        return None
    if value is True:
        return {}
    if not check_keys(value, allowed, p, problems, line=line_of(raw, key)):
        return None
    return value


def parse_cleanup(raw, path: str, problems: Problems, line: int = 0) -> Cleanup | None:
    """Validate ``cleanup:`` (see the module docstring)."""
    n0 = len(problems.items)
    if not check_keys(raw, ["median_outlier", "min_island", "fill_holes", "smooth"], path, problems, line=line):
        return None
    out = {}
    sec = _section(raw, "median_outlier", path, problems, ["size", "threshold"])
    if sec is not None:
        p = join(path, "median_outlier")
        size = as_int(sec.get("size", 5), join(p, "size"), problems, line_of(sec, "size"), minimum=3, maximum=15)
        if size is not None and size % 2 == 0:
            problems.add(join(p, "size"), f"expected an odd window size, got {size}", line_of(sec, "size"))
        thr = as_number(sec.get("threshold", 0.01), join(p, "threshold"), problems, line_of(sec, "threshold"),
                        positive=True)
        if size is not None and thr is not None:
            out["median_outlier"] = MedianOutlier(size=size, threshold=thr)
    if raw.get("min_island") is not None and raw.get("min_island") is not False:
        v = raw["min_island"]
        v = 200 if v is True else v
        n = as_int(v, join(path, "min_island"), problems, line_of(raw, "min_island"), minimum=1)
        if n is not None:
            out["min_island"] = n
    sec = _section(raw, "fill_holes", path, problems, ["max_area"])
    if sec is not None:
        p = join(path, "fill_holes")
        area = as_int(sec.get("max_area", 30), join(p, "max_area"), problems, line_of(sec, "max_area"), minimum=1)
        if area is not None:
            out["fill_holes"] = FillHoles(max_area=area)
    sec = _section(raw, "smooth", path, problems, ["sigma", "depth_sigma"])
    if sec is not None:
        p = join(path, "smooth")
        sigma = as_number(sec.get("sigma", 1.0), join(p, "sigma"), problems, line_of(sec, "sigma"),
                          positive=True, maximum=10.0)
        dsig = as_number(sec.get("depth_sigma", 0.01), join(p, "depth_sigma"), problems,
                         line_of(sec, "depth_sigma"), positive=True, allow_inf=True)
        if sigma is not None and dsig is not None:
            out["smooth"] = Smooth(sigma=sigma, depth_sigma=dsig)
    if len(problems.items) > n0:
        return None
    return Cleanup(**out)


@dataclass(frozen=True)
class SidecarExtras:
    """The real-capture keys of a sidecar (``Sidecar.extra``); None where the key is absent.

    Attributes
    ----------
    texture_camera : TextureCamera or None
        Colour from a separate camera (:mod:`flatscan.sources.range.texture_camera`).
    depth_window : DepthWindow or None
        Keep a slab behind the nearest surface.
    cleanup : Cleanup or None
        The clean-up filters (:mod:`flatscan.sources.range.cleanup`).
    """

    texture_camera: TextureCamera | None = None
    depth_window: DepthWindow | None = None
    cleanup: Cleanup | None = None

    def items(self) -> list[tuple[str, object]]:
        """``(key, value)`` of the keys given, in table order (for writing the sidecar back)."""
        return [(f.name, getattr(self, f.name)) for f in fields(self) if getattr(self, f.name) is not None]

    def keys(self) -> list[str]:
        return [k for k, _ in self.items()]


# key -> validator; each key is a field of SidecarExtras
EXTRA_KEYS = {
    "texture_camera": parse_texture_camera,
    "depth_window": parse_depth_window,
    "cleanup": parse_cleanup,
}

"""Sidecar keys of the real-capture steps: colour from a separate camera, depth window, clean-up.

:class:`SidecarExtras` (``Sidecar.extra``) types them, one field per key, each
a dataclass tree read by the generic parser (:func:`flatscan.config.tree.parse_tree`:
every default and bound is written once, in the field). :data:`EXTRA_KEYS` maps
each key to its ``validator(value, path, problems, line)``; the table is written
out here, nothing registers itself.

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

from dataclasses import dataclass, field, fields

import numpy as np

from flatscan.config.schema import Problems, as_number_list, describe, join, line_of
from flatscan.config.tree import parse_tree
from flatscan.formats.units import UNITS

__all__ = ["EXTRA_KEYS", "SidecarExtras", "TextureCamera", "DepthWindow", "Cleanup", "MedianOutlier",
           "FillHoles", "Smooth", "parse_texture_camera", "parse_depth_window", "parse_cleanup"]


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


_NUMBERS3 = {"expected": "a list of 3 numbers"}


@dataclass(frozen=True, eq=False)
class TextureCamera:
    """A colour camera beside the depth sensor.

    Attributes
    ----------
    fx, fy, cx, cy : float
        Pinhole intrinsics of the colour image in pixels; ``(cx, cy)`` in
        (col, row), integer positions are pixel centres.
    R : ndarray, shape (3, 3), float64
        Rotation, depth frame to colour frame: ``X_color = R X_depth + T``.
    T : tuple of 3 float
        Translation in ``units`` (as given); :attr:`T_m` in metres.
    units : str
        The units ``T`` was given in (``mm``, ``m`` ...).
    occlusion_tolerance : float
        Metres a point may lie behind the nearest point seen along its colour
        ray and still count as visible.
    """

    fx: float = field(metadata={"positive": True})
    fy: float = field(metadata={"positive": True})
    cx: float
    cy: float
    R: np.ndarray = field(metadata={"parse": _rotation, "dump": lambda R: np.asarray(R).tolist()})
    T: tuple[float, float, float] = field(metadata=_NUMBERS3)
    units: str = field(default="m", metadata={"choices": tuple(UNITS), "required": True})
    occlusion_tolerance: float = field(default=0.01, metadata={"positive": True})

    @property
    def T_m(self) -> np.ndarray:
        """(3,) float64 translation in metres."""
        return np.asarray(self.T, dtype=np.float64) * UNITS[self.units]

    def __eq__(self, other) -> bool:
        if not isinstance(other, TextureCamera):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    __hash__ = None


@dataclass(frozen=True)
class DepthWindow:
    """Keep depths in ``[near, near + width]``, ``near`` a low percentile of depth (metres)."""

    width: float = field(metadata={"positive": True})
    near_percentile: float = field(default=1.0, metadata={"min": 0.0, "max": 50.0})


@dataclass(frozen=True)
class MedianOutlier:
    """Drop pixels further than ``threshold`` metres from their ``size`` x ``size`` valid median."""

    size: int = field(default=5, metadata={"min": 3, "max": 15})
    threshold: float = field(default=0.01, metadata={"positive": True})

    @staticmethod
    def _tree_check(node, raw, path, problems, line):
        if node.size % 2 == 0:
            problems.add(join(path, "size"), f"expected an odd window size, got {node.size}", line_of(raw, "size"))
            return None
        return node


@dataclass(frozen=True)
class FillHoles:
    """Fill enclosed invalid regions of at most ``max_area`` pixels."""

    max_area: int = field(default=30, metadata={"min": 1})


@dataclass(frozen=True)
class Smooth:
    """Edge-stopping Gaussian smoothing of depth over valid pixels."""

    sigma: float = field(default=1.0, metadata={"positive": True, "max": 10.0})
    depth_sigma: float = field(default=0.01, metadata={"positive": True, "allow_inf": True})


@dataclass(frozen=True)
class Cleanup:
    """Which clean-up filters run (None = off), in the order listed; ``true`` takes a filter's defaults."""

    median_outlier: MedianOutlier | None = field(default=None, metadata={"switch": True})
    min_island: int | None = field(default=None, metadata={"min": 1, "switch": 200})
    fill_holes: FillHoles | None = field(default=None, metadata={"switch": True})
    smooth: Smooth | None = field(default=None, metadata={"switch": True})


def _validator(cls):
    def validate(raw, path: str, problems: Problems, line: int = 0):
        n0 = len(problems.items)
        out = parse_tree(cls, raw, problems, prefix=path, line=line)
        return None if len(problems.items) > n0 else out
    validate.__name__ = f"parse_{cls.__name__.lower()}"
    validate.__doc__ = f"Validate the ``{cls.__name__}`` key (see the module docstring); None after a problem."
    return validate


parse_texture_camera = _validator(TextureCamera)
parse_depth_window = _validator(DepthWindow)
parse_cleanup = _validator(Cleanup)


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
        """``(key, value)`` of the keys given, in table order."""
        return [(f.name, getattr(self, f.name)) for f in fields(self) if getattr(self, f.name) is not None]

    def keys(self) -> list[str]:
        return [k for k, _ in self.items()]


# key -> validator; each key is a field of SidecarExtras
EXTRA_KEYS = {
    "texture_camera": parse_texture_camera,
    "depth_window": parse_depth_window,
    "cleanup": parse_cleanup,
}

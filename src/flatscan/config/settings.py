"""Pipeline settings: every stage's options, validated from YAML into frozen dataclasses.

The same mapping appears in ``flatscan flatten --config`` files, as the
``defaults:`` of a batch config and as per-scan overrides. Keys (defaults):

.. code-block:: yaml

    mesh: {jump_factor: 5.0}             # cut triangles longer than k pixel footprints
    landmarks: {grid: [25, 25], count: 625}   # landmark sub-grid (rows, cols) in (u, v); a mesh
                                         # file's farthest-point landmarks
    geodesic: {method: fmm, max_vertices: 60000}   # fmm (fast marching) or dijkstra (edge graph);
                                         # above max_vertices the geodesics run on a coarser
                                         # level of the grid (0 or null: never)
    interpolation: landmark              # landmark (landmark MDS) or bilinear (the paper)
    refine: injective                    # injective (fold-free map, default), none (the paper's
                                         # exact method) or smacof (stress majorization)
    smacof: {max_iter: 300, tol: 1.0e-6}
    injective: {mu: 0.4, max_iter: 300, tol: 1.0e-6, max_landmarks: 64, seed: 0}
    texture: {pixel_size: auto, scale: 1.0, max_size: 4096}
    chessboard: {square: 0.01, image: null}   # square side in metres, or a flat image
    metrics: {pair_samples: 20000, seed: 0}
    quality: {max_foldover_fraction: 0.05, max_collapsed_area_fraction: 0.01, collapse_ratio: 1.0e-3,
              max_inner_loop_ratio: 0.5, min_spectrum_share: 0.7}   # thresholds of the quality verdict
    atlas: {mode: auto, disk_max_stretch: 1.5, max_stretch: 1.003, max_curvature: 4.0,
            sharp_angle_deg: 60.0, gutter: 2, chart_landmarks: 32}   # surfaces that are no disk
    outputs: [all]
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from flatscan.config.schema import Problems, check_keys
from flatscan.config.tree import parse_tree, tree_keys, tree_to_dict
from flatscan.core import (
    MIN_LEVEL_VERTICES, OUTPUTS, ChessboardSettings, LandmarkSettings, MeshSettings, QualitySettings, Settings,
    TextureSettings,
)

__all__ = ["Settings", "MeshSettings", "TextureSettings", "ChessboardSettings", "LandmarkSettings", "QualitySettings",
           "parse_settings", "settings_to_dict", "settings_from", "load_settings", "merge_mappings", "OUTPUTS",
           "SETTINGS_KEYS", "MIN_LEVEL_VERTICES"]

SETTINGS_KEYS = tree_keys(Settings)


def merge_mappings(base: dict, override: dict) -> dict:
    """Deep-merge two parsed YAML mappings (override wins; lines kept from each)."""
    out = type(base)() if isinstance(base, dict) else {}
    out.update(base)
    if hasattr(base, "lines"):
        out.line, out.lines = base.line, dict(base.lines)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge_mappings(out[k], v)
        else:
            out[k] = v
        if hasattr(out, "lines") and hasattr(override, "lines"):
            out.lines[k] = override.line_of(k)
    return out


def parse_settings(raw: Any, problems: Problems, *, prefix: str = "", base_dir: Path | None = None,
                   base: Settings | None = None) -> Settings:
    """Validate the settings keys of a mapping (other keys are the caller's to check).

    The parsing is :func:`flatscan.config.tree.parse_tree`'s, driven by the
    field types and metadata of :class:`~flatscan.core.settings.Settings`.

    Parameters
    ----------
    raw : mapping
        Parsed YAML holding any of :data:`SETTINGS_KEYS`.
    problems : Problems
        Collector; on problems the returned Settings holds ``base`` values there.
    prefix : str
        Dotted path of ``raw`` for messages (``defaults``, ``scans[2]``).
    base_dir : Path, optional
        Folder that relative file paths (``chessboard.image``) resolve against.
    base : Settings, optional
        Values for keys that ``raw`` does not give (defaults otherwise).
    """
    return parse_tree(Settings, raw, problems, prefix=prefix, base=base, base_dir=base_dir, only_known=True)


def settings_to_dict(s: Settings) -> dict:
    """Plain, JSON/YAML-ready form of the settings in the YAML layout (for saving and hashing)."""
    return tree_to_dict(s)


def load_settings(path: str | Path) -> Settings:
    """Read a settings YAML file (as for ``flatscan flatten --config``), all problems together."""
    from flatscan.config.loader import load_yaml

    path = Path(path)
    raw = load_yaml(path)
    problems = Problems(str(path))
    if raw is None:
        raw = {}
    if check_keys(raw, SETTINGS_KEYS, "", problems):
        s = parse_settings(raw, problems, base_dir=path.parent)
    else:
        s = Settings()
    problems.raise_if_any()
    return s


def settings_from(mapping: dict, *, base: Settings | None = None, base_dir: Path | None = None) -> Settings:
    """Settings from a mapping shaped like the YAML (``{"landmarks": {"grid": 8}}``), over ``base``.

    Raises
    ------
    ConfigError
        Listing every problem (``key.path: message``).

    Examples
    --------
    >>> from flatscan import settings_from
    >>> settings_from({"landmarks": {"grid": 8}, "refine": "smacof"}).landmarks.grid
    (8, 8)
    >>> settings_from({"landmark": {"grid": 8}})
    Traceback (most recent call last):
    ...
    flatscan.config.schema.ConfigError: <settings>: landmark: unknown key (did you mean `landmarks`?)
    """
    problems = Problems("<settings>")
    if check_keys(mapping, SETTINGS_KEYS, "", problems):
        s = parse_settings(mapping, problems, base_dir=base_dir, base=base)
    else:
        s = base or Settings()
    problems.raise_if_any()
    return s

"""Pipeline settings: every stage's options, validated from YAML into frozen dataclasses.

The same mapping appears in ``flatscan flatten --config`` files, as the
``defaults:`` of a batch config and as per-scan overrides. Keys (defaults):

.. code-block:: yaml

    mesh: {jump_factor: 5.0}             # cut triangles longer than k pixel footprints
    landmarks: {grid: [25, 25]}          # landmark sub-grid (rows, cols) in (u, v)
    geodesic: {method: fmm, max_vertices: 60000}   # fmm (fast marching) or dijkstra (edge graph);
                                         # above max_vertices the geodesics run on a coarser
                                         # level of the grid (0 or null: never)
    interpolation: landmark              # landmark (landmark MDS) or bilinear (the paper)
    refine: none                         # none or smacof (stress majorization)
    smacof: {max_iter: 300, tol: 1.0e-6}
    texture: {pixel_size: auto, scale: 1.0, max_size: 4096}
    chessboard: {square: 0.01, image: null}   # square side in metres, or a flat image
    metrics: {pair_samples: 20000, seed: 0}
    quality: {max_foldover_fraction: 0.05, max_collapsed_area_fraction: 0.01, collapse_ratio: 1.0e-3,
              max_inner_loop_ratio: 0.5, min_spectrum_share: 0.7}   # thresholds of the quality verdict
    outputs: [all]
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from flatscan.config.schema import (
    Problems, as_choice, as_int, as_number, as_str, check_keys, describe, join, line_of,
)

__all__ = ["Settings", "MeshSettings", "TextureSettings", "ChessboardSettings", "parse_settings",
           "settings_to_dict", "settings_from", "merge_mappings", "OUTPUTS", "SETTINGS_KEYS", "MIN_LEVEL_VERTICES"]

from flatscan.core.settings import (  # noqa: E402
    MIN_LEVEL_VERTICES, OUTPUTS, ChessboardSettings, LandmarkSettings, MeshSettings, QualitySettings,
    Settings, TextureSettings,
)

SETTINGS_KEYS = ["mesh", "landmarks", "geodesic", "interpolation", "refine", "smacof", "texture",
                 "chessboard", "metrics", "quality", "outputs"]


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


def _section(raw, key, allowed, prefix, problems):
    value = raw.get(key)
    if value is None:
        return {}
    path = join(prefix, key)
    if not check_keys(value, allowed, path, problems, line=line_of(raw, key)):
        return {}
    return value


def parse_settings(raw: Any, problems: Problems, *, prefix: str = "", base_dir: Path | None = None,
                   base: Settings | None = None) -> Settings:
    """Validate the settings keys of a mapping (other keys are the caller's to check).

    Parameters
    ----------
    raw : mapping
        Parsed YAML holding any of :data:`SETTINGS_KEYS`.
    problems : Problems
        Collector; on problems the returned Settings holds defaults there.
    prefix : str
        Dotted path of ``raw`` for messages (``defaults``, ``scans[2]``).
    base_dir : Path, optional
        Folder that relative file paths (``chessboard.image``) resolve against.
    base : Settings, optional
        Values for keys that ``raw`` does not give (defaults otherwise).
    """
    s = base or Settings()
    if not isinstance(raw, dict):
        return s
    upd: dict[str, Any] = {}
    P = lambda *k: ".".join([prefix, *k]) if prefix else ".".join(k)  # noqa: E731

    sec = _section(raw, "mesh", ["jump_factor"], prefix, problems)
    if "jump_factor" in sec:
        v = as_number(sec["jump_factor"], P("mesh", "jump_factor"), problems, line_of(sec, "jump_factor"),
                      positive=True, allow_inf=True)
        if v is not None:
            upd["mesh"] = MeshSettings(jump_factor=v)

    sec = _section(raw, "landmarks", ["grid"], prefix, problems)
    if "grid" in sec:
        g, p, ln = sec["grid"], P("landmarks", "grid"), line_of(sec, "grid")
        if isinstance(g, int) and not isinstance(g, bool):
            g = [g, g]
        if not isinstance(g, list) or len(g) != 2:
            problems.add(p, f"expected an integer or [rows, cols], got {describe(g)}", ln)
        else:
            a = as_int(g[0], p + "[0]", problems, ln, minimum=2, maximum=200)
            b = as_int(g[1], p + "[1]", problems, ln, minimum=2, maximum=200)
            if a is not None and b is not None:
                upd["landmarks"] = LandmarkSettings(grid=(a, b))

    sec = _section(raw, "geodesic", ["method", "max_vertices"], prefix, problems)
    geo: dict[str, Any] = {}
    if "method" in sec:
        v = as_choice(sec["method"], ["fmm", "dijkstra"], P("geodesic", "method"), problems, line_of(sec, "method"))
        if v:
            geo["method"] = v
    if "max_vertices" in sec:
        mv, p, ln = sec["max_vertices"], P("geodesic", "max_vertices"), line_of(sec, "max_vertices")
        if mv is None or (type(mv) is int and mv == 0):  # never decimate
            geo["max_vertices"] = None
        else:
            v = as_int(mv, p, problems, ln, minimum=MIN_LEVEL_VERTICES)
            if v is not None:
                geo["max_vertices"] = v
    if geo:
        upd["geodesic"] = dataclasses.replace(s.geodesic, **geo)
    for key, choices in (("interpolation", ["landmark", "bilinear"]), ("refine", ["none", "smacof"])):
        if raw.get(key) is not None:
            v = as_choice(raw[key], choices, P(key), problems, line_of(raw, key))
            if v:
                upd[key] = v
    sec = _section(raw, "smacof", ["max_iter", "tol"], prefix, problems)
    if "max_iter" in sec:
        v = as_int(sec["max_iter"], P("smacof", "max_iter"), problems, line_of(sec, "max_iter"), minimum=1)
        if v is not None:
            upd["smacof"] = dataclasses.replace(upd.get("smacof", s.smacof), max_iter=v)
    if "tol" in sec:
        v = as_number(sec["tol"], P("smacof", "tol"), problems, line_of(sec, "tol"), positive=True)
        if v is not None:
            upd["smacof"] = dataclasses.replace(upd.get("smacof", s.smacof), tol=v)

    sec = _section(raw, "texture", ["pixel_size", "scale", "max_size"], prefix, problems)
    if sec:
        t = s.texture
        tv = {}
        if "pixel_size" in sec:
            ps = sec["pixel_size"]
            if ps == "auto" or ps is None:
                tv["pixel_size"] = None
            else:
                v = as_number(ps, P("texture", "pixel_size"), problems, line_of(sec, "pixel_size"), positive=True)
                if v is not None:
                    tv["pixel_size"] = v
        if "scale" in sec:
            v = as_number(sec["scale"], P("texture", "scale"), problems, line_of(sec, "scale"), positive=True)
            if v is not None:
                tv["scale"] = v
        if "max_size" in sec:
            v = as_int(sec["max_size"], P("texture", "max_size"), problems, line_of(sec, "max_size"),
                       minimum=16, maximum=65536)
            if v is not None:
                tv["max_size"] = v
        upd["texture"] = dataclasses.replace(t, **tv)

    sec = _section(raw, "chessboard", ["square", "image"], prefix, problems)
    if sec:
        cv = {}
        if "square" in sec:
            v = as_number(sec["square"], P("chessboard", "square"), problems, line_of(sec, "square"), positive=True)
            if v is not None:
                cv["square"] = v
        if sec.get("image") is not None:
            v = as_str(sec["image"], P("chessboard", "image"), problems, line_of(sec, "image"))
            if v is not None:
                cv["image"] = (base_dir / v) if base_dir is not None else Path(v)
        upd["chessboard"] = dataclasses.replace(s.chessboard, **cv)

    sec = _section(raw, "metrics", ["pair_samples", "seed"], prefix, problems)
    if "pair_samples" in sec:
        v = as_int(sec["pair_samples"], P("metrics", "pair_samples"), problems, line_of(sec, "pair_samples"),
                   minimum=10)
        if v is not None:
            upd["metrics"] = dataclasses.replace(upd.get("metrics", s.metrics), pair_samples=v)
    if "seed" in sec:
        v = as_int(sec["seed"], P("metrics", "seed"), problems, line_of(sec, "seed"), minimum=0)
        if v is not None:
            upd["metrics"] = dataclasses.replace(upd.get("metrics", s.metrics), seed=v)

    qkeys = [f.name for f in dataclasses.fields(QualitySettings)]
    sec = _section(raw, "quality", qkeys, prefix, problems)
    qv = {}
    for k in qkeys:
        if k in sec:
            v = as_number(sec[k], P("quality", k), problems, line_of(sec, k), positive=True)
            if v is not None:
                qv[k] = v
    if qv:
        upd["quality"] = dataclasses.replace(s.quality, **qv)

    if raw.get("outputs") is not None:
        o, p, ln = raw["outputs"], P("outputs"), line_of(raw, "outputs")
        if not isinstance(o, list) or not o:
            problems.add(p, f"expected a list of output names, got {describe(o)}", ln)
        else:
            names = []
            for i, item in enumerate(o):
                v = as_choice(item, ("all",) + OUTPUTS, f"{p}[{i}]", problems, line_of(o, i) or ln)
                if v:
                    names.extend(OUTPUTS if v == "all" else [v])
            upd["outputs"] = tuple(n for n in OUTPUTS if n in names)
    return dataclasses.replace(s, **upd)


def settings_to_dict(s: Settings) -> dict:
    """Plain, JSON/YAML-ready form of the settings in the YAML layout (for saving and hashing)."""
    return {
        "mesh": {"jump_factor": s.mesh.jump_factor},
        "landmarks": {"grid": list(s.landmarks.grid)},
        "geodesic": {"method": s.geodesic.method, "max_vertices": s.geodesic.max_vertices},
        "interpolation": s.interpolation,
        "refine": s.refine,
        "smacof": {"max_iter": s.smacof.max_iter, "tol": s.smacof.tol},
        "texture": {"pixel_size": s.texture.pixel_size if s.texture.pixel_size is not None else "auto",
                    "scale": s.texture.scale, "max_size": s.texture.max_size},
        "chessboard": {"square": s.chessboard.square,
                       "image": str(s.chessboard.image) if s.chessboard.image else None},
        "metrics": {"pair_samples": s.metrics.pair_samples, "seed": s.metrics.seed},
        "quality": dataclasses.asdict(s.quality),
        "outputs": list(s.outputs),
    }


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
    """
    problems = Problems("<settings>")
    if check_keys(mapping, SETTINGS_KEYS, "", problems):
        s = parse_settings(mapping, problems, base_dir=base_dir, base=base)
    else:
        s = base or Settings()
    problems.raise_if_any()
    return s

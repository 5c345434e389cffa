"""Options of a mesh-file input (``mesh_options:`` of a batch entry, or ``flatscan flatten`` flags)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flatscan.formats.units import UNITS  # the one units table

__all__ = ["MESH_OPTION_KEYS", "UNITS", "MeshOptions", "mesh_options_to_dict", "parse_mesh_options"]

MESH_OPTION_KEYS = ("texture", "units", "landmarks", "nonmanifold", "cut_plane", "orientation", "start_vertex")


@dataclass(frozen=True)
class MeshOptions:
    """Options of the general-mesh pipeline (``mesh_options:`` of a batch entry, or CLI flags).

    Attributes
    ----------
    texture : Path or None
        Texture image overriding the one the file names (relative paths are
        relative to the mesh file).
    units : float
        Metres per file unit (``"mm"`` -> 0.001); the flattening is in metres.
    landmarks : int
        Number of farthest-point landmarks (default 625).
    nonmanifold : {"error", "remove"}
        See :func:`flatscan.core.mesh.checks.clean_mesh`.
    cut_plane : ((nx, ny, nz), offset) or None
        Plane in file coordinates; triangles with ``n . centroid < offset``
        are removed (opens a closed surface).
    orientation : {"x", "uv"}
        ``"x"``: ``s`` along the surface's x axis; ``"uv"``: rotated to the
        mesh's texture layout (needs UVs). See :func:`orient_general`.
    start_vertex : int or None
        File vertex index farthest-point sampling starts from.
    """

    texture: Path | None = None
    units: float = 1.0
    landmarks: int = 625
    nonmanifold: str = "error"
    cut_plane: tuple | None = None
    orientation: str = "x"
    start_vertex: int | None = None


def mesh_options_to_dict(opts: MeshOptions) -> dict:
    """The options as the ``mesh_options:`` mapping of a batch entry (absolute texture path)."""
    return {"texture": str(opts.texture) if opts.texture else None, "units": opts.units,
            "landmarks": opts.landmarks, "nonmanifold": opts.nonmanifold,
            "cut_plane": {"normal": [float(x) for x in opts.cut_plane[0]], "offset": float(opts.cut_plane[1])}
            if opts.cut_plane else None,
            "orientation": opts.orientation, "start_vertex": opts.start_vertex}


def parse_mesh_options(raw=None, *, base_dir: Path | None = None) -> MeshOptions:
    """Validate a mapping of mesh options (all problems reported together).

    Parameters
    ----------
    raw : dict or MeshOptions or None
        Keys of :data:`MESH_OPTION_KEYS`:

        .. code-block:: yaml

            texture: face.png          # override the file's texture
            units: mm                  # m, cm, mm, um, in, ft or metres per unit
            landmarks: 625             # farthest-point landmarks
            nonmanifold: error         # or remove
            cut_plane: {normal: [0, 0, 1], offset: 0.0}   # or [nx, ny, nz, offset]
            orientation: x             # or uv
            start_vertex: null         # file vertex index
    base_dir : Path, optional, keyword-only
        Folder a relative ``texture`` is resolved against (a batch file's
        folder); left relative (to the mesh file) otherwise.

    Returns
    -------
    MeshOptions

    Raises
    ------
    ValueError
        ``mesh_options: ...`` listing every unknown key and invalid value.
    """
    if raw is None:
        return MeshOptions()
    if isinstance(raw, MeshOptions):
        return raw
    if not isinstance(raw, dict):
        raise ValueError(f"mesh_options: expected a mapping, got {type(raw).__name__}")
    problems: list[str] = []
    out: dict = {}
    for k in raw:
        if k not in MESH_OPTION_KEYS:
            problems.append(f"unknown key {k!r} (expected one of {', '.join(MESH_OPTION_KEYS)})")
    if raw.get("texture") is not None:
        t = raw["texture"]
        if not isinstance(t, (str, Path)):
            problems.append(f"texture: expected a file path, got {t!r}")
        else:
            out["texture"] = (base_dir / t) if base_dir is not None else Path(t)
    if raw.get("units") is not None:
        u = raw["units"]
        if isinstance(u, str) and u in UNITS:
            out["units"] = UNITS[u]
        elif isinstance(u, (int, float)) and not isinstance(u, bool) and np.isfinite(u) and u > 0:
            out["units"] = float(u)
        else:
            problems.append(f"units: expected one of {', '.join(UNITS)} or a positive number of metres, got {u!r}")
    if raw.get("landmarks") is not None:
        k = raw["landmarks"]
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 3:
            problems.append(f"landmarks: expected an integer >= 3, got {k!r}")
        else:
            out["landmarks"] = int(k)
    if raw.get("nonmanifold") is not None:
        v = raw["nonmanifold"]
        if v not in ("error", "remove"):
            problems.append(f"nonmanifold: expected 'error' or 'remove', got {v!r}")
        else:
            out["nonmanifold"] = v
    if raw.get("cut_plane") is not None:
        c = raw["cut_plane"]
        try:
            if isinstance(c, dict):
                if set(c) != {"normal", "offset"}:
                    raise ValueError
                nrm, off = c["normal"], c["offset"]
            else:
                *nrm, off = c
            nrm = tuple(float(x) for x in nrm)
            off = float(off)
            if len(nrm) != 3 or not all(np.isfinite(nrm + (off,))) or not any(nrm):
                raise ValueError
            out["cut_plane"] = (nrm, off)
        except (TypeError, ValueError):
            problems.append(f"cut_plane: expected {{normal: [nx, ny, nz], offset: d}} or [nx, ny, nz, d], got {c!r}")
    if raw.get("orientation") is not None:
        v = raw["orientation"]
        if v not in ("x", "uv"):
            problems.append(f"orientation: expected 'x' or 'uv', got {v!r}")
        else:
            out["orientation"] = v
    if raw.get("start_vertex") is not None:
        v = raw["start_vertex"]
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            problems.append(f"start_vertex: expected a vertex index >= 0, got {v!r}")
        else:
            out["start_vertex"] = int(v)
    if problems:
        raise ValueError("mesh_options: " + "; ".join(problems))
    return MeshOptions(**out)

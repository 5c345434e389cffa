"""Options of a mesh-file input (``mesh_options:`` of a batch entry, or ``flatscan flatten`` flags)."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path

from flatscan.config.loader import MarkedDict
from flatscan.config.schema import Problems, describe, describe_list, line_of
from flatscan.config.tree import parse_tree, tree_keys, tree_to_dict
from flatscan.core.units import UNITS  # the one units table

__all__ = ["MESH_OPTION_KEYS", "UNITS", "MeshOptions", "mesh_options_to_dict", "parse_mesh_options",
           "parse_mesh_tree"]


def _finite(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x)


def _units(v, path: str, problems: Problems, line: int) -> float | None:
    """A unit name of :data:`UNITS` or a positive number of metres per file unit."""
    if isinstance(v, str) and v in UNITS:
        return UNITS[v]
    if _finite(v) and v > 0:
        return float(v)
    problems.add(path, f"expected one of {', '.join(UNITS)} or a positive number of metres, got {describe(v)}",
                 line)
    return None


def _cut_plane(v, path: str, problems: Problems, line: int) -> tuple | None:
    """``{normal: [nx, ny, nz], offset: d}`` or ``[nx, ny, nz, d]``, with a non-zero normal."""
    if isinstance(v, dict) and set(v) == {"normal", "offset"}:
        nrm, off = v["normal"], v["offset"]
    elif isinstance(v, (list, tuple)) and len(v) == 4:
        *nrm, off = v
    else:
        nrm, off = None, None
    shaped = isinstance(nrm, (list, tuple)) and len(nrm) == 3
    if not shaped:
        problems.add(path, f"expected {{normal: [nx, ny, nz], offset: d}} or [nx, ny, nz, d], got "
                           f"{describe_list(v)}", line)
        return None
    numbers = ", ".join(describe(x) if not isinstance(x, float) else f"{x:g}" for x in (*nrm, off))
    if not all(_finite(x) for x in (*nrm, off)):
        problems.add(path, f"expected four finite numbers nx, ny, nz, d, got {numbers}", line)
        return None
    if not any(nrm):
        problems.add(path, f"the normal (nx, ny, nz) is zero ({numbers}); it points to the side that is kept",
                     line)
        return None
    return tuple(float(x) for x in nrm), float(off)


def _dump_cut_plane(c):
    return {"normal": [float(x) for x in c[0]], "offset": float(c[1])} if c else None


@dataclass(frozen=True)
class MeshOptions:
    """Options of the general-mesh pipeline (``mesh_options:`` of a batch entry, or CLI flags).

    How many farthest-point landmarks is a setting (``landmarks.count`` of
    :class:`~flatscan.core.settings.Settings`), not an option of the file.

    Parsed like the pipeline settings (:func:`flatscan.config.tree.parse_tree`):
    every problem is one line with its key path and line.

    Attributes
    ----------
    texture : Path or None
        Texture image overriding the one the file names (relative paths are
        relative to the mesh file).
    units : float
        Metres per file unit (``"mm"`` -> 0.001); the flattening is in metres.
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
    units: float = field(default=1.0, metadata={"parse": _units})
    nonmanifold: str = field(default="error", metadata={"choices": ("error", "remove")})
    cut_plane: tuple | None = field(default=None, metadata={"parse": _cut_plane, "dump": _dump_cut_plane})
    orientation: str = field(default="x", metadata={"choices": ("x", "uv")})
    start_vertex: int | None = field(default=None, metadata={"min": 0})


MESH_OPTION_KEYS = tuple(tree_keys(MeshOptions))


def mesh_options_to_dict(opts: MeshOptions) -> dict:
    """The options as the ``mesh_options:`` mapping of a batch entry (absolute texture path)."""
    return tree_to_dict(opts)


def parse_mesh_tree(raw, problems: Problems, *, prefix: str = "mesh_options", line: int = 0,
                    base_dir: Path | None = None) -> MeshOptions:
    """Validate a ``mesh_options:`` mapping into :class:`MeshOptions`, problems into ``problems``.

    Each problem is recorded with its key path (``scans[1].mesh_options.units``)
    and line; see :func:`flatscan.config.tree.parse_tree`.
    """
    if isinstance(raw, dict) and "landmarks" in raw:
        problems.add(f"{prefix}.landmarks", "the farthest-point landmark count is a setting now: give "
                     "`landmarks: {count: N}` beside `mesh_options:` (or in `defaults:`)", line_of(raw, "landmarks"))
        raw = _without(raw, "landmarks")
    return parse_tree(MeshOptions, raw, problems, prefix=prefix, line=line, base_dir=base_dir)


def _without(raw: dict, key: str) -> dict:
    """``raw`` less ``key``, keeping a YAML mapping's lines."""
    out = MarkedDict((k, v) for k, v in raw.items() if k != key)
    out.line = getattr(raw, "line", 0)
    out.lines = dict(getattr(raw, "lines", {}))
    return out


def parse_mesh_options(raw=None, *, base_dir: Path | None = None) -> MeshOptions:
    """Validate a mapping of mesh options (all problems reported together).

    Parameters
    ----------
    raw : dict or MeshOptions or None
        Keys of :data:`MESH_OPTION_KEYS`:

        .. code-block:: yaml

            texture: face.png          # override the file's texture
            units: mm                  # m, cm, mm, um, in, ft or metres per unit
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
        One line per problem, ``mesh_options.KEY: message``, naming every
        unknown key and invalid value.
    """
    if raw is None:
        return MeshOptions()
    if isinstance(raw, MeshOptions):
        return raw
    problems = Problems("mesh_options")
    opts = parse_mesh_tree(raw, problems, base_dir=base_dir)
    if problems:
        raise ValueError("\n".join(f"{p.path}: {p.message}" for p in problems.items))
    return opts

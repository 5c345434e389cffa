"""Length units of input files: the one table, metres per unit.

Used by ``mesh_options: {units: ...}`` (a mesh file's coordinates) and by the
sidecar's ``texture_camera: {units: ...}`` (the translation ``T``).
"""

from __future__ import annotations

__all__ = ["UNITS", "metres_per_unit"]

UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "um": 1e-6, "in": 0.0254, "ft": 0.3048}


def metres_per_unit(name: str) -> float:
    """Metres in one ``name`` (a key of :data:`UNITS`); ValueError listing the names otherwise."""
    try:
        return UNITS[name]
    except (KeyError, TypeError):
        raise ValueError(f"units: expected one of {', '.join(UNITS)}, got {name!r}") from None

"""Closed test surfaces in the package winding (trimesh's outward counter-clockwise faces reversed)."""

from __future__ import annotations

import numpy as np
import trimesh


def _pkg(m) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)[:, [0, 2, 1]]


def cube(subdivisions: int = 2):
    """A unit cube, each face cut into ``2 * 4**subdivisions`` triangles (98 vertices for 2)."""
    m = trimesh.creation.box()
    for _ in range(subdivisions):
        m = m.subdivide()
    return _pkg(m)


def sphere(subdivisions: int = 3):
    """The unit icosphere (642 vertices for 3)."""
    return _pkg(trimesh.creation.icosphere(subdivisions))


def capped_cylinder(sections: int = 48):
    """Radius 0.5, height 2, flat caps meeting the side at a right angle."""
    return _pkg(trimesh.creation.cylinder(0.5, 2.0, sections=sections))


def torus(major: int = 48, minor: int = 16):
    """Genus 1: radii 1 and 0.35."""
    return _pkg(trimesh.creation.torus(1.0, 0.35, major_sections=major, minor_sections=minor))


def euler(V: np.ndarray, F: np.ndarray) -> int:
    e = np.unique(np.sort(np.r_[F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]], axis=1), axis=0)
    return len(np.unique(F)) - len(e) + len(F)

"""atlas_reason / map_reason: when a surface gets an atlas, with the reason it records."""

from __future__ import annotations

import dataclasses

import numpy as np

from flatscan import synthetic
from flatscan.core import Settings, Surface
from flatscan.core.atlas.decide import atlas_reason, genus, map_reason
from tests.core.atlas import shapes


def _with(mode="auto", refine="injective"):
    s = Settings(refine=refine)
    return dataclasses.replace(s, atlas=dataclasses.replace(s.atlas, mode=mode))


def _annulus(r_in: float, n: int = 48):
    """A flat ring of radii r_in and 1 (two boundary loops), package winding."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rings = [np.stack([r * np.cos(a), r * np.sin(a), 0 * a], 1) for r in np.linspace(r_in, 1, 4)]
    V = np.vstack(rings)
    F = []
    for k in range(3):
        for i in range(n):
            p, q = k * n + i, k * n + (i + 1) % n
            F += [[p, q + n, q], [p, p + n, q + n]]
    F = np.array(F)
    from flatscan.core.geometry import signed_areas

    return V, (F if signed_areas(V[:, :2], F).sum() > 0 else F[:, [0, 2, 1]])


def test_closed_and_genus_one_surfaces_are_no_disk():
    V, F = shapes.sphere(2)
    assert atlas_reason(Surface("s", V, F)) == "a closed surface of genus 0 (no boundary): no one disk"
    V, F = shapes.torus()
    assert genus(F, 0) == 1
    assert atlas_reason(Surface("t", V, F)) == "a closed surface of genus 1 (no boundary): no one disk"
    assert atlas_reason(Surface("t", V, F), _with("never")) is None
    assert atlas_reason(Surface("t", V, F), _with(refine="none")).startswith("a closed surface")


def test_the_inner_loop_rule_makes_a_wide_ring_an_atlas_but_not_a_disk_with_a_small_hole():
    V, F = _annulus(0.8)
    why = atlas_reason(Surface("ring", V, F))
    assert why == "2 boundary loops, the longest inner one 80 % of the outer (limit 50 %): a tube or a scene, no one disk"
    assert atlas_reason(Surface("ring", V, F), _with(refine="none")) is None  # the paper's map is kept
    V, F = _annulus(0.2)
    assert atlas_reason(Surface("holed", V, F)) is None


def test_a_disk_with_a_good_map_keeps_it_and_always_means_always():
    cap = synthetic.mesh_sphere_cap(h=0.02)
    s = Surface("cap", cap.V, cap.F)
    assert atlas_reason(s) is None
    assert atlas_reason(s, _with("always")) == "atlas.mode: always"
    from flatscan.core.flatten import flatten

    flat = flatten(s, Settings(), n_landmarks=30)
    assert map_reason(s, flat.ST) is None
    tight = dataclasses.replace(Settings().atlas, disk_max_stretch=1.0)
    assert map_reason(s, flat.ST, dataclasses.replace(Settings(), atlas=tight)).startswith("its one map has L2 stretch")
    folded = flat.ST.copy()
    folded[:, 0] *= -1  # every triangle flipped
    assert map_reason(s, folded).startswith(f"its one map folds {len(cap.F)} triangles")
    assert map_reason(s, folded, _with(refine="none")) is None


def test_a_sphere_with_a_small_hole_is_nearly_closed_a_hemisphere_is_not():
    V, F = shapes.sphere(3)
    c = (V[F].mean(axis=1) @ [0, 0, 1.0])
    why = atlas_reason(Surface("holed", V, F[c < 0.95]))  # a hole round the north pole
    assert why is not None and why.startswith("it holds 12.") and why.endswith("a closed surface with holes, no one disk")
    assert atlas_reason(Surface("half", V, F[c < -0.05])) is None  # a little less than a hemisphere
    assert atlas_reason(Surface("holed", V, F[c < 0.95]), _with(refine="none")) is None

"""Refinement of a flattening beyond the paper: a fold-free (locally injective) map.

:func:`refine_injective` (:mod:`flatscan.refine.injective`) and the cleaned
manifold mesh it runs on (:func:`manifold_mesh`, :func:`boundary_loops`;
:mod:`flatscan.refine.manifold`).
"""

from flatscan.refine.injective import InjectiveResult, refine_injective
from flatscan.refine.manifold import ManifoldMesh, boundary_loops, manifold_mesh

__all__ = ["InjectiveResult", "ManifoldMesh", "boundary_loops", "manifold_mesh", "refine_injective"]

"""Refinement of a flattening beyond the paper: a fold-free (locally injective) map.

:func:`refine_injective` (:mod:`flatscan.core.refine.injective`) and the cleaned
manifold mesh it runs on (:func:`manifold_mesh`, :func:`boundary_loops`;
:mod:`flatscan.core.mesh.manifold`).
"""

from flatscan.core.refine.injective import InjectiveResult, refine_injective
from flatscan.core.mesh.manifold import ManifoldMesh, manifold_mesh
from flatscan.core.mesh.topology import boundary_loops

__all__ = ["InjectiveResult", "ManifoldMesh", "boundary_loops", "manifold_mesh", "refine_injective"]

"""The core: the paper's method on arrays, knowing nothing of files or YAML.

What the other layers use is exported here (imported on first use, see
:mod:`flatscan.core._lazy`). ``flatten`` and ``orient`` share their
submodules' names: import them from :mod:`flatscan.core.flatten` and
:mod:`flatscan.core.orient`.
"""

from flatscan.core._lazy import lazy_exports

_EXPORTS = {
    "available_cores": "flatscan.core._threads",
    "compute_threads": "flatscan.core._threads",
    "Flattening": "flatscan.core.flatten",
    "geodesic_level": "flatscan.core.flatten",
    "GeodesicSolver": "flatscan.core.geodesic",
    "make_solver": "flatscan.core.geodesic",
    "check_mesh": "flatscan.core.geometry",
    "collapsed_triangles": "flatscan.core.geometry",
    "flipped_triangles": "flatscan.core.geometry",
    "signed_areas": "flatscan.core.geometry",
    "surface_area": "flatscan.core.geometry",
    "GridMesh": "flatscan.core.mesh",
    "triangulate_grid": "flatscan.core.mesh",
    "clean_mesh": "flatscan.core.mesh.checks",
    "CleanMesh": "flatscan.core.mesh.report",
    "grid_footprint": "flatscan.core.mesh.triangulate",
    "distortion_summary": "flatscan.core.metrics",
    "pair_sample": "flatscan.core.metrics",
    "sample_pairs_stress": "flatscan.core.metrics",
    "stress1": "flatscan.core.metrics",
    "stress1_pairs": "flatscan.core.metrics",
    "triangle_distortion": "flatscan.core.metrics",
    "CaptureInfo": "flatscan.core.provenance",
    "MeshFileInfo": "flatscan.core.provenance",
    "ChessboardSettings": "flatscan.core.settings",
    "LandmarkSettings": "flatscan.core.settings",
    "MeshSettings": "flatscan.core.settings",
    "MIN_LEVEL_VERTICES": "flatscan.core.settings",
    "OUTPUTS": "flatscan.core.settings",
    "QualitySettings": "flatscan.core.settings",
    "Settings": "flatscan.core.settings",
    "TextureSettings": "flatscan.core.settings",
    "Cleaning": "flatscan.core.surface",
    "Colors": "flatscan.core.surface",
    "Grid": "flatscan.core.surface",
    "Surface": "flatscan.core.surface",
    "chessboard": "flatscan.core.texture",
    "overlay": "flatscan.core.texture",
    "pixel_centers": "flatscan.core.texture",
    "st_to_pixel": "flatscan.core.texture",
    "texcoords": "flatscan.core.texture",
    "sample_image": "flatscan.core.texture.sampling",
    "shade_grid": "flatscan.core.texture.shading",
    "texture_stage": "flatscan.core.texture.stage",
    "TextureImages": "flatscan.core.texture.stage",
    "metres_per_unit": "flatscan.core.units",
    "UNITS": "flatscan.core.units",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

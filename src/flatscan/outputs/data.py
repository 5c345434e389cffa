"""What the output writer needs of one flattened scan: :class:`OutputData`, the same for both inputs.

A front end (range capture or mesh file) fills one :class:`OutputData` from its
flattening and texture stage; :func:`flatscan.outputs.writer.write_outputs`
writes the files the settings ask for from it alone. Nothing here knows which
kind of input the arrays came from, except what the arrays themselves say
(an overlay or an st map may be missing; mesh-file inputs add PLY vertex
properties).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

__all__ = ["OutputData", "fig5_pairs", "grid_landmarks_document", "point_landmarks_document"]


def _check_array(x, name: str, want: str, last: tuple[int, ...] = (), dtype=None) -> np.ndarray:
    """``x`` as an array of ``len(want)`` dimensions ending in ``last`` (``want`` names them: "(n, 3)")."""
    x = np.asarray(x) if dtype is None else np.asarray(x, dtype=dtype)
    ndim = sum(1 for t in want.strip("()").split(",") if t.strip())
    if x.ndim != ndim or (last and x.shape[ndim - len(last):] != last):
        raise ValueError(f"{name}: expected shape {want}, got {x.shape}")
    return x


def _check_rgba(x, name: str) -> np.ndarray:
    x = np.asarray(x)
    if x.ndim != 3 or x.shape[2] != 4 or x.dtype != np.uint8:
        raise ValueError(f"{name}: expected an (h, w, 4) uint8 image, got shape {x.shape} dtype {x.dtype}")
    return x


@dataclass(frozen=True, eq=False)
class OutputData:
    """Everything the outputs of one scan are written from (no file or YAML knowledge).

    Attributes
    ----------
    V : ndarray, shape (n, 3), float64
        Vertex positions written to ``mesh.obj`` / ``mesh.ply``: the scanner
        frame in metres for a range capture, the file's own coordinates and
        units for a mesh file.
    F : ndarray, shape (m, 3), int64
        Triangles in the *file* winding (counter-clockwise seen from the
        front, normals towards the viewer), 0-based into ``V``.
    VT : ndarray, shape (n, 2), float64
        Texture coordinates of every vertex into ``flat_texture.png``, in
        [0, 1], ``v = 0`` at the bottom image row (OBJ convention; see
        :func:`flatscan.core.texture.texcoords`).
    flat_rgba : ndarray, shape (h, w, 4), uint8
        The flat texture (``flat_texture.png``), alpha 0 outside the surface.
    board_rgba : ndarray, shape (h, w, 4), uint8
        The flat chessboard (``flat_chessboard.png``), same size.
    landmarks : mapping
        The ``landmarks.json`` document (JSON-ready; see
        :func:`grid_landmarks_document`, :func:`point_landmarks_document`).
    fig5_geodesic, fig5_flat : ndarray, shape (p,), float64
        Geodesic and flat (s, t) distance of the landmark pairs, metres
        (the paper's Fig. 5; :func:`fig5_pairs`).
    distortion_map : ndarray, shape (H, W), float64
        ``|log(flat area / surface area)|`` per pixel, NaN off the surface:
        in the capture's (row, col) frame for a range capture, in the flat
        texture's frame for a mesh file.
    distortion_label : str
        What ``distortion_map`` shows (colour-bar label).
    distortion_background : ndarray, shape (H, W) or (H, W, 3), float, optional
        Image in [0, 1] drawn in grey under the map.
    overlay : ndarray, shape (H, W, 3), float, optional
        The chessboard mapped back onto the capture or the mesh's texture
        (Section V), in [0, 1]; None when there is nothing to map it onto
        (``chessboard_overlay.png`` is then not written).
    st_map : ndarray, shape (H, W, 2), float64, optional
        ``(s, t)`` metres of every capture / texture pixel, NaN off the
        surface (``st_map.exr``); None when there is none.
    ply_properties : mapping of str to ndarray (n,), optional
        Per-vertex properties of ``mesh.ply`` (mesh-file inputs write one,
        with ``s, t, flat_s, flat_t, source_vertex``); None: no PLY.
    ply_comment : str
        Comment line of ``mesh.ply``.
    chart_ids : ndarray, shape (h, w), uint16, optional
        An atlas only: ``chart + 1`` of every texel of the flat texture, 0
        off the charts (``chart_ids.png``); None: one map, no atlas.
    atlas_seams : ndarray, shape (H, W, 3), float, optional
        An atlas only: the shaded surface with its seams (``atlas_seams.png``).
    """

    V: np.ndarray
    F: np.ndarray
    VT: np.ndarray
    flat_rgba: np.ndarray
    board_rgba: np.ndarray
    landmarks: Mapping
    fig5_geodesic: np.ndarray
    fig5_flat: np.ndarray
    distortion_map: np.ndarray
    distortion_label: str
    distortion_background: np.ndarray | None = None
    overlay: np.ndarray | None = None
    st_map: np.ndarray | None = None
    ply_properties: Mapping[str, np.ndarray] | None = None
    ply_comment: str = ""
    chart_ids: np.ndarray | None = None
    atlas_seams: np.ndarray | None = None

    def __post_init__(self):
        V = _check_array(self.V, "V", "(n, 3)", (3,), np.float64)
        F = _check_array(self.F, "F", "(m, 3)", (3,), np.int64)
        VT = _check_array(self.VT, "VT", "(n, 2)", (2,), np.float64)
        if len(VT) != len(V):
            raise ValueError(f"VT: expected shape ({len(V)}, 2), got {VT.shape}")
        if F.size and (F.min() < 0 or F.max() >= len(V)):
            raise ValueError(f"F: vertex indices outside [0, {len(V)})")
        flat = _check_rgba(self.flat_rgba, "flat_rgba")
        board = _check_rgba(self.board_rgba, "board_rgba")
        if board.shape != flat.shape:
            raise ValueError(f"board_rgba: expected shape {flat.shape}, got {board.shape}")
        g = _check_array(self.fig5_geodesic, "fig5_geodesic", "(p,)", (), np.float64)
        d = _check_array(self.fig5_flat, "fig5_flat", "(p,)", (), np.float64)
        if d.shape != g.shape:
            raise ValueError(f"fig5_flat: expected shape {g.shape}, got {d.shape}")
        dm = _check_array(self.distortion_map, "distortion_map", "(H, W)", (), np.float64)
        if self.overlay is not None:
            _check_array(self.overlay, "overlay", "(H, W, 3)", (3,))
        st = None if self.st_map is None else _check_array(self.st_map, "st_map", "(H, W, 2)", (2,), np.float64)
        if self.chart_ids is not None:
            ids = _check_array(self.chart_ids, "chart_ids", "(h, w)", (), np.uint16)
            if ids.shape != flat.shape[:2]:
                raise ValueError(f"chart_ids: expected shape {flat.shape[:2]}, got {ids.shape}")
        if self.atlas_seams is not None:
            _check_array(self.atlas_seams, "atlas_seams", "(H, W, 3)", (3,))
        if not isinstance(self.landmarks, Mapping):
            raise TypeError(f"landmarks: expected a mapping (the landmarks.json document), "
                            f"got {type(self.landmarks).__name__}")
        ply = None
        if self.ply_properties is not None:
            ply = {str(k): np.asarray(v, np.float64) for k, v in self.ply_properties.items()}
            for k, v in ply.items():
                if v.shape != (len(V),):
                    raise ValueError(f"ply_properties[{k!r}]: expected shape ({len(V)},), got {v.shape}")
        for name, value in (("V", V), ("F", F), ("VT", VT), ("flat_rgba", flat), ("board_rgba", board),
                            ("fig5_geodesic", g), ("fig5_flat", d), ("distortion_map", dm), ("st_map", st),
                            ("ply_properties", ply)):
            object.__setattr__(self, name, value)


def fig5_pairs(D_landmarks: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Geodesic and flat distance of every landmark pair ``i < j`` (Fig. 5's scatter).

    Parameters
    ----------
    D_landmarks : ndarray, shape (k, k), float64
        Landmark-to-landmark geodesic distances, metres.
    X : ndarray, shape (k, 2), float64
        The landmarks' (s, t), metres.

    Returns
    -------
    (delta, d) : two ndarrays, shape (k (k - 1) / 2,), float64
    """
    D = np.asarray(D_landmarks, np.float64)
    X = np.asarray(X, np.float64)
    if D.ndim != 2 or D.shape[0] != D.shape[1] or X.shape != (D.shape[0], 2):
        raise ValueError(f"D_landmarks, X: expected shapes (k, k) and (k, 2), got {D.shape} and {X.shape}")
    iu = np.triu_indices(D.shape[0], 1)
    return D[iu], np.linalg.norm(X[iu[0]] - X[iu[1]], axis=1)


def grid_landmarks_document(grid_shape, node, vertex, pixel, X, node_vertex) -> dict:
    """``landmarks.json`` of grid landmarks (range captures).

    Parameters
    ----------
    grid_shape : (int, int)
        Landmark sub-grid (rows, cols).
    node : ndarray, shape (k, 2), int
        Grid node (i, j) of each landmark.
    vertex : ndarray, shape (k,), int
        Its mesh vertex.
    pixel : ndarray, shape (k, 2), int
        Its (row, col) in the (cropped) capture.
    X : ndarray, shape (k, 2), float64
        Its (s, t), metres.
    node_vertex : ndarray, shape grid_shape, int
        Vertex of every node, -1 where the node has none (missing nodes).
    """
    return {
        "grid": [int(g) for g in grid_shape],
        "frames": "pixel = (row, col) in the (cropped) capture; st = (s, t) metres",
        "landmarks": [
            {"node": [int(i), int(j)], "vertex": int(v), "pixel": [int(r), int(c)], "st": [float(s), float(t)]}
            for (i, j), v, (r, c), (s, t) in zip(np.asarray(node), np.asarray(vertex), np.asarray(pixel),
                                                 np.asarray(X))],
        "missing_nodes": [[int(i), int(j)] for i, j in np.argwhere(np.asarray(node_vertex) < 0)],
    }


def point_landmarks_document(vertex, xyz, X, covering_radius) -> dict:
    """``landmarks.json`` of farthest-point landmarks (mesh files).

    Parameters
    ----------
    vertex : ndarray, shape (k,), int
        Vertex index of each landmark *in the input file*.
    xyz : ndarray, shape (k, 3), float64
        Its position in the file's coordinates and units.
    X : ndarray, shape (k, 2), float64
        Its (s, t), metres.
    covering_radius : sequence of float
        Covering radius after each landmark was added, metres.
    """
    return {
        "frames": "vertex = index in the input file; xyz in the file's units; st = (s, t) metres",
        "covering_radius_m": [float(r) for r in np.asarray(covering_radius, np.float64).ravel()],
        "landmarks": [{"vertex": int(v), "xyz": [float(a) for a in p], "st": [float(s), float(t)]}
                      for v, p, (s, t) in zip(np.asarray(vertex), np.asarray(xyz), np.asarray(X))],
    }

"""Rewrite one flattened frame's outputs in the reference's (s, t) plane, atomically.

A frame folder written by :func:`flatscan.run.process_scan` holds its
flattening in its own plane. Given the frame's motion into the reference
plane (:class:`~flatscan.sequence.align.RigidST`, optionally with a
:class:`~flatscan.sequence.align.Residual`) and the common canvas, this
rewrites every file that holds (s, t):

* ``flat_texture.png`` (and ``flat_chessboard.png``): resampled onto the
  common canvas (one bilinear resampling of the frame's own texture);
* ``st_map.exr``: S, T of every capture pixel mapped into the common plane;
* ``mesh.obj`` (the OBJ of the catalog's ``mesh`` output): ``vt``
  recomputed for the common canvas (the same surface point keeps its texel);
* ``landmarks.json``: ``st`` of each landmark;
* ``metrics.json``: read through the schema
  (:func:`flatscan.outputs.read_metrics`), its ``texture`` replaced by the
  common canvas and its ``sequence`` section
  (:class:`~flatscan.outputs.metrics.SequenceAlignment`) set to the motion and
  the frame's own canvas, written back by :func:`flatscan.outputs.write_metrics`;
* ``residual_st.exr`` (new, when the dense residual is used): its (ds, dt)
  field on the common canvas, so that :func:`read_residual` and
  :func:`~flatscan.sequence.align.reference_to_frame` undo the motion.

The chessboard overlay on the capture is unchanged: it is the same board,
now drawn rotated in the common plane. Every file name is the output
catalog's (:mod:`flatscan.outputs.catalog`).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import cv2
import numpy as np

from flatscan.sequence.align import Residual, RigidST, frame_to_reference, resample_rgba

__all__ = ["rewrite_frame", "read_rgba", "rewrite_obj_texcoords", "read_residual", "RESIDUAL_EXR"]

#: The dense residual of a frame (channels DS, DT: metres on the common canvas of ``metrics.json``'s texture).
RESIDUAL_EXR = "residual_st.exr"


def _file(output: str, suffix: str = "") -> str:
    """The first file of the catalog's ``output`` (ending in ``suffix``)."""
    from flatscan.outputs.catalog import entry

    return next(f for f in entry(output).files if f.endswith(suffix))


def read_rgba(path: str | Path) -> np.ndarray:
    """A PNG as RGBA uint8 (opaque when it has no alpha)."""
    from flatscan.formats.images import read_image

    img = read_image(path)
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGRA)
    elif img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2BGRA)
    if img.dtype != np.uint8:
        img = np.round(img.astype(np.float64) / 257.0).astype(np.uint8)
    return cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)


def rewrite_obj_texcoords(path: Path, own_bounds, new_bounds, to_ref) -> int:
    """Replace the ``vt`` lines of an OBJ: own-canvas texcoords -> (s, t) -> ``to_ref`` -> new canvas.

    Returns the number of ``vt`` lines rewritten.
    """
    from flatscan.outputs import write_text
    from flatscan.core import texcoords

    lines = path.read_text(encoding="utf-8").split("\n")
    idx = [i for i, ln in enumerate(lines) if ln.startswith("vt ")]
    if not idx:
        return 0
    vt = np.array([lines[i].split()[1:3] for i in idx], np.float64)
    s0, t0, s1, t1 = own_bounds
    st = np.stack([s0 + vt[:, 0] * (s1 - s0), t0 + (1.0 - vt[:, 1]) * (t1 - t0)], axis=1)
    new = texcoords(to_ref(st), new_bounds)
    for i, (u, v) in zip(idx, new):
        lines[i] = f"vt {u:.7f} {v:.7f}"
    write_text(path, "\n".join(lines))
    return len(idx)


def read_residual(folder: str | Path) -> Residual | None:
    """The residual of a rewritten frame folder, or None when it has none."""
    from flatscan.formats.images import read_exr_channels

    from flatscan.outputs import read_metrics

    folder = Path(folder)
    if not (folder / RESIDUAL_EXR).is_file():
        return None
    tex = read_metrics(folder).texture
    ch = read_exr_channels(folder / RESIDUAL_EXR, ["DS", "DT"])
    d = np.stack([ch["DS"], ch["DT"]], -1).astype(np.float32)
    return Residual(d=d, bounds=tuple(tex.bounds_st_m), size=tuple(tex.size))


def _rewrite_st_map(path: Path, to_ref) -> None:
    from flatscan.formats.images import read_exr_channels, write_exr

    ch = read_exr_channels(path, ["S", "T"])
    st = np.stack([ch["S"], ch["T"]], axis=-1)
    out = np.full_like(st, np.nan)
    ok = np.isfinite(st).all(axis=-1)
    out[ok] = to_ref(st[ok])
    write_exr(path, {"S": out[..., 0], "T": out[..., 1]})


def _rewrite_json(path: Path, edit) -> None:
    from flatscan.outputs import write_json

    data = json.loads(path.read_text(encoding="utf-8"))
    edit(data)
    write_json(path, data)


def rewrite_frame(folder: str | Path, *, rigid: RigidST, residual: Residual | None, own_bounds, canvas_bounds,
                  canvas_size, aligned_rgba: np.ndarray, own_st: np.ndarray, info: dict) -> list[str]:
    """Rewrite a frame folder in the common plane (see the module docstring); atomic.

    Parameters
    ----------
    folder : path
        The frame's output folder (replaced as a whole, or left untouched on error).
    rigid, residual
        The frame's motion into the reference plane.
    own_bounds : (s0, t0, s1, t1)
        The bounds of the frame's own flat texture (its ``metrics.json``).
    canvas_bounds, canvas_size
        The common canvas.
    aligned_rgba : ndarray, shape (h, w, 4), uint8
        The frame's flat texture resampled onto the canvas.
    own_st : ndarray, shape (h, w, 2), float64
        For each canvas pixel, the (s, t) in the frame's own plane it was sampled at.
    info : dict
        The fields of ``metrics.json``'s ``sequence`` section
        (:class:`~flatscan.outputs.metrics.SequenceAlignment`) but the frame's
        own canvas, which is added from its ``metrics.json``.

    Returns
    -------
    list of str
        The files rewritten.
    """
    from flatscan.formats.images import write_png
    from flatscan.outputs import METRICS_JSON, atomic_output_dir

    folder = Path(folder)
    to_ref = lambda st: frame_to_reference(st, rigid, residual)  # noqa: E731
    texture, board, st_map, landmarks = (_file(n) for n in ("flat_texture", "flat_chessboard", "st_map", "landmarks"))
    done = []
    with atomic_output_dir(folder) as tmp:
        for p in folder.iterdir():
            (shutil.copytree if p.is_dir() else shutil.copy2)(p, tmp / p.name)
        write_png(tmp / texture, aligned_rgba)
        done.append(texture)
        if (tmp / board).is_file():
            write_png(tmp / board, resample_rgba(read_rgba(tmp / board), own_bounds, own_st))
            done.append(board)
        if residual is not None:  # kept so the motion can be undone: own = reference_to_frame(st, rigid, residual)
            from flatscan.formats.images import write_exr

            write_exr(tmp / RESIDUAL_EXR, {"DS": residual.d[..., 0], "DT": residual.d[..., 1]})
            done.append(RESIDUAL_EXR)
        if (tmp / st_map).is_file():
            _rewrite_st_map(tmp / st_map, to_ref)
            done.append(st_map)
        obj = _file("mesh", ".obj")
        if (tmp / obj).is_file() and rewrite_obj_texcoords(tmp / obj, own_bounds, canvas_bounds, to_ref):
            done.append(obj)
        if (tmp / landmarks).is_file():
            def lm(d):
                st = np.array([x["st"] for x in d["landmarks"]], np.float64).reshape(-1, 2)
                for x, y in zip(d["landmarks"], to_ref(st)):
                    x["st"] = [float(y[0]), float(y[1])]
                d["frames"] = d.get("frames", "") + " (st in the sequence reference's plane)"
            _rewrite_json(tmp / landmarks, lm)
            done.append(landmarks)
        if (tmp / METRICS_JSON).is_file():
            _rewrite_metrics(tmp, info, own_bounds, canvas_bounds, canvas_size)
            done.append(METRICS_JSON)
        _refresh_marker(tmp)
    return done


def _rewrite_metrics(folder: Path, info: dict, own_bounds, canvas_bounds, canvas_size) -> None:
    """``metrics.json`` through the schema: the texture on the common canvas, the ``sequence`` section set."""
    from flatscan.outputs import read_metrics, write_metrics
    from flatscan.outputs.metrics import SequenceAlignment

    m = read_metrics(folder)
    info = dict(info, shift_st_m=tuple(float(x) for x in info["shift_st_m"]))
    seq = SequenceAlignment(**info, own_bounds_st_m=tuple(float(x) for x in own_bounds), own_size=m.texture.size)
    tex = dataclasses.replace(m.texture, bounds_st_m=tuple(float(x) for x in canvas_bounds),
                              size=tuple(int(x) for x in canvas_size))
    write_metrics(folder, dataclasses.replace(m, texture=tex, sequence=seq))


def _refresh_marker(folder: Path) -> None:
    """Rewrite the frame's ``run.json`` so that it lists every file, the rewritten and the new ones."""
    from flatscan.outputs.files import RUN_JSON, read_marker, write_marker

    old = read_marker(folder) or {}
    (folder / RUN_JSON).unlink(missing_ok=True)
    keep = {k: v for k, v in old.items() if k not in ("flatscan", "kind", "outputs")}
    write_marker(folder, "scan", **dict(keep, rewritten="in the sequence reference's (s, t) plane"))

"""A capture sequence end to end: flatten every frame, bring all into the reference's (s, t) plane.

:func:`flatten_sequence` runs :func:`flatscan.run.process_scan` on each
frame into ``OUT/<frame>/`` (atomically, as the batch does), then registers
each frame's surface to the reference's and carries the reference's (s, t)
over (:mod:`flatscan.sequence.align3d`; ``register="2d"``: aligns each
frame's flat texture to the reference's, :mod:`flatscan.sequence.align`),
rewrites the frame's ``st_map.exr``, flat texture, mesh ``vt`` and landmarks
in the common plane (:mod:`flatscan.sequence.rewrite`) and writes
``OUT/sequence/`` (:mod:`flatscan.sequence.outputs`).

Documented results
------------------
* Frame status (``alignment.csv``): ``reference``; ``ok``; ``low_ecc`` --
  ECC correlation after alignment below ``min_ecc`` (default
  :data:`MIN_ECC`): the frame is rewritten with its best estimate but left
  out of the mean and median; ``align_failed`` -- too little overlap to align
  (left in its own plane); ``failed`` -- it could not be flattened (its
  error is in the table; its folder of an earlier run is removed when
  flatscan wrote it, never otherwise). The other frames go on.
* The reference failing to flatten stops the run (:class:`SequenceError`):
  there is no plane to bring the others into.
* Frames of different grid sizes (or cameras) are fine: the alignment is in
  metres of (s, t), not in capture pixels; ``grid`` in the table says each size.
* A single frame is its own reference: its (s, t) are unchanged (the
  identity; the flat texture is re-cut to its coverage plus 2 texels),
  ``OUT/sequence/`` holds it as mean and median.
* Without a ``texture.pixel_size`` in the settings, every frame's flat texture
  gets the reference's automatic pixel size, so all share one texel size.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path
from typing import Callable

import numpy as np

from flatscan.config.settings import Settings
from flatscan.outputs.sequence_page import SEQUENCE_DIR
from flatscan.sequence import align as al
from flatscan.sequence.rewrite import read_rgba, rewrite_frame
from flatscan.sequence.transfer import compose_residuals

__all__ = ["flatten_sequence", "frame_inputs", "frame_names", "resolve_reference", "SequenceError", "MIN_ECC", "SEQUENCE_DIR",
           "NEEDED_OUTPUTS", "FRAME_LANDMARKS"]

#: A frame whose ECC correlation with the reference after alignment is below this is ``low_ecc``.
#: Aligned synthetic frames reach > 0.9 and the real Kinect frames ~0.8; an unrelated texture ~0.
MIN_ECC = 0.5
#: With ``register: 3d`` every frame takes the reference's (s, t) where the reference sees it; a frame's own
#: flattening only shapes the rest, and is made with at most this landmark grid (about half the time of
#: the default 25 x 25 on a 27k-vertex frame; the reference keeps the settings' grid).
FRAME_LANDMARKS = (12, 12)
#: Outputs every frame needs for the alignment (added to the settings' list).
NEEDED_OUTPUTS = ("flat_texture", "st_map", "metrics")


class SequenceError(ValueError):
    """The sequence as a whole cannot be made (bad frame list, reference failed)."""


def resolve_reference(reference: int | str, names: list[str]) -> int:
    """Index of the reference frame: an index into ``names`` (negative counts from the end) or a name.

    Raises
    ------
    SequenceError
        Naming the frames when the reference is outside the list.
    """
    n = len(names)
    if isinstance(reference, (int, np.integer)) and not isinstance(reference, bool):
        if not -n <= reference < n:
            raise SequenceError(f"reference: {reference} is outside the {n} frame(s) (0..{n - 1})")
        return int(reference) % n
    if isinstance(reference, str):
        if reference in names:
            return names.index(reference)
        shown = ", ".join(names[:8]) + (" ..." if n > 8 else "")
        raise SequenceError(f"reference: {reference!r} is not one of the frames ({shown})")
    raise SequenceError(f"reference: expected a frame index or name, got {reference!r}")


def frame_names(frames) -> list[str]:
    """The frames' names (a sidecar's ``name``, a folder's name), checked unique and not ``sequence``."""
    names = []
    for fr in frames:
        name = getattr(fr, "name", None) if not isinstance(fr, (str, Path)) else Path(fr).name
        if not name:
            raise SequenceError(f"frames: cannot name frame {fr!r}")
        names.append(str(name))
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise SequenceError(f"frames: names must be unique (repeated: {', '.join(dup)})")
    if SEQUENCE_DIR in names:
        raise SequenceError(f"frames: a frame may not be named {SEQUENCE_DIR!r} (the sequence outputs' folder)")
    return names


def frame_inputs(frames) -> list[Path]:
    """Everything the frames read: each scan folder, its ``scan.yaml``, range and texture files."""
    from flatscan.sources.range.sidecar import read_sidecar

    inputs = []
    for fr in frames:
        if isinstance(fr, (str, Path)) or hasattr(fr, "__fspath__"):
            inputs.append(Path(fr))
            try:
                fr = read_sidecar(Path(fr))
            except (ValueError, OSError):  # an unreadable sidecar is the frame's error to report
                continue
        inputs += [Path(p) for p in (getattr(fr, "path", None), getattr(fr, "range", None),
                                     getattr(fr, "texture", None)) if p is not None]
    return inputs


def _remove_own(folder: Path) -> None:
    """Remove ``folder`` only when flatscan wrote it (its marker, nothing added) or it is empty."""
    from flatscan.outputs.files import foreign_files, read_marker

    if folder.is_symlink() or not folder.is_dir():
        return
    if not any(folder.iterdir()):
        folder.rmdir()
        return
    marker = read_marker(folder)
    if marker is not None and not foreign_files(folder, marker):
        shutil.rmtree(folder, ignore_errors=True)


def _flatten(frame, name: str, out: Path, settings: Settings) -> tuple[dict | None, str]:
    """Flatten one frame into ``out/name`` atomically (with flatscan's marker); (summary, '') or (None, error)."""
    from flatscan.errors import ScanError
    from flatscan.outputs.files import atomic_output_dir, write_marker
    from flatscan.run import process_scan

    try:
        with atomic_output_dir(out / name) as tmp:
            summary = process_scan(frame, tmp, settings)
            write_marker(tmp, "scan", command="sequence", frame=name, input=str(getattr(frame, "path", frame)))
            return summary, ""
    except ScanError as exc:
        err = f"{exc.stage}: {exc.cause}"
    except (ValueError, OSError) as exc:
        err = f"{type(exc).__name__}: {exc}"
    _remove_own(out / name)  # no stale result of an earlier run; never a folder flatscan did not write
    return None, err


def _mark_root(out: Path, names: list[str], ref: int, status: str, **more) -> None:
    from flatscan.outputs.files import write_marker

    write_marker(out, "sequence", command="sequence", status=status, frames=names, reference=names[ref], **more)


def _own_texture(folder: Path) -> tuple[np.ndarray, tuple]:
    from flatscan.outputs import read_metrics
    from flatscan.outputs.catalog import entry

    tex = read_metrics(folder).texture
    return read_rgba(folder / entry("flat_texture").files[0]), tuple(float(x) for x in tex.bounds_st_m)


def _work_canvas(ref_bounds, ref_size, all_bounds) -> tuple[tuple, tuple]:
    """The reference's pixel grid extended to hold every frame turned by any angle about the origin."""
    s0, t0, s1, t1 = ref_bounds
    h, w = ref_size
    p = (s1 - s0) / w
    R = max(math.hypot(a, b) for bd in all_bounds for a in bd[0::2] for b in bd[1::2]) + 4 * p
    kl, kt = max(0, math.ceil((s0 + R) / p)), max(0, math.ceil((t0 + R) / p))
    kr, kb = max(0, math.ceil((R - s1) / p)), max(0, math.ceil((R - t1) / p))
    return (s0 - kl * p, t0 - kt * p, s1 + kr * p, t1 + kb * p), (h + kt + kb, w + kl + kr)


def _ecc(a: np.ndarray, b: np.ndarray) -> float:
    ga, ma = al.gray_and_mask(a)
    gb, mb = al.gray_and_mask(b)
    return al.masked_ecc(ga, gb, ma & mb)


def _align(ref_c, img, own_bounds, bounds, size, centers, opts, solid=None) -> dict:
    """Align one frame on the work canvas: motion, resampled texture and the ECC figures.

    ``solid`` is the frame's 3D alignment (:class:`~flatscan.sequence.align3d.Aligned3D`): its
    motion of the plane replaces the 2D search, and the 2D residual, if any, comes after it.
    """
    placed = al.resample_rgba(img, own_bounds, centers)
    if solid is None:
        fit = al.align_rigid(ref_c, placed)
        rigid, base, init = al.rigid_from_warp(fit.warp, bounds, size), None, fit.initial_angle_deg
        sample = lambda st: al.resample_rgba(img, own_bounds, st)  # noqa: E731
    else:  # the colours sampled once, from the capture (not from the frame's own flat texture)
        rigid, base, init = solid.rigid, solid.residual, None
        sample = lambda st: solid.frame.texture_at(st, own_bounds, img.shape[:2])  # noqa: E731
    own_st = al.reference_to_frame(centers, rigid, base)
    aligned = sample(own_st)
    rec = dict(rigid=rigid, residual=base, aligned=aligned, own_st=own_st, initial_angle_deg=init,
               ecc_before=_ecc(ref_c, placed), ecc_rigid=_ecc(ref_c, aligned))
    rec["ecc_after"] = rec["ecc_rigid"]
    if opts["residual"]:
        res = al.residual_flow(ref_c, aligned, bounds, sigma=opts["residual_sigma"], max_px=opts["residual_max_px"])
        full = res if base is None else compose_residuals(res, base)
        st2 = al.reference_to_frame(centers, rigid, full)
        warped = sample(st2)
        e2 = _ecc(ref_c, warped)
        mag = np.linalg.norm(res.d, axis=-1) / ((bounds[2] - bounds[0]) / size[1])
        covered = (ref_c[..., 3] > 127) & (warped[..., 3] > 127)
        rec["residual_flow_mean_px"] = float(mag[covered].mean()) if covered.any() else 0.0
        rec["residual_flow_max_px"] = float(mag[covered].max()) if covered.any() else 0.0
        if e2 >= rec["ecc_rigid"]:  # the residual is kept only when it helps
            rec.update(residual=full, aligned=warped, own_st=st2, ecc_after=e2)
    return rec


def _crop_box(textures, pad: int = 2) -> tuple[slice, slice]:
    cov = np.any([t[..., 3] > 127 for t in textures], axis=0)
    r, c = np.nonzero(cov)
    h, w = cov.shape
    return (slice(max(0, r.min() - pad), min(h, r.max() + 1 + pad)),
            slice(max(0, c.min() - pad), min(w, c.max() + 1 + pad)))


def _frame_settings(settings: Settings) -> Settings:
    """The settings of the frames after the reference with ``register: 3d``: at most
    :data:`FRAME_LANDMARKS` landmarks (their own flattening only shapes what the reference does not see)."""
    grid = tuple(min(int(g), int(m)) for g, m in zip(settings.landmarks.grid, FRAME_LANDMARKS))
    return dataclasses.replace(settings, landmarks=dataclasses.replace(settings.landmarks, grid=grid))


def _settings_for_frames(settings: Settings) -> Settings:
    outs = tuple(dict.fromkeys(tuple(settings.outputs) + NEEDED_OUTPUTS))
    return dataclasses.replace(settings, outputs=outs)


def flatten_sequence(frames, out_dir: str | Path, settings: Settings = Settings(), *, reference: int | str = 0,
                     residual: bool = True, residual_sigma: float = 4.0, residual_max_px: float = 3.0,
                     min_ecc: float = MIN_ECC, fps: float = 5.0, register: str = "3d", poses=None,
                     progress: Callable[[str], None] | None = None, key: str | None = None) -> dict:
    """Flatten a capture sequence into one (s, t) plane (see the module docstring).

    Parameters
    ----------
    frames : sequence of Sidecar or path
        The frames in order: validated sidecars (named) or scan folders
        (named after the folder).
    out_dir : path
        ``OUT``: frames go to ``OUT/<name>/``, the sequence to ``OUT/sequence/``.
    settings : Settings
        Pipeline settings for every frame (``flat_texture``, ``st_map`` and
        ``metrics`` are always written).
    reference : int or str, keyword-only
        Index or name of the reference frame (default the first).
    residual : bool, keyword-only
        Add the dense DIS residual after the rigid alignment (kept per frame
        only when it raises the ECC correlation).
    residual_sigma, residual_max_px : float, keyword-only
        Smoothing (canvas pixels) and bound of the residual.
    min_ecc : float, keyword-only
        Frames below this ECC correlation after alignment are ``low_ecc``.
    fps : float, keyword-only
        Frame rate of ``aligned.mp4``.
    register : {"3d", "2d"}, keyword-only
        ``"3d"``: each frame's surface is registered to the reference's
        (:mod:`flatscan.sequence.register`) and takes the reference's (s, t)
        through the 3D correspondence (:mod:`flatscan.sequence.transfer`);
        the frames after the reference are flattened with at most
        :data:`FRAME_LANDMARKS` landmarks;
        ``"2d"``: the flat textures are aligned by a rigid motion of the
        plane (:func:`flatscan.sequence.align.align_rigid`), as before.
    poses : path, optional, keyword-only
        A Stanford ``.conf`` file placing the frames (the views of a
        multi-view capture) in one world frame
        (:mod:`flatscan.sequence.poses`): ICP starts from them.
    progress : callable, optional, keyword-only
        Called with a short message as each frame starts and ends.
    key : str, optional, keyword-only
        A resume key (a batch's :func:`flatscan.batch.resume.sequence_key`),
        stored in ``OUT/run.json`` with whether every frame made the mean
        (``complete``), so that a rerun can tell the result is current.

    Returns
    -------
    dict
        ``rows`` (one per frame, :data:`flatscan.sequence.outputs.CSV_COLUMNS`
        plus ``folder``), ``reference``, ``canvas`` and ``outputs``.

    Raises
    ------
    SequenceError
        No frames, repeated names, a reference outside the list, or a
        reference that fails to flatten.
    """
    frames = list(frames)
    if not frames:
        raise SequenceError("frames: expected at least one frame")
    if not (0.0 <= min_ecc <= 1.0):
        raise SequenceError(f"min_ecc: expected a number in [0, 1], got {min_ecc!r}")
    if not fps > 0:
        raise SequenceError(f"fps: expected a positive number, got {fps!r}")
    names = frame_names(frames)
    ref = resolve_reference(reference, names)
    if register not in ("3d", "2d"):
        raise SequenceError(f"register: expected '3d' or '2d', got {register!r}")
    known = None
    if poses is not None:
        from flatscan.sequence.poses import PosesError, frame_poses, read_conf

        if register != "3d":
            raise SequenceError("poses: known poses need register: 3d")
        try:
            known = frame_poses(read_conf(poses), frames, names, ref, source=str(poses))
        except PosesError as exc:
            raise SequenceError(str(exc)) from None
    from flatscan.outputs.files import check_output_target

    out = check_output_target(out_dir, frame_inputs(frames), kind="sequence", what="out_dir")
    out.mkdir(parents=True, exist_ok=True)
    _mark_root(out, names, ref, "running")  # a run stopped half-way may be rerun into the same folder
    say = progress or (lambda msg: None)
    opts = dict(residual=residual, residual_sigma=residual_sigma, residual_max_px=residual_max_px, register=register,
                poses=known)

    settings = _settings_for_frames(settings)
    order = [ref] + [i for i in range(len(frames)) if i != ref]
    rows = [dict(frame=n, status="", in_mean=False, error="") for n in names]
    for i in order:
        say(f"flatten {names[i]}")
        summ, err = _flatten(frames[i], names[i], out, settings)
        if summ is None:
            if i == ref:
                raise SequenceError(f"reference frame {names[i]!r} failed to flatten: {err}")
            rows[i].update(status="failed", error=err)
            continue
        rows[i].update(flat_size="x".join(map(str, summ.get("flat_texture_size", []))), folder=str(out / names[i]))
        if i == ref and settings.texture.pixel_size is None:  # one texel size for the whole sequence
            from flatscan.outputs import read_metrics

            p = read_metrics(out / names[i]).texture.pixel_size_m
            settings = dataclasses.replace(settings, texture=dataclasses.replace(settings.texture, pixel_size=p))
        if i == ref and register == "3d":
            settings = _frame_settings(settings)
    result = _align_all(out, names, ref, rows, opts, min_ecc, fps, say, frames=frames, settings=settings)
    complete = all(r["in_mean"] for r in result["rows"])
    # lists every file below OUT: a rerun may replace them, none else
    _mark_root(out, names, ref, "done", **({} if key is None else {"key": key, "complete": complete}))
    return result


def _align_all(out: Path, names, ref, rows, opts, min_ecc, fps, say, *, frames, settings) -> dict:
    from flatscan.outputs import read_metrics

    from flatscan.sequence import align3d

    own = {i: _own_texture(out / names[i]) for i, r in enumerate(rows) if r["status"] != "failed"}
    for i in own:
        grid = read_metrics(out / names[i]).grid.capture.grid
        rows[i]["grid"] = "x".join(map(str, grid))
    ref_img, ref_bounds = own[ref]
    bounds, size = _work_canvas(ref_bounds, ref_img.shape[:2], [b for _, b in own.values()])
    centers = al.canvas_centers(bounds, size)
    ref_c = al.resample_rgba(ref_img, ref_bounds, centers)
    recs = {ref: dict(rigid=al.RigidST(), residual=None, aligned=ref_c, own_st=centers, ecc_before=1.0,
                      ecc_rigid=1.0, ecc_after=1.0, initial_angle_deg=0.0)}
    rows[ref].update(status="reference", in_mean=True)
    ref_fs, solids = (None, {}) if opts["register"] != "3d" else align3d.align_frames(
        frames, [out / n for n in names], ref, list(own), bounds, size, jump_factor=settings.mesh.jump_factor,
        poses=opts["poses"], say=say)
    for i in own:
        if i == ref:
            continue
        say(f"align {names[i]}")
        try:
            if isinstance(solids.get(i), str):
                raise ValueError(solids[i])
            recs[i] = _align(ref_c, own[i][0], own[i][1], bounds, size, centers, opts, solids.get(i))
            recs[i]["solid"] = solids.get(i)
        except ValueError as exc:
            rows[i].update(status="align_failed", error=str(exc))
            continue
        ok = recs[i]["ecc_after"] >= min_ecc
        rows[i].update(status="ok" if ok else "low_ecc", in_mean=ok)
        if not ok:
            rows[i]["error"] = f"ECC correlation {recs[i]['ecc_after']:.3f} after alignment is below {min_ecc:g}"
    rs, cs = _crop_box([r["aligned"] for r in recs.values()])
    s0, t0, s1, _ = bounds
    p = (s1 - s0) / size[1]
    cb = (s0 + cs.start * p, t0 + rs.start * p, s0 + cs.stop * p, t0 + rs.stop * p)
    csize = (rs.stop - rs.start, cs.stop - cs.start)
    for i, rec in recs.items():
        rg = rec["rigid"]
        rows[i].update(angle_deg=rg.angle_deg, shift_s_m=rg.shift[0], shift_t_m=rg.shift[1],
                       **{k: rec.get(k) for k in ("initial_angle_deg", "ecc_before", "ecc_rigid", "ecc_after",
                                                   "residual_flow_mean_px", "residual_flow_max_px")},
                       **align3d.motion_fields(rec.get("solid")))
        rec["aligned"] = rec["aligned"][rs, cs]
        if rec.get("solid") is not None:
            rec["distance_map"] = rec["solid"].distance_map[rs, cs]
        info = {"reference": names[ref], "angle_deg": rg.angle_deg, "shift_st_m": list(rg.shift),
                "residual": rec["residual"] is not None, "status": rows[i]["status"],
                "ecc_before": rec["ecc_before"], "ecc_after": rec["ecc_after"],
                "rule": "st_ref = R(angle) st_own + shift (+ dense residual when residual is true)"}
        res = rec["residual"]
        if res is not None:  # the part on the common canvas (beyond it no frame is covered)
            res = al.Residual(d=np.ascontiguousarray(res.d[rs, cs]), bounds=cb, size=csize)
        rewrite_frame(out / names[i], rigid=rg, residual=res, own_bounds=own[i][1], canvas_bounds=cb,
                      canvas_size=csize, aligned_rgba=rec["aligned"], own_st=rec["own_st"][rs, cs], info=info)
    from flatscan.sequence.write import write_sequence_dir

    surface = None if ref_fs is None else align3d.sequence_surface(
        ref_fs, [recs[i]["solid"] for i in sorted(recs) if i != ref and rows[i]["in_mean"]], cb)
    outputs = write_sequence_dir(out / SEQUENCE_DIR, names, ref, rows, recs, cb, csize, fps=fps, min_ecc=min_ecc,
                                 surface=surface)
    return {"rows": rows, "reference": names[ref], "canvas": {"bounds_st_m": list(cb), "size": list(csize),
                                                               "pixel_size_m": p}, "outputs": outputs}

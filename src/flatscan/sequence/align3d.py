"""A frame brought into the reference's (s, t) plane through 3D: register the surfaces, transfer (s, t).

:func:`read_frame_surface` reads a flattened frame back as arrays (its
surface, own (s, t) per vertex from its ``st_map.exr``, colour image and
points per pixel); :func:`align_frame_3d` registers it to the reference
(:mod:`flatscan.sequence.register`), gives its vertices the reference's
(s, t) (:mod:`flatscan.sequence.transfer`) and returns the motion of the
flat plane in the form the sequence rewrites every output through
(``st_own = rigid^-1(st_ref + d(st_ref))``), with the registration's
residual per canvas texel.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flatscan.sequence.register import (
    Registration, Rigid3, Target, coarse_from_features, register_surface, target, vertex_normals,
)
from flatscan.sequence.transform import Residual, RigidST

__all__ = ["FrameSurface", "Aligned3D", "read_frame_surface", "align_frame_3d", "SMOOTH"]

#: The smoothness weight of the transferred (s, t)'s misfit (:func:`flatscan.sequence.transfer.extend_st`)
#: per unit of (ICP RMS / median edge)^2, the range noise against the sampling (at most 16): it evens out the
#: jitter that depth noise gives the closest points. The Biwi Kinect frames (0.63 mm RMS on 1.6 mm edges,
#: a weight of about 3): ECC after alignment 0.9912 with none, 0.9952 with 4, 0.9944 with 16; the
#: noise-free synthetic head (0.004 mm) gets ~0 (a weight of 4 there lowered its ECC 0.988-0.992 -> 0.979-0.988).
SMOOTH = 20.0


@dataclass(frozen=True, eq=False)
class FrameSurface:
    """A flattened frame as arrays.

    Attributes
    ----------
    V : ndarray, shape (n, 3), float64
        x/y/z metres, the frame's camera frame.
    F : ndarray, shape (m, 3), int64
        Triangles (the package winding).
    own_st : ndarray, shape (n, 2), float64
        The frame's own flattening at each vertex, metres (NaN where none).
    image : ndarray, shape (H, W, 3), uint8
        The capture's colour on its (row, col) grid.
    xyz : ndarray, shape (H, W, 3), float64
        The surface point of each pixel, NaN where invalid.
    vertex_rc : ndarray, shape (n, 2), float64
        The capture pixel ``(row, col)`` of each vertex.
    texture : ndarray, shape (H, W, 3), float32
        The capture's colour in [0, 1].
    texture_mask : ndarray, shape (H, W), bool
        Pixels whose colour is known.
    """

    V: np.ndarray
    F: np.ndarray
    own_st: np.ndarray
    image: np.ndarray
    xyz: np.ndarray
    vertex_rc: np.ndarray
    texture: np.ndarray
    texture_mask: np.ndarray

    def texture_at(self, own_st: np.ndarray, own_bounds, own_size) -> np.ndarray:
        """The capture's colour at points of the frame's own (s, t) plane, as RGBA uint8 (one resampling).

        The capture pixel of each point comes from the frame's own flattening
        drawn on its own flat texture's grid (``own_bounds``, ``own_size``),
        interpolated there bilinearly (a smooth map of positions); the colour
        is then sampled once from the capture
        (:func:`flatscan.core.texture.sampling.sample_image`), as the
        frame's own flat texture was -- so an aligned frame is as sharp as
        its own flat texture, not resampled from it a second time.

        Parameters
        ----------
        own_st : ndarray, shape (h, w, 2), float64
            Where to sample, the frame's own (s, t) metres (NaN: nothing).
        own_bounds, own_size
            The frame's own flat texture canvas.
        """
        from scipy.ndimage import map_coordinates

        from flatscan.core.texture.raster import rasterize, st_to_pixel
        from flatscan.core.texture.sampling import sample_image

        ok = np.isfinite(self.own_st).all(1)
        Fk = self.F[ok[self.F].all(1)]
        r = rasterize(np.where(ok[:, None], self.own_st, 0.0), Fk, self.vertex_rc, bounds=tuple(own_bounds),
                      size=tuple(own_size))
        pix = st_to_pixel(np.nan_to_num(own_st, nan=-1e9), own_bounds, own_size).reshape(-1, 2).T
        rc = np.stack([map_coordinates(r.values[..., k], pix, order=1, mode="constant", cval=np.nan)
                       for k in range(2)], -1)
        rgb = sample_image(self.texture, rc, mask=self.texture_mask)
        good = np.isfinite(rgb).all(-1) & np.isfinite(own_st.reshape(-1, 2)).all(-1)
        out = np.zeros((rc.shape[0], 4), np.uint8)
        out[good, :3] = np.round(np.clip(rgb[good], 0, 1) * 255).astype(np.uint8)
        out[good, 3] = 255
        return out.reshape(own_st.shape[:2] + (4,))


@dataclass(frozen=True, eq=False)
class Aligned3D:
    """The result of :func:`align_frame_3d`.

    Attributes
    ----------
    registration : Registration
        Frame -> reference in 3D.
    rigid : RigidST
        The 2D rigid part of the own -> reference map of (s, t).
    residual : Residual
        The rest of it, on the reference canvas.
    matched : float
        Share of the frame's vertices that found a reference point (the overlap).
    distance_map : ndarray, shape (h, w), float32
        The frame's distance to the reference surface after registration at
        each canvas texel, metres (NaN where unmatched or not covered).
    frame : FrameSurface
        The frame (its capture's colour, for :meth:`FrameSurface.texture_at`).
    V : ndarray, shape (n, 3), float64
        The frame's vertices carried into the reference's camera frame.
    st : ndarray, shape (n, 2), float64
        Their (s, t) in the reference's plane (NaN where the frame's own flattening has none).
    on_reference : ndarray, shape (n,), bool
        The vertices that took the reference's (s, t) (the others lie beyond what it sees).
    """

    registration: Registration
    rigid: RigidST
    residual: Residual
    matched: float
    distance_map: np.ndarray
    frame: FrameSurface
    V: np.ndarray
    st: np.ndarray
    on_reference: np.ndarray


def read_frame_surface(frame, folder: str | Path, *, jump_factor: float = 5.0) -> FrameSurface:
    """Read a frame's capture again (its sidecar or scan folder) and its own (s, t) from ``folder/st_map.exr``.

    Raises
    ------
    ValueError
        When the st_map's grid is not the capture's.
    """
    from flatscan.formats.images import read_exr_channels
    from flatscan.sources import RangeSource, surface_from_capture

    cap = (frame if isinstance(frame, RangeSource) else RangeSource(frame)).read()
    surf = surface_from_capture(cap, jump_factor=jump_factor)
    path = Path(folder) / "st_map.exr"
    ch = read_exr_channels(path, ["S", "T"])
    st = np.stack([ch["S"], ch["T"]], -1).astype(np.float64)
    if st.shape[:2] != cap.shape:
        raise ValueError(f"{path}: grid {st.shape[:2]} is not the capture's {cap.shape}")
    rc = surf.grid.vertex_pixel
    xyz = np.where(cap.mask[..., None], cap.points, np.nan)
    img = np.clip(np.round(np.asarray(cap.texture) * 255), 0, 255).astype(np.uint8)
    tmask = cap.mask if cap.texture_mask is None else (cap.mask & cap.texture_mask)
    return FrameSurface(V=np.asarray(surf.V, np.float64), F=np.asarray(surf.F, np.int64), own_st=st[rc[:, 0], rc[:, 1]],
                        image=img, xyz=xyz, vertex_rc=rc.astype(np.float64), texture=np.asarray(cap.texture),
                        texture_mask=tmask)


def _best(regs: list[Registration]) -> Registration:
    """The smallest residual among the registrations resting on at least 0.8 of the largest overlap."""
    most = max(r.inlier_fraction for r in regs)
    return min((r for r in regs if r.inlier_fraction >= 0.8 * most), key=lambda r: r.rms_m)


def align_frame_3d(ref: FrameSurface, frame: FrameSurface, bounds, size, *, init: Rigid3 | None = None,
                   max_angle_deg: float = 45.0, ref_target: Target | None = None, onto=None,
                   agree: float = 3.0, neighbour: Rigid3 | None = None) -> Aligned3D:
    """Register ``frame`` to ``ref`` in 3D and carry the reference's (s, t) over (see the module docstring).

    Parameters
    ----------
    ref, frame : FrameSurface
    bounds, size
        The reference canvas (:mod:`flatscan.sequence.transform`).
    init : Rigid3, optional, keyword-only
        A known pose of the frame in the reference's frame (a multi-view
        capture's): ICP starts there instead of from features and centroids.
    max_angle_deg : float, keyword-only
        The normal test of a match.
    ref_target : Target, optional, keyword-only
        :func:`~flatscan.sequence.register.target` of the reference's surface, when made already.
    onto : (Target, ndarray), optional, keyword-only
        A surface beyond the reference and its (s, t) per vertex (n, 2): :func:`align_frames`
        passes the union of what the frames done before see beyond the reference. A frame vertex the
        reference does not see takes the (s, t) of its closest point there (same tests) when that
        agrees, within ``agree`` edge lengths of the reference, with the (s, t) the frame's own
        flattening continues to: a part two frames see beyond the reference then gets one (s, t),
        while a part their own flattenings place differently (a thin bridge, as a neck under the
        chin) keeps each frame's own shape rather than being torn between the two.
    agree : float, keyword-only
    neighbour : Rigid3, optional, keyword-only
        The motion of the frame next to this one towards the reference (registered before): a
        second start, which holds where a turn is too large for the features alone.

    ICP starts from ``init``, else from SIFT matches (:func:`coarse_from_features`) and from
    ``neighbour``; from the centroids too when no fit converged resting on at least 70 % of the
    frame. The fit kept has the smallest residual among those resting on at least 0.8 of the
    largest overlap.

    Raises
    ------
    ValueError
        Too little overlap to register or to fit the plane's motion.
    """
    from flatscan.core.texture.raster import rasterize
    from flatscan.sequence import transfer as tr

    tg = target(ref.V, ref.F) if ref_target is None else ref_target
    regs = []
    starts = [(init, "given")] if init is not None else [
        (coarse_from_features(ref.image, ref.xyz, frame.image, frame.xyz), "features"), (neighbour, "neighbour")]
    for start, label in starts:
        if start is None:
            continue
        try:
            regs.append(register_surface(frame.V, frame.F, tg, init=start, coarse=label))
        except ValueError:
            pass
    if not any(r.converged and r.inlier_fraction >= 0.7 for r in regs):
        try:
            regs.append(register_surface(frame.V, frame.F, tg))
        except ValueError:
            if not regs:
                raise
    reg = _best(regs)
    X = reg.motion.apply(frame.V)
    NX = reg.motion.rotate(vertex_normals(frame.V, frame.F))
    gate = max(4.0 * reg.rms_m, 2.0 * _edge(ref))
    smooth = min(16.0, SMOOTH * (reg.rms_m / _edge(frame)) ** 2)
    m = tr.closest_points(X, NX, ref.V, ref.F, max_dist=gate, max_angle_deg=max_angle_deg, boundary=tg.boundary,
                          tree=tg.tree)
    st = tr.transfer_st(m, ref.F, ref.own_st)
    dist = np.where(np.isfinite(st).all(1), np.abs(m.distance), np.nan)
    on_ref = np.isfinite(st).all(1)
    if (np.isfinite(st).all(1) & np.isfinite(frame.own_st).all(1)).sum() < 16:
        raise ValueError(f"too little overlap to carry (s, t) over ({int(np.isfinite(st).all(1).sum())} matched "
                         "vertices)")
    st_all, rigid = tr.extend_st(frame.F, frame.own_st, st, smooth=smooth)
    if onto is not None:  # beyond the reference: the frames done before, where they agree with this one
        on, on_st = onto
        m2 = tr.closest_points(X, NX, on.V, on.F, max_dist=gate, max_angle_deg=max_angle_deg, boundary=on.boundary,
                               tree=on.tree)
        st2 = tr.transfer_st(m2, on.F, on_st)
        extra = ~np.isfinite(st).all(1) & np.isfinite(st2).all(1) & np.isfinite(st_all).all(1)
        extra[extra] = np.linalg.norm(st2[extra] - st_all[extra], axis=1) < agree * _edge(ref)
        if extra.any():
            st[extra] = st2[extra]
            dist[extra] = np.abs(m2.distance[extra])
            st_all, rigid = tr.extend_st(frame.F, frame.own_st, st, smooth=smooth)
    matched = np.isfinite(st).all(1) & np.isfinite(frame.own_st).all(1)
    residual, _ = tr.residual_on_canvas(frame.F, frame.own_st, st_all, rigid, bounds, size)
    ok = np.isfinite(st_all).all(1)
    dist = np.where(matched, dist, np.nan)
    Fk = frame.F[ok[frame.F].all(1)]
    attrs = np.column_stack([np.nan_to_num(dist, nan=0.0), matched.astype(np.float64)])
    r = rasterize(np.where(ok[:, None], st_all, 0.0), Fk, attrs, bounds=tuple(bounds), size=tuple(size))
    dmap = np.where(r.coverage & (r.values[..., 1] > 0.999), r.values[..., 0], np.nan).astype(np.float32)
    return Aligned3D(registration=reg, rigid=rigid, residual=residual, matched=float(matched.mean()), distance_map=dmap,
                     frame=frame, V=X, st=st_all, on_reference=on_ref)


def motion_fields(solid: Aligned3D | None) -> dict:
    """The ``alignment.csv`` fields of a frame's 3D registration (empty without one)."""
    if solid is None:
        return {}
    reg = solid.registration
    mo = reg.motion
    ax = mo.axis
    return dict(rot_angle_deg=mo.angle_deg, rot_axis_x=float(ax[0]), rot_axis_y=float(ax[1]), rot_axis_z=float(ax[2]),
                tx_m=float(mo.t[0]), ty_m=float(mo.t[1]), tz_m=float(mo.t[2]), icp_rms_mm=reg.rms_m * 1e3,
                icp_inliers=reg.inlier_fraction, matched=solid.matched, coarse=reg.coarse)


def align_frames(frames, folders, ref: int, indices, bounds, size, *, jump_factor: float = 5.0, poses=None,
                 say=lambda msg: None) -> dict:
    """:func:`align_frame_3d` for each frame index in ``indices`` against ``frames[ref]``.

    Parameters
    ----------
    frames : list
        The sequence's frames (sidecars or scan folders).
    folders : list of Path
        Their flattened output folders (each with ``st_map.exr``).
    poses : dict of int to Rigid3, optional, keyword-only
        Known poses in the reference's frame (frame -> reference).

    Returns
    -------
    (FrameSurface, dict)
        The reference, and index -> :class:`Aligned3D` or the error message (str) of a frame that
        could not be aligned.
    """
    from flatscan.sequence.union import union_surface

    ref_fs = read_frame_surface(frames[ref], folders[ref], jump_factor=jump_factor)
    tg = target(ref_fs.V, ref_fs.F)
    gate = 2.0 * _edge(ref_fs)
    beyond, onto, out = [], None, {}
    for i in sorted((i for i in indices if i != ref), key=lambda i: (abs(i - ref), i)):  # nearest frames first
        say(f"register {Path(folders[i]).name}")
        try:
            fs = read_frame_surface(frames[i], folders[i], jump_factor=jump_factor)
            side = [j for j in out if not isinstance(out[j], str) and (j - ref) * (i - ref) > 0]
            near = min(side, key=lambda j: abs(i - j)) if side else None
            out[i] = align_frame_3d(ref_fs, fs, bounds, size, init=None if poses is None else poses.get(i),
                                    ref_target=tg, onto=onto,
                                    neighbour=None if near is None else out[near].registration.motion)
        except (ValueError, np.linalg.LinAlgError) as exc:
            out[i] = f"3D registration: {exc}"
            continue
        a = out[i]
        if (~a.on_reference).sum() >= 3:  # what this frame sees beyond the reference, for the next ones
            beyond.append((a.V, fs.F, np.where(a.on_reference[:, None], np.nan, a.st)))
            V, F, ST = union_surface(beyond, gate=gate)
            onto = (target(V, F), ST) if len(F) else None
    return ref_fs, {i: out[i] for i in sorted(out)}


def _edge(fs: FrameSurface) -> float:
    """The median edge length of a frame's surface, metres."""
    return float(np.median(np.linalg.norm(fs.V[fs.F[:, 0]] - fs.V[fs.F[:, 1]], axis=1)))


def sequence_surface(ref: FrameSurface, solids, bounds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference and the registered frames as one surface (:func:`flatscan.sequence.union.union_surface`).

    Returns ``(V, F, VT)`` for an OBJ: x/y/z metres in the reference's camera frame, triangles wound
    towards the camera (as ``mesh.obj``), texture coordinates into the common canvas ``bounds``.
    """
    from flatscan.core.texture.raster import texcoords
    from flatscan.sequence.union import union_surface

    parts = [(ref.V, ref.F, ref.own_st)] + [(s.V, s.frame.F, s.st) for s in solids]
    V, F, ST = union_surface(parts, gate=2.0 * _edge(ref))
    return V, F[:, [0, 2, 1]], texcoords(ST, tuple(bounds))

"""Known poses of the views of a multi-view capture: Stanford's ``.conf`` files.

The Stanford 3D Scanning Repository ships each object's range scans with a
``.conf`` file (written by scanalyze) that places every scan in one world
frame, one line per scan::

    camera 0.0 0.0 0.0 0.0 0.0 0.0 1.0
    bmesh bun000.ply 0 0 0 0 0 0 1
    bmesh bun045.ply -0.0520211 -0.000383981 -0.0109223 0.00548449 -0.294635 -0.0038555 0.955586

``bmesh FILE tx ty tz qi qj qk qr`` (``mesh`` too): the scan's points go to
the world by ``x_world = R(q) x + t``, ``q`` a unit quaternion with its real
part last. :func:`read_conf` reads them; :func:`frame_poses` gives each frame
of a sequence its motion into the reference's frame,
``pose_ref^-1 o pose_frame``, which starts its ICP
(:func:`flatscan.sequence.align3d.align_frame_3d`).

A frame is matched to a line by its range file's name (a sidecar's
``range:``), else its name, else its folder's name.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flatscan.sequence.register import Rigid3

__all__ = ["read_conf", "frame_poses", "PosesError"]


class PosesError(ValueError):
    """A ``.conf`` file that cannot be read, or frames it does not place (the message names the file)."""


def read_conf(path: str | Path) -> dict[str, Rigid3]:
    """The scans of a Stanford ``.conf`` file: file name -> pose (scan -> world).

    Raises
    ------
    PosesError
        Naming the file and line of a malformed entry, or a file without any.
    """
    from scipy.spatial.transform import Rotation

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PosesError(f"{path}: cannot read the poses file ({exc})") from None
    out = {}
    for k, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts or parts[0] not in ("bmesh", "mesh"):
            continue
        try:
            if len(parts) != 9:
                raise ValueError(f"expected 'bmesh FILE tx ty tz qi qj qk qr', got {len(parts) - 1} fields")
            t = np.array([float(x) for x in parts[2:5]])
            q = np.array([float(x) for x in parts[5:9]])
            if not np.isfinite(t).all() or not np.isfinite(q).all() or not 0.9 < np.linalg.norm(q) < 1.1:
                raise ValueError("expected finite numbers and a unit quaternion")
        except ValueError as exc:
            raise PosesError(f"{path}:{k}: {exc}") from None
        out[parts[1]] = Rigid3(Rotation.from_quat(q / np.linalg.norm(q)).as_matrix(), t)
    if not out:
        raise PosesError(f"{path}: no 'bmesh FILE tx ty tz qi qj qk qr' line")
    return out


def _keys(frame, name: str) -> list[str]:
    keys = []
    rng = getattr(frame, "range", None)
    if rng is not None:
        keys.append(Path(rng).name)
    keys.append(name)
    p = getattr(frame, "path", None) or (frame if isinstance(frame, (str, Path)) else None)
    if p is not None:
        keys.append(Path(p).name)
    return keys


def frame_poses(poses: dict[str, Rigid3], frames, names: list[str], ref: int, source: str = "poses") -> dict:
    """Each frame's motion into the reference's frame (index -> Rigid3), from the poses of ``read_conf``.

    Raises
    ------
    PosesError
        Naming the frames the poses do not place.
    """
    found, missing = {}, []
    for i, (fr, name) in enumerate(zip(frames, names)):
        key = next((k for k in _keys(fr, name) if k in poses), None)
        if key is None:
            missing.append(name)
        else:
            found[i] = poses[key]
    if missing:
        raise PosesError(f"{source}: no pose for frame(s) {', '.join(missing)} (entries: "
                         f"{', '.join(sorted(poses)[:8])}{' ...' if len(poses) > 8 else ''})")
    inv = found[ref].inverse()
    return {i: inv.compose(p) for i, p in found.items() if i != ref}

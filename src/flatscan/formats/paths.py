"""Files a mesh file names (``mtllib``, ``map_Kd``, a PLY's ``TextureFile``) kept inside its folder.

The rule of the sidecars (:mod:`flatscan.sources.range.sidecar`): a name with
``..``, an absolute path, or a symbolic link whose target lies outside the
mesh file's folder is refused, unless the caller allows outside paths (a
batch config's ``allow_outside_paths: true``, ``flatscan flatten
--allow-outside-paths``). A mesh downloaded from anywhere can otherwise make
flatscan read ``/etc/passwd`` as a material library or render
``../private.png`` into a flat texture.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["OUTSIDE_HINT", "InputRefused", "named_file", "local_name"]


class InputRefused(ValueError):
    """An input file flatscan will not read as given: a name leading out of its folder, a FIFO or folder where
    a file belongs, a mesh naming several textures. ``flatscan flatten`` exits 2 for it (the user's call to
    change), not 1 (a scan that failed)."""

#: What a refusal advises.
OUTSIDE_HINT = ("copy the file beside the mesh, or allow it with `allow_outside_paths: true` in the batch "
                "config (flatscan flatten --allow-outside-paths)")


def named_file(folder: Path, name: str, *, what: str, where: str, allow_outside: bool = False) -> Path:
    """The file ``name`` a mesh file in ``folder`` refers to, refused when it leads out of ``folder``.

    Parameters
    ----------
    folder : Path
        The mesh file's folder; relative names resolve here.
    name : str
        The name as written in the file.
    what : str
        The statement, for the message (``"mtllib"``, ``"map_Kd"``).
    where : str
        The file and line that names it (``"mesh.obj:3"``).
    allow_outside : bool, keyword-only
        Accept a name that leaves ``folder``.

    Returns
    -------
    Path
        ``folder / name`` (not resolved: a missing file is the caller's to report).

    Raises
    ------
    ValueError
        ``where: what NAME leads outside the mesh's folder FOLDER (it resolves to REAL); HINT``.
    """
    p = Path(folder) / name
    if not allow_outside:
        real, root = os.path.realpath(p), os.path.realpath(folder)
        if os.path.commonpath([real, root]) != root:
            raise InputRefused(f"{where}: {what} {name} leads outside the mesh's folder {folder} "
                             f"(it resolves to {real}); {OUTSIDE_HINT}")
    return p


def local_name(folder: Path, name: str, notes: list[str] | None = None) -> str:
    """``name`` as a file beside a mesh exported elsewhere: Windows separators, or only its base name.

    Exporters on Windows write ``textures\\skin.png`` or ``C:\\Users\\...\\skin.png``. The
    backslashes become ``/``; a name that is not found but whose base name is a file in ``folder``
    is taken as that file (trimesh and MeshLab do the same), with a note. An absolute POSIX path
    stays as it is, for :func:`named_file` to refuse.
    """
    unix = name.replace("\\", "/") if "\\" in name else name
    if (Path(folder) / unix).is_file() or unix.startswith("/"):
        return unix
    base = unix.rsplit("/", 1)[-1]
    if base != unix and (Path(folder) / base).is_file():
        if notes is not None:
            notes.append(f"{name} taken as {base} beside the mesh (a path of the machine it was exported on)")
        return base
    return unix

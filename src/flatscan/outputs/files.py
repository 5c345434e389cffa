"""Output folders that appear complete or not at all, and never replace what flatscan did not write.

Rule (README, "Where results go"): flatscan writes a result folder beside
its final place and swaps it in only when complete, and it replaces only a
folder that it wrote itself -- one holding flatscan's ``run.json`` marker
(:func:`write_marker`, :func:`read_marker`), or an empty folder. An existing
file, a populated folder of anything else, and an output that is, lies
inside or holds one of the inputs are refused before anything is computed
(:func:`check_output_target`) and again at the moment of replacement
(:func:`atomic_output_dir`).
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterable

from flatscan.formats.atomic import write_text
from flatscan.outputs.tmpnames import NAME_MAX, TMP_PREFIX, make_tmp_dir, name_too_long, tmp_stem  # noqa: F401


__all__ = ["atomic_output_dir", "remove_stale", "write_json", "write_text", "write_marker", "read_marker",
           "check_output_target", "disk_full_message", "list_outputs", "foreign_files", "OutputTargetError", "RUN_JSON", "TMP_PREFIX",
           "BATCH_ROOT_FILES", "NAME_MAX", "tmp_stem"]

RUN_JSON = "run.json"
KINDS = ("scan", "batch", "compare", "sequence")
# What a batch writes into its output root beside the scans' folders: a root without a marker
# (written before roots had one) is recognised as flatscan's when it holds only these.
BATCH_ROOT_FILES = frozenset({"summary.csv", "summary.json", "flatscan.log", "report.html", ".flatscan.lock",
                              RUN_JSON})
_MAX_MARKER_BYTES = 64 << 20


class OutputTargetError(ValueError):
    """An output folder names a place that flatscan must not write or replace."""


# --- the run.json marker ---------------------------------------------------------------------------

def write_marker(folder: str | Path, kind: str, **fields: Any) -> Path:
    """Write ``folder/run.json`` marking the folder as a flatscan output of ``kind``.

    Parameters
    ----------
    folder : path
        The (temporary) output folder.
    kind : {"scan", "batch", "compare", "sequence"}
        What the folder holds: one scan's outputs, a batch root, a comparison,
        a capture sequence's root (``OUT/<frame>/`` and ``OUT/sequence/``).
    **fields
        Further JSON-serialisable entries (inputs, settings, seconds ...).

    Returns
    -------
    Path
        The marker file.
    """
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    from flatscan import __version__

    folder = Path(folder)
    fields.setdefault("outputs", list_outputs(folder))
    path = folder / RUN_JSON
    write_json(path, {"flatscan": __version__, "kind": kind, **fields})
    return path


def list_outputs(folder: str | Path) -> list[dict]:
    """Every file below ``folder``: ``{"path": relative POSIX path, "bytes": size}``, sorted."""
    root = Path(folder)
    return [{"path": p.relative_to(root).as_posix(), "bytes": p.stat().st_size}
            for p in sorted(root.rglob("*")) if p.is_file()]


# Files flatscan adds to an output folder after listing its outputs in run.json.
_LATE_FILES = frozenset({RUN_JSON, "config.yaml", "report.html"})


def foreign_files(folder: str | Path, marker: dict) -> list[str]:
    """Files in a flatscan output folder that its marker does not list (a user's additions).

    A marker without an ``outputs`` list (older versions) lists nothing to check against: [].
    """
    listed = marker.get("outputs")
    if not isinstance(listed, list):
        return []
    names = {o.get("path") for o in listed if isinstance(o, dict)} | _LATE_FILES
    root = Path(folder)
    return [rel for rel in (p.relative_to(root).as_posix() for p in sorted(root.rglob("*"))
                            if p.is_file() or p.is_symlink()) if rel not in names]


def read_marker(folder: str | Path) -> dict | None:
    """The marker of a folder flatscan wrote (its ``run.json``), or None.

    A ``run.json`` counts only when it is a regular file holding a JSON object
    with a ``"flatscan"`` entry (the version that wrote it); its ``"kind"``
    defaults to ``"scan"`` (a batch's scan folders carry no kind).
    """
    path = Path(folder) / RUN_JSON
    try:
        if path.is_symlink() or not path.is_file() or path.stat().st_size > _MAX_MARKER_BYTES:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or "flatscan" not in data:
        return None
    data.setdefault("kind", "scan")
    return data


# --- may this place be written? --------------------------------------------------------------------

def _describe_entries(folder: Path, limit: int = 4) -> str:
    names = sorted(p.name + ("/" if p.is_dir() else "") for p in folder.iterdir())
    shown = ", ".join(names[:limit]) + (f" and {len(names) - limit} more" if len(names) > limit else "")
    return f"{len(names)} entr{'y' if len(names) == 1 else 'ies'} ({shown})"


def _batch_root_without_marker(folder: Path) -> bool:
    """A batch root without a marker: only a batch's own files, marked scan folders and empty folders."""
    ours = False  # at least one thing only a batch writes: its log, lock, summary or a marked scan folder
    for p in folder.iterdir():
        if p.name in BATCH_ROOT_FILES and p.is_file() and not p.is_symlink():
            ours = ours or p.name != "report.html"
        elif p.name.startswith(TMP_PREFIX):
            continue
        elif p.is_dir() and not p.is_symlink() and read_marker(p) is not None:
            ours = True
        elif not (p.is_dir() and not p.is_symlink() and not any(p.iterdir())):
            return False
    return ours


def _refuse_existing(out: Path, kind: str, label: str) -> None:
    """Raise unless ``out`` (resolved) is absent, an empty folder or flatscan's output of ``kind``."""
    if not os.path.lexists(out):
        for parent in out.parents:
            if os.path.lexists(parent):
                if not parent.is_dir():
                    raise OutputTargetError(f"{label}: {parent} is a file, not a folder; nothing was written")
                break
        return
    if not out.is_dir():
        raise OutputTargetError(
            f"{label}: is an existing file; flatscan writes a folder there and replaces only a folder "
            f"it wrote itself (one holding its {RUN_JSON}); nothing was written")
    if not any(out.iterdir()):
        return
    marker = read_marker(out)
    if marker is None:
        if kind == "batch" and _batch_root_without_marker(out):
            return
        raise OutputTargetError(
            f"{label}: is a folder that flatscan did not write (no flatscan {RUN_JSON}), holding "
            f"{_describe_entries(out)}; flatscan replaces only a folder it wrote itself: name a new or "
            f"empty folder; nothing was written")
    if marker["kind"] != kind:
        raise OutputTargetError(
            f"{label}: holds a flatscan {marker['kind']} output ({RUN_JSON}), not a {kind} output; "
            f"name another folder; nothing was written")
    _refuse_foreign(out, marker, label, "nothing was written", nested=kind == "sequence")


def _nested_ok(root: Path, rel: str) -> bool:
    """``rel`` lies in a left-over ``.tmp-`` folder or a sub-folder of ``root`` that flatscan wrote whole."""
    top = rel.split("/", 1)[0]
    sub = root / top
    if "/" not in rel or sub.is_symlink() or not sub.is_dir():
        return False
    if top.startswith(TMP_PREFIX):
        return True
    marker = read_marker(sub)
    return marker is not None and not foreign_files(sub, marker)


def _refuse_foreign(out: Path, marker: dict, label: str, tail: str, *, nested: bool = False) -> None:
    extra = foreign_files(out, marker)
    if nested:  # a sequence root grows marked frame folders as it runs (an interrupted run's included)
        extra = [rel for rel in extra if not _nested_ok(out, rel)]
    if extra:
        shown = ", ".join(extra[:4]) + (f" and {len(extra) - 4} more" if len(extra) > 4 else "")
        raise OutputTargetError(
            f"{label}: is a flatscan output, but holds {len(extra)} file{'s' if len(extra) != 1 else ''} flatscan "
            f"did not write ({shown}); move them or name another folder; {tail}")


def _inside(a: Path, b: Path) -> bool:
    """``a`` is ``b`` or lies below it (both resolved)."""
    return a == b or b in a.parents


def check_output_target(out: str | Path, inputs: Iterable[str | Path] = (), *, kind: str = "scan",
                        what: str = "--out") -> Path:
    """Refuse an output place that flatscan must not write; return it resolved.

    Parameters
    ----------
    out : path
        The output folder (``--out`` or a batch's ``out:``).
    inputs : iterable of paths
        Everything the run reads: scan folders, sidecar-referenced range and
        texture files, mesh files, texture images.
    kind : {"scan", "batch", "compare", "sequence"}
        The output being written. A scan or compare output replaces ``out``
        as a whole; a batch writes ``out/<scan>/`` folders and summary files;
        a sequence writes ``out/<frame>/`` and ``out/sequence/`` folders (each
        marked) and its root's ``run.json``.
    what : str
        How the message names ``out`` (``"--out"``, ``"config.yaml:3: out:"`` ...).

    Raises
    ------
    OutputTargetError
        (a ValueError) naming ``out`` and what is there: an existing file; a
        populated folder without flatscan's ``run.json``; flatscan's output of
        another kind; an input that ``out`` is, lies inside or holds; for a
        scan or compare output, the current folder or one holding it.
    """
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    given = str(out)
    out = Path(out).resolve()
    label = f"{what} {given}" if given == str(out) else f"{what} {given} ({out})"
    if name_too_long(out.name):
        raise OutputTargetError(f"{what}: {name_too_long(out.name)}; nothing was written")
    inputs = [(raw, Path(raw).resolve()) for raw in inputs]
    for raw, src in inputs:
        if out == src:
            raise OutputTargetError(f"{label}: is the input {raw}; nothing was written")
    for raw, src in inputs:
        if _inside(out, src):
            raise OutputTargetError(f"{label}: lies inside the input {raw}; nothing was written")
        if _inside(src, out):
            raise OutputTargetError(f"{label}: holds the input {raw}; nothing was written")
    if kind != "batch":
        cwd = Path.cwd().resolve()
        if _inside(cwd, out):
            here = "is the current folder" if cwd == out else "holds the current folder"
            raise OutputTargetError(f"{label}: {here}, which flatscan cannot replace; name a folder to write, "
                                    f"e.g. {what} flat; nothing was written")
    _refuse_existing(out, kind, label)
    return out


def disk_full_message(exc: BaseException, where: str | Path) -> str | None:
    """A plain message when ``exc`` (or its cause) is a full disk, else None.

    Recognises ``ENOSPC``/``EDQUOT`` and numpy's short-write message
    (``"4728 requested and 0 written"``), which carries no errno.
    """
    seen = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        full = (isinstance(e, OSError) and e.errno in (errno.ENOSPC, errno.EDQUOT)) or bool(
            re.search(r"\d+ requested and \d+ written", str(e)))
        if full:
            where = Path(where)
            probe = next((p for p in (where, *where.parents) if p.exists()), Path("."))
            try:
                free = shutil.disk_usage(probe).free
                left = f"{free / 1e6:.1f} MB free"
            except OSError:
                left = "free space unknown"
            return (f"the disk is full: no space left on the device holding {where} ({left} once the partial "
                    f"result was removed); "
                    f"free some space and run again (any previous result there is unchanged)")
        cause = getattr(e, "cause", None)
        e = e.__cause__ or e.__context__ or (cause if isinstance(cause, BaseException) else None)
    return None


# --- atomic folders ------------------------------------------------------------------------------------

def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(a))


def _replaceable(final: Path) -> None:
    """At the moment of replacement: ``final`` must be an empty folder or carry flatscan's marker."""
    if not final.is_dir() or final.is_symlink():
        raise OutputTargetError(f"{final}: is an existing file, not a folder flatscan wrote; left untouched")
    if not any(final.iterdir()):
        return
    marker = read_marker(final)
    if marker is None:
        raise OutputTargetError(f"{final}: is a folder that flatscan did not write (no flatscan {RUN_JSON}), "
                                f"holding {_describe_entries(final)}; left untouched")
    _refuse_foreign(final, marker, str(final), "left untouched")


@contextmanager
def atomic_output_dir(final: str | Path, *, replace: bool = True):
    """Yield a fresh temporary folder beside ``final``; move it into place on success.

    On any exception (including ``KeyboardInterrupt``) the temporary folder is
    removed and an existing ``final`` is left untouched. The old result stays
    in place until the new one is complete, then the two are swapped in one
    step where the system allows. An existing ``final`` is replaced only when
    it is an empty folder or one flatscan wrote (its ``run.json`` marker,
    :func:`read_marker`); anything else raises :class:`OutputTargetError`
    before and after the work. A folder left by a killed process keeps the
    ``.tmp-`` prefix, so it is never mistaken for a result and is cleaned by
    :func:`remove_stale`.
    """
    final = Path(final).resolve()
    if not final.name:
        raise OutputTargetError(f"{final}: cannot be replaced (the root of the file system)")
    if os.path.lexists(final):
        if not replace:
            raise FileExistsError(f"{final}: already exists")
        _replaceable(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = make_tmp_dir(final, OutputTargetError)
    try:
        yield tmp
        from flatscan.formats.atomic import _umask

        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700
        if os.path.lexists(final):
            if not replace:
                raise FileExistsError(f"{final}: already exists")
            _replaceable(final)
            if _exchange(tmp, final):  # tmp now holds the old result
                shutil.rmtree(tmp, ignore_errors=True)
                return
            old = final.with_name(f"{TMP_PREFIX}{tmp_stem(final.name)}.old.{os.getpid()}")
            os.replace(final, old)
            os.replace(tmp, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def remove_stale(root: str | Path) -> list[Path]:
    """Remove temporary folders left in ``root`` by killed runs; return them.

    An old result set aside during a non-atomic swap (``.tmp-NAME.old.PID``)
    whose ``NAME`` is missing is put back instead: the run died between the
    two renames, and the old result is the only one.
    """
    root = Path(root)
    gone = []
    if root.is_dir():
        for p in root.iterdir():
            if p.name.startswith(TMP_PREFIX) and p.is_dir():
                m = re.fullmatch(re.escape(TMP_PREFIX) + r"(.+)\.old\.\d+", p.name)
                if m and not os.path.lexists(root / m.group(1)):
                    os.replace(p, root / m.group(1))
                    continue
                shutil.rmtree(p, ignore_errors=True)
                gone.append(p)
    return gone


def write_json(path: str | Path, data: Any) -> None:
    """Write JSON atomically (NaN/inf written as null)."""
    text = json.dumps(_clean(data), indent=2, sort_keys=False)
    write_text(path, text + "\n")


def _clean(x):
    import math

    import numpy as np

    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, Path):
        return str(x)
    return x

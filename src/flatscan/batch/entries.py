"""The scan list of a batch config: entries -> matched paths -> validated sources (:class:`ScanJob`).

Each ``scans:`` entry is a folder, a glob, a sidecar file or a mesh file, with
optional per-scan overrides. Range captures get their ``scan.yaml`` (or inline
``sidecar:``) merged with the entry's sidecar keys and validated by
:func:`flatscan.sources.range.sidecar.parse_sidecar`; a problem is reported in
the file whose keys it is about. Mesh files get their ``mesh_options:``
parsed like the settings (:func:`flatscan.config.mesh_options.parse_mesh_tree`).
Names are checked to be unique, usable folder names.
"""

from __future__ import annotations

import glob
import os
import re
from pathlib import Path
from typing import Any

from flatscan.config.loader import MarkedDict, YamlError, load_yaml
from flatscan.config.mesh_options import MESH_OPTION_KEYS, parse_mesh_tree
from flatscan.config.schema import Problem, Problems, as_str, check_keys, describe, line_of
from flatscan.config.settings import SETTINGS_KEYS, Settings, merge_mappings, parse_settings
from flatscan.batch.sources import ScanJob, ScanSource
from flatscan.sources import MeshSource
from flatscan.sources import MESH_SUFFIXES
from flatscan.sources.range import sidecar_keys
from flatscan.sources.range.sidecar import KEYS as SIDECAR_KEYS
from flatscan.sources import SIDECAR_NAME, parse_sidecar
from flatscan.storage import StorageError, is_url, join_url, local_path, url_of

__all__ = ["ENTRY_KEYS", "RESERVED_NAMES", "resolve_jobs", "abspath", "bad_path_chars"]

# Files the batch writes in the output root: no scan may take these names.
RESERVED_NAMES = ("summary.csv", "summary.json", "flatscan.log")
_GLOB_CHARS = re.compile(r"[*?\[]")


def _entry_keys() -> list[str]:
    extra = [k for k in sidecar_keys.EXTRA_KEYS if k not in SIDECAR_KEYS]
    return ["path", "sidecar", "mesh_options", *SIDECAR_KEYS, *extra, *SETTINGS_KEYS]


ENTRY_KEYS = _entry_keys()


# --- helpers ---------------------------------------------------------------------------------------

_SEG = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _segments(path: str) -> list:
    return [m.group(1) if m.group(1) is not None else int(m.group(2)) for m in _SEG.finditer(path)]


def _find(tree: Any, segs: list) -> tuple[int, int]:
    """How many leading steps of ``segs`` exist in ``tree``, and the line of the last of them."""
    node, line, depth = tree, getattr(tree, "line", 0), 0
    for s in segs:
        if isinstance(node, dict) and s in node:
            line = line_of(node, s) or line
            node = node[s]
        elif isinstance(node, list) and isinstance(s, int) and 0 <= s < len(node):
            line = line_of(node, s) or line
            node = node[s]
        else:
            break
        depth += 1
    return depth, line


def _prefixed(prefix: str, path: str) -> str:
    if not prefix:
        return path
    if not path:
        return prefix
    return prefix + path if path.startswith("[") else f"{prefix}.{path}"


def abspath(p: str | Path) -> Path:
    return Path(os.path.abspath(p))


def bad_path_chars(s: str) -> bool:
    return any(ord(c) < 32 for c in s)


def _matches(pattern: str, base_dir: Path, out_root: Path) -> tuple[list[Path], list[Path]]:
    """Scan folders, sidecar files and mesh files a glob matches; and the matches inside ``out_root``."""
    full = os.path.join(str(base_dir), os.path.expanduser(pattern))
    found, in_out = [], []
    for m in sorted(glob.glob(full)):
        p = abspath(m)
        if p == out_root or out_root in p.parents:
            in_out.append(p)  # the output root may sit among the scans: never a scan
            continue
        if p.is_dir() or (p.is_file() and p.suffix.lower() in (".yaml", ".yml", *MESH_SUFFIXES)):
            found.append(p)  # folders, sidecar files or mesh files
    return found, in_out


# --- the scan list ----------------------------------------------------------------------------------

def _scan_entries(raw: Any, problems: Problems, line: int):
    """Yield ``(index, entry mapping or None, path string, line)`` for valid-looking entries."""
    if not isinstance(raw, list):
        problems.add("scans", f"expected a list of scan folders (or mappings with `path:`), got {describe(raw)}",
                     line)
        return
    if not raw:
        problems.add("scans", "expected at least one scan folder", line)
        return
    for i, item in enumerate(raw):
        p, ln = f"scans[{i}]", line_of(raw, i) or line
        if isinstance(item, str):
            yield i, None, item, ln
            continue
        if not isinstance(item, dict):
            problems.add(p, f"expected a scan folder (string) or a mapping with `path:`, got {describe(item)}",
                         ln)
            continue
        if "sequence" in item:  # a capture sequence: flatscan.sequence.config.parse_sequence_jobs
            continue
        ok = check_keys(item, ENTRY_KEYS, p, problems, required=["path"], line=ln)
        if not ok or "path" not in item:
            continue
        ln = getattr(item, "line", 0) or ln
        path = as_str(item["path"], f"{p}.path", problems, line_of(item, "path"))
        if path is not None:
            yield i, item, path, ln


def _resolve_paths(i: int, item: dict | None, path: str, base_dir: Path, out_root: Path,
                   problems: Problems, ln: int, storage_options: dict | None = None) -> list[Path]:
    pp = f"scans[{i}]" if item is None else f"scans[{i}].path"
    pln = line_of(item, "path") if item is not None else ln
    if bad_path_chars(path):
        problems.add(pp, f"control characters in the path {path!r}", pln)
        return []
    path = local_path(path)
    if not is_url(path) and url_of(base_dir) is not None and not os.path.isabs(os.path.expanduser(path)):
        path = join_url(url_of(base_dir), path)  # a config fetched from a URL: relative to its URL
    if is_url(path):  # object storage: listed once, sidecars fetched into the local mirror
        from flatscan.batch.remote import stage_entry

        try:
            found, in_out = stage_entry(path, storage_options or {}, out_root, MESH_SUFFIXES)
        except StorageError as exc:
            problems.add(pp, str(exc), pln)
            return []
        if not found and in_out:
            problems.add(pp, f"{path!r} matches only {_count(in_out, 'path')} inside the output root "
                             f"{url_of(out_root)} ({in_out[0]} ...), which the batch never reads as scans; "
                             "move `out:` away from the scans or narrow the glob", pln)
        elif not found:
            problems.add(pp, f"{path!r} matches no scan folder, sidecar or mesh file" if _GLOB_CHARS.search(path)
                         else f"{path!r} does not exist", pln)
        return found
    try:
        if _GLOB_CHARS.search(path):
            found, in_out = _matches(path, base_dir, out_root)
            if not found and in_out:
                problems.add(pp, f"{path!r} matches only {_count(in_out, 'path')} inside the output root "
                                 f"{out_root} ({in_out[0].name} ...), which the batch never reads as scans; "
                                 "move `out:` away from the scans or narrow the glob", pln)
            elif not found:
                problems.add(pp, f"{path!r} matches no scan folder (looked in {base_dir})", pln)
            return found
        p = abspath(base_dir / os.path.expanduser(path))
        if not p.exists():
            problems.add(pp, f"{path!r} does not exist (looked for {p})", pln)
            return []
        return [p]
    except OSError as exc:
        problems.add(pp, f"cannot look up {path!r}: {exc.strerror or exc}", pln)
        return []


def _overrides(item: dict | None) -> MarkedDict:
    """The entry's sidecar keys, as a mapping that keeps their lines."""
    out = MarkedDict()
    out.line, out.lines = getattr(item, "line", 0), {}
    if item is None:
        return out
    keys = [k for k in item if k in SIDECAR_KEYS or k in sidecar_keys.EXTRA_KEYS]
    for k in keys:
        out[k] = item[k]
        out.lines[k] = line_of(item, k)
    return out


_PINHOLE = ("fx", "fy", "cx", "cy")


def _switches_camera_model(base: Any, over: Any) -> bool:
    """Whether a camera override is of the other model (pinhole vs pixel_pitch) than the sidecar's."""
    if not isinstance(base, dict) or not isinstance(over, dict):
        return False
    pin = lambda m: any(k in m for k in _PINHOLE)  # noqa: E731
    return ("pixel_pitch" in base and pin(over)) or ("pixel_pitch" in over and pin(base))


def _sidecar(i: int, item: dict | None, target: Path, config_src: str, col,
             problems: Problems, ln: int, multi: bool,
             allow_outside: bool = False) -> tuple[Path, ScanSource | None, bool]:
    """Validate the sidecar of one matched path; problems go to the file they are in."""
    inline = item is not None and "sidecar" in item
    pp = f"scans[{i}]" if item is None else f"scans[{i}].path"
    pln = line_of(item, "path") if item is not None else ln
    if inline:
        if not target.is_dir():
            problems.add(pp, f"with an inline `sidecar:`, `path` must be a scan folder; {target} is not a folder",
                         pln)
            return target, None, True
        folder = target
        base_raw = item["sidecar"]
        if not isinstance(base_raw, dict):
            problems.add(f"scans[{i}].sidecar", f"expected a mapping of sidecar keys, got {describe(base_raw)}",
                         line_of(item, "sidecar"))
            return folder, None, True
        sc_path = folder / f"{SIDECAR_NAME} (inline in {Path(config_src).name})"
        base_src, base_prefix = config_src, f"scans[{i}].sidecar"
    else:
        if target.is_dir():
            folder, sc_path = target, target / SIDECAR_NAME
            if not sc_path.is_file():
                hint = "a glob's folders must all be scans" if multi else "add one"
                problems.add(pp, f"{folder} has no {SIDECAR_NAME} ({hint}, or describe the capture with an "
                                 "inline `sidecar:`)", pln)
                return folder, None, False
        else:
            folder, sc_path = target.parent, target
        try:
            base_raw = load_yaml(sc_path)
        except YamlError as exc:
            col.add("", Problem("", str(exc)))
            return folder, None, False
        base_src, base_prefix = str(sc_path), ""

    over = _overrides(item)
    if isinstance(base_raw, dict) and _switches_camera_model(base_raw.get("camera"), over.get("camera")):
        trimmed = MarkedDict((k, v) for k, v in base_raw.items() if k != "camera")
        trimmed.line = getattr(base_raw, "line", 0)
        trimmed.lines = {k: v for k, v in getattr(base_raw, "lines", {}).items() if k != "camera"}
        base_raw = trimmed  # a camera of the other model replaces the sidecar's, key by key makes no sense
    if isinstance(base_raw, dict) and over:
        merged = merge_mappings(base_raw, over)
    elif over and base_raw is None:
        merged = over
    else:
        merged = base_raw
    local = Problems(str(sc_path))
    sc = parse_sidecar(merged, sc_path, problems=local, allow_outside_paths=allow_outside)
    entry_prefix = f"scans[{i}]"
    for p in local.items:
        # A problem belongs to the file whose keys reach deepest along its path (the batch
        # file on a tie: its values win the merge).
        segs = _segments(p.path)
        d_over, l_over = _find(over, segs)
        d_base, l_base = _find(base_raw, segs) if isinstance(base_raw, dict) else (0, 0)
        if d_over > 0 and d_over >= d_base:
            problems.add(_prefixed(entry_prefix, p.path), p.message, l_over or ln)
            continue
        where = _prefixed(base_prefix, p.path)
        line = l_base if d_base > 0 else p.line
        if base_src == config_src:
            problems.add(where, p.message, line or line_of(item, "sidecar"))
        else:
            col.add(base_src, Problem(where, p.message, line))
    return folder, sc, inline


def _mesh_source(i: int, item: dict | None, target: Path, problems: Problems, ln: int,
                 allow_outside: bool = False) -> MeshSource | None:
    """A mesh-file entry: its name and validated ``mesh_options:`` (sidecar keys do not apply)."""
    p = f"scans[{i}]"
    stray = []
    if item is not None:
        stray = [k for k in item if (k in SIDECAR_KEYS and k != "name") or k == "sidecar"
                 or k in sidecar_keys.EXTRA_KEYS]
        for k in stray:
            problems.add(f"{p}.{k}", f"`{k}` is a range-capture key; a mesh file takes its options under "
                                     f"`mesh_options:` ({', '.join(MESH_OPTION_KEYS)})", line_of(item, k))
    raw = item.get("mesh_options") if item is not None else None
    before = len(problems.items)
    opts = parse_mesh_tree(raw, problems, prefix=f"{p}.mesh_options", base_dir=target.parent,
                           line=line_of(item, "mesh_options") if item is not None else ln)
    name = item.get("name") if item is not None and item.get("name") is not None else target.stem
    if not isinstance(name, str) or not name:
        problems.add(f"{p}.name", f"expected a non-empty string, got {describe(name)}", line_of(item, "name"))
        return None
    if stray or len(problems.items) > before:
        return None
    return MeshSource(path=target, name=name, options=opts, allow_outside_paths=allow_outside)


def _count(items, what: str) -> str:
    return f"{len(items)} {what}{'s' if len(items) != 1 else ''}"


def _check_name(name: str) -> str | None:
    if name in (".", "..") or name.startswith("."):
        return "cannot start with '.' (the output root keeps hidden temporary folders)"
    if any(c in name for c in "/\\") or bad_path_chars(name):
        return "must be a single folder name (no '/', '\\' or control characters)"
    if name in RESERVED_NAMES:
        return f"is a file the batch writes in the output root ({', '.join(RESERVED_NAMES)})"
    if len(name.encode("utf-8", "surrogatepass")) > 200:
        return "is too long for a folder name (over 200 bytes)"
    return None


class _Names:
    """Scan names already taken, to refuse a repeat (or one differing only in case)."""

    def __init__(self):
        self.seen: dict[str, tuple[int, int, Path]] = {}
        self.folded: dict[str, str] = {}

    def problem(self, name: str, i: int, ln: int, folder: Path) -> str | None:
        bad = _check_name(name)
        if bad:
            return f"scan name {name!r} {bad}"
        if name in self.seen:
            j, lj, fj = self.seen[name]
            return (f"duplicate scan name {name!r} ({folder}; scans[{j}] on line {lj} already names {fj}); "
                    "give one of them its own `name:`")
        if name.casefold() in self.folded:
            other = self.folded[name.casefold()]
            return (f"scan names {other!r} and {name!r} differ only in case (one output folder on "
                    "case-insensitive file systems); rename one with `name:`")
        self.seen[name] = (i, ln, folder)
        self.folded[name.casefold()] = name
        return None


def _source(i, item, target, n_targets, src, col, problems, ln, allow_outside):
    """``(folder, source or None, inline)`` of one matched path, or None when the entry is refused."""
    if target.is_file() and target.suffix.lower() in MESH_SUFFIXES:
        return target.parent, _mesh_source(i, item, target, problems, ln, allow_outside), False
    if item is not None and item.get("mesh_options") is not None:
        problems.add(f"scans[{i}].mesh_options", f"mesh options need `path:` to name a mesh file "
                                                 f"({', '.join(MESH_SUFFIXES)}), not {target}",
                     line_of(item, "mesh_options"))
        return None
    return _sidecar(i, item, target, src, col, problems, ln, n_targets > 1, allow_outside)


def resolve_jobs(scans: Any, scans_line: int, *, base_dir: Path, out_root: Path, defaults: Settings, src: str,
                 col, problems: Problems, allow_outside: bool = False,
                 storage_options: dict | None = None) -> list[ScanJob]:
    """The jobs of a ``scans:`` list, in order; every problem recorded.

    ``problems`` collects the batch file's problems, ``col`` (``add(source,
    Problem)``) those of the sidecar files the entries name. ``allow_outside``
    lets sidecars name files outside their scan folder (``allow_outside_paths: true``);
    ``storage_options`` go to fsspec for URL entries (:func:`flatscan.batch.remote.stage_entry`).
    """
    jobs: list[ScanJob] = []
    names = _Names()
    folders: dict[tuple, tuple[int, int]] = {}
    for i, item, spath, ln in _scan_entries(scans, problems, scans_line):
        targets = _resolve_paths(i, item, spath, base_dir, out_root, problems, ln, storage_options)
        settings = defaults
        if item is not None:
            settings = parse_settings(item, problems, prefix=f"scans[{i}]", base_dir=base_dir, base=defaults)
        if item is not None and item.get("name") is not None and len(targets) > 1:
            problems.add(f"scans[{i}].name", f"one name for the {len(targets)} folders that {spath!r} matches; "
                                             "drop `name:` or list the folders one by one",
                         line_of(item, "name"))
            continue
        for target in targets:
            got = _source(i, item, target, len(targets), src, col, problems, ln, allow_outside)
            if got is None:
                continue
            folder, sc, inline = got
            where = target if not target.is_dir() else folder
            # One capture is one (folder, range file): a folder holding several captures (frames)
            # may be listed once per range file, with its own sidecar and name.
            key = (where, getattr(sc, "range", None))
            if key in folders:
                j, lj = folders[key]
                problems.add(f"scans[{i}]", f"{where} is already listed by scans[{j}] (line {lj}); list a capture "
                                            "once (to give one scan of a glob its own settings, list it on its "
                                            "own and narrow the glob)", ln)
                continue
            folders[key] = (i, ln)
            if sc is None:
                continue
            bad = names.problem(sc.name, i, ln, folder)
            if bad:
                problems.add(f"scans[{i}]", bad, ln)
                continue
            jobs.append(ScanJob(name=sc.name, folder=folder, source=sc, settings=settings, entry=i, inline=inline))
    return jobs

"""Batch config: a YAML file naming scans, an output root, an executor and default settings.

Validated into frozen dataclasses before anything runs. Every problem -- in the
batch file and in each ``scan.yaml`` it names -- is collected and reported
together with its file and line (:class:`BatchConfigError`). The format is
documented key by key in ``configs/reference.yaml``:

.. code-block:: yaml

    scans:                       # folders or globs, relative to this file
      - ../scans/*/              # each folder holds a scan.yaml
      - path: ../captures/face   # a mapping: overrides for one folder
        name: face-fine          # output folder name (default: the folder's name)
        landmarks: {grid: 40}    # any settings key (see `defaults:`)
        camera: {fx: 580.0, fy: 580.0, cx: 320, cy: 240}   # any sidecar key, merged over scan.yaml
      - path: ../../shared/scans/tum-rgbd-frame
        sidecar:                 # inline sidecar: the folder needs no scan.yaml
          range: TUM_depth.png   # paths relative to `path`
          depth_scale: 0.0002
    out: ../out/batch            # output root, relative to this file (`--out` overrides)
    executor: processes          # processes | serial | dask, or a mapping {type, workers, address}
    defaults:                    # settings for every scan (flatscan.config.settings)
      landmarks: {grid: [25, 25]}

The per-scan settings are the pipeline's (:func:`flatscan.config.settings.parse_settings`),
so this module checks only the batch-level keys and the scan list; the
sidecar keys are the reader's (:func:`flatscan.sources.range.sidecar.parse_sidecar`).
"""

from __future__ import annotations

import glob
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flatscan.config.loader import MarkedDict, YamlError, load_yaml
from flatscan.config.schema import (
    ConfigError, Problem, Problems, as_choice, as_int, as_str, check_keys, describe, line_of,
)
from flatscan.config.settings import SETTINGS_KEYS, Settings, merge_mappings, parse_settings
from flatscan.sources.range import sidecar_keys
from flatscan.sources.mesh.meshfile import MESH_SUFFIXES
from flatscan.sources.range.sidecar import KEYS as SIDECAR_KEYS
from flatscan.sources.range.sidecar import SIDECAR_NAME, Sidecar, parse_sidecar

__all__ = [
    "BatchConfig", "BatchConfigError", "ExecutorConfig", "ScanJob", "load_batch_config",
    "parse_batch_config", "default_workers", "TOP_KEYS", "ENTRY_KEYS", "EXECUTORS", "RESERVED_NAMES",
]

TOP_KEYS = ["scans", "out", "executor", "defaults"]
EXECUTOR_KEYS = ["type", "workers", "address"]
EXECUTORS = ["processes", "serial", "dask"]
# Files the batch writes in the output root: no scan may take these names.
RESERVED_NAMES = ("summary.csv", "summary.json", "flatscan.log")
_GLOB_CHARS = re.compile(r"[*?\[]")
_ADDRESS = re.compile(r"^(?:[a-z][a-z0-9+.-]*://\S+|[^\s/:]+:\d+)$")


def _entry_keys() -> list[str]:
    extra = [k for k in sidecar_keys.EXTRA_KEYS if k not in SIDECAR_KEYS]
    return ["path", "sidecar", "mesh_options", *SIDECAR_KEYS, *extra, *SETTINGS_KEYS]


ENTRY_KEYS = _entry_keys()


def default_workers() -> int:
    """Cores this process may use (the default number of workers)."""
    from flatscan.core._threads import available_cores

    return available_cores()


@dataclass(frozen=True)
class ExecutorConfig:
    """How scans are run.

    Attributes
    ----------
    type : {"processes", "serial", "dask"}
    workers : int or None
        Worker processes (``processes``) or LocalCluster workers (``dask``
        without ``address``); None means one per core.
    address : str or None
        Scheduler of an existing Dask cluster (``tcp://host:8786``).
    """

    type: str = "processes"
    workers: int | None = None
    address: str | None = None

    @property
    def n_workers(self) -> int:
        return self.workers if self.workers is not None else default_workers()


@dataclass(frozen=True)
class ScanJob:
    """One scan of a batch: its validated sidecar and resolved settings.

    Attributes
    ----------
    name : str
        Output folder name under the output root; unique in the batch.
    folder : Path
        The scan folder (absolute); the sidecar's relative paths resolve here.
    sidecar : Sidecar or MeshSource
        Validated, with per-scan overrides merged in; ``sidecar.name == name``.
        A ``path:`` naming a mesh file (.obj, .ply), with optional
        ``mesh_options:``, gives a
        :class:`flatscan.general.MeshSource` (the general-mesh pipeline).
    settings : Settings
        ``defaults:`` with the entry's overrides on top.
    entry : int
        Index of the ``scans:`` entry that named this scan (a glob names several).
    inline : bool
        Whether the sidecar is given inline in the batch file.
    """

    name: str
    folder: Path
    sidecar: Sidecar
    settings: Settings
    entry: int
    inline: bool = False


@dataclass(frozen=True)
class BatchConfig:
    """A validated batch config; all paths absolute."""

    path: Path
    scans: tuple[ScanJob, ...]
    out: Path
    executor: ExecutorConfig
    defaults: Settings


class BatchConfigError(ConfigError):
    """Problems in a batch config and in the sidecars it names, all together.

    ``items`` lists ``(source file, Problem)``; ``problems`` the Problems alone.
    Each line of the message reads ``file:line: path: message``.
    """

    def __init__(self, source: str, items: list[tuple[str, Problem]]):
        super().__init__(source, [p for _, p in items])
        self.items = list(items)
        self.args = ("\n".join(_format(s, p) for s, p in self.items),)


def _format(source: str, p: Problem) -> str:
    return p.format(source) if source else p.message


class _Collector:
    """Problems of several files, in order, without repeats."""

    def __init__(self, main: str):
        self.main = main
        self.items: list[tuple[str, Problem]] = []
        self._seen: set = set()

    def add(self, source: str, problem: Problem) -> None:
        k = (source, problem)
        if k not in self._seen:
            self._seen.add(k)
            self.items.append(k)

    def take(self, source: str, problems: Problems) -> None:
        for p in problems.items:
            self.add(source, p)

    def raise_if_any(self) -> None:
        if self.items:
            raise BatchConfigError(self.main, self.items)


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


def _abspath(p: str | Path) -> Path:
    return Path(os.path.abspath(p))


def _bad_path_chars(s: str) -> bool:
    return any(ord(c) < 32 for c in s)


# --- sections -------------------------------------------------------------------------------------

def _executor(raw: Any, problems: Problems, line: int) -> ExecutorConfig:
    if raw is None:
        return ExecutorConfig()
    if isinstance(raw, str):
        kind = as_choice(raw, EXECUTORS, "executor", problems, line)
        return ExecutorConfig(type=kind or "processes")
    if not isinstance(raw, dict):
        problems.add("executor", f"expected one of {', '.join(f'`{e}`' for e in EXECUTORS)} or a mapping "
                                 f"{{type, workers, address}}, got {describe(raw)}", line)
        return ExecutorConfig()
    check_keys(raw, EXECUTOR_KEYS, "executor", problems, line=line)
    kind = "processes"
    if "type" in raw:
        kind = as_choice(raw["type"], EXECUTORS, "executor.type", problems, line_of(raw, "type")) or kind
    workers = None
    if raw.get("workers") is not None:
        workers = as_int(raw["workers"], "executor.workers", problems, line_of(raw, "workers"),
                         minimum=1, maximum=4096)
    address = None
    if raw.get("address") is not None:
        ln = line_of(raw, "address")
        address = as_str(raw["address"], "executor.address", problems, ln)
        if address is not None and not _ADDRESS.match(address):
            problems.add("executor.address",
                         f"expected a scheduler address like tcp://host:8786, got {address!r}", ln)
            address = None
        elif address is not None and kind != "dask":
            problems.add("executor.address", f"only used with `type: dask` (the type is `{kind}`)", ln)
            address = None
        elif address is not None and workers is not None:
            problems.add("executor.workers",
                         "an existing cluster (`address:`) brings its own workers; remove `workers:`",
                         line_of(raw, "workers"))
            workers = None
    return ExecutorConfig(type=kind, workers=workers, address=address)


def _defaults(raw: Any, problems: Problems, base_dir: Path, line: int) -> Settings:
    if raw is None:
        return Settings()
    if not check_keys(raw, SETTINGS_KEYS, "defaults", problems, line=line):
        return Settings()
    return parse_settings(raw, problems, prefix="defaults", base_dir=base_dir)


def _out(raw: Any, out: str | Path | None, problems: Problems, base_dir: Path, line: int,
         present: bool) -> Path:
    if out is not None:
        return _abspath(out)
    if not present:
        problems.add("out", "required key is missing (the output root; or give --out DIR)", line)
        return _abspath(base_dir / "out")
    value = as_str(raw, "out", problems, line)
    if value is None:
        return _abspath(base_dir / "out")
    if _bad_path_chars(value):
        problems.add("out", f"control characters in the path {value!r}", line)
        return _abspath(base_dir / "out")
    return _abspath(base_dir / os.path.expanduser(value))


def _matches(pattern: str, base_dir: Path, out_root: Path) -> list[Path]:
    full = os.path.join(str(base_dir), os.path.expanduser(pattern))
    found = []
    for m in sorted(glob.glob(full)):
        p = _abspath(m)
        if p == out_root or out_root in p.parents:
            continue  # the output root may sit among the scans
        if p.is_dir() or (p.is_file() and p.suffix.lower() in (".yaml", ".yml", *MESH_SUFFIXES)):
            found.append(p)  # folders, sidecar files or mesh files
    return found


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
        ok = check_keys(item, ENTRY_KEYS, p, problems, required=["path"], line=ln)
        if not ok or "path" not in item:
            continue
        ln = getattr(item, "line", 0) or ln
        path = as_str(item["path"], f"{p}.path", problems, line_of(item, "path"))
        if path is not None:
            yield i, item, path, ln


def _resolve_paths(i: int, item: dict | None, path: str, base_dir: Path, out_root: Path,
                   problems: Problems, ln: int) -> list[Path]:
    pp = f"scans[{i}]" if item is None else f"scans[{i}].path"
    pln = line_of(item, "path") if item is not None else ln
    if _bad_path_chars(path):
        problems.add(pp, f"control characters in the path {path!r}", pln)
        return []
    try:
        if _GLOB_CHARS.search(path):
            found = _matches(path, base_dir, out_root)
            if not found:
                problems.add(pp, f"{path!r} matches no scan folder (looked in {base_dir})", pln)
            return found
        p = _abspath(base_dir / os.path.expanduser(path))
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


def _sidecar(i: int, item: dict | None, target: Path, config_src: str, col: _Collector,
             problems: Problems, ln: int, multi: bool) -> tuple[Path, Sidecar | None, bool]:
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
    sc = parse_sidecar(merged, sc_path, problems=local)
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


def _mesh_source(i: int, item: dict | None, target: Path, problems: Problems, ln: int):
    """A mesh-file entry: its name and validated ``mesh_options:`` (sidecar keys do not apply)."""
    from flatscan.config.mesh_options import parse_mesh_options
    from flatscan.general import MeshSource

    p = f"scans[{i}]"
    if item is not None:
        stray = [k for k in item if (k in SIDECAR_KEYS and k != "name") or k == "sidecar"
                 or k in sidecar_keys.EXTRA_KEYS]
        for k in stray:
            problems.add(f"{p}.{k}", f"`{k}` is a range-capture key; a mesh file takes its options under "
                                     f"`mesh_options:` ({', '.join(_mesh_keys())})", line_of(item, k))
    else:
        stray = []
    raw = item.get("mesh_options") if item is not None else None
    try:
        opts = parse_mesh_options(raw, base_dir=target.parent)
    except ValueError as exc:
        for line in str(exc).splitlines():
            line = line.removeprefix("mesh_options: ")
            problems.add(f"{p}.mesh_options", line, line_of(item, "mesh_options") if item is not None else ln)
        return None
    name = item.get("name") if item is not None and item.get("name") is not None else target.stem
    if not isinstance(name, str) or not name:
        problems.add(f"{p}.name", f"expected a non-empty string, got {describe(name)}", line_of(item, "name"))
        return None
    return None if stray else MeshSource(path=target, name=name, options=opts)


def _mesh_keys() -> tuple[str, ...]:
    from flatscan.config.mesh_options import MESH_OPTION_KEYS

    return MESH_OPTION_KEYS


def _check_name(name: str) -> str | None:
    if name in (".", "..") or name.startswith("."):
        return "cannot start with '.' (the output root keeps hidden temporary folders)"
    if any(c in name for c in "/\\") or _bad_path_chars(name):
        return "must be a single folder name (no '/', '\\' or control characters)"
    if name in RESERVED_NAMES:
        return f"is a file the batch writes in the output root ({', '.join(RESERVED_NAMES)})"
    if len(name.encode("utf-8", "surrogatepass")) > 200:
        return "is too long for a folder name (over 200 bytes)"
    return None


def parse_batch_config(raw: Any, path: str | Path, *, out: str | Path | None = None) -> BatchConfig:
    """Validate a parsed batch config into a :class:`BatchConfig`.

    Parameters
    ----------
    raw : mapping
        The parsed YAML (``flatscan.config.loader``), whose lines are used in messages.
    path : str or Path
        The config file; relative paths in it resolve against its folder.
    out : str or Path, optional
        Output root overriding ``out:`` (the ``--out`` option; relative to
        the current folder).

    Raises
    ------
    BatchConfigError
        Listing every problem of the config and of the sidecars it names,
        each with its file, line and dotted key path.
    """
    path = _abspath(path)
    base_dir = path.parent
    src = str(path)
    problems = Problems(src)
    col = _Collector(src)
    if raw is None:
        problems.add("", "the file is empty: expected a mapping with `scans:` (see configs/reference.yaml)")
        col.take(src, problems)
        col.raise_if_any()
    if isinstance(raw, dict):
        for k in [k for k in raw if k in SETTINGS_KEYS]:
            problems.add(str(k), f"`{k}` is a setting: put it under `defaults:` (or in a scan entry)",
                         line_of(raw, k))
        import difflib

        near_setting = set()
        for k in raw:
            if k in SETTINGS_KEYS or k in TOP_KEYS:
                continue
            close = difflib.get_close_matches(str(k), SETTINGS_KEYS, n=1, cutoff=0.6)
            if close and not difflib.get_close_matches(str(k), TOP_KEYS, n=1, cutoff=0.6):
                problems.add(str(k), f"unknown key (did you mean `{close[0]}`? settings go under `defaults:`)",
                             line_of(raw, k))
                near_setting.add(k)
        rest = MarkedDict({k: v for k, v in raw.items() if k not in SETTINGS_KEYS and k not in near_setting})
        rest.line, rest.lines = getattr(raw, "line", 0), getattr(raw, "lines", {})
        check_keys(rest, TOP_KEYS, "", problems, required=["scans"])
    else:
        check_keys(raw, TOP_KEYS, "", problems)
        col.take(src, problems)
        col.raise_if_any()

    executor = _executor(raw.get("executor"), problems, line_of(raw, "executor"))
    if executor.type == "dask":
        import importlib.util

        if importlib.util.find_spec("distributed") is None:
            problems.add("executor", "`dask` needs the optional extra: pip install 'flatscan[dask]'",
                         line_of(raw, "executor"))
    defaults = _defaults(raw.get("defaults"), problems, base_dir, line_of(raw, "defaults"))
    out_root = _out(raw.get("out"), out, problems, base_dir, line_of(raw, "out"), "out" in raw)

    jobs: list[ScanJob] = []
    seen: dict[str, tuple[int, int, Path]] = {}
    folded: dict[str, str] = {}
    folders: dict[tuple, tuple[int, int]] = {}
    entries = _scan_entries(raw["scans"], problems, line_of(raw, "scans")) if "scans" in raw else ()
    for i, item, spath, ln in entries:
        targets = _resolve_paths(i, item, spath, base_dir, out_root, problems, ln)
        settings = defaults
        if item is not None:
            settings = parse_settings(item, problems, prefix=f"scans[{i}]", base_dir=base_dir, base=defaults)
        if item is not None and item.get("name") is not None and len(targets) > 1:
            problems.add(f"scans[{i}].name", f"one name for the {len(targets)} folders that {spath!r} matches; "
                                             "drop `name:` or list the folders one by one",
                         line_of(item, "name"))
            continue
        for target in targets:
            if target.is_file() and target.suffix.lower() in MESH_SUFFIXES:
                folder, sc, inline = target.parent, _mesh_source(i, item, target, problems, ln), False
            else:
                if item is not None and item.get("mesh_options") is not None:
                    problems.add(f"scans[{i}].mesh_options", f"mesh options need `path:` to name a mesh file "
                                                             f"({', '.join(MESH_SUFFIXES)}), not {target}",
                                 line_of(item, "mesh_options"))
                    continue
                folder, sc, inline = _sidecar(i, item, target, src, col, problems, ln, len(targets) > 1)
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
            name = sc.name
            bad = _check_name(name)
            if bad:
                problems.add(f"scans[{i}]", f"scan name {name!r} {bad}", ln)
                continue
            if name in seen:
                j, lj, fj = seen[name]
                problems.add(f"scans[{i}]", f"duplicate scan name {name!r} ({folder}; scans[{j}] on line {lj} "
                                            f"already names {fj}); give one of them its own `name:`", ln)
                continue
            if name.casefold() in folded:
                other = folded[name.casefold()]
                problems.add(f"scans[{i}]", f"scan names {other!r} and {name!r} differ only in case (one output "
                                            "folder on case-insensitive file systems); rename one with `name:`",
                             ln)
                continue
            seen[name] = (i, ln, folder)
            folded[name.casefold()] = name
            jobs.append(ScanJob(name=name, folder=folder, sidecar=sc, settings=settings, entry=i, inline=inline))

    col.take(src, problems)
    # the config's problems first, in line order; then each sidecar's, as found
    col.items.sort(key=lambda sp: (0, sp[1].line) if sp[0] == src else (1, 0))
    col.raise_if_any()
    return BatchConfig(path=path, scans=tuple(jobs), out=out_root, executor=executor, defaults=defaults)


def load_batch_config(path: str | Path, *, out: str | Path | None = None) -> BatchConfig:
    """Read and validate a batch config file (see :func:`parse_batch_config`).

    Raises
    ------
    YamlError
        The file is missing, unreadable or not valid YAML (duplicate keys included).
    BatchConfigError
        Every problem of the config and its sidecars, together.
    """
    raw = load_yaml(path)
    return parse_batch_config(raw, path, out=out)

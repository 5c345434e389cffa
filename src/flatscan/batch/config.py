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
      - sequence: ../captures/turn/frame_*   # a capture sequence: its frames in one (s, t) plane,
        reference: 0             # into OUT/<name>/ (name: default the last folder, here `turn`)
      - s3://lab-scans/2026/*/   # URLs too (s3://, gs://, az://, memory://; file:// is a path)
    out: ../out/batch            # output root, relative to this file (`--out` overrides); or a URL prefix
    storage_options: {}          # passed to fsspec for every URL (credentials: prefer AWS_* / ~/.aws)
    executor: processes          # processes | serial | dask, or a mapping {type, workers, address}
    allow_outside_paths: false   # sidecars may name files outside their scan folder (default: refused)
    defaults:                    # settings for every scan (flatscan.config.settings)
      landmarks: {grid: [25, 25]}

The per-scan settings are the pipeline's (:func:`flatscan.config.settings.parse_settings`),
so this module checks only the batch-level keys and the scan list; the
sidecar keys are the reader's (:func:`flatscan.sources.range.sidecar.parse_sidecar`).
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib.util
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flatscan.batch.entries import ENTRY_KEYS, RESERVED_NAMES, abspath, bad_path_chars, resolve_jobs
from flatscan.batch.sources import ScanJob, is_mesh, scan_inputs
from flatscan.config.loader import MarkedDict, load_yaml
from flatscan.config.schema import (
    ConfigError, Problem, Problems, as_bool, as_choice, as_str, check_keys, describe, join, line_of,
)
from flatscan.config.settings import SETTINGS_KEYS, Settings
from flatscan.config.tree import parse_tree
from flatscan.outputs import check_output_target
from flatscan.storage import default_mirror, is_url, local_path, url_of, urls_in_text
from flatscan.storage import join_url

__all__ = [
    "BatchConfig", "BatchConfigError", "BatchError", "ExecutorConfig", "ScanJob", "load_batch_config",
    "parse_batch_config", "default_workers", "TOP_KEYS", "ENTRY_KEYS", "EXECUTORS", "RESERVED_NAMES",
]

TOP_KEYS = ["scans", "out", "executor", "defaults", "allow_outside_paths", "storage_options"]
EXECUTOR_KEYS = ["type", "workers", "address"]
EXECUTORS = ["processes", "serial", "dask"]
_ADDRESS = re.compile(r"^(?:[a-z][a-z0-9+.-]*://\S+|[^\s/:]+:\d+)$")


def default_workers() -> int:
    """Cores this process may use (the default number of workers)."""
    from flatscan.core import available_cores

    return available_cores()


@dataclass(frozen=True)
class ExecutorConfig:
    """How scans are run (``executor:``, a dataclass tree read by :func:`flatscan.config.tree.parse_tree`).

    Attributes
    ----------
    type : {"processes", "serial", "dask"}
    workers : int or None
        Worker processes (``processes``) or LocalCluster workers (``dask``
        without ``address``); None means one per core.
    address : str or None
        Scheduler of an existing Dask cluster (``tcp://host:8786``).
    """

    type: str = field(default="processes", metadata={"choices": tuple(EXECUTORS)})
    workers: int | None = field(default=None, metadata={"min": 1, "max": 4096})
    address: str | None = None

    @property
    def n_workers(self) -> int:
        return self.workers if self.workers is not None else default_workers()

    @staticmethod
    def _tree_check(node, raw, path, problems, line):
        """An address is a scheduler's, for ``type: dask`` only, which then brings its own workers."""
        if node.address is None:
            return node
        ln = line_of(raw, "address")
        if not _ADDRESS.match(node.address):
            problems.add(join(path, "address"), f"expected a scheduler address like tcp://host:8786, got "
                                                f"{node.address!r}", ln)
        elif node.type != "dask":
            problems.add(join(path, "address"), f"only used with `type: dask` (the type is `{node.type}`)", ln)
        elif node.workers is not None:
            problems.add(join(path, "workers"), "an existing cluster (`address:`) brings its own workers; "
                                                "remove `workers:`", line_of(raw, "workers"))
        else:
            return node
        return dataclasses.replace(node, address=None)


@dataclass(frozen=True)
class BatchConfig:
    """A validated batch config; all paths absolute."""

    path: Path
    scans: tuple[ScanJob, ...]
    out: Path
    executor: ExecutorConfig
    defaults: Settings
    out_line: int = 0  # line of `out:` in the config; 0 when given by --out
    sequences: tuple = ()  # SequenceJob of each `sequence:` entry (flatscan.sequence.config)
    # `storage_options:` for every URL (fsspec); may hold credentials: never shown
    storage_options: dict = field(default_factory=dict, repr=False, compare=False)

    def inputs(self) -> list[Path]:
        """Every path the batch reads: scan folders, sidecar files, range, texture and mesh files, images."""
        found: list[Path] = []
        for job in self.scans:
            if not is_mesh(job.source):
                found.append(job.folder)
                sidecar = Path(job.source.path)
                if sidecar.is_file():  # not an inline sidecar
                    found.append(sidecar)
            found += [Path(p) for p in scan_inputs(job).values()]
        if self.sequences:
            from flatscan.sequence.run import frame_inputs

            for seq in self.sequences:
                found += frame_inputs(seq.frames)
        return list(dict.fromkeys(found))

    def check_out(self, *, fresh: bool = True) -> Path:
        """Refuse an output root flatscan must not write; the resolved root otherwise.

        The one check of every output (:func:`~flatscan.outputs.files.check_output_target`),
        given :meth:`inputs`. ``flatscan run`` and ``flatscan validate`` (and :func:`~flatscan.batch.run_batch`)
        refuse an output root that is, lies inside or holds any input, an
        existing file, or a folder of other things than a batch's results.

        A prefix on object storage is listed (``fresh=False``: the listing
        this process made last, if any).

        Raises
        ------
        OutputTargetError
            A ValueError naming the output root and the input (or what is there).
        """
        what = f"{self.path}:{self.out_line}: out:" if self.out_line else "--out"
        if url_of(self.out) is not None:  # an out: prefix on object storage
            from flatscan.batch.remote import check_out

            check_out(self.out, self.inputs(), self.storage_options, what, fresh=fresh)
            return self.out
        return check_output_target(self.out, self.inputs(), kind="batch", what=what)


class BatchError(RuntimeError):
    """The batch cannot start (output root locked or not writable, Dask missing)."""


class BatchConfigError(ConfigError):
    """Problems in a batch config and in the sidecars it names, all together.

    ``items`` lists ``(source file, Problem)``; ``problems`` the Problems alone.
    Each line of the message reads ``file:line: path: message``.
    """

    def __init__(self, source: str, items: list[tuple[str, Problem]]):
        # a scan on object storage is named by its URL, not by the local mirror that validated it
        items = [(urls_in_text(s), dataclasses.replace(p, message=urls_in_text(p.message))) for s, p in items]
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

# --- sections -------------------------------------------------------------------------------------

def _executor(raw: Any, problems: Problems, line: int) -> ExecutorConfig:
    """``executor:``: a type's name, or the :class:`ExecutorConfig` mapping."""
    if raw is None:
        return ExecutorConfig()
    if isinstance(raw, str):
        kind = as_choice(raw, EXECUTORS, "executor", problems, line)
        return ExecutorConfig(type=kind or "processes")
    if not isinstance(raw, dict):
        problems.add("executor", f"expected one of {', '.join(f'`{e}`' for e in EXECUTORS)} or a mapping "
                                 f"{{type, workers, address}}, got {describe(raw)}", line)
        return ExecutorConfig()
    return parse_tree(ExecutorConfig, raw, problems, prefix="executor", line=line)


def _defaults(raw: Any, problems: Problems, base_dir: Path, line: int) -> Settings:
    """``defaults:``: the settings tree (:class:`~flatscan.core.settings.Settings`), unknown keys refused."""
    return parse_tree(Settings, raw, problems, prefix="defaults", line=line, base_dir=base_dir)


def _out(raw: Any, out: str | Path | None, problems: Problems, base_dir: Path, line: int,
         present: bool) -> Path:
    if out is not None:
        out = local_path(str(out))
        return default_mirror().local(out.rstrip("/")) if is_url(out) else abspath(out)
    if not present:
        problems.add("out", "required key is missing (the output root; or give --out DIR)", line)
        return abspath(base_dir / "out")
    value = as_str(raw, "out", problems, line)
    if value is None:
        return abspath(base_dir / "out")
    if bad_path_chars(value):
        problems.add("out", f"control characters in the path {value!r}", line)
        return abspath(base_dir / "out")
    value = local_path(value)
    if not is_url(value) and url_of(base_dir) is not None and not os.path.isabs(os.path.expanduser(value)):
        value = join_url(url_of(base_dir), value)  # a config fetched from a URL: relative to its URL
    if is_url(value):
        return default_mirror().local(value.rstrip("/"))
    return abspath(base_dir / os.path.expanduser(value))


def _storage_options(raw: Any, problems: Problems, line: int) -> dict:
    """``storage_options:``: a mapping passed to fsspec as it is (its values are never echoed)."""
    if raw is None:
        return {}
    if not isinstance(raw, dict) or not all(isinstance(k, str) for k in raw):
        problems.add("storage_options", f"expected a mapping of fsspec options (key: value), got {describe(raw)}",
                     line)
        return {}
    from flatscan.batch.sources import plain

    return plain(dict(raw))


def _sequences(scans: Any, base_dir: Path, src: str, problems: Problems, defaults: Settings, jobs) -> list:
    """The ``sequence:`` entries of ``scans:``; their names may not repeat a scan's or each other's."""
    from flatscan.batch.entries import _check_name
    from flatscan.sequence.config import parse_sequence_jobs

    seqs = parse_sequence_jobs(scans, base_dir, src, problems, defaults)
    taken = {j.name.casefold(): f"scan {j.name!r} (scans[{j.entry}])" for j in jobs}
    kept = []
    for q in seqs:
        bad = _check_name(q.name)
        if bad is None and q.name.casefold() in taken:
            bad = f"is already taken by {taken[q.name.casefold()]}"
        if bad:
            problems.add(f"scans[{q.entry}].name", f"sequence name {q.name!r} {bad}", q.line)
            continue
        taken[q.name.casefold()] = f"the sequence scans[{q.entry}]"
        kept.append(q)
    return kept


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
    path = abspath(path)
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
        near_setting = set()
        for k in [k for k in raw if k in ("address", "workers", "type")]:  # executor keys at the top level
            problems.add(str(k), f"`{k}` belongs to the executor: write `executor: {{type: dask, address: "
                                 "tcp://HOST:8786}` (or `{type: processes, workers: 4}`)", line_of(raw, k))
            near_setting.add(k)
        for k in raw:
            if k in SETTINGS_KEYS or k in TOP_KEYS or k in near_setting:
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
        if importlib.util.find_spec("distributed") is None:
            problems.add("executor", "`dask` needs the optional extra: pip install 'flatscan[dask]'",
                         line_of(raw, "executor"))
    defaults = _defaults(raw.get("defaults"), problems, base_dir, line_of(raw, "defaults"))
    out_root = _out(raw.get("out"), out, problems, base_dir, line_of(raw, "out"), "out" in raw)
    options = _storage_options(raw.get("storage_options"), problems, line_of(raw, "storage_options"))

    jobs, seqs = [], []
    if "scans" in raw:
        allow = raw.get("allow_outside_paths", False)
        if as_bool(allow, "allow_outside_paths", problems, line_of(raw, "allow_outside_paths")) is None:
            allow = False
        jobs = resolve_jobs(raw["scans"], line_of(raw, "scans"), base_dir=base_dir, out_root=out_root,
                            defaults=defaults, src=src, col=col, problems=problems, allow_outside=allow,
                            storage_options=options)
        seqs = _sequences(raw["scans"], base_dir, src, problems, defaults, jobs)
        if seqs and url_of(out_root) is not None:
            problems.add("out", "sequence entries write to a folder on disk; object storage is for scans only "
                                "(give the sequences a batch config of their own)", line_of(raw, "out"))
    col.take(src, problems)
    # the config's problems first, in line order; then each sidecar's, as found
    col.items.sort(key=lambda sp: (0, sp[1].line) if sp[0] == src else (1, 0))
    col.raise_if_any()
    return BatchConfig(path=path, scans=tuple(jobs), out=out_root, executor=executor, defaults=defaults,
                       out_line=line_of(raw, "out") if out is None else 0, sequences=tuple(seqs),
                       storage_options=options)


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

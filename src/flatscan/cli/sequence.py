"""``flatscan sequence CONFIG_OR_FOLDER --out OUT``: every frame of a capture sequence in one (s, t) plane.

A folder's scan sub-folders are the frames (name order); a YAML is a sequence
config (:mod:`flatscan.sequence.config`). Exit codes: 0 every frame aligned
into the mean; 1 some frame failed or is left out of the mean; 2 bad config,
input or output place (the reference failed, no frames, ``--out`` refused:
nothing was touched); 130 interrupted.
"""

from __future__ import annotations

import sys
from pathlib import Path

from flatscan.cli._common import EXIT_FAILED, EXIT_OK, EXIT_USAGE, CommandError, checked_out

__all__ = ["register", "run", "load"]


def load(source: Path, out: Path | None, config: Path | None) -> list:
    """``[(name or None, SequenceConfig)]`` of a folder, a sequence YAML or a batch config's ``sequence:`` entries.

    Problems raise :class:`CommandError` (exit 2).
    """
    from flatscan.config.loader import YamlError, load_yaml
    from flatscan.config.schema import ConfigError
    from flatscan.config.settings import Settings, load_settings
    from flatscan.sequence.config import ALIGN_DEFAULTS, SequenceConfig, frames_in_folder, parse_sequence_config

    try:
        if source.is_dir():
            settings = load_settings(config) if config else Settings()
            return [(None, SequenceConfig(path=source, frames=frames_in_folder(source), out=out, settings=settings,
                                          align=dict(ALIGN_DEFAULTS)))]
        if config:
            raise CommandError("--config: a sequence YAML gives its settings under `defaults:`")
        raw = load_yaml(source)
        if not (isinstance(raw, dict) and "scans" in raw and "sequence" not in raw):
            return [(None, parse_sequence_config({} if raw is None else raw, source, out=out))]
        from flatscan.batch.config import parse_batch_config

        batch = parse_batch_config(raw, source, out=out)
    except (ConfigError, YamlError, ValueError, FileNotFoundError) as exc:
        raise CommandError(str(exc), EXIT_USAGE) from None
    if not batch.sequences:
        raise CommandError(f"{source}: a batch config without `sequence:` entries (run it with flatscan run)")
    return [(q.name, SequenceConfig(path=source, frames=list(q.frames), reference=q.reference, out=batch.out / q.name,
                                    settings=q.settings, align=dict(q.align))) for q in batch.sequences]


def _table(result: dict, out) -> None:
    rows = result["rows"]
    print(f"sequence of {len(rows)} frame(s), reference {result['reference']} -> {out}")
    print(f"  {'frame':24s} {'status':12s} {'angle':>8s} {'ECC before':>10s} {'ECC after':>10s} {'3D turn':>8s} "
          f"{'ICP RMS mm':>10s}")
    f = lambda v, spec: format(v, spec) if isinstance(v, float) else ""  # noqa: E731
    for r in rows:
        a, b, e = r.get("angle_deg"), r.get("ecc_before"), r.get("ecc_after")
        print(f"  {r['frame']:24s} {r['status']:12s} {f(a, '8.2f'):>8s} {f(b, '10.3f'):>10s} {f(e, '10.3f'):>10s} "
              f"{f(r.get('rot_angle_deg'), '8.2f'):>8s} {f(r.get('icp_rms_mm'), '10.3f'):>10s}"
              + (f"  {r['error']}" if r.get("error") else ""))


def _one(cfg, args, source: Path, kind: str, what: str) -> int:
    from flatscan.sequence.run import SequenceError, flatten_sequence, frame_inputs, frame_names, resolve_reference

    align = dict(cfg.align)
    if args.no_residual:
        align["residual"] = False
    if args.register is not None:
        align["register"] = args.register
    if args.min_ecc is not None:
        if not 0.0 <= args.min_ecc <= 1.0:
            raise CommandError(f"--min-ecc: expected a number in [0, 1], got {args.min_ecc:g}")
        align["min_ecc"] = args.min_ecc
    ref = cfg.reference
    if args.reference is not None:
        ref = int(args.reference) if args.reference.lstrip("-").isdigit() else args.reference
    try:
        resolve_reference(ref, frame_names(cfg.frames))  # a wrong reference before the output place is looked at
        out = checked_out(cfg.out, [source, *frame_inputs(cfg.frames)], kind=kind, what=what)
        result = flatten_sequence(cfg.frames, cfg.out, cfg.settings, reference=ref,
                                  progress=lambda m: print(m, file=sys.stderr), **align)
    except SequenceError as exc:
        raise CommandError(str(exc), EXIT_USAGE) from None
    _table(result, cfg.out)
    from flatscan.report.html import write_report

    print(f"wrote {write_report(out)}")
    return EXIT_OK if all(r["in_mean"] for r in result["rows"]) else EXIT_FAILED


def _out_of_yaml(source, url: str | None = None):
    """A sequence YAML's ``out:`` when it is a URL, or relative to a YAML read from ``url`` (then a URL too)."""
    from flatscan.storage import canonical, is_url, join_url

    if not Path(source).is_file():
        return None
    from flatscan.config.loader import YamlError, load_yaml

    try:
        raw = load_yaml(source)
    except YamlError:
        return None  # load() names the problem
    out = raw.get("out") if isinstance(raw, dict) and "scans" not in raw else None
    if not isinstance(out, str):
        return None
    if is_url(out):
        return canonical(out)
    if url is not None and not Path(out).expanduser().is_absolute():
        return join_url(url.rsplit("/", 1)[0], out)
    return None


def run(args) -> int:
    if args.out is None and isinstance(args.source, str) and args.source.lower().endswith((".yaml", ".yml")):
        from flatscan.cli._remote import fetch_config

        args.out = _out_of_yaml(fetch_config(args.source), args.source)
    elif args.out is None and not isinstance(args.source, str):
        args.out = _out_of_yaml(args.source)
    if any(isinstance(getattr(args, a), str) for a in ("source", "out", "config")):  # URLs: copies in, OUT uploaded
        from flatscan.cli._remote import run_on_urls

        return run_on_urls(args, "sequence", run, inputs=("source",), kind="sequence")
    entries = load(args.source, args.out, args.config)
    if entries[0][1].out is None:
        raise CommandError("--out: give an output folder (or `out:` in the config)")
    if entries[0][0] is None:
        return _one(entries[0][1], args, args.source, "sequence", "--out")
    # a batch config's sequence entries: each OUT/<name>/ checked and written as a sequence output
    if getattr(args, "remote_out", None):
        raise CommandError(f"--out {args.remote_out}: a batch config's sequence entries write to a folder on disk "
                           "(give the sequence a YAML of its own to write it to object storage)")
    root = entries[0][1].out.parent
    checked_out(root, [args.source, *[p for _, c in entries for p in _inputs(c)]], kind="batch")
    codes = [_one(cfg, args, args.source, "sequence", f"{args.source}: sequence {name!r}: out") for name, cfg in entries]
    from flatscan.report.html import write_report

    print(f"wrote {write_report(root)}")
    return max(codes)


def _inputs(cfg) -> list:
    from flatscan.sequence.run import frame_inputs

    return frame_inputs(cfg.frames)


def register(sub) -> None:
    p = sub.add_parser(
        "sequence", help="flatten every frame of a capture sequence into one common (s, t) plane",
        description=(
            "Flatten each frame of a capture sequence, register every frame's surface to the reference's in 3D "
            "(robust point-to-plane ICP) and give its pixels the reference's (s, t) through that correspondence "
            "(--register 2d: align the flat textures rigidly instead, by log-polar phase correlation + ECC), "
            "optionally with a small DIS optical-flow residual after it, rewrite "
            "each frame's st_map.exr, flat texture and mesh UVs in that plane, and write OUT/<frame>/ and "
            "OUT/sequence/ (aligned textures, mean, median, count, contact sheet, MP4, alignment.csv, index.html) and OUT/report.html. "
            "CONFIG_OR_FOLDER: a folder whose scan sub-folders are the frames (name order), or a sequence YAML "
            "(sequence:, reference:, out:, defaults:, align:), or a batch config whose `scans:` hold `sequence:` entries "
            "(each into OUT/<name>/; the scans themselves are `flatscan run`'s). OUT must be new, empty or a sequence output "
            "flatscan wrote (its run.json); it may not be, lie inside or hold an input. Exit 0 every frame in "
            "the mean, 1 some frame failed or left out, 2 bad config, input or OUT (nothing touched)."))
    from flatscan.cli._remote import path_or_url

    p.add_argument("source", metavar="CONFIG_OR_FOLDER", type=path_or_url,
                   help="sequence folder, sequence YAML or batch config with sequence: entries (a path or a URL: "
                        "a YAML on object storage names its frames relative to its URL)")
    p.add_argument("--out", type=path_or_url, help="output folder OUT or a URL prefix (a YAML's `out:` otherwise)")
    p.add_argument("--reference", help="reference frame: index (0 = first) or name")
    p.add_argument("--config", type=path_or_url,
                   help="folder form: settings YAML (the keys of a batch's defaults), a path or a URL")
    p.add_argument("--no-residual", action="store_true", help="rigid alignment only (no dense residual)")
    p.add_argument("--register", choices=("3d", "2d"),
                   help="3d (default): register the surfaces and carry the reference's (s, t) over; "
                        "2d: align the flat textures by a rigid motion of the plane")
    p.add_argument("--min-ecc", type=float, metavar="R",
                   help="leave frames below this ECC correlation after alignment out of the mean (default 0.5)")
    p.set_defaults(func=run)

"""Capture sequences: one flat frame for every frame of a face, all in one (s, t) plane.

Each frame is flattened as a single scan is (:func:`flatscan.run.process_scan`),
then brought into the reference frame's plane by a rigid motion (rotation +
translation, no scale: the maps are metric) found from the flat textures
(:mod:`flatscan.sequence.align`), optionally refined by a small dense residual;
its ``st_map.exr``, flat texture and mesh ``vt`` are rewritten in that plane
and ``OUT/sequence/`` gets the aligned textures, their mean, median and
coverage count, a contact sheet, an MP4 and ``alignment.csv``
(:func:`flatscan.sequence.run.flatten_sequence`).

``flatscan sequence CONFIG_OR_FOLDER --out OUT``: a folder's scan sub-folders
are the frames (name order); a YAML is a sequence config
(:mod:`flatscan.sequence.config`). Exit codes: 0 every frame aligned into the
mean; 1 some frame failed or is left out of the mean; 2 bad config or input
(the reference failed, no frames ...); 130 interrupted.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["flatten_sequence", "register_cli"]


def flatten_sequence(*args, **kwargs):
    """See :func:`flatscan.sequence.run.flatten_sequence`."""
    from flatscan.sequence.run import flatten_sequence as run

    return run(*args, **kwargs)


def _load(args):
    from flatscan.config.settings import Settings, load_settings
    from flatscan.sequence.config import ALIGN_DEFAULTS, SequenceConfig, frames_in_folder, load_sequence_config

    src = Path(args.source)
    if src.is_dir():
        settings = load_settings(args.config) if args.config else Settings()
        return SequenceConfig(path=src, frames=frames_in_folder(src), out=args.out, settings=settings,
                              align=dict(ALIGN_DEFAULTS))
    if args.config:
        raise ValueError("--config: a sequence YAML gives its settings under `defaults:`")
    return load_sequence_config(src, out=args.out)


def _sequence_cmd(args) -> int:
    from flatscan.config.loader import YamlError
    from flatscan.config.schema import ConfigError
    from flatscan.sequence.run import SequenceError, flatten_sequence as run

    try:
        cfg = _load(args)
    except (ConfigError, YamlError, ValueError, FileNotFoundError) as exc:
        print(f"flatscan sequence: error: {exc}", file=sys.stderr)
        return 2
    if cfg.out is None:
        print("flatscan sequence: error: --out: give an output folder (or `out:` in the config)", file=sys.stderr)
        return 2
    align = dict(cfg.align)
    if args.no_residual:
        align["residual"] = False
    if args.min_ecc is not None:
        align["min_ecc"] = args.min_ecc
    ref = cfg.reference
    if args.reference is not None:
        ref = int(args.reference) if args.reference.lstrip("-").isdigit() else args.reference
    try:
        result = run(cfg.frames, cfg.out, cfg.settings, reference=ref, progress=lambda m: print(m, file=sys.stderr),
                     **align)
    except SequenceError as exc:
        print(f"flatscan sequence: error: {exc}", file=sys.stderr)
        return 2
    rows = result["rows"]
    print(f"sequence of {len(rows)} frame(s), reference {result['reference']} -> {cfg.out}")
    print(f"  {'frame':24s} {'status':12s} {'angle':>8s} {'ECC before':>10s} {'ECC after':>10s}")
    for r in rows:
        a, b, e = r.get("angle_deg"), r.get("ecc_before"), r.get("ecc_after")
        f = lambda v, spec: format(v, spec) if isinstance(v, float) else ""  # noqa: E731
        print(f"  {r['frame']:24s} {r['status']:12s} {f(a, '8.2f'):>8s} {f(b, '10.3f'):>10s} {f(e, '10.3f'):>10s}"
              + (f"  {r['error']}" if r.get("error") else ""))
    return 0 if all(r["in_mean"] for r in rows) else 1


def register_cli(sub) -> None:
    """Add ``flatscan sequence`` to the CLI."""
    p = sub.add_parser(
        "sequence", help="flatten every frame of a capture sequence into one common (s, t) plane",
        description=(
            "Flatten each frame of a capture sequence, align every flat texture rigidly (log-polar phase "
            "correlation + ECC, optionally a small DIS optical-flow residual) to the reference frame's, rewrite "
            "each frame's st_map.exr, flat texture and mesh UVs in that plane, and write OUT/sequence/ (aligned "
            "textures, mean, median, count, contact sheet, MP4, alignment.csv, index.html). CONFIG_OR_FOLDER: a "
            "folder whose scan sub-folders are the frames (name order), or a sequence YAML (sequence:, "
            "reference:, out:, defaults:, align:)."))
    p.add_argument("source", metavar="CONFIG_OR_FOLDER", type=Path, help="sequence folder or sequence YAML")
    p.add_argument("--out", type=Path, help="output folder OUT (a YAML's `out:` otherwise)")
    p.add_argument("--reference", help="reference frame: index (0 = first) or name")
    p.add_argument("--config", type=Path, help="folder form: settings YAML (the keys of a batch's defaults)")
    p.add_argument("--no-residual", action="store_true", help="rigid alignment only (no dense residual)")
    p.add_argument("--min-ecc", type=float, metavar="R",
                   help="leave frames below this ECC correlation after alignment out of the mean (default 0.5)")
    p.set_defaults(func=_sequence_cmd)

"""Tiny synthetic scans and stand-ins for the pipeline used by the batch tests.

The stand-ins are module-level functions so that worker processes (spawned,
or Dask's) can import them by name: ``run_batch(config, process=...)``.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np

from flatscan.formats.images import write_exr, write_png

N = 40  # tiny grids keep a whole batch within seconds
PITCH = 0.002

# Settings that make the real pipeline quick on the tiny scans: a 6x6 landmark grid, few
# Stress-1 pairs, no plots.
TINY_DEFAULTS = """defaults:
  landmarks: {grid: 6}
  metrics: {pair_samples: 200}
  outputs: [flat_texture, st_map, landmarks, metrics]
"""


def write_tiny_scan(folder: Path, *, amplitude: float = 0.004, depth=None, n: int = N) -> Path:
    """A ``z = 0.5 - A sin sin`` orthographic range image with a texture and scan.yaml."""
    folder.mkdir(parents=True, exist_ok=True)
    r, c = np.mgrid[0:n, 0:n].astype(np.float64)
    if depth is None:
        depth = 0.5 - amplitude * np.sin(2 * np.pi * c / n) * np.sin(2 * np.pi * r / n)
    write_exr(folder / "range.exr", {"Z": depth})
    tex = np.zeros((n, n, 3), np.uint8)
    tex[..., 0] = (c * 255 / (n - 1)).astype(np.uint8)
    tex[..., 1] = (r * 255 / (n - 1)).astype(np.uint8)
    write_png(folder / "texture.png", tex)
    (folder / "scan.yaml").write_text(
        f"range: range.exr\ntexture: texture.png\ncamera: {{pixel_pitch: [{PITCH}, {PITCH}]}}\n")
    return folder


def write_corrupt_scan(folder: Path) -> Path:
    """A scan whose range file is not an EXR (truncated download)."""
    write_tiny_scan(folder)
    (folder / "range.exr").write_bytes(b"v/1\x01 this is not an OpenEXR file" * 10)
    return folder


def write_empty_scan(folder: Path) -> Path:
    """A scan with no valid pixel (all depths zero)."""
    return write_tiny_scan(folder, depth=np.zeros((N, N)))


def real(sidecar, out_dir, settings):
    import flatscan.run

    return flatscan.run.process_scan(sidecar, out_dir, settings)


def kill_crash_scans(sidecar, out_dir, settings):
    """The pipeline, except that a scan named ``crash*`` kills its worker halfway through writing."""
    if sidecar.name.startswith("crash"):
        (Path(out_dir) / "flat_texture.png").write_bytes(b"half an image")
        os.kill(os.getpid(), signal.SIGKILL)
    return real(sidecar, out_dir, settings)


def fixed_metrics(sidecar, out_dir, settings):
    """No computation: one output file and metrics derived from the settings."""
    (Path(out_dir) / "result.txt").write_text(f"{sidecar.name} {settings.landmarks.grid}\n")
    return {"n_landmarks": settings.landmarks.grid[0] * settings.landmarks.grid[1], "value": np.float64(0.5)}


def warns(sidecar, out_dir, settings):
    import warnings

    warnings.warn("texture has no alpha", UserWarning)
    return fixed_metrics(sidecar, out_dir, settings)


def disk_full(sidecar, out_dir, settings):
    import errno

    (Path(out_dir) / "partial.txt").write_text("x")
    raise OSError(errno.ENOSPC, "No space left on device", str(Path(out_dir) / "mesh.obj"))


def raises_value_error(sidecar, out_dir, settings):
    (Path(out_dir) / "partial.txt").write_text("x")
    raise ValueError("boom")


SITECUSTOMIZE = '''
# Test hook for the SIGINT test: scans named slow* write a partial file, say they started, and sleep.
# It replaces the batch task's process (flatscan.batch.task.process_function), as a test's Task.process would.
import os
if os.environ.get("FLATSCAN_TEST_SLOW"):
    import pathlib
    import time

    import flatscan.batch.task as _task

    _real = _task.process_function

    def _slow(source, out_dir, settings, **kw):
        if source.name.startswith("slow"):
            (pathlib.Path(out_dir) / "partial.txt").write_text("half")
            (pathlib.Path(os.environ["FLATSCAN_TEST_SLOW"]) / source.name).write_text(str(os.getpid()))
            time.sleep(120)
        return _real()(source, out_dir, settings, **kw)

    _task.process_function = lambda: _slow
'''


def quality_by_name(sidecar, out_dir, settings):
    """fixed_metrics, with a quality warning for scans named ``fold*`` (as the pipeline's verdict)."""
    m = fixed_metrics(sidecar, out_dir, settings)
    if sidecar.name.startswith("fold"):
        return {**m, "quality": "warning", "quality_reasons": ["foldovers 12.0 % > 1 %", "2 boundary loops"]}
    return {**m, "quality": "ok", "quality_reasons": []}


def timed(sidecar, out_dir, settings):
    """fixed_metrics, noting when each scan started and ended in ``$FLATSCAN_TEST_TIMES/<name>``."""
    import time

    t0 = time.time()
    time.sleep(0.3)
    m = fixed_metrics(sidecar, out_dir, settings)
    (Path(os.environ["FLATSCAN_TEST_TIMES"]) / sidecar.name).write_text(f"{t0} {time.time()}")
    return m

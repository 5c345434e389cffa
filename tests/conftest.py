"""Shared fixtures: synthetic captures written with the same libraries flatscan reads with."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flatscan.formats.images import write_exr, write_png

REPO = Path(__file__).resolve().parents[1]
SHARED_SCANS = REPO.parent / "shared" / "scans"


@pytest.fixture
def shared_scans() -> Path:
    """The real public captures beside the repo; skip when absent (a user's fresh clone)."""
    if not SHARED_SCANS.is_dir():
        pytest.skip("../shared/scans is not present")
    return SHARED_SCANS


def write_scan(folder: Path, sidecar: str, *, depth=None, channels=None, png_depth=None,
               texture=None, texture_name="texture.png", range_name=None) -> Path:
    """Write a scan folder: range file, optional texture and ``scan.yaml``."""
    folder.mkdir(parents=True, exist_ok=True)
    if depth is not None:
        write_exr(folder / (range_name or "range.exr"), {"Z": depth})
    if channels is not None:
        write_exr(folder / (range_name or "range.exr"), channels)
    if png_depth is not None:
        write_png(folder / (range_name or "depth.png"), png_depth)
    if texture is not None:
        write_png(folder / texture_name, texture)
    (folder / "scan.yaml").write_text(sidecar)
    return folder


@pytest.fixture
def make_scan(tmp_path):
    def make(name="scan", **kw):
        return write_scan(tmp_path / name, **kw)
    return make


def plane_depth(H=40, W=50, z0=1.0, slope=(0.0, 0.0)):
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    return z0 + slope[0] * r + slope[1] * c


# --- a real S3 API on the loopback: moto's server (tests of object storage) -------------------------

@pytest.fixture(scope="session")
def s3_endpoint():
    """``http://127.0.0.1:PORT`` of a moto S3 server running for the session (skip without moto or s3fs)."""
    pytest.importorskip("s3fs")
    server = pytest.importorskip("moto.server")
    import logging
    import socket

    logging.getLogger("werkzeug").setLevel(logging.ERROR)  # no request log lines
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    srv = server.ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)
    srv.start()
    yield f"http://127.0.0.1:{port}"
    srv.stop()


@pytest.fixture
def s3_bucket(s3_endpoint, monkeypatch, tmp_path):
    """A new, empty bucket on the moto server, found through the standard AWS variables only.

    Returns ``(fs, bucket)``: an s3fs filesystem and the bucket's name. ``~/.aws`` is kept out
    (``AWS_CONFIG_FILE`` and ``AWS_SHARED_CREDENTIALS_FILE`` point at nothing).
    """
    import uuid

    import s3fs

    for k in ("AWS_PROFILE", "AWS_SESSION_TOKEN", "AWS_SECURITY_TOKEN"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("AWS_ENDPOINT_URL", s3_endpoint)
    monkeypatch.setenv("AWS_ACCESS_KEY_ID", "testing")
    monkeypatch.setenv("AWS_SECRET_ACCESS_KEY", "testing")
    monkeypatch.setenv("AWS_DEFAULT_REGION", "us-east-1")
    monkeypatch.setenv("AWS_CONFIG_FILE", str(tmp_path / "no-aws-config"))
    monkeypatch.setenv("AWS_SHARED_CREDENTIALS_FILE", str(tmp_path / "no-aws-credentials"))
    s3fs.S3FileSystem.clear_instance_cache()
    fs = s3fs.S3FileSystem()
    bucket = f"flatscan-{uuid.uuid4().hex[:12]}"
    fs.mkdir(bucket)
    yield fs, bucket
    s3fs.S3FileSystem.clear_instance_cache()

"""The local mirror: one path for one URL, and back."""

from __future__ import annotations

from pathlib import Path

import pytest

from flatscan.storage import Mirror, default_mirror, url_of, urls_in_text


def test_round_trip_and_paths_outside_the_mirror(tmp_path):
    m = Mirror(tmp_path)
    for url in ("s3://bucket/scans/a/range.exr", "memory://flatscan/x", "gs://b/k"):
        assert m.url(m.local(url)) == url
    assert m.local("s3://bucket/a") == tmp_path / "s3" / "bucket" / "a"
    assert m.url(tmp_path.parent / "elsewhere") is None and m.url(tmp_path) is None
    with pytest.raises(ValueError, match=r"url: '\.\.' in 's3://b/\.\./x'"):
        m.local("s3://b/../x")


def test_messages_name_urls():
    m = default_mirror()
    p = m.local("s3://lab/scans/a") / "scan.yaml"
    assert url_of(p) == "s3://lab/scans/a/scan.yaml" and url_of(Path("/elsewhere")) is None
    assert urls_in_text(f"{p}:3: camera: bad") == "s3://lab/scans/a/scan.yaml:3: camera: bad"

"""Which strings are URLs, their filesystems, and errors that name the URL."""

from __future__ import annotations

import importlib.util

import pytest

from flatscan.storage import StorageError, canonical, filesystem, is_url, join_url, local_path, storage_error


@pytest.mark.parametrize("s, expected", [("s3://b/k", True), ("gs://b", True), ("az://c/x", True),
                                         ("memory://x", True), ("file:///tmp/x", False), ("C://x", False),
                                         ("scans/*/", False), ("/abs/path", False), (3, False)])
def test_is_url(s, expected):
    assert is_url(s) is expected


def test_file_urls_are_local_paths_and_join_resolves_dots():
    assert local_path("file:///data/scans") == "/data/scans" and local_path("scans") == "scans"
    assert join_url("s3://b/scans/a", "../c/range.exr") == "s3://b/scans/c/range.exr"
    assert join_url("s3://b/a", "../../../x") == "s3://b/x"  # never above the bucket
    assert canonical("S3://b//scans/./a/") == "s3://b/scans/a"


@pytest.mark.skipif(importlib.util.find_spec("gcsfs") is not None, reason="gcsfs is installed")
def test_a_missing_fsspec_package_names_the_extra():
    with pytest.raises(StorageError, match=r"^gs://lab/scans: reading gs:// URLs needs gcsfs: "
                                           r"pip install 'flatscan\[gcs\]'$"):
        filesystem("gs://lab/scans")


def test_an_unknown_scheme_is_named():
    with pytest.raises(StorageError, match=r"^zz9://b/k: unknown storage scheme zz9:// "):
        filesystem("zz9://b/k")


def test_errors_in_plain_words_naming_the_url():
    assert str(storage_error(PermissionError("Forbidden"), "s3://b/k")).startswith(
        "s3://b/k: permission denied reading it (Forbidden); check the credentials")
    assert str(storage_error(FileNotFoundError("The specified bucket does not exist"), "s3://nob/k")) == \
        "s3://nob/k: the bucket 'nob' does not exist"
    assert str(storage_error(FileNotFoundError("b/k"), "s3://b/k")) == "s3://b/k: not found"

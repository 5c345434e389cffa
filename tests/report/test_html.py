"""Tests of flatscan.report.html: a static report that works from disk, checked in headless Chromium."""

from __future__ import annotations

import json
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import cv2
import pytest

from flatscan.cli import main
from flatscan.config.settings import settings_from
from flatscan.run import process_scan
from flatscan.report.html import collect_scans, write_report
from flatscan.synthetic import cylinder, face, write_scan_folder

SMALL = settings_from({"landmarks": {"grid": [8, 8]}, "metrics": {"pair_samples": 1000}})
IMAGES = ("flat_texture.png", "chessboard_overlay.png", "geodesic_vs_flat.png", "distortion.png")


class Links(HTMLParser):
    """Every src and href of a page, and the ids."""

    def __init__(self):
        super().__init__()
        self.src, self.href, self.ids = [], [], set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "src" in a:
            self.src.append(a["src"])
        if "href" in a:
            self.href.append(a["href"])
        if "id" in a:
            self.ids.add(a["id"])


def links_of(path: Path) -> Links:
    p = Links()
    p.feed(path.read_text(encoding="utf-8"))
    return p


@pytest.fixture(scope="module")
def batch_root(tmp_path_factory):
    """A batch output root: two flattened scans, one failed scan listed in summary.json."""
    root = tmp_path_factory.mktemp("batch")
    scans = tmp_path_factory.mktemp("scans")
    rows = []
    for name, scan in (("cylinder", cylinder(40)), ("face one", face(40))):
        out = root / name
        out.mkdir()
        process_scan(write_scan_folder(scan, scans / name), out, SMALL)
        rows.append({"scan": name, "status": "ok", "error": None})
    rows.append({"scan": "broken", "status": "failed", "error": "read: range.exr: not an OpenEXR file"})
    (root / "summary.json").write_text(json.dumps(rows))
    return root


def test_batch_report_lists_every_scan_with_relative_links(batch_root):
    path = write_report(batch_root)
    assert path == batch_root / "report.html"
    text = path.read_text(encoding="utf-8")
    links = links_of(path)
    # the four figures of both scans, referenced relative to the report, all present on disk
    assert sorted(links.src) == sorted(f"{d}/{f}" for d in ("cylinder", "face%20one") for f in IMAGES)
    for ref in links.src + links.href:
        assert not ref.startswith(("/", "file:", "http:", "https:", "//")), ref
        assert ":" not in ref.split("/")[0], ref  # no scheme, no drive letter
        if ref.startswith("#"):
            assert ref[1:] in links.ids
        else:
            assert (batch_root / ref.replace("%20", " ")).exists(), ref
    assert "broken" in text and "read: range.exr: not an OpenEXR file" in text
    assert str(batch_root) not in text  # nothing absolute of this machine
    # the summary table links to each scan's section
    assert sum(h.startswith("#") for h in links.href) == 3


def test_single_scan_report(batch_root, tmp_path):
    single = tmp_path / "cylinder"
    shutil.copytree(batch_root / "cylinder", single)
    path = write_report(single)
    links = links_of(path)
    assert sorted(links.src) == sorted(IMAGES)
    m = json.loads((single / "metrics.json").read_text())
    assert f"{m['stress1']['vertex_pairs']:.5f}" in path.read_text()


def test_report_survives_broken_folders(tmp_path):
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "metrics.json").write_text("{not json")
    (tmp_path / "summary.json").write_text(json.dumps(
        {"scans": [{"scan": "gone", "status": "failed", "error": "mesh: empty mask"},
                   {"scan": "bad", "status": "ok"}, {"scan": "nofolder", "status": "ok"}]}))
    entries = {e.name: e for e in collect_scans(tmp_path)}
    assert entries["gone"].status == "failed" and entries["gone"].error == "mesh: empty mask"
    assert entries["gone"].folder is None
    assert entries["bad"].status == "failed" and entries["bad"].error.startswith("metrics.json: ")
    assert entries["nofolder"].error == "no metrics.json in the output folder"
    text = write_report(tmp_path).read_text()
    assert "mesh: empty mask" in text and "0 of 3 scan(s)" in text


def test_report_of_chosen_scans_and_validation(batch_root, tmp_path):
    entries = collect_scans(batch_root, scans=["face one", {"scan": "broken", "status": "failed", "error": "x"}])
    assert [e.name for e in entries] == ["face one", "broken"]
    assert [e.folder for e in entries] == ["face one", None]
    with pytest.raises(FileNotFoundError, match="output folder not found"):
        write_report(tmp_path / "missing")
    with pytest.raises(ValueError, match="scans: a mapping needs a 'scan' key"):
        collect_scans(batch_root, scans=[{"name": "x"}])
    with pytest.raises(ValueError, match="scans: expected folder names or mappings, got int"):
        collect_scans(batch_root, scans=[3])
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "No scans found." in write_report(empty).read_text()


def test_report_cli(batch_root, capsys):
    assert main(["report", str(batch_root)]) == 0
    assert "report.html" in capsys.readouterr().out


CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def chromium(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.skip("chromium is not installed")
    profile = tmp_path / f"profile-{len(list(tmp_path.iterdir()))}"
    return subprocess.run([exe, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args],
                          capture_output=True, text=True, timeout=60)


def test_report_renders_in_headless_chromium(batch_root, tmp_path):
    report = write_report(batch_root)
    shot = tmp_path / "shot.png"
    chromium(tmp_path, f"--screenshot={shot}", "--window-size=1200,2000", report.as_uri())
    img = cv2.imread(str(shot))
    assert img is not None and img.shape[:2] == (2000, 1200)
    assert img.std() > 20  # text, tables and figures, not a blank page
    assert (img.reshape(-1, 3).min(axis=1) < 128).mean() > 0.01  # some dark content is drawn

    dom = chromium(tmp_path, "--virtual-time-budget=5000", "--dump-dom", report.as_uri()).stdout
    assert 'data-images-loaded="8/8"' in dom  # every image loaded from its relative path

"""Every capture of configs/real.yaml reads (skipped when ../shared/scans is absent).

The scans and their sidecars are the ones ``flatscan run configs/real.yaml`` runs; here each is read,
its clean-up report checked, and its grid triangulated.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flatscan.batch.config import load_batch_config
from flatscan.sources.range.capture import capture_from_sidecar
from flatscan.core.mesh import triangulate_grid
from tests.conftest import SHARED_SCANS

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "real.yaml"
NAMES = ["biwi-face-0", "biwi-face-2", "bunny-bun000", "realsense-face", "tum-frame",
         "primesense-person-face", "openni-frame", "pcl-mug-cloud"]


@pytest.fixture(scope="module")
def jobs():
    if not SHARED_SCANS.is_dir():
        pytest.skip("../shared/scans is not present")
    return {j.name: j for j in load_batch_config(CONFIG, out=SHARED_SCANS.parent / "unused").scans}


def test_real_yaml_lists_every_capture(jobs):
    assert sorted(jobs) == sorted(NAMES)
    ranges = {j.source.range.resolve().relative_to(SHARED_SCANS.resolve()).as_posix() for j in jobs.values()}
    assert ranges == {
        "biwi-kinect-face/depth/frame_00000.png", "biwi-kinect-face/depth/frame_00002.png",
        "stanford-bunny-rangegrid/bun000.ply", "realsense-face-mesh/realsense_face3_sf2_deep_input.obj",
        "tum-rgbd-frame/TUM_depth.png", "tum-rgbd-frame/person_depth_primesense.png",
        "pcl-openni-rgbd/frame_20121214T142255.814212_depth.tiff",
        "pcl-openni-rgbd/table_scene_mug_stereo_textured.pcd"}


@pytest.mark.parametrize("name", NAMES)
def test_real_capture_reads_and_triangulates(jobs, name):
    cap = capture_from_sidecar(jobs[name].source)
    mesh = triangulate_grid(cap.points, cap.mask, footprint=cap.footprint)
    assert mesh.n_vertices > 1000 and cap.mask[tuple(mesh.vertex_pixel.T)].all()
    assert np.isfinite(cap.points[cap.mask]).all() and np.isfinite(cap.footprint[cap.mask]).all()
    assert cap.texture.shape == cap.points.shape and cap.texture.dtype == np.float32
    rep = cap.meta.get("cleanup") or {}
    if name.startswith("biwi"):
        # the face, coloured through the separate RGB camera: nearly every pixel seen
        assert cap.shape == (146, 110) and cap.meta["texture_coverage"] > 0.95
        assert 0.80 < rep["depth_window"]["near_m"] < 0.86  # the nose
        assert mesh.n_vertices > 0.9 * cap.mask.sum()  # one surface
        assert rep["fill_holes"]["pixels_filled"] > 0 and "smooth" in rep
        assert 0.80 < np.nanmin(cap.depth) and np.nanmax(cap.depth) < 0.96
        # skin, not the dark background: the registered colour at the middle of the face is bright
        assert cap.texture[70, 55].mean() > 0.35
    elif name == "bunny-bun000":
        assert cap.shape == (400, 512) and "camera" not in cap.meta
        assert cap.mask.sum() == 40256 - rep["min_island"]["pixels_removed"]
        assert 4e-4 < np.nanmedian(cap.footprint) < 7e-4  # 0.5 mm scan-line increment (echo_lgincr)
    elif name == "realsense-face":
        assert cap.meta["range_kind"] == "obj_grid" and cap.mask.sum() + rep["min_island"]["pixels_removed"] \
            - rep["fill_holes"]["pixels_filled"] == 18722
        assert 0.38 < np.nanmin(cap.depth) and np.nanmax(cap.depth) < 0.45
    elif name == "primesense-person-face":
        assert rep["depth_window"]["near_m"] < 0.75 and np.nanmax(cap.depth) < 0.9  # the wall is cut away
    elif name == "pcl-mug-cloud":
        assert cap.meta["range_kind"] == "pcd_organized" and cap.meta["color_field"] == "rgba"
        assert not np.allclose(cap.texture[cap.mask], 0.5)

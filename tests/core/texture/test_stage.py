"""The one texture stage, on a plane whose flattening is the identity: grid and mesh surfaces."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.core.mesh import triangulate_grid
from flatscan.core.settings import Settings, TextureSettings
from flatscan.core.surface import Colors, Grid, Surface
from flatscan.core.texture.stage import FOLDOVER_TINT, bleed, texture_stage

H, W, PITCH = 20, 30, 0.002
r, c = np.mgrid[0:H, 0:W].astype(float)
MESH = triangulate_grid(np.stack([c * PITCH, r * PITCH, np.ones_like(r)], -1), np.ones((H, W), bool))
ST = MESH.vertex_pixel[:, ::-1] * PITCH  # the plane's isometric flattening: s = u pitch, t = v pitch
TEX = np.stack([c / W, r / H, np.full_like(r, 0.5)], -1).astype(np.float32)
S = Settings(texture=TextureSettings(pixel_size=PITCH))


def test_grid_surface_images():
    s = Surface("p", MESH.V, MESH.F, grid=Grid(MESH.vertex_pixel, MESH.pixel_vertex),
                colors=Colors(texture=TEX, vertex_rc=MESH.vertex_pixel))
    t = texture_stage(s, ST, S)
    assert t.source == "capture" and t.pixel == PITCH and t.raster.n_foldovers == 0
    # one flat pixel per capture pixel: the flat texture is the capture's texture, shifted by the padding
    inside = t.flat_rgba[..., 3] == 255
    assert inside.sum() >= (H - 1) * (W - 1)
    assert t.flat_rgba.shape == t.board_rgba.shape and (t.board_rgba[..., 3] == 255).sum() == inside.sum()
    # st map: every vertex pixel holds its (s, t); the overlay lies on the capture
    np.testing.assert_allclose(t.st_map[MESH.vertex_pixel[:, 0], MESH.vertex_pixel[:, 1]], ST)
    assert t.overlay.shape == (H, W, 3) and t.area_frame == "capture" and t.area_map.shape == (H, W)
    np.testing.assert_allclose(np.nan_to_num(t.area_map), 0.0, atol=1e-9)  # an isometry keeps every area


@pytest.mark.parametrize("colors, source", [(Colors(vertex_rgb=np.full((H * W, 3), 0.25)), "vertex_colors"),
                                            (Colors(), "shading")])
def test_mesh_surface_images(colors, source):
    s = Surface("m", MESH.V, MESH.F, colors=colors)
    t = texture_stage(s, ST, S)
    assert t.source == source and t.overlay is None and t.st_map is None
    assert t.area_frame == "flat" and t.area_map.shape == t.size and t.area_background.shape == t.size + (3,)
    on = t.flat_rgba[..., 3] == 255
    grey = t.flat_rgba[on, :3]
    assert (grey == grey[0]).all()  # a flat plane facing the light: one grey; the colours: 0.25 * 255
    if source == "vertex_colors":
        assert grey[0, 0] == 64


def test_mesh_texture_through_corners_maps_the_board_back_into_the_texture():
    corners = MESH.vertex_pixel[MESH.F].astype(float)
    s = Surface("m", MESH.V, MESH.F, colors=Colors(texture=TEX, corner_rc=corners))
    t = texture_stage(s, ST, Settings())
    assert t.source == "texture" and t.pixel == pytest.approx(PITCH)  # one flat pixel per texture pixel
    assert t.overlay.shape == (H, W, 3) and t.st_map.shape == (H, W, 2)
    np.testing.assert_allclose(t.st_map[5, 7], [7 * PITCH, 5 * PITCH], atol=1e-12)


def test_folds_are_tinted_and_bleed_keeps_alpha():
    s = Surface("m", MESH.V, MESH.F, colors=Colors(vertex_rgb=np.zeros((H * W, 3))))
    folded = ST.copy()
    folded[MESH.pixel_vertex[10, 15]] += [0.01, 0.0]  # one vertex dragged over its neighbours
    t = texture_stage(s, folded, S)
    assert t.raster.n_foldovers > 0
    tint = np.round(0.5 * np.array(FOLDOVER_TINT) * 255)
    assert (t.flat_rgba[t.raster.foldover][:, :3] == tint).all()
    img = np.zeros((3, 3, 4), np.uint8)
    img[1, 1] = [10, 20, 30, 255]
    out = bleed(img)
    assert (out[..., :3] == [10, 20, 30]).all() and (out[..., 3] == img[..., 3]).all()

"""Colour from a separate camera: registration, occlusion, the sidecar key and the hook."""

from __future__ import annotations

import numpy as np
import pytest

from flatscan.config.schema import ConfigError, Problems
from flatscan.sources.range import Pinhole, backproject, read_capture
from flatscan.sources.range.texture_camera import project_points, register_texture
from flatscan.sources.range.sidecar import parse_sidecar
from flatscan.sources.range.sidecar_keys import TextureCamera, parse_texture_camera


def rot(ax, ay, az):
    """Rotation about x, then y, then z (radians)."""
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def test_coloured_dot_lands_where_it_belongs():
    # Depth camera sees a tilted plane z = 1 + 0.1 x; a colour camera, rotated
    # and shifted (known R, T), sees a red Gaussian dot at the image of the 3D
    # point behind depth pixel (27.3, 44.6). Registration must put the dot back there.
    H, W, f, cx, cy = 60, 80, 200.0, 39.5, 29.5
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    a = (c - cx) / f
    z = 1.0 / (1.0 - 0.1 * a)
    pts, _ = backproject(z, Pinhole(f, f, cx, cy))
    cam = TextureCamera(fx=180.0, fy=185.0, cx=50.0, cy=40.0, R=rot(0.035, -0.05, 0.02),
                        T=np.array([-0.025, 0.005, 0.01]))
    r0, c0 = 27.3, 44.6
    a0 = (c0 - cx) / f
    z0 = 1.0 / (1.0 - 0.1 * a0)
    X0 = np.array([a0 * z0, (r0 - cy) / f * z0, z0])
    (rc0, cc0), _ = project_points(X0, cam)
    Hc, Wc = 80, 100
    rr, cc = np.mgrid[0:Hc, 0:Wc].astype(np.float64)
    color = np.zeros((Hc, Wc, 3), np.float32)
    color[..., 0] = np.exp(-((rr - rc0) ** 2 + (cc - cc0) ** 2) / (2 * 1.5 ** 2))
    color[..., 1], color[..., 2] = 0.2, 0.3
    reg = register_texture(pts, np.ones((H, W), bool), color, cam)
    assert reg.texture_mask.all() and reg.occluded == 0 and reg.outside == 0
    red = reg.texture[..., 0].astype(np.float64)
    got = np.array([(red * r).sum(), (red * c).sum()]) / red.sum()
    assert np.hypot(*(got - [r0, c0])) < 0.5
    np.testing.assert_allclose(reg.texture[..., 1], 0.2, atol=1e-6)
    # The dot would be far off with the translation ignored (a real failure mode).
    shifted = register_texture(pts, np.ones((H, W), bool), color,
                               TextureCamera(180.0, 185.0, 50.0, 40.0, cam.R, np.zeros(3)))
    red = shifted.texture[..., 0].astype(np.float64)
    off = np.array([(red * r).sum(), (red * c).sum()]) / red.sum()
    assert np.hypot(*(off - [r0, c0])) > 3


def _occlusion_scene():
    # Background wall at z = 1, a 10x10 pixel box face at z = 0.5 (rows/cols 25..34 x 35..44).
    # The colour camera sits 0.1 m to the right (+x): the box hides background cols 25..34.
    H, W, f, cx, cy = 60, 80, 100.0, 39.5, 29.5
    z = np.ones((H, W))
    z[25:35, 35:45] = 0.5
    pts, _ = backproject(z, Pinhole(f, f, cx, cy))
    cam = TextureCamera(fx=100.0, fy=100.0, cx=59.5, cy=29.5, R=np.eye(3), T=np.array([-0.1, 0.0, 0.0]))
    color = np.ones((60, 120, 3), np.float32)
    return pts, np.ones((H, W), bool), color, cam


def test_occluded_pixels_are_masked():
    pts, mask, color, cam = _occlusion_scene()
    reg = register_texture(pts, mask, color, cam)
    hidden = ~reg.texture_mask
    assert reg.outside == 0 and reg.occluded == hidden.sum()
    assert hidden[26:34, 26:34].all()  # deep in the shadow
    near = np.zeros_like(hidden)
    near[23:38, 23:37] = True  # the shadow is rows/cols 25..34 (+1 pixel of z-buffer splat)
    assert not hidden[~near].any()
    assert not hidden[25:35, 35:45].any()  # the box itself is seen
    assert 100 <= hidden.sum() <= 121
    np.testing.assert_allclose(reg.texture[hidden], 0.5)  # grey, not the wall's colour
    # with a tolerance beyond the 0.5 m gap nothing is hidden: it is the depth test that masks
    assert register_texture(pts, mask, color, cam, occlusion_tolerance=0.6).texture_mask.all()


def test_pixels_projecting_outside_the_colour_image_are_masked():
    pts, mask, color, cam = _occlusion_scene()
    small = TextureCamera(100.0, 100.0, 39.5, 29.5, np.eye(3), np.array([-0.1, 0.0, 0.0]))
    reg = register_texture(pts, mask, color[:, :80], small)
    # wall pixel col c lands at colour col c - 10: cols 0..9 fall off the left edge
    assert reg.outside == 60 * 10
    assert not reg.texture_mask[:, :10].any() and reg.texture_mask[:, 10:25].all()


def test_register_texture_checks_its_inputs():
    pts, mask, color, cam = _occlusion_scene()
    with pytest.raises(ValueError, match=r"^mask: expected shape \(60, 80\), got \(60, 79\)$"):
        register_texture(pts, mask[:, 1:], color, cam)
    with pytest.raises(ValueError, match=r"^color: expected shape \(Hc, Wc, 3\), got \(60, 120\)$"):
        register_texture(pts, mask, color[..., 0], cam)
    with pytest.raises(ValueError, match=r"^occlusion_tolerance: expected a positive number, got 0.0$"):
        register_texture(pts, mask, color, cam, occlusion_tolerance=0.0)


GOOD = {"fx": 500, "fy": 500, "cx": 320, "cy": 240, "R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        "T": [-25, 0, 0], "units": "mm"}


def _problems(raw):
    problems = Problems("scan.yaml")
    out = parse_texture_camera(raw, "texture_camera", problems)
    return out, [(p.path, p.message) for p in problems.items]


def test_texture_camera_key_validates():
    cam, probs = _problems(GOOD)
    assert probs == [] and cam.units == "mm"
    np.testing.assert_allclose(cam.T_m, [-0.025, 0, 0])  # mm -> metres
    assert cam.occlusion_tolerance == 0.01
    cam, _ = _problems({**GOOD, "units": "m", "T": [0.1, 0, 0], "occlusion_tolerance": 0.02})
    np.testing.assert_allclose(cam.T_m, [0.1, 0, 0])
    assert cam.occlusion_tolerance == 0.02
    # the one units table (flatscan.formats.units, shared with mesh_options: units:)
    cam, _ = _problems({**GOOD, "units": "cm", "T": [-2.5, 0, 0]})
    np.testing.assert_allclose(cam.T_m, [-0.025, 0, 0])
    cam, _ = _problems({**GOOD, "units": "in", "T": [1, 0, 0]})
    np.testing.assert_allclose(cam.T_m, [0.0254, 0, 0])


@pytest.mark.parametrize("change, expected", [
    ({"R": [[1, 0], [0, 1]]}, ("texture_camera.R", "expected a 3x3 list of rows [[r11, r12, r13], ...], got a list")),
    ({"R": "I"}, ("texture_camera.R", "expected a 3x3 list of rows [[r11, r12, r13], ...], got 'I'")),
    ({"R": [[1, 0, 0], [0, 1, "a"], [0, 0, 1]]}, ("texture_camera.R[1][2]", "expected a number, got 'a'")),
    ({"R": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]},
     ("texture_camera.R", "not a rotation: R R^T differs from the identity by 3 (tolerance 0.001)")),
    ({"R": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}, ("texture_camera.R", "not a rotation: det(R) is negative (a reflection)")),
    ({"T": [1, 2]}, ("texture_camera.T", "expected a list of 3 numbers, got a list of 2 items")),
    ({"units": "inch"}, ("texture_camera.units", "expected one of `m`, `cm`, `mm`, `um`, `in`, `ft`, got 'inch' "
                                                 "(did you mean `in`?)")),
    ({"units": "furlong"}, ("texture_camera.units", "expected one of `m`, `cm`, `mm`, `um`, `in`, `ft`, got 'furlong'")),
    ({"fx": -5}, ("texture_camera.fx", "expected a positive number, got -5")),
    ({"cy": True}, ("texture_camera.cy", "expected a number, got true")),
    ({"occlusion_tolerance": 0}, ("texture_camera.occlusion_tolerance", "expected a positive number, got 0")),
    ({"baseline": 3}, ("texture_camera.baseline", "unknown key (valid keys: R, T, cx, cy, fx, fy, "
                                                   "occlusion_tolerance, units)")),
])
def test_texture_camera_key_rejects(change, expected):
    cam, probs = _problems({**GOOD, **change})
    assert cam is None and probs == [expected]


def test_texture_camera_key_missing_keys_and_not_a_mapping():
    raw = {k: v for k, v in GOOD.items() if k not in ("units", "T")}
    cam, probs = _problems(raw)
    assert cam is None and probs == [("texture_camera.T", "required key is missing"),
                                     ("texture_camera.units", "required key is missing")]
    cam, probs = _problems([1, 2])
    assert cam is None and probs == [("texture_camera", "expected a mapping, got a list")]


def test_texture_camera_through_the_sidecar_names_file_and_key(tmp_path):
    raw = {"range": "d.png", "texture_camera": {**GOOD, "units": "inch"}}
    with pytest.raises(ConfigError, match=r"scan.yaml: texture_camera.units: expected one of `m`, `cm`, `mm`, "
                                          r"`um`, `in`, `ft`, got 'inch'"):
        parse_sidecar(raw, tmp_path / "scan.yaml")


def test_texture_camera_capture_reads_a_differently_sized_colour_image(make_scan):
    # Depth 40x50 (mm PNG) of a wall at 1 m; the colour image is 30x60: different size, read by the hook.
    depth = np.full((40, 50), 1000, np.uint16)
    color = np.zeros((30, 60, 3), np.uint8)
    color[..., 2] = 200  # blue
    scan = make_scan(png_depth=depth, texture=color, sidecar=(
        "range: depth.png\ndepth_scale: 0.001\ntexture: texture.png\n"
        "camera: {fx: 50, fy: 50, cx: 24.5, cy: 19.5}\n"
        "texture_camera: {fx: 50, fy: 50, cx: 29.5, cy: 14.5, units: m, T: [0, 0, 0],\n"
        "                 R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}\n"))
    cap = read_capture(scan)
    # colour rows span 30 pixels: depth rows 0..4 and 35..39 fall outside (15 +- 14.5 + 0.5)
    assert cap.texture_mask[5:35].all() and not cap.texture_mask[:5].any() and not cap.texture_mask[35:].any()
    np.testing.assert_allclose(cap.texture[20, 25], [0, 0, 200 / 255], atol=1e-6)
    assert cap.meta["texture_registration"]["outside"] == 10 * 50
    assert cap.meta["texture_coverage"] == pytest.approx(30 / 40)


def test_texture_camera_needs_a_texture(make_scan):
    scan = make_scan(png_depth=np.full((10, 12), 900, np.uint16), sidecar=(
        "range: depth.png\ndepth_scale: 0.001\ncamera: {fx: 50, fy: 50, cx: 6, cy: 5}\n"
        "texture_camera: {fx: 50, fy: 50, cx: 6, cy: 5, units: m, T: [0, 0, 0],\n"
        "                 R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}\n"))
    with pytest.raises(ValueError, match=r"scan.yaml: `texture_camera:` needs `texture:`, the colour camera's image$"):
        read_capture(scan)

"""Check a capture's files from their headers, without decoding a pixel.

:func:`check_capture_headers` is what ``flatscan validate`` asks of every
range scan: each file named by the sidecar is a regular file, opens, declares
a size within ``max_pixels``, holds what the sidecar says (EXR channels, a
single-channel 16-bit or float depth image, ``depth_scale`` for integer
depth) and fits the others (texture on the range grid, ROI inside it). Its
messages are the ones a run gives for the same fault, because both come from
the same functions of the format modules (:data:`~flatscan.sources.range.formats.RANGE_READERS`).
"""

from __future__ import annotations

from pathlib import Path

from flatscan.formats.headers import image_header, require_regular_file
from flatscan.sources.range.formats import range_format
from flatscan.sources.range.sidecar import Sidecar

__all__ = ["check_capture_headers"]


def _camera_problem(sc: Sidecar) -> str:
    return (f"{sc.path}: `camera:` is needed to back-project the depth image {sc.range.name} "
            "(pinhole {fx, fy, cx, cy} or {pixel_pitch: [dx, dy]})")


def _range_problems(sc: Sidecar, max_pixels: int) -> tuple[list[str], tuple[int, int] | None, bool]:
    """Problems of the range file, its grid shape (when the header has it), and whether it reads the texture."""
    try:
        fmt = range_format(sc.range)
        require_regular_file(sc.range)
        shape, kind = fmt.check(Path(sc.range), sc, max_pixels)
    except (ValueError, OSError) as exc:
        return [str(exc)], None, False
    problems = [_camera_problem(sc)] if kind == "depth" and sc.camera is None else []
    return problems, shape, fmt.has_texture


def check_capture_headers(sidecar: Sidecar, *, max_pixels: int | None = None) -> list[str]:
    """Problems with a range scan's files, found from their headers alone.

    Parameters
    ----------
    sidecar : Sidecar
        A validated sidecar (:func:`~flatscan.sources.range.read_sidecar`).
    max_pixels : int, optional, keyword-only
        Largest image accepted; the sidecar's ``max_pixels`` when omitted.

    Returns
    -------
    list of str
        One message per problem, each naming its file, worded as a run would
        word it; empty when every file opens and fits. Checked: missing or
        non-regular file (FIFO, folder), unknown range type, truncated or
        corrupt EXR (chunk table beyond the end of the file), bogus EXR data
        window, size above ``max_pixels``, EXR channel choice, 8-bit, RGB or
        unsupported depth, integer depth without ``depth_scale``, missing
        ``camera:``, an OBJ without ``depth_scale``, texture unreadable or
        not on the range grid, ROI outside the grid.
    """
    if not isinstance(sidecar, Sidecar):
        raise TypeError(f"sidecar: expected a Sidecar, got {type(sidecar).__name__}")
    sc = sidecar
    limit = sc.max_pixels if max_pixels is None else int(max_pixels)
    problems, shape, reads_texture = _range_problems(sc, limit)
    if sc.texture is not None:
        try:
            t = image_header(sc.texture, max_pixels=limit)
        except (ValueError, OSError) as exc:
            problems.append(str(exc))
        else:
            same_grid = sc.extra.texture_camera is None and not reads_texture
            if same_grid and shape is not None and t.shape != shape:
                problems.append(
                    f"{sc.texture}: texture is {t.width}x{t.height} (width x height) but the range grid "
                    f"{sc.range.name} is {shape[1]}x{shape[0]}; they must be registered on the same grid")
    elif sc.extra.texture_camera is not None:
        problems.append(f"{sc.path}: `texture_camera:` needs `texture:`, the colour camera's image")
    if sc.roi is not None and shape is not None and (sc.roi.row1 > shape[0] or sc.roi.col1 > shape[1]):
        problems.append(f"{sc.path}: roi rows {sc.roi.row0}:{sc.roi.row1}, cols {sc.roi.col0}:{sc.roi.col1} "
                        f"lies outside the {shape[0]}x{shape[1]} range grid of {sc.range.name}")
    elif shape is not None:
        h, w = (sc.roi.row1 - sc.roi.row0, sc.roi.col1 - sc.roi.col0) if sc.roi is not None else shape
        if h < 2 or w < 2:  # as the run would find after reading every pixel
            problems.append(f"{sc.range}: the range grid{' (its roi)' if sc.roi is not None else ''} is {w}x{h} "
                            "(width x height): a surface needs at least a 2x2 block of valid, connected pixels")
    return problems

"""Reading and writing image files: EXR through OpenEXR, the rest through OpenCV.

OpenCV's wheels have no EXR codec, so EXR goes through the ``OpenEXR`` module
(``OpenEXR.File(..., separate_channels=True)``). Its channel dict is emptied
when the file closes, so pixels are copied inside the ``with``. PNG, TIFF and
JPEG are read with ``cv2.IMREAD_UNCHANGED`` (the default flag would turn 16-bit
depth into 8-bit colour).

All writers are atomic: they write a temporary file beside the target and
rename it into place, so an interrupted run never leaves a half-written image.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import OpenEXR

from flatscan.formats.atomic import atomic_path
from flatscan.formats.headers import ImageTooLarge, exr_header, image_header, require_regular_file

__all__ = [
    "read_exr_channels", "exr_channel_names", "write_exr", "read_image", "read_color",
    "write_png",
]


def exr_channel_names(path: str | Path, *, max_pixels: int | None = None) -> list[str]:
    """Channel names of an EXR file, read from the header only (see :func:`~flatscan.formats.headers.exr_header`)."""
    return sorted(exr_header(path, max_pixels=max_pixels).channels)


def read_exr_channels(path: str | Path, names: list[str] | None = None, *,
                      max_pixels: int | None = None) -> dict[str, np.ndarray]:
    """Read channels of a scanline or tiled EXR.

    Parameters
    ----------
    path : str or Path
    names : list of str, optional
        Channels wanted; all when omitted. A missing one is a ValueError that
        lists the channels the file has.

    Returns
    -------
    dict of str to ndarray, shape (H, W), float64
        Pixel rows top to bottom, as (row, col).

    The header is checked first (size against ``max_pixels``, chunk table
    against the file size), so a truncated or oversized file is refused
    before any pixel is decoded.
    """
    path = Path(path)
    exr_header(path, max_pixels=max_pixels)
    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            channels = f.channels()
            have = sorted(channels)
            wanted = have if names is None else list(names)
            missing = [n for n in wanted if n not in channels]
            if missing:
                raise ValueError(
                    f"{path}: missing channel {', '.join(missing)} (the file has {', '.join(have) or 'none'})")
            # copy inside the with: the dict is emptied when the file closes
            out = {n: np.array(channels[n].pixels, dtype=np.float64, copy=True) for n in wanted}
    except (RuntimeError, ValueError) as exc:
        if str(exc).startswith(str(path)):
            raise
        raise ValueError(f"{path}: truncated or corrupt OpenEXR file (its pixels do not decode)") from None
    for n, a in out.items():
        if a.ndim != 2:
            raise ValueError(f"{path}: channel {n} has shape {a.shape}, expected a 2D image")
    return out


# EXR compressions by name. "none" is the default, chosen for speed: on a 1280x1024
# float32 (s, t) map (half of it NaN) ZIP took 130 ms to write and PIZ 400 ms,
# uncompressed 11-24 ms, for 4.7 / 4.4 MB against 10.5 MB (RLE and ZIPS gained
# nothing or little; PXR24 is lossy). ``benchmarks/scale.py`` prints the sizes.
EXR_COMPRESSIONS = {
    "none": OpenEXR.NO_COMPRESSION,
    "zip": OpenEXR.ZIP_COMPRESSION,
    "zips": OpenEXR.ZIPS_COMPRESSION,
    "piz": OpenEXR.PIZ_COMPRESSION,
    "rle": OpenEXR.RLE_COMPRESSION,
}


def write_exr(path: str | Path, channels: dict[str, np.ndarray], *, half: bool = False,
              compression: str = "none") -> None:
    """Write 2D float channels to a scanline EXR file atomically.

    Parameters
    ----------
    channels : dict of str to ndarray, shape (H, W)
        Stored as float32 (or float16 with ``half=True``).
    compression : {"none", "zip", "zips", "piz", "rle"}, keyword-only
        Lossless compression; the default writes fastest (see
        ``EXR_COMPRESSIONS``).
    """
    if compression not in EXR_COMPRESSIONS:
        raise ValueError(f"compression: expected one of {', '.join(EXR_COMPRESSIONS)}, got {compression!r}")
    dtype = np.float16 if half else np.float32
    data = {k: np.ascontiguousarray(v, dtype=dtype) for k, v in channels.items()}
    shapes = {v.shape for v in data.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise ValueError(f"channels: expected 2D arrays of one shape, got {sorted(shapes)}")
    header = {"compression": EXR_COMPRESSIONS[compression], "type": OpenEXR.scanlineimage}
    with atomic_path(path) as tmp:
        with OpenEXR.File(header, data) as f:
            f.write(str(tmp))


def read_image(path: str | Path, *, max_pixels: int | None = None) -> np.ndarray:
    """Read a PNG/TIFF/JPEG exactly as stored (``IMREAD_UNCHANGED``).

    The header is read first: a size above ``max_pixels``
    (:data:`~flatscan.formats.headers.DEFAULT_MAX_PIXELS` when omitted) is
    refused before any pixel is decoded.

    Returns
    -------
    ndarray, shape (H, W) or (H, W, C)
        The file's dtype; colour channels in OpenCV's BGR(A) order.
    """
    path = require_regular_file(path)
    try:
        image_header(path, max_pixels=max_pixels)
    except ImageTooLarge:
        raise
    except ValueError:
        pass  # Pillow does not know every variant OpenCV reads: let the decoder decide
    data = np.fromfile(str(path), dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if img is None:
        raise ValueError(f"{path}: not a readable image (corrupt or unsupported format)")
    return img


def read_color(path: str | Path, *, max_pixels: int | None = None) -> np.ndarray:
    """Read an 8- or 16-bit colour or grey image as RGB float32 in [0, 1].

    ``max_pixels`` as in :func:`read_image`.

    Returns
    -------
    ndarray, shape (H, W, 3), float32
    """
    path = Path(path)
    img = read_image(path, max_pixels=max_pixels)
    if img.dtype == np.uint8:
        scale = 255.0
    elif img.dtype == np.uint16:
        scale = 65535.0
    elif img.dtype in (np.float32, np.float64):
        scale = 1.0
    else:
        raise ValueError(f"{path}: unsupported texture dtype {img.dtype} (expected 8- or 16-bit)")
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    elif img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    elif img.shape[2] == 1:
        img = np.repeat(img, 3, axis=2)
    else:
        raise ValueError(f"{path}: texture has {img.shape[2]} channels (expected 1, 3 or 4)")
    return np.clip(img.astype(np.float32) / np.float32(scale), 0.0, 1.0)


def write_png(path: str | Path, image: np.ndarray) -> None:
    """Write an RGB/RGBA (or grey) uint8/uint16 image as PNG, atomically.

    Parameters
    ----------
    image : ndarray, shape (H, W), (H, W, 3) or (H, W, 4)
        RGB(A) order (converted to OpenCV's BGR(A) here).
    """
    image = np.asarray(image)
    if image.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"image: expected uint8 or uint16, got {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 3:
        image = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
    elif image.ndim == 3 and image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_RGBA2BGRA)
    elif image.ndim != 2:
        raise ValueError(f"image: expected shape (H, W), (H, W, 3) or (H, W, 4), got {image.shape}")
    # zlib's run-length strategy (OpenCV's default, named so that a change of
    # default cannot slow it down): 19 ms for a 1280x1024 RGBA texture against
    # 48 ms at level 1 and 400 ms at level 9 with the default strategy, for
    # 0.19 / 0.19 / 0.13 MB.
    ok, buf = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE])
    if not ok:
        raise ValueError(f"{path}: PNG encoding failed")
    with atomic_path(path) as tmp:
        buf.tofile(str(tmp))

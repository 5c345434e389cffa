"""Image headers read without decoding a pixel: size, channels and sample type.

A hostile or broken file must be refused before its pixels are decoded: a
1.7 MB PNG may declare 30000 x 30000 pixels (9 GB once decoded), a truncated
EXR has an intact header but its chunk table points past the end of the file.
PNG headers are parsed here (the IHDR chunk, the first 33 bytes), EXR headers
too (attributes and the chunk offset table; OpenEXR's ``header_only`` read
accepts truncated files), TIFF and JPEG through Pillow's lazy ``Image.open``
(which reads the header only).

Sizes above ``max_pixels`` are refused with :class:`ImageTooLarge`; the
default :data:`DEFAULT_MAX_PIXELS` (100 million pixels, 10000 x 10000) is
overridden by the sidecar key ``max_pixels``.
"""

from __future__ import annotations

import os
import stat
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flatscan.formats.paths import InputRefused

__all__ = ["ImageHeader", "ImageTooLarge", "DEFAULT_MAX_PIXELS", "image_header", "exr_header",
           "require_regular_file", "check_size", "excerpt"]

DEFAULT_MAX_PIXELS = 100_000_000

_PNG_SIG = b"\x89PNG\r\n\x1a\n"
_EXR_MAGIC = 20000630
# scan lines per chunk of each EXR compression (NONE, RLE, ZIPS, ZIP, PIZ, PXR24, B44, B44A, DWAA, DWAB)
_EXR_LINES = {0: 1, 1: 1, 2: 1, 3: 16, 4: 32, 5: 16, 6: 32, 7: 32, 8: 32, 9: 256}
_EXR_TYPES = {0: "uint32", 1: "float16", 2: "float32"}


class ImageTooLarge(ValueError):
    """An image declares more pixels than the limit allows (raised before decoding)."""


@dataclass(frozen=True)
class ImageHeader:
    """What an image file declares, read from its header.

    Attributes
    ----------
    height, width : int
        Pixel rows and columns (for EXR, of the data window).
    channels : tuple of str
        Channel names: EXR's own, ``("Y",)`` grey, ``("Y", "A")``,
        ``("R", "G", "B")`` or ``("R", "G", "B", "A")`` otherwise.
    dtype : str
        Sample type as a numpy name (``uint8``, ``uint16``, ``float32`` ...);
        for EXR the type of the first channel (see ``channel_types``).
    format : str
        ``"png"``, ``"exr"``, ``"tiff"``, ``"jpeg"`` ...
    channel_types : tuple of str
        EXR: the sample type of each channel, in ``channels`` order.
    """

    height: int
    width: int
    channels: tuple[str, ...]
    dtype: str
    format: str
    channel_types: tuple[str, ...] = ()

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)


def require_regular_file(path: str | Path) -> Path:
    """``path`` if it is a regular file (symlinks followed); else FileNotFoundError/ValueError.

    A FIFO, device or folder is never opened (reading a FIFO blocks forever).
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: file not found") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        kind = ("a folder" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode)
                else "a device or socket")
        raise InputRefused(f"{path}: not a regular file ({kind}); only regular files are read")
    return path


def excerpt(text: str, limit: int = 120) -> str:
    """At most ``limit`` characters of ``text`` on one line (errors never echo a whole file)."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def check_size(path: Path, height: int, width: int, max_pixels: int | None) -> None:
    """Raise :class:`ImageTooLarge` if ``height x width`` exceeds ``max_pixels``."""
    limit = DEFAULT_MAX_PIXELS if max_pixels is None else int(max_pixels)
    if height * width > limit:
        raise ImageTooLarge(
            f"{path}: the image declares {width}x{height} pixels (width x height), {height * width:,} in all, "
            f"above the limit of {limit:,} (the sidecar key max_pixels); refused before decoding")


def _png_header(path: Path, head: bytes) -> ImageHeader:
    if len(head) < 33 or head[12:16] != b"IHDR":
        raise ValueError(f"{path}: not a readable PNG file (truncated or corrupt header)")
    width, height, depth, ctype = struct.unpack(">IIBB", head[16:26])
    names = {0: ("Y",), 2: ("R", "G", "B"), 3: ("R", "G", "B"), 4: ("Y", "A"), 6: ("R", "G", "B", "A")}
    if ctype not in names or depth not in (1, 2, 4, 8, 16) or width == 0 or height == 0:
        raise ValueError(f"{path}: not a readable PNG file (invalid header)")
    dtype = "uint16" if depth == 16 and ctype != 3 else "uint8"
    return ImageHeader(int(height), int(width), names[ctype], dtype, "png")


_PIL_MODES = {"1": (("Y",), "uint8"), "L": (("Y",), "uint8"), "P": (("R", "G", "B"), "uint8"),
              "LA": (("Y", "A"), "uint8"), "RGB": (("R", "G", "B"), "uint8"),
              "RGBA": (("R", "G", "B", "A"), "uint8"), "CMYK": (("C", "M", "Y", "K"), "uint8"),
              "I;16": (("Y",), "uint16"), "I;16B": (("Y",), "uint16"), "I;16L": (("Y",), "uint16"),
              "I": (("Y",), "int32"), "F": (("Y",), "float32"), "YCbCr": (("R", "G", "B"), "uint8")}


def _pil_header(path: Path) -> ImageHeader:
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:  # lazy: reads the header only
                w, h, mode, fmt = im.size[0], im.size[1], im.mode, (im.format or "").lower()
                tags = dict(getattr(im, "tag_v2", {}) or {})
    except Image.DecompressionBombError:
        raise ImageTooLarge(f"{path}: the image declares more pixels than can be decoded safely; "
                            "refused before decoding") from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError, struct.error):
        raise ValueError(f"{path}: not a readable image (corrupt or unsupported format)") from None
    if mode in _PIL_MODES and 258 not in tags:
        names, dtype = _PIL_MODES[mode]
    else:  # TIFF (Pillow opens 16-bit RGB as 8-bit "RGB"): the tags say what is stored
        spp = int(tags.get(277, 1))
        bits = tags.get(258, (8,))
        bits = int(bits[0] if isinstance(bits, tuple) else bits)
        fmt_tag = tags.get(339, 1)
        kind = {1: "uint", 2: "int", 3: "float"}.get(int(fmt_tag[0] if isinstance(fmt_tag, tuple) else fmt_tag), "uint")
        names = ("Y",) if spp == 1 else ("R", "G", "B", "A")[:spp] if spp <= 4 else tuple(f"C{i}" for i in range(spp))
        dtype = f"{kind}{bits}"
    return ImageHeader(int(h), int(w), names, dtype, fmt or path.suffix.lower().lstrip("."))


def image_header(path: str | Path, *, max_pixels: int | None = None) -> ImageHeader:
    """Header of an image file (EXR, PNG, TIFF, JPEG ...), no pixel decoded.

    Parameters
    ----------
    path : str or Path
        A regular file (FIFOs and folders are refused unopened).
    max_pixels : int, optional, keyword-only
        Largest ``height * width`` accepted; :data:`DEFAULT_MAX_PIXELS` when omitted.

    Raises
    ------
    FileNotFoundError
        No such file.
    ImageTooLarge
        The declared size exceeds ``max_pixels``.
    ValueError
        Not a regular file; truncated, corrupt or unknown format (the file named).
    """
    path = require_regular_file(path)
    with open(path, "rb") as fh:
        head = fh.read(33)
    if head[:8] == _PNG_SIG:
        hdr = _png_header(path, head)
    elif len(head) >= 4 and struct.unpack("<i", head[:4])[0] == _EXR_MAGIC:
        hdr = exr_header(path, max_pixels=max_pixels)
    else:
        hdr = _pil_header(path)
    check_size(path, hdr.height, hdr.width, max_pixels)
    return hdr


def _exr_corrupt(path: Path, why: str) -> ValueError:
    return ValueError(f"{path}: truncated or corrupt OpenEXR file ({why})")


def _exr_unreadable(path: Path) -> ValueError:
    return ValueError(f"{path}: not a readable OpenEXR file (corrupt or wrong format)")


def _exr_attributes(path: Path, data: bytes, pos: int, long_names: bool) -> tuple[dict, int]:
    """``{name: (type, bytes)}`` of one EXR header, and the position after it."""
    attrs = {}
    limit = 255 if long_names else 31
    while True:
        end = data.find(b"\0", pos)
        if end < 0:
            raise _exr_unreadable(path)
        if end == pos:
            return attrs, pos + 1
        name = data[pos:end].decode("latin-1")
        tend = data.find(b"\0", end + 1)
        if tend < 0 or end - pos > limit or tend + 5 > len(data):
            raise _exr_unreadable(path)
        typ = data[end + 1:tend].decode("latin-1")
        (size,) = struct.unpack("<i", data[tend + 1:tend + 5])
        if size < 0 or tend + 5 + size > len(data):
            raise _exr_unreadable(path)
        attrs[name] = (typ, data[tend + 5:tend + 5 + size])
        pos = tend + 5 + size


def _exr_channels(raw: bytes) -> list[tuple[str, str]]:
    out, pos = [], 0
    while pos < len(raw) and raw[pos] != 0:
        end = raw.index(b"\0", pos)
        name = raw[pos:end].decode("latin-1")
        (ptype,) = struct.unpack("<i", raw[end + 1:end + 5])
        out.append((name, _EXR_TYPES.get(ptype, f"type{ptype}")))
        pos = end + 17
    return out


def exr_header(path: str | Path, *, max_pixels: int | None = None) -> ImageHeader:
    """Header of a single-part EXR, with its chunk table checked against the file size.

    Reads the header attributes and the chunk offset table (a few kilobytes),
    then the 8-byte leader of every scan-line chunk, so a truncated file is
    found without decompressing anything.

    Raises
    ------
    ImageTooLarge, ValueError
        As :func:`image_header`; a bogus data window (``max < min``) or a
        chunk beyond the end of the file is "truncated or corrupt".
    """
    path = require_regular_file(path)
    size = path.stat().st_size
    with open(path, "rb") as fh:
        data = fh.read(min(size, 1 << 20))
        if len(data) < 8 or struct.unpack("<i", data[:4])[0] != _EXR_MAGIC:
            raise _exr_unreadable(path)
        flags = struct.unpack("<I", data[4:8])[0]
        tiled, long_names, deep, multi = (bool(flags & b) for b in (0x200, 0x400, 0x800, 0x1000))
        attrs, pos = _exr_attributes(path, data, 8, long_names)
        for key in ("channels", "compression", "dataWindow"):
            if key not in attrs:
                raise _exr_unreadable(path)
        if len(attrs["dataWindow"][1]) < 16 or len(attrs["compression"][1]) < 1:
            raise _exr_unreadable(path)
        x0, y0, x1, y1 = struct.unpack("<iiii", attrs["dataWindow"][1][:16])
        if x1 < x0 or y1 < y0:
            raise _exr_corrupt(path, f"bogus data window ({x0}, {y0}) - ({x1}, {y1})")
        H, W = y1 - y0 + 1, x1 - x0 + 1
        check_size(path, H, W, max_pixels)
        try:
            chans = _exr_channels(attrs["channels"][1])
        except (struct.error, ValueError):
            raise _exr_unreadable(path) from None
        if multi:
            _refuse_parts(path, data, pos, long_names, attrs, chans)
        if not (tiled or deep or multi):
            _exr_check_chunks(path, fh, data, pos, size, H, attrs["compression"][1][0], y0)
    return ImageHeader(H, W, tuple(c[0] for c in chans), chans[0][1] if chans else "float32", "exr",
                       tuple(c[1] for c in chans))


def _refuse_parts(path: Path, data: bytes, pos: int, long_names: bool, first: dict, chans) -> None:
    """A multi-part EXR of more than one part is refused naming its parts (flatscan reads one part)."""
    def label(attrs, chans):
        name = attrs.get("name", ("", b"?"))[1].rstrip(b"\0").decode("latin-1", "replace")
        return f"{name} [{', '.join(c[0] for c in chans)}]"

    parts = [label(first, chans)]
    while pos < len(data) and data[pos] != 0 and len(parts) < 64:
        attrs, pos = _exr_attributes(path, data, pos, long_names)
        parts.append(label(attrs, _exr_channels(attrs.get("channels", ("", b"\0"))[1])))
    if len(parts) > 1:
        raise ValueError(f"{path}: a multi-part OpenEXR file ({len(parts)} parts: {'; '.join(parts)}); flatscan "
                         "reads single-part files: save the part with the depth (or X, Y, Z) as its own EXR")


def _exr_check_chunks(path, fh, data, pos, size, H, compression, y0) -> None:
    lines = _EXR_LINES.get(int(compression))
    if lines is None:
        return  # a compression this check does not know: leave it to the reader
    n = -(-H // lines)
    if pos + 8 * n > size:
        raise _exr_corrupt(path, f"the chunk table needs {8 * n} bytes, the file ends before")
    fh.seek(pos)
    offsets = np.frombuffer(fh.read(8 * n), dtype="<u8")
    if len(offsets) < n or (offsets < pos + 8 * n).any() or (offsets + 8 > size).any():
        raise _exr_corrupt(path, f"a chunk lies beyond the end of the file ({size} bytes)")
    for off in offsets:
        fh.seek(int(off))
        y, packed = struct.unpack("<ii", fh.read(8))
        if packed < 0 or int(off) + 8 + packed > size or not y0 <= y < y0 + H:
            raise _exr_corrupt(path, f"the chunk of scan line {y} ends beyond the end of the file "
                               f"({size} bytes)")

"""Image dimensions from a file's header, read before anything is decoded.

OpenCV (5.x here) has no header-only read in Python: ``cv2.imdecode`` allocates the whole frame
before it looks at the pixels, so a 1 MB PNG claiming 30000x30000 pixels decodes to 900 MB.  The
dimensions are therefore read from the header of each format OpenCV decodes for camera frames
(PNG, JPEG, BMP, PNM/PAM, TIFF, WebP, GIF, Sun raster), and the frame is decoded only when they
are within the pixel limit.  A file in none of these formats is not decoded at all.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Header:
    format: str
    width: int
    height: int

    @property
    def pixels(self) -> int:
        return self.width * self.height


#: What the header readers below know, for messages.
FORMATS = "PNG, JPEG, BMP, PNM, TIFF, WebP, GIF, Sun raster"


def _png(data: bytes) -> tuple[int, int] | None:
    if len(data) < 24 or data[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", data[16:24])


#: JPEG start-of-frame markers (baseline, progressive, lossless, arithmetic...): not C4, C8, CC.
_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


def _jpeg(data: bytes) -> tuple[int, int] | None:
    at = 2
    while at + 4 <= len(data):
        if data[at] != 0xFF:
            return None
        marker = data[at + 1]
        if marker == 0xFF:  # fill byte
            at += 1
            continue
        if marker in (0x01, 0xD8) or 0xD0 <= marker <= 0xD7:  # no length
            at += 2
            continue
        if marker in (0xD9, 0xDA):  # end of image, start of scan: no frame header before it
            return None
        (length,) = struct.unpack(">H", data[at + 2:at + 4])
        if marker in _SOF:
            if at + 9 > len(data):
                return None
            height, width = struct.unpack(">HH", data[at + 5:at + 9])
            return width, height
        at += 2 + length
    return None


def _bmp(data: bytes) -> tuple[int, int] | None:
    if len(data) < 26:
        return None
    (size,) = struct.unpack("<I", data[14:18])
    if size == 12:  # OS/2 BITMAPCOREHEADER
        return struct.unpack("<HH", data[18:22])
    width, height = struct.unpack("<ii", data[18:26])
    return abs(width), abs(height)


_PNM_TOKEN = re.compile(rb"(?:\s|#[^\n]*\n?)*(\d+)")


def _pnm(data: bytes) -> tuple[int, int] | None:
    head = data[:4096]
    if head[:2] == b"P7":  # PAM: WIDTH and HEIGHT lines
        width = re.search(rb"\nWIDTH\s+(\d+)", head)
        height = re.search(rb"\nHEIGHT\s+(\d+)", head)
        return (int(width.group(1)), int(height.group(1))) if width and height else None
    first = _PNM_TOKEN.match(head, 2)
    second = _PNM_TOKEN.match(head, first.end()) if first else None
    return (int(first.group(1)), int(second.group(1))) if first and second else None


def _tiff(data: bytes) -> tuple[int, int] | None:
    order = "<" if data[:2] == b"II" else ">"
    if len(data) < 8:
        return None
    (first,) = struct.unpack(order + "I", data[4:8])
    if first + 2 > len(data):
        return None
    (count,) = struct.unpack(order + "H", data[first:first + 2])
    found: dict[int, int] = {}
    for index in range(count):
        at = first + 2 + 12 * index
        if at + 12 > len(data):
            break
        tag, kind, _ = struct.unpack(order + "HHI", data[at:at + 8])
        if tag in (256, 257):  # ImageWidth, ImageLength: SHORT or LONG, in the entry itself
            fmt = order + ("H" if kind == 3 else "I")
            found[tag] = struct.unpack(fmt, data[at + 8:at + 8 + struct.calcsize(fmt)])[0]
    return (found[256], found[257]) if 256 in found and 257 in found else None


def _webp(data: bytes) -> tuple[int, int] | None:
    chunk = data[12:16]
    if chunk == b"VP8 " and len(data) >= 30:
        width, height = struct.unpack("<HH", data[26:30])
        return width & 0x3FFF, height & 0x3FFF
    if chunk == b"VP8L" and len(data) >= 25:
        b0, b1, b2, b3 = data[21:25]
        return 1 + (b0 | (b1 & 0x3F) << 8), 1 + (b1 >> 6 | b2 << 2 | (b3 & 0x0F) << 10)
    if chunk == b"VP8X" and len(data) >= 30:
        width = int.from_bytes(data[24:27], "little") + 1
        height = int.from_bytes(data[27:30], "little") + 1
        return width, height
    return None


def _gif(data: bytes) -> tuple[int, int] | None:
    return struct.unpack("<HH", data[6:10]) if len(data) >= 10 else None


def _sun(data: bytes) -> tuple[int, int] | None:
    return struct.unpack(">II", data[4:12]) if len(data) >= 12 else None


#: (format, signature test, header reader)
_READERS: tuple[tuple[str, Callable[[bytes], bool], Callable[[bytes], tuple[int, int] | None]],
                ...] = (
    ("PNG", lambda d: d.startswith(b"\x89PNG\r\n\x1a\n"), _png),
    ("JPEG", lambda d: d.startswith(b"\xff\xd8"), _jpeg),
    ("BMP", lambda d: d.startswith(b"BM"), _bmp),
    ("PNM", lambda d: re.match(rb"P[1-7]\s", d[:3]) is not None, _pnm),
    ("TIFF", lambda d: d[:4] in (b"II*\x00", b"MM\x00*"), _tiff),
    ("WebP", lambda d: d[:4] == b"RIFF" and d[8:12] == b"WEBP", _webp),
    ("GIF", lambda d: d[:6] in (b"GIF87a", b"GIF89a"), _gif),
    ("Sun raster", lambda d: d.startswith(b"\x59\xa6\x6a\x95"), _sun),
)


def read_header(data: bytes) -> Header | str:
    """The format and dimensions the header gives, or why there are none (for a message)."""
    for name, matches, reader in _READERS:
        if matches(data):
            try:
                size = reader(data)
            except (struct.error, ValueError):
                size = None
            if size is None:
                return f"its {name} header is truncated or invalid"
            return Header(name, int(size[0]), int(size[1]))
    return f"not an image in a format sfxeh reads ({FORMATS})"


__all__ = ["FORMATS", "Header", "read_header"]

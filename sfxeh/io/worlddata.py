"""World data read from files: camera frames (decoded within the pixel limit) and range scans.

The scenario loader and the shell read a world's files through these readers, so a frame or a
scan is checked the same way wherever it comes from: its size before it is read, its pixels before
it is decoded, every cell of a scan.
"""

from __future__ import annotations

import itertools
import math
import os
from array import array
from pathlib import Path

import numpy as np

from ..common.errors import (InputError, PathError, Problem, Problems)
from ..common.files import open_input, read_input, size_words
from .imagedecoder import decode_image

MAX_IMAGE_PIXELS = 50_000_000
#: An image file larger than this is refused unread (a 50-megapixel PNG is under 150 MiB).
MAX_IMAGE_BYTES = 256 << 20


def max_image_pixels() -> int:
    """The pixel limit in force: $SFXEH_MAX_IMAGE_PIXELS if set, else :data:`MAX_IMAGE_PIXELS`."""
    text = os.environ.get("SFXEH_MAX_IMAGE_PIXELS", "").strip().replace("_", "")
    if not text:
        return MAX_IMAGE_PIXELS
    if not text.isdigit() or int(text) <= 0:
        raise InputError(f"SFXEH_MAX_IMAGE_PIXELS must be a positive whole number of pixels, "
                         f"got {os.environ['SFXEH_MAX_IMAGE_PIXELS']!r}")
    return int(text)


#: Decoded frames (or why a file is not one) by file identity, within one load.
ImageCache = dict[tuple[int, int, int, int], "np.ndarray | str"]


def read_image(out: Problems, path: Path, line: int | None, sensor: str,
               cache: ImageCache | None = None, max_pixels: int | None = None
               ) -> np.ndarray | None:
    """An 8-bit gray or BGR image, or a problem saying why the file is not one.

    The dimensions are read from the header first (:mod:`sfxeh.io.imageheader`) and the frame is
    decoded only within ``max_pixels`` (default :func:`max_image_pixels`).  With ``cache``, a
    file listed many times is read and decoded once (the frames are then one array): the cache
    is looked up by the file's identity before the file is read.
    """
    try:
        limit = max_pixels if max_pixels is not None else max_image_pixels()
    except InputError as exc:
        out.add(line, str(exc))
        return None
    key = _identity(path) if cache is not None else None
    found = cache.get(key) if cache is not None and key is not None else None
    if found is None:
        try:
            data = read_input(path, MAX_IMAGE_BYTES)
        except PathError as exc:
            return _unreadable(out, line, f"image file for {sensor}", path, exc)
        except InputError as exc:
            out.add(line, str(exc))
            return None
        found = decode_image(data, limit)
        if cache is not None and key is not None:
            cache[key] = found
    if isinstance(found, str):
        out.add(line, f"image file for {sensor} {found}: {path}")
        return None
    return found


def _unreadable(out: Problems, line: int | None, what: str, path: Path, exc: PathError) -> None:
    """Record why a world file cannot be read ("image file for bw_camera not found: x.png")."""
    out.add(line, f"{what} {'not found' if exc.missing else exc.problem}: {path}")


def _identity(path: Path) -> tuple[int, int, int, int] | None:
    try:
        info = os.stat(path)
    except (OSError, ValueError):  # ValueError: a NUL character in the name
        return None
    return info.st_dev, info.st_ino, info.st_mtime_ns, info.st_size


#: A range file larger than this is refused unread (a day of 1081-beam scans at 40 Hz is ~2 GiB;
#: scenarios hold seconds of them).
MAX_RANGE_BYTES = 256 << 20
#: A longer line of a range file is refused (a 1081-beam laser scan is ~8 KiB).
MAX_RANGE_LINE = 1 << 20


def read_ranges(out: Problems, path: Path, line: int | None, sensor: str) -> np.ndarray | None:
    """Range scans: one scan per line, one column per transducer, metres (``#`` comments).

    Read line by line into one flat array of doubles, so memory is about 8 bytes per value (the
    text of a value takes 5 to 8), not a Python float and a list slot per value.
    """
    try:
        stream = open_input(path, MAX_RANGE_BYTES)
    except PathError as exc:
        return _unreadable(out, line, f"range file for {sensor}", path, exc)

    def bad(number: int, message: str) -> None:
        out.items.append(Problem(str(path), number, f"range scan for {sensor}{message}"))

    values = array("d")
    width = None
    with stream:
        for number in itertools.count(1):
            try:
                raw = stream.readline(MAX_RANGE_LINE + 1)
            except OSError as exc:
                out.add(line, f"range file for {sensor} cannot be read: {path}: "
                        f"{exc.strerror or exc}")
                return None
            if not raw:
                break
            if len(raw) > MAX_RANGE_LINE and not raw.endswith(b"\n"):
                bad(number, f": line longer than {size_words(MAX_RANGE_LINE)} (one scan per "
                    "line, one column per transducer)")
                return None
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                bad(number, f": not UTF-8 text ({exc.reason} at byte {exc.start})")
                return None
            stripped = text.split("#", 1)[0].strip()
            if not stripped:
                continue
            cells = stripped.split(",")
            try:
                row = [float(c) for c in cells]
            except ValueError:
                bad(number, f": not numbers: {stripped[:60]!r}")
                return None
            if width is None:
                width = len(row)
            elif len(row) != width:
                bad(number, f" has {len(row)} columns, expected {width} (one per transducer)")
                return None
            if any(math.isinf(v) for v in row):
                bad(number, ": infinite range")
                return None
            values.extend(row)
    if width is None:
        out.add(line, f"range file for {sensor} holds no scan: {path}")
        return None
    return np.frombuffer(values, dtype=float).reshape(-1, width)


__all__ = ["ImageCache", "MAX_IMAGE_BYTES", "MAX_IMAGE_PIXELS", "MAX_RANGE_BYTES", "MAX_RANGE_LINE", "max_image_pixels", "read_image", "read_ranges"]

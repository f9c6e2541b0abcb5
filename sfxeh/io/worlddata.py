"""World data read from files: camera frames (decoded within the pixel limit) and range scans;
and a scalar sensor's readings, given in the scenario itself.

The scenario loader and the shell read a world's files through these readers, so a frame or a
scan is checked the same way wherever it comes from: its size before it is read, its pixels before
it is decoded, every cell of a scan.  A scenario's history of earlier readings (``world.history``)
is read here too (:func:`read_history`).
"""

from __future__ import annotations

import itertools
import math
import os
from array import array
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..common.errors import (InputError, PathError, Problem, Problems)
from ..fusion.history import History
from ..fusion.validity import validity_of
from ..fusion.vocabulary import DataKind
from ..common.files import open_input, read_input, size_words
from .imagedecoder import decode_image

if TYPE_CHECKING:
    from ..knowledge import KnowledgeBase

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
    """An 8-bit or 16-bit (as the file holds it) gray or BGR image, or a problem saying why the
    file is not one.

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
        found = decode_image(data, limit, keep_16bit=True)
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

    A cell may say what REP 117 lets a driver say: empty or ``nan`` an erroneous reading (NaN),
    ``inf`` (or ``+inf``) no return, ``-inf`` too close; their validity is the caller's to work
    out against the sensor's limits (:func:`sfxeh.fusion.validity.validity_of`).  A file of
    numbers only reads as it always has.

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
                row = [float(c) if c.strip() else math.nan for c in cells]
            except ValueError:
                bad(number, f": not numbers: {stripped[:60]!r}")
                return None
            if width is None:
                width = len(row)
            elif len(row) != width:
                bad(number, f" has {len(row)} columns, expected {width} (one per transducer)")
                return None
            values.extend(row)
    if width is None:
        out.add(line, f"range file for {sensor} holds no scan: {path}")
        return None
    return np.frombuffer(values, dtype=float).reshape(-1, width)


#: The most readings a scenario may give a scalar sensor (``world.values``, ``world.history``).
MAX_VALUES = 100_000
#: The words a scalar reading may be besides a number, as a range file's cells may say them.
_NAMED = {"nan": math.nan, "inf": math.inf, "+inf": math.inf, "-inf": -math.inf}


def typed_reading(text: str) -> object:
    """A reading typed on a command line or at a prompt: a number where it reads as one, else
    the word (for :func:`read_values` to take, ``nan``, or to refuse)."""
    try:
        return float(text)
    except ValueError:
        return text


def read_values(out: Problems, value: object, line: int | None, where: str
                ) -> np.ndarray | None:
    """A scalar sensor's readings from a scenario (``world.values.SENSOR``): one number, or a
    list of them oldest first; a reading the sensor did not give is ``.nan`` (or ``nan``,
    ``inf``, ``-inf`` as a range file's cells say them).  A read-only 1-D float64 array, or None
    with the problem added to ``out``."""
    items = value if isinstance(value, list) else [value]
    if not items:
        out.add(line, f"{where}: expected a number or a list of numbers (oldest first), got an "
                "empty list")
        return None
    if len(items) > MAX_VALUES:
        out.add(line, f"{where}: {len(items)} readings, more than {MAX_VALUES:,}")
        return None
    readings = []
    for index, item in enumerate(items):
        at = f"[{index}]" if isinstance(value, list) else ""
        if isinstance(item, str) and item.strip().lower() in _NAMED:
            readings.append(_NAMED[item.strip().lower()])
        elif isinstance(item, (int, float)) and not isinstance(item, bool):
            try:
                readings.append(float(item))
            except OverflowError:  # an integer beyond any double
                out.add(line, f"{where}{at}: {str(item)[:20]}... ({len(str(item))} digits) is "
                        "too large for a reading")
                return None
        else:
            out.add(line, f"{where}{at}: expected a number (or .nan for no reading), got "
                    f"{item!r:.60}")
            return None
    array_ = np.array(readings, dtype=np.float64)
    array_.flags.writeable = False
    return array_


__all__ = ["ImageCache", "MAX_IMAGE_BYTES", "MAX_IMAGE_PIXELS", "MAX_RANGE_BYTES", "MAX_RANGE_LINE", "MAX_VALUES", "max_image_pixels", "read_history", "read_image", "read_ranges", "read_values", "typed_reading"]


def read_history(out: Problems, kb: "KnowledgeBase", sensor: str, value: object,
                 line: int | None, base: Path, cache: ImageCache | None = None
                 ) -> History | None:
    """A scenario's ``world.history.SENSOR``: its earlier readings, oldest first, from a list
    of files (image files for a camera, one earlier frame each; range files for a range sensor,
    each scan of them one earlier reading) or of numbers (a scalar sensor), or None with the
    problems added to ``out``.

    The sensor must keep a history (sensors.yaml ``history: N``) of at least as many readings;
    they are one cycle apart (``k / rate`` seconds back for the reading ``k`` cycles back, the
    knowledge base's ``rate``), and a range sensor's keep their validity against its ``range:``.
    """
    where = f"world.history.{sensor}"
    spec = kb.sensors[sensor]
    if spec.history == 0:
        out.add(line, f"{where}: the sensor keeps no history (declare history: N for it in "
                f"sensors.yaml)")
        return None
    if spec.data == DataKind.SCALAR:
        values = read_values(out, value, line, where)
        if values is None:
            return None
        if values.size > spec.history:
            out.add(line, f"{where}: {values.size} earlier readings, more than the "
                    f"{spec.history} the sensor keeps (sensors.yaml history: {spec.history})")
            return None
        return History.of_values(values, [(values.size - k) / kb.rate
                                          for k in range(values.size)])
    files = [value] if isinstance(value, str) else value
    if not isinstance(files, list) or not files or not all(isinstance(f, str) for f in files):
        out.add(line, f"{where}: expected a list of file paths, oldest first, got {value!r}")
        return None
    if spec.data not in ("image", "ranges"):
        out.add(line, f"{where}: the sensor has no data to keep (data: {spec.data})")
        return None
    before = len(out.items)
    if spec.data == "image":
        frames = [read_image(out, base / f, line, sensor, cache) for f in files]
        count = len(frames)
    else:
        blocks = [read_ranges(out, base / f, line, sensor) for f in files]
        widths = {b.shape[1] for b in blocks if b is not None}
        if len(widths) > 1:
            out.add(line, f"{where}: the files have {' and '.join(map(str, sorted(widths)))} "
                    "columns; one sensor's scans have one width")
        count = sum(b.shape[0] for b in blocks if b is not None)
    if len(out.items) > before:
        return None
    if count > spec.history:
        out.add(line, f"{where}: {count} earlier readings, more than the {spec.history} the "
                f"sensor keeps (sensors.yaml history: {spec.history})")
        return None
    ages = [(count - k) / kb.rate for k in range(count)]
    if spec.data == "image":
        return History.of_frames([f for f in frames if f is not None], ages)
    scans = np.vstack([b for b in blocks if b is not None])
    return History(tuple(ages), scans=scans, validity=validity_of(scans, spec.range))

"""Decompression limits for robot logs: nothing a log holds expands past a bound.

A rosbag2 may be compressed three ways, and each is decompressed by the ``rosbags`` library: an
MCAP file's chunks (``lz4`` or ``zstd``, with their uncompressed size declared in the chunk
record), a whole storage file (``compression_mode: file``, expanded into a temporary folder
before it is read) or each message (``compression_mode: message``).  A chunk, file or message
of a hundred kilobytes can expand to gigabytes (a "decompression bomb"), so every one of them
goes through the bounded decompressors of this module, which :func:`install` puts in the
library's place:

- what one compressed piece may expand to is :func:`limit_for` its compressed size: at most
  :data:`RATIO` times it, and never less than :data:`FLOOR` (sensor data compresses by a few
  times; a run of zeros by thousands);
- an MCAP chunk whose declared uncompressed size is past that limit is refused before a byte is
  decompressed, and one that expands past what it declares is cut off at the declared size;
- a compressed storage file whose zstd frames declare a total past the limit is refused before
  anything is written to the temporary folder, and its expansion is stopped at the limit when
  the frames do not say.

Past a limit the log is refused with :class:`DecompressionLimit` (an
:class:`~sfxeh.common.errors.InputError`, exit 2) saying what would have expanded to how much.
"""

from __future__ import annotations

import io
import threading
from typing import Any, BinaryIO, Callable

from ..common.errors import InputError
from ..common.files import size_words

#: What one compressed piece may expand to, at most, per byte of it.
RATIO = 100
#: ... and never less than this (bytes): a small chunk of real images is allowed its frames.
FLOOR = 64 * 1024 * 1024
#: Bytes decompressed per step while a file is expanded.
_STEP = 1 << 20


class DecompressionLimit(InputError):
    """A compressed part of a log would expand past its limit."""


def limit_for(compressed: int) -> int:
    """The most bytes ``compressed`` bytes may expand to."""
    return max(FLOOR, RATIO * max(0, int(compressed)))


def _refused(what: str, size: int | None, compressed: int, limit: int) -> DecompressionLimit:
    grows = f"declares {size_words(size)}" if size is not None else "expands"
    return DecompressionLimit(
        f"{what} of {size_words(compressed)} {grows}, more than the limit of "
        f"{size_words(limit)} ({RATIO} times its size, at least {size_words(FLOOR)}): "
        "refused as a decompression bomb")


def _zstd() -> Any:
    try:
        from compression import zstd  # type: ignore[import-not-found]
    except ImportError:
        from backports import zstd  # type: ignore[import-not-found,no-redef]
    return zstd


def zstd_bounded(data: bytes, limit: int, what: str = "zstd data") -> bytes:
    """``data`` decompressed (every frame), or DecompressionLimit past ``limit`` bytes."""
    zstd = _zstd()
    out: list[bytes] = []
    total = 0
    rest = bytes(data)
    while rest:
        decompressor = zstd.ZstdDecompressor()
        feed = rest
        while not decompressor.eof:
            piece = decompressor.decompress(feed, max_length=min(_STEP, limit - total + 1))
            feed = b""
            total += len(piece)
            if total > limit:
                raise _refused(what, None, len(data), limit)
            out.append(piece)
            if not piece and decompressor.needs_input:
                raise InputError(f"{what}: a zstd frame is truncated")
        rest = decompressor.unused_data
    return b"".join(out)


def lz4_bounded(data: bytes, limit: int, what: str = "lz4 data") -> bytes:
    """``data`` (an LZ4 frame) decompressed, or DecompressionLimit past ``limit`` bytes."""
    from lz4.frame import LZ4FrameDecompressor  # type: ignore[import-untyped]

    decompressor = LZ4FrameDecompressor()
    out = []
    total = 0
    piece = decompressor.decompress(data, max_length=min(_STEP, limit + 1))
    while True:
        total += len(piece)
        if total > limit:
            raise _refused(what, None, len(data), limit)
        out.append(piece)
        if decompressor.eof or not piece:
            break
        piece = decompressor.decompress(b"", max_length=min(_STEP, limit - total + 1))
    return b"".join(out)


def chunk(data: bytes, compression: str, size: int) -> bytes:
    """An MCAP chunk's records: refused when its declared ``size`` is past the limit for its
    compressed length, and never more than ``size`` bytes decompressed (a chunk that expands
    further is cut there, and the library's size check then refuses it)."""
    limit = limit_for(len(data))
    if size > limit:
        raise _refused(f"MCAP chunk ({compression})", size, len(data), limit)
    if compression == "zstd":
        return _cut(zstd_bounded, data, size)
    if compression == "lz4":
        return _cut(lz4_bounded, data, size)
    return data


def _cut(decompress: Callable[[bytes, int, str], bytes], data: bytes, size: int) -> bytes:
    try:
        return decompress(data, size, "MCAP chunk")
    except DecompressionLimit:
        raise DecompressionLimit(f"an MCAP chunk of {size_words(len(data))} expands past the "
                                 f"{size_words(size)} it declares: the log is corrupt or "
                                 "hostile") from None


def declared_size(stream: BinaryIO) -> int | None:
    """The content size the first zstd frame of ``stream`` declares in its header (the stream
    is left where it was), or None when it does not say."""
    zstd = _zstd()
    start = stream.tell()
    try:
        head = stream.read(18)  # the longest frame header
        info = zstd.get_frame_info(head)
    except (zstd.ZstdError, OSError, ValueError):
        return None
    finally:
        stream.seek(start)
    size = info.decompressed_size
    return None if size is None else int(size)


class _BoundedReader(io.RawIOBase):
    """A decompressing reader that fails once more than ``limit`` bytes came out."""

    def __init__(self, inner: Any, limit: int, compressed: int, what: str) -> None:
        self._inner, self._limit, self._compressed, self._what = inner, limit, compressed, what
        self._total = 0

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: Any) -> int:
        data = self._inner.read(min(len(buffer), self._limit - self._total + 1))
        self._total += len(data)
        if self._total > self._limit:
            raise _refused(self._what, None, self._compressed, self._limit)
        buffer[: len(data)] = data
        return len(data)

    def close(self) -> None:
        self._inner.close()
        super().close()


class _BoundedZstd:
    """The ``zstd`` module as the bag reader sees it: bounded ``decompress`` and ``open``."""

    def __init__(self, real: Any) -> None:
        self._real = real

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)

    def decompress(self, data: bytes) -> bytes:
        return zstd_bounded(data, limit_for(len(data)), "a compressed message")

    def open(self, stream: BinaryIO, mode: str = "rb", **kwargs: Any) -> Any:
        stream.seek(0, io.SEEK_END)
        compressed = stream.tell()
        stream.seek(0)
        limit = limit_for(compressed)
        what = f"compressed storage file {getattr(stream, 'name', '')!s}".rstrip()
        size = declared_size(stream)
        if size is not None and size > limit:
            raise _refused(what, size, compressed, limit)
        inner = self._real.open(stream, mode, **kwargs)
        return io.BufferedReader(_BoundedReader(inner, limit, compressed, what), _STEP)


_installed = False
_lock = threading.Lock()


def install() -> None:
    """Put the bounded decompressors in the ``rosbags`` reader's place (once per process)."""
    global _installed
    with _lock:
        if _installed:
            return
        from rosbags.rosbag2 import reader, storage_mcap

        table = getattr(storage_mcap, "DECOMPRESSORS", None)
        if isinstance(table, dict):
            table["lz4"] = lambda data, size: chunk(data, "lz4", size)
            table["zstd"] = lambda data, size: chunk(data, "zstd", size)
        if hasattr(reader, "zstd") and not isinstance(reader.zstd, _BoundedZstd):
            reader.zstd = _BoundedZstd(reader.zstd)
        _installed = True


__all__ = ["DecompressionLimit", "FLOOR", "RATIO", "chunk", "declared_size", "install",
           "limit_for", "lz4_bounded", "zstd_bounded"]

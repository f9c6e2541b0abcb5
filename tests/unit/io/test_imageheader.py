"""sfxeh.io.imageheader: dimensions from the header, so a frame is checked before it is decoded."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sfxeh.io.imageheader import Header, read_header

#: Every format the header readers know that this OpenCV can write.
EXTENSIONS = [".png", ".jpg", ".bmp", ".ppm", ".pgm", ".pbm", ".pam", ".tiff", ".webp", ".gif",
              ".ras"]


def encoded(extension: str, width: int, height: int) -> bytes:
    channels = 1 if extension in (".pgm", ".pbm") else 3
    image = np.full((height, width, channels), 90, np.uint8)
    if not cv2.haveImageWriter("x" + extension):
        pytest.skip(f"this OpenCV writes no {extension}")
    ok, buffer = cv2.imencode(extension, image)
    assert ok
    return buffer.tobytes()


@pytest.mark.parametrize("extension", EXTENSIONS)
@pytest.mark.parametrize("width, height", [(37, 23), (640, 480), (8, 300)])
def test_the_header_gives_what_opencv_decodes(extension: str, width: int, height: int) -> None:
    data = encoded(extension, width, height)
    header = read_header(data)
    assert isinstance(header, Header), header
    decoded = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    assert (header.width, header.height) == (decoded.shape[1], decoded.shape[0])
    assert header.pixels == width * height


def test_a_jpeg_with_metadata_before_its_frame_header() -> None:
    data = encoded(".jpg", 64, 48)
    app1 = b"\xff\xe1" + (2 + 1000).to_bytes(2, "big") + b"Exif\0\0" + bytes(994)
    header = read_header(data[:2] + app1 + data[2:])
    assert isinstance(header, Header) and (header.width, header.height) == (64, 48)


@pytest.mark.parametrize("extension", [".png", ".jpg", ".bmp", ".tiff", ".webp", ".gif"])
def test_a_truncated_header_is_named(extension: str) -> None:
    data = encoded(extension, 37, 23)
    cut = {".png": 20, ".jpg": 4, ".bmp": 20, ".tiff": 8, ".webp": 20, ".gif": 8}[extension]
    found = read_header(data[:cut])
    assert isinstance(found, str) and "header is truncated or invalid" in found


def test_anything_else_is_no_format_sfxeh_reads() -> None:
    assert read_header(b"hello, I am not a picture").startswith(
        "not an image in a format sfxeh reads (PNG, JPEG")


@given(st.binary(max_size=64), st.sampled_from([b"", b"\x89PNG\r\n\x1a\n", b"\xff\xd8", b"BM",
                                                b"P6 ", b"II*\x00", b"MM\x00*", b"GIF89a"]))
def test_no_bytes_make_the_header_reader_raise(tail: bytes, head: bytes) -> None:
    assert isinstance(read_header(head + tail), (Header, str))

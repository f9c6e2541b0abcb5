"""The one image decoder (sfxeh.io.imagedecoder): scenario image files and robot logs' compressed
images are decoded by the same code, with the same pixel limit, so the two cannot drift apart
(they had: a log's image was never checked for its shape or size)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from sfxeh.io.imagedecoder import decode_image
from sfxeh.io.rosbag import _Skip, compressed_image
from sfxeh.common.errors import Problems
from sfxeh.io.worlddata import read_image

GRAY = (np.arange(64 * 48, dtype=np.uint32).reshape(48, 64) % 251).astype(np.uint8)


def _png(frame: np.ndarray) -> bytes:
    ok, encoded = cv2.imencode(".png", frame)
    assert ok
    return encoded.tobytes()


def _message(data: bytes) -> SimpleNamespace:
    return SimpleNamespace(format="png", data=np.frombuffer(data, np.uint8))


def test_a_file_and_a_logged_image_of_the_same_bytes_decode_to_the_same_frame(
        tmp_path: Path) -> None:
    bgra = np.dstack([GRAY, GRAY // 2, GRAY // 3, np.full_like(GRAY, 255)])
    data = _png(bgra)
    path = tmp_path / "frame.png"
    path.write_bytes(data)
    out = Problems("test")
    from_file = read_image(out, path, None, "camera")
    assert not out.items and from_file is not None
    from_log = compressed_image(_message(data))
    assert from_file.shape == (48, 64, 3) and from_file.flags["C_CONTIGUOUS"]
    np.testing.assert_array_equal(from_file, from_log)


def test_regression_a_logged_image_too_small_for_a_camera_frame_is_skipped() -> None:
    """The log's copy of the decoder had no size or shape checks."""
    with pytest.raises(_Skip, match=r"compressed image \('png'\) is 4x4, too small to be a "
                                    "camera frame"):
        compressed_image(_message(_png(GRAY[:4, :4])))


def test_sixteen_bits_are_scaled_from_a_log_and_refused_from_a_file() -> None:
    wide = GRAY.astype(np.uint16) * 257
    assert decode_image(_png(wide), 10**6) == "is uint16, expected 8-bit"
    np.testing.assert_array_equal(decode_image(_png(wide), 10**6, scale_16bit=True), GRAY)


def test_the_pixel_limit_and_the_formats_are_checked_before_decoding(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cv2, "imdecode", lambda *a: pytest.fail("decoded"))
    assert decode_image(_png(GRAY), 1000).startswith(
        "is 64x48 (3,072 pixels), more than the limit of 1,000 pixels")
    ok, bmp = cv2.imencode(".bmp", GRAY)
    assert ok
    assert decode_image(bmp.tobytes(), 10**6, formats=("JPEG", "PNG")) == \
        "is BMP; JPEG and PNG are read"

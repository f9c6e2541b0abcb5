"""ROS messages to sensor data (sfxeh.io.rosmsg): REP 117's meanings kept, images as sent.

The messages are rosbags' own message classes, the ones a replay deserializes; the Killian scans
and the scikit-image photographs are the data.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

pytest.importorskip("rosbags")

from sfxeh.fusion.validity import Validity  # noqa: E402
from sfxeh.io import rosmsg  # noqa: E402
from test_rosbag import (T, header, image_msg, photographs, range_msg,  # noqa: E402
                         scan_msg)

REPO = Path(__file__).resolve().parents[3]
CORNER = np.loadtxt(REPO / "scenarios" / "data" / "laser_corner.csv", delimiter=",", ndmin=2)


def test_a_laser_scan_keeps_every_reading_and_says_why_each_is_invalid() -> None:
    ranges = CORNER[0].copy()                        # a real Killian scan, 0.05 to 50 m
    ranges[:5] = [math.nan, math.inf, -math.inf, 0.01, 60.0]
    values, codes = rosmsg.laser_ranges(scan_msg(1.0, ranges))
    np.testing.assert_array_equal(values[:3], np.array([math.nan, math.inf, -math.inf]))
    np.testing.assert_allclose(values[3:], ranges[3:].astype(np.float32), rtol=1e-6)
    assert [Validity(c) for c in codes[:5]] == [Validity.ERRONEOUS, Validity.NO_RETURN,
                                                Validity.TOO_CLOSE, Validity.BELOW_MIN,
                                                Validity.ABOVE_MAX]
    assert (codes[5:] == Validity.VALID).all()
    assert not values.flags.writeable and not codes.flags.writeable


def test_the_limits_themselves_are_valid_readings() -> None:
    _, codes = rosmsg.laser_ranges(scan_msg(1.0, np.r_[0.05, 50.0, CORNER[0][2:]]))
    assert (codes == Validity.VALID).all()


@pytest.mark.parametrize("value, code", [
    (2.5, Validity.VALID), (math.inf, Validity.NO_RETURN), (-math.inf, Validity.TOO_CLOSE),
    (math.nan, Validity.ERRONEOUS), (0.1, Validity.BELOW_MIN), (10.5, Validity.ABOVE_MAX),
    (0.15, Validity.VALID), (10.0, Validity.VALID)])
def test_a_range_reading_is_what_the_driver_sent_with_its_meaning(value: float,
                                                                  code: Validity) -> None:
    reading, found = rosmsg.range_reading(range_msg(0.0, value))
    assert found is code
    assert (math.isnan(reading) and math.isnan(value)) or reading == pytest.approx(value)


def test_a_driver_that_leaves_its_limits_unset_only_has_nan_and_infinities_invalid() -> None:
    message = T["sensor_msgs/msg/Range"](header=header(0), radiation_type=0, field_of_view=0.1,
                                         min_range=0.0, max_range=0.0, range=3.0, variance=0.0)
    assert rosmsg.range_reading(message) == (3.0, Validity.VALID)


def test_sixteen_bit_frames_stay_sixteen_bits_unless_the_topic_scales_them() -> None:
    gray, _ = photographs()
    wide = gray.astype(np.uint16) * 257 + 3
    for bigendian in (False, True):
        frame = rosmsg.image(image_msg(1.0, wide, "mono16", bigendian=bigendian))
        assert frame.dtype == np.uint16
        np.testing.assert_array_equal(frame, wide)
    np.testing.assert_array_equal(rosmsg.image(image_msg(1.0, wide, "16UC1"), 255 / 65535), gray)


def test_a_sixteen_bit_png_stays_sixteen_bits() -> None:
    gray, _ = photographs()
    wide = gray.astype(np.uint16) * 250
    ok, png = cv2.imencode(".png", wide)
    assert ok
    message = T["sensor_msgs/msg/CompressedImage"](header=header(1.0), format="png",
                                                   data=png.reshape(-1))
    frame = rosmsg.compressed_image(message, max_pixels=10**6)
    assert frame.dtype == np.uint16
    np.testing.assert_array_equal(frame, wide)
    np.testing.assert_array_equal(rosmsg.compressed_image(message, 1 / 250, max_pixels=10**6),
                                  gray)


def test_colour_frames_arrive_in_the_channel_order_the_modules_read() -> None:
    _, bgr = photographs()
    np.testing.assert_array_equal(rosmsg.image(image_msg(1.0, bgr[:, :, ::-1], "rgb8")), bgr)
    rgba = np.dstack([bgr[:, :, ::-1], np.full(bgr.shape[:2], 255, np.uint8)])
    np.testing.assert_array_equal(rosmsg.image(image_msg(1.0, rgba, "rgba8")), bgr)


def test_an_unsupported_encoding_is_unusable_with_the_reason() -> None:
    gray, _ = photographs()
    message = image_msg(1.0, gray, "mono8")
    message.encoding = "bayer_rggb8"
    with pytest.raises(rosmsg.Unusable, match="'bayer_rggb8' is not supported"):
        rosmsg.image(message)

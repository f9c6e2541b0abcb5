"""ROS messages as the sensor data sfxeh's sensor modules read: the one conversion, shared.

Both ways sfxeh meets ROS data turn a message into world data with these functions and no
others: the replay of a robot log (:mod:`sfxeh.io.rosbag`, messages deserialized by ``rosbags``)
and the live ROS 2 node (:mod:`sfxeh.running.node`, messages from ``rclpy`` subscriptions), both
through :class:`sfxeh.io.topicfeed.TopicFeed`.  A function here reads only the message's fields by
name (``encoding``, ``data``, ``ranges``, ``range_min``, ...), so a rosbags dataclass and an rclpy
message (whose ``uint8[]`` fields are ``array.array`` or ``bytes``, its ``byte`` fields one-byte
``bytes``) convert alike; a message that cannot be used raises :class:`Unusable` with the reason.

- ``sensor_msgs/msg/Image``: ``mono8``, ``8UC1``, ``bgr8``, ``rgb8``, ``bgra8``, ``rgba8`` become
  the uint8 gray or BGR frame the camera modules read; 16-bit ``mono16`` and ``16UC1`` (depth)
  become 8 bits by the topic's ``scale:`` (value x scale, rounded, clipped to 0..255: ``0.051``
  maps depth in millimetres up to 5 m), by default 255/65535 (the full 16-bit range, the factor
  ``rosbags-image`` converts by).
  A frame of more pixels than the limit of scenario images (``$SFXEH_MAX_IMAGE_PIXELS``) is
  refused before its pixels are read.
- ``sensor_msgs/msg/CompressedImage``: JPEG or PNG, its header checked against the same pixel
  limit before OpenCV decodes it.
- ``sensor_msgs/msg/LaserScan``: the ranges in metres.  As the message definition says, values
  outside ``[range_min, range_max]`` are discarded: they read ``range_max`` (no return, as a sonar
  that hears no echo), ``-inf`` (too close, REP 117) reads ``range_min``.
- ``sensor_msgs/msg/Range``: one reading; ``+inf`` reads ``max_range``, ``-inf`` ``min_range`` and
  NaN (an erroneous reading) ``max_range``.
- ``diagnostic_msgs/msg/DiagnosticStatus``: its level as an int (:func:`level_of`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .imagedecoder import decode_image

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
RANGE = "sensor_msgs/msg/Range"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"

#: The message types that can carry each kind of sensor data (sensors.yaml ``data``).
TYPES_FOR: Mapping[str, tuple[str, ...]] = {
    "image": (IMAGE, COMPRESSED),
    "ranges": (LASER_SCAN, RANGE),
}
#: Raw image encodings read, and the OpenCV layout each becomes (``rosbags-image`` names).
ENCODINGS: Mapping[str, str] = {
    "mono8": "mono8", "8UC1": "mono8", "mono16": "mono8", "16UC1": "mono8",
    "bgr8": "bgr8", "rgb8": "bgr8", "bgra8": "bgr8", "rgba8": "bgr8",
}
#: diagnostic_msgs/msg/DiagnosticStatus levels.
OK, WARN, ERROR, STALE = 0, 1, 2, 3


class Unusable(Exception):
    """This message cannot be used (the reason is the message); its sensor goes on without it."""


def level_of(value: Any) -> int:
    """A DiagnosticStatus level as an int: rosbags gives an int, rclpy a one-byte ``bytes``
    (the message declares the field ``byte``)."""
    if isinstance(value, (bytes, bytearray)):
        return value[0] if value else OK
    return int(value)


def scaled(frame: np.ndarray, scale: float | None) -> np.ndarray:
    """A 16-bit frame in the 8 bits the camera modules read: value x ``scale``, rounded and
    clipped to 0..255 (None: 255/65535, the full 16-bit range, the factor ``rosbags-image``
    converts 16 to 8 bits by)."""
    factor = 255.0 / 65535.0 if scale is None else scale
    return np.clip(np.rint(frame.astype(np.float64) * factor), 0, 255).astype(np.uint8)


def image(message: Any, scale: float | None = None) -> np.ndarray:
    """A sensor_msgs/msg/Image as a uint8 gray or BGR frame (rows padded by ``step`` allowed);
    a 16-bit one (``mono16``, ``16UC1`` depth) read by ``rosbags-image`` and brought to 8 bits
    by ``scale`` (the topic's ``scale:``, :func:`scaled`)."""
    from rosbags.image import ImageError, image_to_cvimage

    encoding = str(message.encoding)
    if encoding not in ENCODINGS:
        raise Unusable(f"image encoding {encoding!r} is not supported (supported: "
                    f"{', '.join(ENCODINGS)})")
    channels = {"mono8": 1, "8UC1": 1, "mono16": 2, "16UC1": 2}.get(encoding)
    bytes_per_pixel = channels or (3 if encoding in ("bgr8", "rgb8") else 4)
    height, width, step = int(message.height), int(message.width), int(message.step)
    from .worlddata import max_image_pixels

    limit = max_image_pixels()
    if height * width > limit:
        raise Unusable(f"image is {width}x{height} ({height * width:,} pixels), more than the "
                       f"limit of {limit:,} pixels (set SFXEH_MAX_IMAGE_PIXELS to allow larger "
                       "images)")
    row = width * bytes_per_pixel
    data = np.asarray(message.data, dtype=np.uint8).reshape(-1)
    if height < 1 or width < 1 or step < row or data.size < step * height:
        raise Unusable(f"image {width}x{height} {encoding} with step {step} needs "
                    f"{step * height} bytes, the message has {data.size}")
    packed = data[: step * height].reshape(height, step)[:, :row].copy().reshape(-1)
    frame = _RawImage(encoding, height, width, bool(message.is_bigendian), packed)
    wide = encoding in ("mono16", "16UC1")
    try:  # rosbags-image reads the pixels (byte order included) and converts colour spaces
        out = image_to_cvimage(frame, None if wide else ENCODINGS[encoding])  # type: ignore[arg-type]
    except (ImageError, ValueError, TypeError) as exc:
        raise Unusable(f"image {encoding} does not convert: {exc}") from None
    if wide:  # 16 to 8 bits by the stated scale, rounded (rosbags-image would truncate)
        out = scaled(out, scale)
    return np.ascontiguousarray(out, dtype=np.uint8)


@dataclass(frozen=True)
class _RawImage:
    encoding: str
    height: int
    width: int
    is_bigendian: bool
    data: np.ndarray


def compressed_image(message: Any, scale: float | None = None) -> np.ndarray:
    """A sensor_msgs/msg/CompressedImage (JPEG or PNG) as a uint8 gray or BGR frame, decoded as a
    scenario's image file is (``sfxeh.io.imagedecoder``); a 16-bit PNG brought to 8 bits by
    ``scale`` (the topic's ``scale:``, as :func:`scaled`)."""
    from .worlddata import max_image_pixels

    frame = decode_image(bytes(np.asarray(message.data, dtype=np.uint8)), max_image_pixels(),
                         formats=("JPEG", "PNG"),
                         scale_16bit=True if scale is None else float(scale))
    if isinstance(frame, str):
        raise Unusable(f"compressed image ({message.format!r}) {frame}")
    return frame


def laser_ranges(message: Any) -> np.ndarray:
    """A LaserScan's ranges in metres, discarded values as the module says."""
    low, high = float(message.range_min), float(message.range_max)
    ranges = np.asarray(message.ranges, dtype=np.float64).copy()
    if ranges.size == 0:
        raise Unusable("laser scan has no ranges")
    too_close = ranges == -np.inf
    outside = ~np.isfinite(ranges) | (ranges < low) | (ranges > high)
    ranges[outside] = high
    ranges[too_close] = low
    return ranges


def range_reading(message: Any) -> float:
    """One Range message's reading in metres (REP 117 for the infinities)."""
    value, low, high = float(message.range), float(message.min_range), float(message.max_range)
    if value == -math.inf:
        return low
    if not math.isfinite(value) or value > high:
        return high
    return max(value, low)


__all__ = ["COMPRESSED", "DIAGNOSTICS", "ENCODINGS", "ERROR", "IMAGE", "LASER_SCAN", "OK", "RANGE",
           "STALE", "TYPES_FOR", "Unusable", "WARN", "compressed_image", "image", "laser_ranges",
           "level_of", "range_reading", "scaled"]

"""ROS messages as the sensor data sfxeh's sensor modules read: the one conversion, shared.

Both ways sfxeh meets ROS data use this module and nothing else to turn a message into world
data: the replay of a robot log (:mod:`sfxeh.io.rosbag`, messages deserialized by ``rosbags``)
and a live ROS 2 node (messages from ``rclpy`` subscriptions).  A function here reads only the
message's fields by name (``encoding``, ``data``, ``ranges``, ``range_min``, ...), so a rosbags
dataclass and an rclpy message convert alike; a message that cannot be used raises
:class:`Unusable` with the reason, and the caller decides what that means (the replay skips the
message and reports it, the sensor's data grows stale).

Ranges keep REP 117's meanings (:mod:`sfxeh.fusion.validity`): the values are the driver's, NaN
and the infinities included, and each comes with its :class:`~sfxeh.fusion.validity.Validity`
code against the limits the message itself carries.

- ``sensor_msgs/msg/LaserScan``: :func:`laser_ranges`, the ranges and their validity against
  ``[range_min, range_max]``.
- ``sensor_msgs/msg/Range``: :func:`range_reading`, the reading and its validity against
  ``[min_range, max_range]`` (one transducer; the replay assembles rings of them).
- ``sensor_msgs/msg/Image``: :func:`image`.  ``mono8``/``8UC1`` become a gray uint8 frame and
  ``bgr8``/``rgb8``/``bgra8``/``rgba8`` a BGR uint8 frame (the channel order OpenCV and the
  camera modules use; alpha, which says nothing of the scene, is dropped).  ``mono16``/``16UC1``
  stay 16 bits (a uint16 frame, byte order resolved) unless the topic gives a ``scale:``, which
  brings them to 8 bits (value x scale, rounded, clipped to 0..255) for modules written for 8.
- ``std_msgs/msg/Float64`` and ``std_msgs/msg/Float32``: :func:`scalar_reading`, a scalar
  sensor's reading (a weight plate's load) as the driver sent it; as REP 117 has it for ranges,
  NaN (or an infinity) is a reading that is not valid, kept as it is for the sensor modules.
- ``sensor_msgs/msg/CompressedImage``: :func:`compressed_image`, JPEG or PNG decoded by
  :func:`sfxeh.io.imagedecoder.decode_image` within the pixel limit; a 16-bit PNG stays 16 bits
  unless the topic gives a ``scale:``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..fusion.validity import RangeLimits, Validity, validity_of
from .imagedecoder import decode_image

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
RANGE = "sensor_msgs/msg/Range"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"
FLOAT64 = "std_msgs/msg/Float64"
FLOAT32 = "std_msgs/msg/Float32"

#: The message types that can carry each kind of sensor data (sensors.yaml ``data``).
TYPES_FOR: Mapping[str, tuple[str, ...]] = {
    "image": (IMAGE, COMPRESSED),
    "ranges": (LASER_SCAN, RANGE),
    "scalar": (FLOAT64, FLOAT32),
}
#: Raw image encodings read, and the layout each becomes (``rosbags-image`` names): 8-bit gray,
#: 8-bit BGR, or 16-bit gray kept as it is.
ENCODINGS: Mapping[str, str] = {
    "mono8": "mono8", "8UC1": "mono8", "mono16": "mono16", "16UC1": "mono16",
    "bgr8": "bgr8", "rgb8": "bgr8", "bgra8": "bgr8", "rgba8": "bgr8",
}
_BYTES_PER_PIXEL: Mapping[str, int] = {
    "mono8": 1, "8UC1": 1, "mono16": 2, "16UC1": 2, "bgr8": 3, "rgb8": 3, "bgra8": 4, "rgba8": 4,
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


def scaled(frame: np.ndarray, scale: float) -> np.ndarray:
    """A 16-bit frame in 8 bits: value x ``scale``, rounded and clipped to 0..255 (a topic's
    ``scale:``; 255/65535 maps the full 16-bit range)."""
    return np.clip(np.rint(frame.astype(np.float64) * scale), 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class _RawImage:
    encoding: str
    height: int
    width: int
    is_bigendian: bool
    data: np.ndarray


def image(message: Any, scale: float | None = None) -> np.ndarray:
    """A sensor_msgs/msg/Image as the frame its camera sent: uint8 gray or BGR, or uint16 gray
    for ``mono16``/``16UC1`` (rows padded by ``step`` allowed); ``scale`` (the topic's
    ``scale:``) brings a 16-bit frame to 8 bits (:func:`scaled`)."""
    from rosbags.image import ImageError, image_to_cvimage

    encoding = str(message.encoding)
    if encoding not in ENCODINGS:
        raise Unusable(f"image encoding {encoding!r} is not supported (supported: "
                       f"{', '.join(ENCODINGS)})")
    bytes_per_pixel = _BYTES_PER_PIXEL[encoding]
    height, width, step = int(message.height), int(message.width), int(message.step)
    from .worlddata import max_image_pixels

    limit = max_image_pixels()
    if height * width > limit:
        raise Unusable(f"image is {width}x{height} ({height * width:,} pixels), more than the "
                       f"limit of {limit:,} pixels (set SFXEH_MAX_IMAGE_PIXELS to allow larger "
                       "images)")
    row = width * bytes_per_pixel
    data = np.asarray(message.data, dtype=np.uint8).reshape(-1)
    if height < 1 or width < 1:
        raise Unusable(f"image {width}x{height} {encoding} has no pixels")
    if step < row:
        raise Unusable(f"image {width}x{height} {encoding}: its step {step} is shorter than a "
                       f"row ({width} pixels of {bytes_per_pixel} bytes need a step of at least "
                       f"{row})")
    if data.size < step * height:
        raise Unusable(f"image {width}x{height} {encoding} with step {step} needs "
                       f"{step * height} bytes, the message has {data.size}")
    packed = data[: step * height].reshape(height, step)[:, :row].copy().reshape(-1)
    frame = _RawImage(encoding, height, width, bool(message.is_bigendian), packed)
    wide = ENCODINGS[encoding] == "mono16"
    try:  # rosbags-image reads the pixels (byte order included) and converts colour spaces
        out = image_to_cvimage(frame, None if wide else ENCODINGS[encoding])  # type: ignore[arg-type]
    except (ImageError, ValueError, TypeError) as exc:
        raise Unusable(f"image {encoding} does not convert: {exc}") from None
    if wide:
        out = np.asarray(out, dtype=np.uint16)
        return np.ascontiguousarray(scaled(out, scale) if scale is not None else out)
    return np.ascontiguousarray(out, dtype=np.uint8)


def compressed_image(message: Any, scale: float | None = None, *,
                     max_pixels: int | None = None) -> np.ndarray:
    """A sensor_msgs/msg/CompressedImage (JPEG or PNG) as the frame its camera sent, decoded as a
    scenario's image file is (:mod:`sfxeh.io.imagedecoder`): uint8 gray or BGR, a 16-bit PNG
    uint16 unless ``scale`` (the topic's ``scale:``) brings it to 8 bits.  ``max_pixels``: the
    pixel limit (default: that of scenario images, ``$SFXEH_MAX_IMAGE_PIXELS``)."""
    if max_pixels is None:
        from .worlddata import max_image_pixels

        max_pixels = max_image_pixels()
    frame = decode_image(bytes(np.asarray(message.data, dtype=np.uint8)), max_pixels,
                         formats=("JPEG", "PNG"),
                         scale_16bit=False if scale is None else float(scale), keep_16bit=True)
    if isinstance(frame, str):
        raise Unusable(f"compressed image ({message.format!r}) {frame}")
    return frame


def _limits(low: float, high: float) -> RangeLimits | None:
    """The message's limits, or None when they are not usable (then only NaN and the
    infinities are invalid: a driver that leaves them unset says nothing about them)."""
    try:
        return RangeLimits(low, high)
    except ValueError:
        return None


def laser_ranges(message: Any) -> tuple[np.ndarray, np.ndarray]:
    """A LaserScan's ranges in metres as the driver sent them, and their validity against the
    message's ``[range_min, range_max]`` (REP 117: NaN erroneous, +inf no return, -inf too
    close, a finite value outside the limits invalid)."""
    ranges = np.array(message.ranges, dtype=np.float64)
    if ranges.size == 0:
        raise Unusable("laser scan has no ranges")
    validity = validity_of(ranges, _limits(float(message.range_min), float(message.range_max)))
    ranges.flags.writeable = False
    return ranges, validity


def range_reading(message: Any) -> tuple[float, Validity]:
    """One Range message's reading in metres as the driver sent it, and its validity against
    the message's ``[min_range, max_range]`` (REP 117)."""
    value = float(message.range)
    limits = _limits(float(message.min_range), float(message.max_range))
    return value, Validity(int(validity_of(np.array([value]), limits)[0]))


def scalar_reading(message: Any) -> float:
    """A std_msgs Float64 or Float32 message's ``data`` as the driver sent it (NaN and the
    infinities kept: a reading that is not finite is invalid, and the sensor modules treat it
    as missing)."""
    value = message.data
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise Unusable(f"a scalar reading's data is {type(value).__name__}, not a number")
    return float(value)


def range_limits(message: Any) -> RangeLimits | None:
    """The limits a LaserScan or Range message gives its readings (None when unusable)."""
    if hasattr(message, "range_min"):
        return _limits(float(message.range_min), float(message.range_max))
    return _limits(float(message.min_range), float(message.max_range))


__all__ = ["COMPRESSED", "DIAGNOSTICS", "ENCODINGS", "ERROR", "IMAGE", "LASER_SCAN", "OK", "RANGE", "STALE", "TYPES_FOR", "Unusable", "WARN", "compressed_image", "image", "laser_ranges", "level_of", "range_limits", "range_reading", "scalar_reading", "scaled", "FLOAT32", "FLOAT64"]

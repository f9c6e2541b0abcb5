"""The one image decoder: a camera frame from the bytes of an encoded image, within the pixel limit.

Every encoded image sfxeh reads goes through :func:`decode_image`: scenario and shell image files
(``sfxeh.io.worlddata.read_image``) and robot logs' ``CompressedImage`` messages
(``sfxeh.io.rosbag``).  The dimensions are read from the header first (:mod:`sfxeh.io.imageheader`),
so a file claiming more pixels than the limit is never handed to OpenCV (which allocates the
whole frame before it looks at the pixels); what OpenCV gives is made an 8-bit gray or BGR frame
or refused with the reason.  Each caller words the subject ("image file for bw_camera",
"compressed image"); the decoder says what is wrong with it.
"""

from __future__ import annotations

import numpy as np

from .imageheader import Header, read_header


def decode_image(data: bytes, limit: int, formats: tuple[str, ...] = (),
                 scale_16bit: bool | float = False) -> np.ndarray | str:
    """The frame (a contiguous uint8 H x W or H x W x 3 BGR array), or what is wrong with the
    image, in words to follow its subject ("is not a readable image (...)").

    ``limit`` is the pixel limit (width x height); ``formats`` the header formats accepted (all
    that :mod:`sfxeh.io.imageheader` reads when empty); ``scale_16bit`` scales a 16-bit image to
    8 bits (a robot's depth or thermal PNG) where it is otherwise refused: ``True`` by 255/65535
    (the full 16-bit range), a number by that factor (a log topic's ``scale:``), each value
    rounded and clipped to 0..255.
    """
    import cv2  # imported when an image is decoded: most commands never decode one

    header = read_header(data)
    if isinstance(header, str):
        return f"is not a readable image (truncated or not an image: {header})"
    if formats and header.format not in formats:
        return f"is {header.format}; {' and '.join(formats)} are read"
    if header.pixels > limit:
        return (f"is {header.width}x{header.height} ({header.pixels:,} pixels), more than the "
                f"limit of {limit:,} pixels (set SFXEH_MAX_IMAGE_PIXELS to allow larger images)")
    try:
        image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED) \
            if data else None
    except MemoryError:
        return _out_of_memory(header)
    except cv2.error as exc:  # a decoder that throws instead of returning None
        if "memory" in str(exc).lower() or "allocate" in str(exc).lower():
            return _out_of_memory(header)
        image = None
    if image is None:
        return "is not a readable image (truncated or not an image)"
    if image.dtype == np.uint16 and scale_16bit is not False:
        factor = 255.0 / 65535.0 if scale_16bit is True else float(scale_16bit)
        image = np.clip(np.rint(image.astype(np.float64) * factor), 0, 255).astype(np.uint8)
    if image.dtype != np.uint8:
        return f"is {image.dtype}, expected 8-bit"
    if image.ndim == 3 and image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] != 3):
        return f"has shape {image.shape}, expected gray or BGR"
    if min(image.shape[:2]) < 8:
        return f"is {image.shape[1]}x{image.shape[0]}, too small to be a camera frame"
    return np.ascontiguousarray(image)


def _out_of_memory(header: Header) -> str:
    return (f"could not be decoded: out of memory for its {header.width}x{header.height} "
            f"pixels ({header.format})")


__all__ = ["decode_image"]

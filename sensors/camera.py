"""Camera sensor module: the light-intensity pre-condition challenge and the camera diagnostic.

Functions the knowledge base names (each takes one :class:`SensorQuery`, returns a :class:`Finding`):

``intensity_challenge``
    The environmental pre-condition challenge for light intensity (Chavez & Murphy, section 4.2,
    Figure 5b: "thresholds bandw: 110 color: 100", "Average pixel value is for b&w image: 72.088486",
    "returnval for intensity is: 0x2").  For each camera in ``query.sensors`` it takes the current
    frame ``query.frames[camera][-1]``, converts a colour frame to gray (OpenCV's BGR luma weights),
    and measures the mean pixel value with OpenCV.  A camera whose mean is below its expected
    ``min`` violates the pre-condition.

    Params: ``expected`` = ``{camera: {"min": number}}`` (required for every camera queried; a
    missing or non-numeric minimum is a knowledge-base mistake and gives an ``error`` finding rather
    than a silent conclusion), ``min_std`` (default 2.0).

    A frame that is missing, unreadable, or constant (standard deviation below ``min_std``) makes that
    camera *inconclusive*: a dead camera's black frame has a low mean but says nothing about the
    light, so it must not confirm an environmental change (the camera diagnostic catches it).
    The threshold, 2 grey levels, is a flat frame's spread plus a margin for quantisation noise
    (a dead camera's black frame has 0) and far below the spread of any real scene: the
    photographs shipped in ``scenarios/data`` have gray standard deviations of 32 and 73 lit, 30
    and 41 darkened.

    Outcome: ``confirmed`` with ``sensors`` = the violating cameras if any violates; else
    ``inconclusive`` if any camera was inconclusive; else ``denied``.  Evidence: ``mean`` and
    ``std`` ``{camera: value}`` (3 decimals, for every camera whose frame could be measured),
    ``thresholds`` ``{camera: min}``, ``bitmask`` (OR of ``query.bits`` over the violators: 0x2 for
    the paper's b&w camera), ``problems`` ``{camera: why inconclusive}``, and ``missing_bits`` (the
    violators that have no bit in ``query.bits``; they add nothing to the bitmask).

``diagnostic``
    One camera in ``query.sensors``; inspects ``query.frames[camera]`` (oldest to newest).  A
    malfunction is confirmed (``sensors=(camera,)``, ``evidence["fault"]`` the first fault found,
    ``evidence["faults"]`` all of them) when the current frame is:

    - ``no_frame``: absent;
    - ``unreadable``: not a uint8 ndarray, empty, or of the wrong shape (2-D gray, or 3-D with 1,
      3 (BGR) or 4 (BGRA) channels); or the frames are not a sequence (a bare array is refused:
      one BGR image and a stack of gray frames look alike);
    - ``constant``: standard deviation below ``min_std`` (default 2.0, as above), a blank or dead
      camera;
    - ``saturated``: the fraction of gray pixels at or above ``saturated_level`` (default 250)
      exceeds ``max_saturated`` (default 0.5).  Half the image blown out is an iris, gain or
      sensor failure, not a bright scene: the lit photographs have 0.22 % and 0 % of their
      pixels at 250 or more;
    - ``frozen``: identical to the previous frame: mean absolute difference at most ``frozen_mad``
      (default 0.0, so only an exact repeat) when there are two or more frames.  Real video has
      sensor noise, so two live frames are never byte-identical; a frame grabber that stopped
      returns the same buffer.  Scenario authors must therefore not repeat one still photograph
      as two frames of a working camera.

    Otherwise ``denied``.  A dim but otherwise normal image (the darkened photograph, mean about 72)
    is denied: darkness is an environmental change, not a malfunction, and the pre-condition
    challenge is the test that finds it.  Evidence: ``mean``, ``std``, ``saturated`` (fraction),
    ``mad`` (to the previous frame, when compared), ``frames``.

Helpers (plain functions, used by ``scenarios/data/make_data.py`` and the tests):
``histogram_compression(image, factor)`` and ``darken(image, compressions, factor)``.

The module is loaded by file path, so it is self-contained: it imports only numpy, cv2 and
``sfxeh.sensormodule``.  Nothing here raises on bad data; it reports an ``error`` or
``inconclusive`` finding with the reason instead.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import cv2
import numpy as np

from sfxeh.sensormodule import Finding, SensorQuery

#: Defaults for the parameters (the knowledge base may override each one).
DEFAULT_MIN_STD = 2.0
DEFAULT_MAX_SATURATED = 0.5
DEFAULT_SATURATED_LEVEL = 250
DEFAULT_FROZEN_MAD = 0.0

#: The compression factor of one of the paper's "two histogram compressions".  Two of them scale
#: intensities by 0.5625, which takes the shipped b&w photograph (mean 129.06) to 72.6, next to the
#: paper's measured 72.09.
DEFAULT_COMPRESSION_FACTOR = 0.75


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def histogram_compression(image: np.ndarray, factor: float) -> np.ndarray:
    """One histogram compression: map the intensity range [0, 255] linearly onto [0, 255*factor].

    Every channel value ``v`` becomes ``round(v * factor)`` (OpenCV's ``convertScaleAbs``: round to
    nearest, saturated to uint8), so 0 stays 0 and 255 becomes ``round(255 * factor)``.  The shape
    and channel order are kept; the result is a new uint8 array.  ``factor`` must be in [0, 1]
    (a compression, not a stretch); anything else raises ``ValueError``, as does a non-uint8 image.
    """
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
        raise ValueError("histogram_compression needs a uint8 image array")
    if not (isinstance(factor, (int, float)) and 0.0 <= float(factor) <= 1.0):
        raise ValueError(f"compression factor must be a number in [0, 1], got {factor!r}")
    return cv2.convertScaleAbs(np.ascontiguousarray(image), alpha=float(factor), beta=0.0)


def darken(
    image: np.ndarray, compressions: int = 2, factor: float = DEFAULT_COMPRESSION_FACTOR
) -> np.ndarray:
    """The paper's darkening: ``compressions`` successive histogram compressions by ``factor``.

    Each step rounds to uint8, as saving an intermediate image would, so two compressions by 0.75
    map [0, 255] onto [0, 143] (``round(round(255 * 0.75) * 0.75)``), and the mean falls to about
    0.5625 of the original.
    """
    if not isinstance(compressions, int) or isinstance(compressions, bool) or compressions < 0:
        raise ValueError(f"compressions must be a non-negative int, got {compressions!r}")
    out = histogram_compression(image, factor) if compressions else np.array(image, copy=True)
    for _ in range(compressions - 1):
        out = histogram_compression(out, factor)
    return out


# --------------------------------------------------------------------------------------------
# Internals
# --------------------------------------------------------------------------------------------


def _gray(image: object) -> tuple[np.ndarray | None, str]:
    """The frame as a 2-D uint8 gray image, or None and why it cannot be read."""
    if not isinstance(image, np.ndarray):
        return None, f"frame is {type(image).__name__}, not an image array"
    if image.dtype != np.uint8:
        return None, f"frame dtype is {image.dtype}, not uint8"
    if image.size == 0:
        return None, f"frame is empty (shape {image.shape})"
    if image.ndim == 2:
        return np.ascontiguousarray(image), ""
    if image.ndim == 3:
        channels = image.shape[2]
        if channels == 1:
            return np.ascontiguousarray(image[:, :, 0]), ""
        if channels == 3:
            return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_BGR2GRAY), ""
        if channels == 4:
            return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_BGRA2GRAY), ""
        return None, f"frame has {channels} channels (expected 1, 3 or 4)"
    return None, f"frame has {image.ndim} dimensions (expected 2 or 3)"


def _frames(query: SensorQuery, sensor: str) -> tuple[Sequence[Any] | None, str, str]:
    """The sensor's frame sequence, or None with the fault ("no_frame" / "unreadable") and why."""
    frames = query.frames.get(sensor) if isinstance(query.frames, Mapping) else None
    if frames is None:
        return None, "no_frame", "no frames"
    if isinstance(frames, np.ndarray) or not isinstance(frames, Sequence) or isinstance(frames, str):
        # A bare array is ambiguous (one BGR image, or a stack of gray frames?): refuse to guess.
        return None, "unreadable", f"frames must be a sequence of images, got {type(frames).__name__}"
    if len(frames) == 0:
        return None, "no_frame", "no frames"
    return frames, "", ""


def _mean_std(gray: np.ndarray) -> tuple[float, float]:
    mean, std = cv2.meanStdDev(gray)
    return float(mean[0, 0]), float(std[0, 0])


def _number(params: Mapping[str, Any], name: str, default: float, low: float, high: float) -> float:
    """A numeric parameter within [low, high]; ValueError naming it otherwise."""
    value = params.get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"parameter {name} must be a number, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"parameter {name} must be in [{low:g}, {high:g}], got {value!r}")
    return float(value)


def _only_sensor(query: SensorQuery) -> tuple[str | None, str]:
    sensors = tuple(query.sensors)
    if len(sensors) != 1 or not isinstance(sensors[0], str):
        return None, f"a diagnostic examines exactly one sensor, got {sensors!r}"
    return sensors[0], ""


# --------------------------------------------------------------------------------------------
# Sensor-module functions
# --------------------------------------------------------------------------------------------


def intensity_challenge(query: SensorQuery) -> Finding:
    """Challenge the light-intensity pre-condition for the cameras in ``query.sensors``.

    See the module docstring for params, outcomes and evidence keys.
    """
    params = query.params if isinstance(query.params, Mapping) else {}
    try:
        min_std = _number(params, "min_std", DEFAULT_MIN_STD, 0.0, 255.0)
    except ValueError as exc:
        return Finding("error", reason=str(exc))
    cameras = tuple(query.sensors)
    if not cameras:
        return Finding("error", reason="no cameras to check")
    expected = params.get("expected")
    if not isinstance(expected, Mapping):
        return Finding("error", reason="params.expected must map each camera to {min: number}")
    thresholds: dict[str, float | int] = {}
    for camera in cameras:
        entry = expected.get(camera)
        minimum = entry.get("min") if isinstance(entry, Mapping) else None
        if (
            isinstance(minimum, bool)
            or not isinstance(minimum, (int, float))
            or not math.isfinite(minimum)
        ):
            return Finding(
                "error",
                reason=f"no numeric expected minimum intensity for {camera} (params.expected.{camera}.min)",
            )
        thresholds[camera] = minimum

    means: dict[str, float] = {}
    stds: dict[str, float] = {}
    problems: dict[str, str] = {}
    violators: list[str] = []
    for camera in cameras:
        frames, _, why = _frames(query, camera)
        if frames is None:
            problems[camera] = why
            continue
        gray, why = _gray(frames[-1])
        if gray is None:
            problems[camera] = why
            continue
        mean, std = _mean_std(gray)
        means[camera], stds[camera] = round(mean, 3), round(std, 3)
        if std < min_std:
            problems[camera] = f"constant frame (std {std:.2f} < {min_std:g}) says nothing about the light"
        elif mean < thresholds[camera]:
            violators.append(camera)

    bits = query.bits if isinstance(query.bits, Mapping) else {}
    bitmask = 0
    missing_bits: list[str] = []
    parts: list[str] = []
    for camera in cameras:
        if camera in violators:
            bit = bits.get(camera)
            if isinstance(bit, int) and not isinstance(bit, bool):
                bitmask |= bit
                parts.append(f"{camera} mean {means[camera]:.2f} < {thresholds[camera]:g} (0x{bit:x})")
            else:
                missing_bits.append(camera)
                parts.append(f"{camera} mean {means[camera]:.2f} < {thresholds[camera]:g} (no bit)")
        elif camera in problems:
            parts.append(f"{camera} inconclusive: {problems[camera]}")
        else:
            parts.append(f"{camera} mean {means[camera]:.2f} >= {thresholds[camera]:g}")

    evidence: dict[str, Any] = {
        "mean": means,
        "std": stds,
        "thresholds": thresholds,
        "bitmask": bitmask,
        "problems": problems,
        "missing_bits": missing_bits,
    }
    inconclusive = tuple(c for c in cameras if c in problems)
    reason = "; ".join(parts)
    if violators:
        outcome = "confirmed"
    elif inconclusive:
        outcome = "inconclusive"
    else:
        outcome = "denied"
    return Finding(outcome, tuple(violators), inconclusive, evidence, reason)


def diagnostic(query: SensorQuery) -> Finding:
    """Diagnose the one camera in ``query.sensors`` from its frames.

    See the module docstring for params, faults and evidence keys.
    """
    camera, why = _only_sensor(query)
    if camera is None:
        return Finding("error", reason=why)
    params = query.params if isinstance(query.params, Mapping) else {}
    try:
        min_std = _number(params, "min_std", DEFAULT_MIN_STD, 0.0, 255.0)
        max_saturated = _number(params, "max_saturated", DEFAULT_MAX_SATURATED, 0.0, 1.0)
        level = _number(params, "saturated_level", DEFAULT_SATURATED_LEVEL, 1.0, 255.0)
        frozen_mad = _number(params, "frozen_mad", DEFAULT_FROZEN_MAD, 0.0, 255.0)
    except ValueError as exc:
        return Finding("error", reason=str(exc))

    def malfunction(faults: list[tuple[str, str]], evidence: dict[str, Any]) -> Finding:
        evidence["fault"] = faults[0][0]
        evidence["faults"] = [code for code, _ in faults]
        reason = f"{camera}: " + "; ".join(text for _, text in faults)
        return Finding("confirmed", (camera,), (), evidence, reason)

    frames, fault, why = _frames(query, camera)
    if frames is None:
        return malfunction([(fault, why)], {"frames": 0})
    evidence: dict[str, Any] = {"frames": len(frames)}
    current = frames[-1]
    gray, why = _gray(current)
    if gray is None:
        return malfunction([("unreadable", f"current frame unreadable: {why}")], evidence)

    faults: list[tuple[str, str]] = []
    mean, std = _mean_std(gray)
    evidence["mean"], evidence["std"] = round(mean, 3), round(std, 3)
    if std < min_std:
        faults.append(("constant", f"constant frame (std {std:.2f} < {min_std:g}, mean {mean:.1f})"))

    saturated = cv2.countNonZero(cv2.compare(gray, level, cv2.CMP_GE)) / gray.size
    evidence["saturated"] = round(saturated, 4)
    if saturated > max_saturated:
        faults.append(
            ("saturated", f"{saturated:.1%} of pixels >= {level:g} (more than {max_saturated:.0%})")
        )

    if len(frames) >= 2:
        previous = frames[-2]
        comparable = (
            isinstance(previous, np.ndarray)
            and previous.dtype == current.dtype
            and previous.shape == current.shape
        )
        if comparable:
            mad = cv2.norm(
                np.ascontiguousarray(current), np.ascontiguousarray(previous), cv2.NORM_L1
            ) / current.size
            evidence["mad"] = round(mad, 4)
            if mad <= frozen_mad:
                faults.append(
                    ("frozen", f"frozen: current frame repeats the previous one (mean abs diff {mad:.3f})")
                )
        else:
            evidence["frozen_test"] = "skipped: previous frame unreadable or of another shape"

    if faults:
        return malfunction(faults, evidence)
    return Finding(
        "denied",
        (),
        (),
        evidence,
        f"{camera} works: mean {mean:.1f}, std {std:.1f}, {saturated:.1%} saturated"
        + (f", changed from the previous frame (mean abs diff {evidence['mad']:.2f})" if "mad" in evidence else ""),
    )


__all__ = ["darken", "diagnostic", "histogram_compression", "intensity_challenge"]

"""Camera sensor module: the light-intensity pre-condition challenge, the camera diagnostic, and
the feature extractors of the b&w camera ("vertical edges") and the colour camcorder ("color").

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
    - ``unreadable``: not a uint8 or uint16 ndarray (a 16-bit frame is measured on the 8-bit
      scale, :func:`_eight_bit`), empty, or of the wrong shape (2-D gray, or 3-D with 1,
      3 (BGR) or 4 (BGRA) channels); or the frames are not a sequence (a bare array is refused:
      one BGR image and a stack of gray frames look alike);
    - ``constant``: standard deviation below ``min_std`` (default 2.0, as above), a blank or dead
      camera;
    - ``saturated``: the fraction of gray pixels clipped, at or above ``saturated_level``
      (default 250) in patches of 5 x 5 of one exact value, exceeds ``max_saturated`` (default
      0.5).  Half the image blown out is an iris, gain or sensor failure, not a bright scene: the
      lit photographs have 0.22 % and 0 % of their pixels at 250 or more, and a white scene seen
      by a live sensor keeps its read noise (the held-out world's horse silhouette: 66 % of its
      pixels at 250 or more, none in such patches);
    - ``frozen``: identical to the previous frame: mean absolute difference at most ``frozen_mad``
      (default 0.0, so only an exact repeat) when there are two or more frames.  Real video has
      sensor noise, so two live frames are never byte-identical; a frame grabber that stopped
      returns the same buffer.  Scenario authors must therefore not repeat one still photograph
      as two frames of a working camera.

    Otherwise ``denied``.  A dim but otherwise normal image (the darkened photograph, mean about 72)
    is denied: darkness is an environmental change, not a malfunction, and the pre-condition
    challenge is the test that finds it.  Evidence: ``mean``, ``std``, ``saturated`` (fraction),
    ``mad`` (to the previous frame, when compared), ``frames``.

Feature extractors the knowledge base names (each takes one :class:`SensorQuery` for one camera,
with its parameters in ``query.params``, and returns an :class:`Extraction`: the body of
evidence's belief (support, against, dontknow), the measured ``feature`` and the ``mapping`` in
words with the numbers):

``vertical_edges``
    Long, strong vertical lines (door frame, walls) in the current frame, from a Sobel-x column
    profile; absolute contrast, so it falls in dim light (the b&w camera has no auto-gain).
``red_region``
    The red fire extinguisher as a red HSV region of plausible size and shape, after the
    camcorder's auto-gain, so dim light does not hide it.

Both map their feature to a belief with :func:`ramp_belief` (a piecewise-linear ramp with
``low``, ``high``, ``max_support``, ``max_against``) scaled by a confidence from the frame's
contrast; poor or missing data gives dontknow, never support or against.  See each function's
docstring for its parameters and defaults (``VERTICAL_EDGES_DEFAULTS``, ``RED_REGION_DEFAULTS``).

Helpers (plain functions, used by ``scenarios/data/make_data.py`` and the tests):
``histogram_compression(image, factor)`` and ``darken(image, compressions, factor)``.

The module is loaded by file path, so it is self-contained: it imports only numpy, cv2 and
``sfxeh.sensing``.  Nothing here raises on bad data; it reports an ``error`` or
``inconclusive`` finding, or (an extractor) the belief (0, 0, 1) with ``feature["problem"]``.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Sequence

import cv2
import numpy as np

from sfxeh.sensing import Extraction, Finding, Injection, SensorQuery, accepts, ramp_belief, required, unit_ramp
from sfxeh.sensing.purity import inputs_only

#: Defaults for the parameters (the knowledge base may override each one).
DEFAULT_MIN_STD = 2.0
DEFAULT_MAX_SATURATED = 0.5
DEFAULT_SATURATED_LEVEL = 250
DEFAULT_FROZEN_MAD = 0.0
#: Below this noise (gray levels, :func:`_noise_sigma`) a flat frame is not a live sensor's: a
#: sensor in the dark still shows its read noise (the campaign worlds' cameras: 0.25 to 2.7
#: lit, about 1 with the lights off); a cut line or a dead camera gives exact constants.
DEFAULT_MIN_NOISE = 0.2
#: Above this noise a frame is a noisy sensor or line: twice the noisiest healthy frame of the
#: tuned campaign worlds (2.7, gravel); injected video noise of 15 gray levels measures 8.6 to
#: 16.6.
DEFAULT_MAX_NOISE = 6.0
#: Dead patches (exactly flat 5 x 5 neighbourhoods at or below ``dead_level``) on more than this
#: share of the frame are a dead part of the sensor (healthy campaign frames: at most 0.3 %;
#: the noiseless night photograph of scenario 29: 15 %).
DEFAULT_MAX_DEAD = 0.2
DEFAULT_DEAD_LEVEL = 16.0
#: The newest frame's sharpness (:func:`_sharpness`) below this share of the sharpest earlier
#: frame is a lens that lost focus (healthy: 0.97 to 1.0 over the campaign worlds; a blur of
#: 2.5 pixels: 0.29 to 0.60; dimming: 1.0 to 1.4).
DEFAULT_MIN_SHARPNESS = 0.7
#: A channel balance (:func:`_balance`) moved by more than this (natural log) from every
#: earlier frame is a colour cast (the light dimming or the auto-gain scale every channel alike:
#: 0.0 to 0.05; a channel at half gain: 0.51 to 0.54).
DEFAULT_MAX_CAST = 0.35
#: Brightness jumps of more than this share, up then down (or down then up) over the newest
#: three frames, are a flickering camera; a light change dims once.
DEFAULT_MAX_JUMP = 0.15
#: The light dims a whole view alike: tile brightness ratios (:func:`_uneven_drop`) spread
#: wider than this say part of the view darkened (the light's dimming: at most 0.1 on the
#: campaign worlds, rounding in dark tiles; a dead band: about 1).
DEFAULT_MAX_SPREAD = 0.35
#: A camera without auto-gain whose mean fell by less than this share over its frames saw the
#: light hold.
DEFAULT_MIN_DROP = 0.15
#: An earlier frame shows the same view as the current one when their 8 x 8 block means
#: (:func:`_same_view`) correlate at least this much.  The tests over frames (blur, colour cast,
#: flicker, an uneven or no drop of the light) compare a view with itself: on the Killian log a
#: camera panning across one photograph keeps 0.85 or more over six frames, the pan's cut to
#: another photograph gives -0.3 (and a sharpness ratio of 0.15, which is no blur); dimming,
#: flicker, a colour cast and a blur keep about 1, a band blacked out too (its blocks are left
#: out).
DEFAULT_MIN_VIEW = 0.5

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


def _eight_bit(image: np.ndarray) -> np.ndarray:
    """A frame on the 8-bit scale this module's thresholds are in: a uint16 frame (a camera that
    sends 16 bits) divided by 257 and rounded, so 65535 reads 255; a uint8 frame as it is."""
    if image.dtype == np.uint16:
        return cv2.convertScaleAbs(np.ascontiguousarray(image), alpha=1.0 / 257.0)
    return image


def _gray(image: object) -> tuple[np.ndarray | None, str]:
    """The frame as a 2-D uint8 gray image (a 16-bit frame on the 8-bit scale, :func:`_eight_bit`),
    or None and why it cannot be read."""
    if not isinstance(image, np.ndarray):
        return None, f"frame is {type(image).__name__}, not an image array"
    if image.dtype == np.uint16 and image.size:
        image = _eight_bit(image)
    if image.dtype != np.uint8:
        return None, f"frame dtype is {image.dtype}, not uint8 or uint16"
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


#: The numeric parameters of the challenge and the diagnostic: (default, lowest, highest).
_LIMITS: dict[str, tuple[float, float, float]] = {
    "min_std": (DEFAULT_MIN_STD, 0.0, 255.0),
    "min_noise": (DEFAULT_MIN_NOISE, 0.0, 255.0),
    "max_noise": (DEFAULT_MAX_NOISE, 0.0, 255.0),
    "dead_level": (DEFAULT_DEAD_LEVEL, 0.0, 255.0),
    "max_dead": (DEFAULT_MAX_DEAD, 0.0, 1.0),
    "max_jump": (DEFAULT_MAX_JUMP, 0.0, 10.0),
    "max_spread": (DEFAULT_MAX_SPREAD, 0.0, 10.0),
    "min_drop": (DEFAULT_MIN_DROP, 0.0, 1.0),
    "max_cast": (DEFAULT_MAX_CAST, 0.0, 10.0),
    "min_view": (DEFAULT_MIN_VIEW, -1.0, 1.0),
    "max_saturated": (DEFAULT_MAX_SATURATED, 0.0, 1.0),
    "saturated_level": (DEFAULT_SATURATED_LEVEL, 1.0, 255.0),
    "frozen_mad": (DEFAULT_FROZEN_MAD, 0.0, 255.0),
    "min_sharpness": (DEFAULT_MIN_SHARPNESS, 0.0, 1.0),
}


def _numbers(params: Mapping[str, Any], *names: str) -> tuple[float, ...]:
    """The named numeric parameters (:data:`_LIMITS`), in order; ValueError naming a bad one."""
    return tuple(_number(params, name, *_LIMITS[name]) for name in names)


def _only_sensor(query: SensorQuery) -> tuple[str | None, str]:
    sensors = tuple(query.sensors)
    if len(sensors) != 1 or not isinstance(sensors[0], str):
        return None, f"a diagnostic examines exactly one sensor, got {sensors!r}"
    return sensors[0], ""


def _noise_sigma(gray: np.ndarray, skip: np.ndarray | None = None) -> float:
    """The sensor's noise in gray levels, from one frame (Immerkaer's operator, with a median
    so that edges and texture weigh little): the response of the 3 x 3 kernel
    [[1, -2, 1], [-2, 4, -2], [1, -2, 1]], which cancels any locally planar image, has standard
    deviation 6 sigma for white noise of sigma.  Pixels where ``skip`` is true (dead patches)
    are left out; 0 when nothing is left."""
    if gray.shape[0] < 3 or gray.shape[1] < 3:
        return 0.0
    if gray.dtype == np.uint8:
        # On 8 bits the response is a whole number of magnitude at most 16 * 255, exact in
        # int16: its median is read off a histogram (what np.median's sort gives, in a
        # fraction of the time; tests/unit/sensors/test_camera_noise.py compares the two).
        response = np.abs(cv2.filter2D(np.ascontiguousarray(gray), cv2.CV_16S, _NOISE_KERNEL,
                                       borderType=cv2.BORDER_REFLECT)[1:-1, 1:-1])
        if skip is not None:
            response = response[~skip[1:-1, 1:-1]]
        if response.size == 0:
            return 0.0
        return _histogram_median(response) / (0.6745 * 6.0)
    response = np.abs(cv2.filter2D(gray.astype(np.float32), -1, _NOISE_KERNEL,
                                   borderType=cv2.BORDER_REFLECT))[1:-1, 1:-1]
    if skip is not None:
        response = response[~skip[1:-1, 1:-1]]
    if response.size == 0:
        return 0.0
    return float(np.median(response)) / (0.6745 * 6.0)


def _histogram_median(values: np.ndarray) -> float:
    """The median of non-negative whole numbers (an integer array), as np.median has it: the
    middle value, or the mean of the two middle values of an even count."""
    counts = np.cumsum(np.bincount(values.ravel()))
    n = int(counts[-1])
    upper = int(np.searchsorted(counts, n // 2, side="right"))  # the value at sorted index n // 2
    if n % 2:
        return float(upper)
    lower = int(np.searchsorted(counts, n // 2 - 1, side="right"))
    return (lower + upper) / 2


_NOISE_KERNEL = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], dtype=np.float32)


def _flat(gray: np.ndarray) -> np.ndarray | None:
    """Where the frame is in flat patches: pixels whose whole 5 x 5 neighbourhood has one
    exact value (None for a frame smaller than that)."""
    if gray.shape[0] < 5 or gray.shape[1] < 5:
        return None
    kernel = np.ones((5, 5), np.uint8)
    return cv2.dilate(gray, kernel) == cv2.erode(gray, kernel)


def _dead_patches(gray: np.ndarray, level: float) -> np.ndarray:
    """Where the frame is in dead patches: pixels at or below ``level`` whose whole 5 x 5
    neighbourhood has one exact value.  A live sensor's noise never holds a patch that still,
    even in the dark; a dead readout does (a noiseless, rendered image may too)."""
    flat = _flat(gray)
    return np.zeros(gray.shape, dtype=bool) if flat is None else flat & (gray <= level)


def _clipped(gray: np.ndarray, level: float) -> float:
    """The share of the frame blown out: at or above ``level`` in flat patches (:func:`_flat`),
    where the sensor clipped what it saw at its top value.  A white scene a live sensor sees
    (a silhouette's background, a sheet of paper) keeps its read noise, so it is bright, not
    clipped flat; a frame too small for patches counts its pixels at or above ``level``."""
    bright = gray >= level
    flat = _flat(gray)
    clipped = bright if flat is None else bright & flat
    return float(np.count_nonzero(clipped)) / gray.size


def _dead_fraction(gray: np.ndarray, level: float, min_noise: float) -> float:
    """The share of the frame in dead patches (:func:`_dead_patches`) when the rest of it shows
    a live sensor's noise (at least ``min_noise``); 0 otherwise, since without noise a still
    patch says nothing."""
    patches = _dead_patches(gray, level)
    if not patches.any() or _noise_sigma(gray, patches) < min_noise:
        return 0.0
    return float(np.count_nonzero(patches)) / gray.size


def _sharpness(gray: np.ndarray) -> float:
    """Edge content per unit of contrast: mean absolute Laplacian of the frame smoothed at 1.5
    pixels (the sensor's own noise mostly smoothed away), over the frame's standard deviation, so
    that the same view dimmer or brighter scores the same and a blurred one less."""
    smooth = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), 1.5)
    std = float(smooth.std())
    if std <= 0:
        return 0.0
    return float(np.abs(cv2.Laplacian(smooth, cv2.CV_32F)).mean()) / std


def _cast(now: np.ndarray, before: Sequence[np.ndarray]) -> float:
    """How far (natural log, the largest channel) a channel balance moved from the earlier
    frames' (the farthest of them: a cast that began a frame ago has moved from the frames
    before it)."""
    return max(float(np.abs(np.log(now / b)).max()) for b in before)


#: Below this average of a colour frame's channel means (gray levels) its channel balance says
#: nothing: deep in the dark the darkest channel's values round to 0 first (the coffee view of
#: the campaign's cameraman world at 13 compressions, average 22: balance moved by 0.37, at 11,
#: average 36: 0.16; a colour cast of the fault models keeps an average of 56 or more).
MIN_BALANCE_MEAN = 32.0


def _balance(image: np.ndarray) -> np.ndarray | None:
    """A colour frame's channel means over their average (None for a gray frame, or one too
    dark to tell, :data:`MIN_BALANCE_MEAN`)."""
    if image.ndim != 3 or image.shape[2] < 3:
        return None
    means = np.array(cv2.mean(np.ascontiguousarray(image[..., :3]))[:3], dtype=np.float64)
    if means.mean() < MIN_BALANCE_MEAN:
        return None
    return np.maximum(means, 0.5) / means.mean()


# --------------------------------------------------------------------------------------------
# Sensor-module functions
# --------------------------------------------------------------------------------------------


def _uneven_drop(gray: np.ndarray, earlier: Sequence[np.ndarray], max_spread: float
                 ) -> float | None:
    """How unevenly the frame darkened since the previous frame, when it darkened: the spread
    (largest minus smallest) of the brightness ratios of a 4 x 4 grid of tiles lit before.  The
    light dimming scales every part of a view alike; a dead band or a readout fault darkens
    only part of it.  None when there is no earlier frame or nothing darkened."""
    if not earlier:
        return None
    before, _ = _gray(earlier[-1])
    if before is None or before.shape != gray.shape:
        return None
    rows, cols = gray.shape
    if rows < 4 or cols < 4:
        return None
    ratios = []
    for i in range(4):
        for j in range(4):
            tile = np.s_[i * rows // 4:(i + 1) * rows // 4, j * cols // 4:(j + 1) * cols // 4]
            lit = float(before[tile].mean())
            if lit >= 20.0:
                ratios.append(float(gray[tile].mean()) / lit)
    if len(ratios) < 4 or float(np.median(ratios)) > 0.9:
        return None
    return round(max(ratios) - min(ratios), 3)


@inputs_only
@accepts(params={"min_std": float, "min_noise": float, "dead_level": float, "max_dead": float,
                 "max_jump": float, "max_spread": float, "min_drop": float, "max_cast": float,
                 "min_view": float, "auto_gain": list},
         expected={"min": required(float)})
def intensity_challenge(query: SensorQuery) -> Finding:
    """Challenge the light-intensity pre-condition for the cameras in ``query.sensors``.

    See the module docstring for params, outcomes and evidence keys.
    """
    params = query.params if isinstance(query.params, Mapping) else {}
    try:
        (min_std, min_noise, dead_level, max_dead, max_jump, max_spread, min_drop, max_cast,
         min_view) = _numbers(params, "min_std", "min_noise", "dead_level", "max_dead",
                              "max_jump", "max_spread", "min_drop", "max_cast", "min_view")
    except ValueError as exc:
        return Finding("error", reason=str(exc))
    gained = params.get("auto_gain", [])
    if not isinstance(gained, (list, tuple)) or not all(isinstance(c, str) for c in gained):
        return Finding("error", reason=f"parameter auto_gain must be a list of camera ids, got {gained!r}")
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
    flat_dark: list[str] = []
    steady: list[str] = []  # cameras without auto-gain, lit, whose light did not drop
    for camera in cameras:
        frames, _, why = _frames(query, camera)
        if frames is None:
            problems[camera] = why
            continue
        gray, why = _gray(frames[-1])
        if gray is None:
            problems[camera] = why
            continue
        mean, _ = _mean_std(gray)
        dead, std, noise = _dead(gray, min_std, min_noise)
        means[camera], stds[camera] = round(mean, 3), round(std, 3)
        earlier = _same_view(_history(frames, frames[-1]), gray, dead_level, min_view)
        if dead:
            problems[camera] = (f"constant frame without sensor noise (std {std:.2f}, noise "
                                f"{noise:.2f}) says nothing about the light")
            if mean <= dead_level and std > 0:  # a cut line gives one exact value
                flat_dark.append(camera)
        elif mean < thresholds[camera]:
            own = _own_darkness(frames[-1], gray, earlier, dead_level, min_noise, max_dead,
                                max_jump, max_spread, max_cast)
            if own:
                problems[camera] = f"its darkness is the camera's, not the light's: {own}"
            else:
                violators.append(camera)
        elif camera not in gained and earlier:
            before = float(cv2.mean(_gray(earlier[0])[0])[0])
            if before > 0 and mean / before > 1.0 - min_drop:
                steady.append(camera)
    if steady and violators:
        # The light is shared: a camera without auto-gain that saw it hold says the others'
        # darkness is their own.
        for camera in violators:
            problems[camera] = (f"mean {means[camera]:.2f} below {thresholds[camera]:g}, but the "
                                f"light held for {', '.join(steady)}: not corroborated")
        violators = []
    lights_out = bool(flat_dark) and len(flat_dark) == len(cameras)
    if lights_out:  # every camera near-black and flat at once: the lights went out
        violators = list(cameras)
        for camera in cameras:
            problems.pop(camera, None)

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
    if lights_out:
        parts.append("every camera near-black and flat at once: the lights are out")

    evidence: dict[str, Any] = {
        "mean": means,
        "std": stds,
        "thresholds": thresholds,
        "bitmask": bitmask,
        "problems": problems,
        "missing_bits": missing_bits,
    }
    if lights_out:  # only then: the paper's transcript (Figure 5b) prints every evidence key
        evidence["lights_out"] = True
    inconclusive = tuple(c for c in cameras if c in problems)
    reason = "; ".join(parts)
    if violators:
        outcome = "confirmed"
    elif inconclusive:
        outcome = "inconclusive"
    else:
        outcome = "denied"
    return Finding(outcome, tuple(violators), inconclusive, evidence, reason)


def _own_darkness(frame: np.ndarray, gray: np.ndarray, earlier: Sequence[np.ndarray],
                  dead_level: float, min_noise: float, max_dead: float, max_jump: float,
                  max_spread: float, max_cast: float) -> str:
    """Why a dark frame's darkness is the camera's own ("": nothing says so): dead patches,
    a colour cast (the light dims every channel alike), brightness flickering over the newest
    frames, or a darkening of part of the view."""
    patches = _dead_fraction(gray, dead_level, min_noise)
    if patches > max_dead:
        return f"{patches:.0%} of the frame is exactly flat (a dead part of the sensor)"
    now = _balance(frame)
    before = [b for b in (_balance(f) for f in earlier) if b is not None]
    if now is not None and before and _cast(now, before) > max_cast:
        return f"its channel balance moved by {_cast(now, before):.2f} (a colour cast)"
    grays = [g for g in (_gray(f)[0] for f in earlier) if g is not None]
    jumps = _flicker(grays + [gray], max_jump)
    if jumps is not None:
        return f"its brightness jumps {jumps[0]:+.0%} then {jumps[1]:+.0%} (flicker)"
    spread = _uneven_drop(gray, earlier, max_spread)
    if spread is not None and spread > max_spread:
        return f"part of the view darkened, not all of it (tile ratios spread {spread:.2f})"
    return ""


def _dead(gray: np.ndarray, min_std: float, min_noise: float) -> tuple[bool, float, float]:
    """Whether a frame is a dead camera's or a cut line's (flat and without the sensor's noise),
    with its standard deviation and noise."""
    _, std = _mean_std(gray)
    noise = _noise_sigma(gray)
    return std < min_std and noise < min_noise, std, noise


def _history(frames: Sequence[Any], current: np.ndarray) -> list[np.ndarray]:
    """The earlier frames comparable with the current one (same shape and dtype), oldest first."""
    return [f for f in frames[:-1] if isinstance(f, np.ndarray) and f.dtype == current.dtype
            and f.shape == current.shape]


def _blocks(gray: np.ndarray) -> np.ndarray:
    """A gray frame's 8 x 8 block means (what stays of a view under blur, noise and a change
    of the light's level)."""
    return cv2.resize(gray.astype(np.float32), (8, 8), interpolation=cv2.INTER_AREA).ravel()


def _same_view(frames: Sequence[np.ndarray], gray: np.ndarray, dead_level: float,
               min_view: float) -> list[np.ndarray]:
    """The newest earlier frames (oldest first) that show the view of ``gray``, back to the
    first that shows another: their block means (:func:`_blocks`) correlate with the current
    frame's at least ``min_view``, over the blocks lit (above ``dead_level``) in both, so that
    a band blacked out does not count.  With fewer than 8 blocks lit in both, or one frame flat
    over them, nothing tells the views apart and the frame is kept."""
    now = _blocks(gray)
    kept: list[np.ndarray] = []
    for frame in reversed(frames):
        before_gray, _ = _gray(frame)
        if before_gray is None:
            break
        before = _blocks(before_gray)
        lit = (now > dead_level) & (before > dead_level)
        if int(lit.sum()) >= 8:
            a, b = now[lit] - now[lit].mean(), before[lit] - before[lit].mean()
            norm = float(np.sqrt((a @ a) * (b @ b)))
            if norm > 0 and float(a @ b) / norm < min_view:
                break
        kept.append(frame)
    return kept[::-1]


def _flicker(grays: Sequence[np.ndarray], max_jump: float) -> list[float] | None:
    """The relative brightness jumps between the newest three frames when they go up then down
    (or down then up) by more than ``max_jump`` each; None otherwise."""
    if len(grays) < 3:
        return None
    means = [float(cv2.mean(g)[0]) for g in grays[-3:]]
    if min(means[:2]) <= 1.0:
        return None
    jumps = [means[1] / means[0] - 1.0, means[2] / means[1] - 1.0]
    if jumps[0] * jumps[1] < 0 and min(abs(j) for j in jumps) > max_jump:
        return [round(j, 3) for j in jumps]
    return None


@inputs_only
@accepts(params={"min_std": float, "max_saturated": float, "saturated_level": float,
                 "frozen_mad": float, "min_noise": float, "max_noise": float, "max_dead": float,
                 "dead_level": float, "min_sharpness": float, "max_cast": float,
                 "max_jump": float, "min_view": float})
def diagnostic(query: SensorQuery) -> Finding:
    """Diagnose the one camera in ``query.sensors`` from its frames.

    See the module docstring for params, faults and evidence keys.
    """
    camera, why = _only_sensor(query)
    if camera is None:
        return Finding("error", reason=why)
    params = query.params if isinstance(query.params, Mapping) else {}
    try:
        (min_std, max_saturated, level, frozen_mad, min_noise, max_noise, max_dead, dead_level,
         min_sharpness, max_cast, max_jump, min_view) = _numbers(
            params, "min_std", "max_saturated", "saturated_level", "frozen_mad", "min_noise",
            "max_noise", "max_dead", "dead_level", "min_sharpness", "max_cast", "max_jump",
            "min_view")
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
    mean, _ = _mean_std(gray)
    dead, std, noise = _dead(gray, min_std, min_noise)
    evidence["mean"], evidence["std"], evidence["noise"] = round(mean, 3), round(std, 3), round(noise, 3)
    if dead:
        faults.append(("constant", f"constant frame without sensor noise (std {std:.2f} < "
                       f"{min_std:g}, noise {noise:.2f} < {min_noise:g}, mean {mean:.1f}): a dead "
                       "camera or a cut line"))

    saturated = _clipped(gray, level)
    evidence["saturated"] = round(saturated, 4)
    if saturated > max_saturated:
        faults.append(
            ("saturated", f"{saturated:.1%} of pixels clipped flat at >= {level:g} (more than "
             f"{max_saturated:.0%})")
        )
    if not dead:
        if noise > max_noise:
            faults.append(("noisy", f"video noise of {noise:.1f} gray levels (more than "
                           f"{max_noise:g})"))
        patches = _dead_fraction(gray, dead_level, min_noise)
        evidence["dead_patches"] = round(patches, 4)
        if patches > max_dead:
            faults.append(("dead_region", f"{patches:.0%} of the frame is exactly flat at or "
                           f"below {dead_level:g} (more than {max_dead:.0%}): part of the "
                           "sensor is dead"))

    earlier = _history(frames, current)
    if len(frames) >= 2 and not earlier:
        evidence["frozen_test"] = "skipped: previous frame unreadable or of another shape"
    if earlier:
        previous = earlier[-1] if frames[-2] is earlier[-1] else None
        if previous is not None:
            mad = cv2.norm(np.ascontiguousarray(current), np.ascontiguousarray(previous),
                           cv2.NORM_L1) / current.size
            evidence["mad"] = round(mad, 4)
            if mad <= frozen_mad:
                faults.append(("frozen", "frozen: current frame repeats the previous one (mean "
                               f"abs diff {mad:.3f})"))
        else:
            evidence["frozen_test"] = "skipped: previous frame unreadable or of another shape"
        seen = _same_view(earlier, gray, dead_level, min_view)
        if len(seen) < len(earlier):
            evidence["same_view"] = len(seen)
        grays = [g for g in (_gray(f)[0] for f in seen) if g is not None]
        live = [g for g in grays if _mean_std(g)[1] >= min_std or not _dead(g, min_std, min_noise)[0]]
        if live and not dead:
            sharpest = max(_sharpness(g) for g in live)
            ratio = _sharpness(gray) / sharpest if sharpest > 0 else 1.0
            evidence["sharpness_ratio"] = round(ratio, 3)
            if ratio < min_sharpness:
                faults.append(("blurred", f"sharpness {ratio:.0%} of the sharpest earlier frame "
                               f"(less than {min_sharpness:.0%}): the lens lost focus"))
            now = _balance(current)
            if now is not None:
                before = [b for b in (_balance(f) for f in seen) if b is not None]
                if before:
                    cast = _cast(now, before)
                    evidence["cast"] = round(cast, 3)
                    if cast > max_cast:
                        faults.append(("colour_cast", f"channel balance moved by {cast:.2f} "
                                       f"(log, more than {max_cast:g}) from an earlier frame"))
        jumps = _flicker(grays + [gray], max_jump)
        if jumps is not None:
            evidence["jumps"] = jumps
            faults.append(("flicker", f"brightness jumps {jumps[0]:+.0%} then {jumps[1]:+.0%} "
                           "over the newest three frames: a failing iris or gain control"))

    if faults:
        return malfunction(faults, evidence)
    return Finding(
        "denied",
        (),
        (),
        evidence,
        f"{camera} works: mean {mean:.1f}, std {std:.1f}, noise {noise:.1f}, {saturated:.1%} saturated"
        + (f", changed from the previous frame (mean abs diff {evidence['mad']:.2f})" if "mad" in evidence else ""),
    )


# --------------------------------------------------------------------------------------------
# Feature extractors: from a frame to a body of evidence's belief
# --------------------------------------------------------------------------------------------

#: Defaults of the extractors' parameters; each can be overridden in ``query.params``.
VERTICAL_EDGES_DEFAULTS: dict[str, float] = {
    "max_tilt": 20.0,          # degrees from vertical an edge may lean and still count
    "strips": 8,               # horizontal strips the column profile is taken in
    "lines": 4,                # strongest peaks averaged per strip (a door frame: 2 posts x 2 edges)
    "background": 31,          # pixels: width of the running background under the profile
    "min_prominence": 6.0,     # gray levels: a smaller peak is no line
    "quantile": 0.5,           # of the strips' values: a line must cross this share of them
    "low": 25.0, "high": 35.0, "max_support": 0.9, "max_against": 0.8,
    "min_std": 2.0, "full_std": 10.0,
}
RED_REGION_DEFAULTS: dict[str, Any] = {
    "auto_gain": True,         # the camcorder's gain: False models a camera without one
    "gain_percentile": 99.0,   # this percentile of V is brought to 255 ...
    "max_gain": 8.0,           # ... by one global gain of at most this
    "hue_width": 7,            # OpenCV hue units (2 degrees each) either side of red (0)
    "min_saturation": 100, "min_value": 50,
    "min_area": 0.002, "max_area": 0.5,      # fractions of the image
    "min_aspect": 0.2, "max_aspect": 5.0,    # bounding-box height / width
    "min_solidity": 0.4,                     # region area / its convex hull's area
    "low": 0.002, "high": 0.008, "max_support": 0.9, "max_against": 0.8,
    "min_std": 2.0, "full_std": 10.0,
}


def _kinds(defaults: Mapping[str, Any]) -> dict[str, type]:
    """What ``sfxeh check`` may accept for each parameter: true or false, else a number."""
    return {name: bool if isinstance(value, bool) else float for name, value in defaults.items()}


def _extractor_params(query: SensorQuery, defaults: Mapping[str, Any]) -> dict[str, Any]:
    """``query.params`` over ``defaults``, each checked; ValueError naming the first bad one."""
    given = query.params if isinstance(query.params, Mapping) else {}
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(map(str, unknown))}")
    out: dict[str, Any] = {}
    for name, default in defaults.items():
        value = given.get(name, default)
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ValueError(f"parameter {name} must be true or false, got {value!r}")
        elif isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"parameter {name} must be a number, got {value!r}")
        elif value < 0:
            raise ValueError(f"parameter {name} must not be negative, got {value!r}")
        out[name] = value
    if not out["low"] < out["high"]:
        raise ValueError(f"need low < high, got {out['low']:g} and {out['high']:g}")
    for name in ("max_support", "max_against"):
        if out[name] > 1:
            raise ValueError(f"parameter {name} must be in [0, 1], got {out[name]:g}")
    return out


def _no_belief(why: str, feature: dict[str, Any] | None = None) -> Extraction:
    """Total ignorance, with the reason: what poor or missing data gives."""
    feature = dict(feature or {})
    feature["problem"] = why
    return Extraction((0.0, 0.0, 1.0), feature, f"{why}: no evidence either way -> (0.00, 0.00, 1.00)")


def _prepare(
    query: SensorQuery, defaults: Mapping[str, Any], name: str,
    within: Callable[[Mapping[str, Any]], bool], bounds: str,
) -> Extraction | tuple[dict[str, Any], str, np.ndarray, np.ndarray]:
    """An extractor's checked parameters, its sensor, the current frame and that frame in gray;
    or the total ignorance that bad parameters or a missing or unreadable frame give."""
    try:
        p = _extractor_params(query, defaults)
    except ValueError as exc:
        return _no_belief(f"{name}: {exc}")
    if not within(p):
        return _no_belief(f"{name}: need {bounds}")
    sensors = tuple(query.sensors)
    if len(sensors) != 1 or not isinstance(sensors[0], str):
        return _no_belief(f"an extractor reads exactly one sensor, got {sensors!r}")
    frames, _, why = _frames(query, sensors[0])
    if frames is None:
        return _no_belief(f"{sensors[0]}: {why}")
    gray, why = _gray(frames[-1])
    if gray is None:
        return _no_belief(f"{sensors[0]}: {why}")
    return p, sensors[0], _eight_bit(frames[-1]), gray


def _column_profiles(gray: np.ndarray, max_tilt: float, strips: int) -> np.ndarray:
    """(strips, width) float32: per strip, the column means of the vertical-edge response.

    The response is ``|Sobel x| / 4`` rounded to a gray level (a step of c gray levels gives c)
    where the gradient is within ``max_tilt`` degrees of horizontal (the edge within ``max_tilt``
    of vertical: ``|Sobel y| <= tan(max_tilt) |Sobel x|``), else 0.  Rows below the last whole
    strip are left out.  Each strip is filtered on its own (with one row of context above and
    below, so the result is that of the whole frame): small buffers are several times faster
    than frame-sized ones where fresh memory is expensive.
    """
    height, width = gray.shape
    rows = height // strips
    tilt = 0.25 * math.tan(math.radians(max_tilt))
    profiles = np.empty((strips, width), np.float32)
    for i in range(strips):
        top = i * rows
        above, below = max(0, top - 1), min(height, top + rows + 1)
        block = gray[above:below]
        inner = slice(top - above, top - above + rows)
        sobel_x = cv2.Sobel(block, cv2.CV_16S, 1, 0, ksize=3)[inner]
        sobel_y = cv2.Sobel(block, cv2.CV_16S, 0, 1, ksize=3)[inner]
        upright = cv2.compare(cv2.convertScaleAbs(sobel_y, alpha=0.25),
                              cv2.convertScaleAbs(sobel_x, alpha=tilt), cv2.CMP_LE)
        contrast = cv2.convertScaleAbs(sobel_x, alpha=0.25)  # at most 1020 / 4 = 255: no clipping
        profiles[i] = cv2.reduce(cv2.bitwise_and(contrast, upright), 0, cv2.REDUCE_AVG, dtype=cv2.CV_32F)
    return profiles


def _line_strengths(
    profiles: np.ndarray, background: int, min_prominence: float, lines: int
) -> np.ndarray:
    """Per strip, the mean prominence of its ``lines`` strongest column-profile peaks (gray levels).

    The profile is smoothed over 3 columns; its background is a running morphological opening
    ``background`` columns wide, so broad texture (grass, gravel) rises the background, not the
    peaks.  A peak is a local maximum of profile minus background of at least ``min_prominence``;
    a strip with fewer than ``lines`` peaks counts the missing ones as 0.
    """
    smooth = cv2.blur(profiles, (3, 1), borderType=cv2.BORDER_REPLICATE)
    kernel = np.ones((1, int(background) | 1), np.uint8)
    base = cv2.morphologyEx(smooth, cv2.MORPH_OPEN, kernel, borderType=cv2.BORDER_REPLICATE)
    rise = smooth - base
    inner = rise[:, 1:-1]
    peak = (inner >= rise[:, :-2]) & (inner > rise[:, 2:]) & (inner >= min_prominence)
    heights = np.sort(np.where(peak, inner, 0.0), axis=1)[:, ::-1][:, : int(lines)]
    return heights.mean(axis=1)


@inputs_only
@accepts(params=_kinds(VERTICAL_EDGES_DEFAULTS))
def vertical_edges(query: SensorQuery) -> Extraction:
    """The b&w camera's "vertical edges" belief: long, strong vertical lines in the current frame.

    Feature (a Sobel-x column profile: 2 to 20 times cheaper than Canny + HoughLinesP on
    640 x 480, and unlike their thresholded edges it falls in proportion to the light, see
    ``benchmarks/bench_extractors.py``): the gray frame (a colour frame is converted) gets the
    vertical-edge response ``|Sobel x| / 4`` at pixels whose gradient is within ``max_tilt``
    degrees of horizontal; it is averaged down each column within each of ``strips`` horizontal
    strips; in each strip's profile the ``lines`` strongest peaks above a running background
    (``background`` columns wide; at least ``min_prominence`` high) are averaged.  ``strength`` is
    the ``quantile`` of those strip values (the median by default: a line that does not cross at
    least half of the strips is not long).  It is in gray levels of edge contrast and is absolute:
    the b&w camera has no auto-gain, so in dim light (two histogram compressions scale
    intensities by 0.5625) the strength falls by that factor and the door frame's lines no longer
    count as strong.  That is what makes the paper's conflict.

    Mapping: :func:`ramp_belief` of ``strength`` with ``low`` 25, ``high`` 35 (gray levels),
    ``max_support`` 0.9, ``max_against`` 0.8; confidence ``(std - min_std) / (full_std - min_std)``
    clipped to [0, 1] from the frame's gray standard deviation (``min_std`` 2, ``full_std`` 10): a
    blank or nearly flat frame says nothing (darkened real scenes keep a std of 24 to 41).  A missing
    or unreadable frame, a frame smaller than ``strips`` x 3 rows or 3 x ``background`` columns, or
    a bad parameter gives (0, 0, 1) and ``feature["problem"]``.

    Feature keys: ``strength``, ``strips`` (per-strip values), ``std``, ``mean``, ``confidence``,
    ``size`` ([height, width]).
    """
    prepared = _prepare(
        query, VERTICAL_EDGES_DEFAULTS, "vertical_edges",
        lambda p: p["strips"] >= 1 and p["lines"] >= 1 and p["background"] >= 3
        and 0 < p["max_tilt"] < 90 and p["quantile"] <= 1,
        "strips, lines >= 1, background >= 3, 0 < max_tilt < 90, quantile in [0, 1]",
    )
    if isinstance(prepared, Extraction):
        return prepared
    p, sensor, _, gray = prepared
    strips, background = int(p["strips"]), int(p["background"])
    height, width = gray.shape
    mean, std = _mean_std(gray)
    feature: dict[str, Any] = {"size": [height, width], "mean": round(mean, 3), "std": round(std, 3)}
    if height < 3 * strips or width < 3 * background:
        return _no_belief(f"{sensor}: frame {height} x {width} too small for {strips} strips and a "
                          f"{background}-column background", feature)
    per_strip = _line_strengths(
        _column_profiles(gray, p["max_tilt"], strips), background, p["min_prominence"], p["lines"]
    )
    strength = float(np.quantile(per_strip, p["quantile"]))
    confidence = unit_ramp(std, p["min_std"], p["full_std"])
    feature.update(strength=round(strength, 3), strips=[round(float(v), 2) for v in per_strip],
                   confidence=round(confidence, 3))
    belief, words = ramp_belief(strength, p["low"], p["high"], p["max_support"], p["max_against"], confidence)
    mapping = (
        f"vertical-line strength {strength:.1f} gray levels (quantile {p['quantile']:g} over "
        f"{strips} strips of the {int(p['lines'])} strongest Sobel-x column peaks); confidence from "
        f"gray std {std:.1f} (none at {p['min_std']:g}, full at {p['full_std']:g}); {words}"
    )
    return Extraction(belief, feature, mapping)


def _auto_gain(hsv: np.ndarray, percentile: float, max_gain: float) -> float:
    """The camcorder's auto-gain: the one global gain, between 1 and ``max_gain``, that brings the
    ``percentile`` of V (the channel maximum, 0-255) to 255."""
    counts = np.cumsum(cv2.calcHist([hsv], [2], None, [256], [0, 256]).ravel())
    level = int(np.searchsorted(counts, counts[-1] * percentile / 100.0))
    return max(1.0, min(max_gain, 255.0 / max(level, 1)))


def _red_regions(hsv: np.ndarray, gain: float, p: Mapping[str, Any]) -> tuple[list[dict[str, Any]], float]:
    """The red regions of an HSV frame seen with ``gain``, largest first (area as a fraction,
    aspect, solidity, bbox, and whether it is plausible: all bounds of ``p`` met), and the red
    fraction of the frame.  A global gain leaves hue and saturation as they are and scales V, so
    ``V x gain >= min_value`` is tested as ``V >= (min_value - 0.5) / gain`` on the frame itself
    (the 0.5: the gained value would be rounded)."""
    width, sat = int(p["hue_width"]), int(p["min_saturation"])
    value = min(256, max(0, math.ceil((p["min_value"] - 0.5) / gain))) if p["min_value"] > 0 else 0
    if value > 255:
        mask = np.zeros(hsv.shape[:2], np.uint8)
    else:
        mask = cv2.inRange(hsv, (0, sat, value), (width, 255, 255))
        if width > 0:
            mask |= cv2.inRange(hsv, (180 - width, sat, value), (179, 255, 255))
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    # After a 3 x 3 opening every region holds a 3 x 3 block, so there are at most size / 9 of them.
    ltype = cv2.CV_16U if mask.size <= 9 * 65535 else cv2.CV_32S
    _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=ltype)
    total = float(mask.size)
    regions = []
    for i in np.argsort(-stats[1:, cv2.CC_STAT_AREA], kind="stable")[:20] + 1:
        x, y, w, h, area = (int(v) for v in stats[i])
        fraction = area / total
        if fraction < p["min_area"] / 4:
            break
        contours, _ = cv2.findContours(
            (labels[y : y + h, x : x + w] == i).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
        )
        hull = cv2.contourArea(cv2.convexHull(np.vstack(contours)))
        solidity = min(1.0, area / hull) if hull > 0 else 1.0
        aspect = h / w
        plausible = (p["min_area"] <= fraction <= p["max_area"] and p["min_aspect"] <= aspect <= p["max_aspect"]
                     and solidity >= p["min_solidity"])
        regions.append({"area": round(fraction, 5), "aspect": round(aspect, 3), "solidity": round(solidity, 3),
                        "bbox": [x, y, w, h], "plausible": bool(plausible)})
    return regions, cv2.countNonZero(mask) / total


@inputs_only
@accepts(params=_kinds(RED_REGION_DEFAULTS))
def red_region(query: SensorQuery) -> Extraction:
    """The colour camcorder's "color" belief: the red fire extinguisher as a red region.

    The current frame (BGR; BGRA has its alpha dropped) first gets the camcorder's auto-gain
    (``auto_gain`` true): one global gain, between 1 and ``max_gain`` 8, that brings the
    ``gain_percentile`` 99 of V to 255 (a histogram stretch; hue and saturation do not change),
    so a dim frame is normalised before extraction.  Then, in HSV (OpenCV: hue 0-179), red pixels
    are those within ``hue_width`` 7 of hue 0 (14 degrees either way) with saturation at least
    ``min_saturation`` 100 and value at least ``min_value`` 50; a 3 x 3 opening removes specks.
    Each connected red region is plausible as the extinguisher when its area is between
    ``min_area`` 0.2 % and ``max_area`` 50 % of the frame, its bounding box's height / width is
    between ``min_aspect`` 0.2 and ``max_aspect`` 5, and its solidity (area / convex hull) is at
    least ``min_solidity`` 0.4.  ``area`` is the largest plausible region's fraction of the frame
    (0 without one).

    Mapping: :func:`ramp_belief` of ``area`` with ``low`` 0.002, ``high`` 0.008, ``max_support``
    0.9, ``max_against`` 0.8; confidence from the gray standard deviation of the gained frame
    (none at ``min_std`` 2, full at ``full_std`` 10): a blank frame, or one too dark for the gain
    to rescue, says nothing.  A gray (one-channel) frame has no colour and, like a missing or
    unreadable frame or a bad parameter, gives (0, 0, 1) with ``feature["problem"]``.

    Feature keys: ``area``, ``regions`` (how many plausible), ``red_fraction`` (all red pixels
    after the opening), ``gain``, ``best`` (the chosen region: area, aspect, solidity, bbox
    [x, y, w, h]) or None, ``candidates`` (up to 5 largest regions, with ``plausible``), ``std``,
    ``confidence``, ``size``.
    """
    prepared = _prepare(
        query, RED_REGION_DEFAULTS, "red_region",
        lambda p: p["hue_width"] <= 89 and p["min_saturation"] <= 255 and p["min_value"] <= 255
        and p["gain_percentile"] <= 100 and p["min_area"] <= p["max_area"] <= 1
        and p["min_aspect"] <= p["max_aspect"],
        "hue_width <= 89, min_saturation and min_value <= 255, gain_percentile <= 100, "
        "min_area <= max_area <= 1, min_aspect <= max_aspect",
    )
    if isinstance(prepared, Extraction):
        return prepared
    p, sensor, frame, gray = prepared
    if frame.ndim == 2 or frame.shape[2] == 1:
        return _no_belief(f"{sensor}: a one-channel frame has no colour")
    hsv = cv2.cvtColor(np.ascontiguousarray(frame[:, :, :3]), cv2.COLOR_BGR2HSV)
    gain = _auto_gain(hsv, p["gain_percentile"], p["max_gain"]) if p["auto_gain"] else 1.0
    std = min(_mean_std(gray)[1] * gain, 127.5)  # the gained frame's (clipping aside)
    regions, red_fraction = _red_regions(hsv, gain, p)
    plausible = [r for r in regions if r["plausible"]]
    best = plausible[0] if plausible else None
    area = best["area"] if best else 0.0
    confidence = unit_ramp(std, p["min_std"], p["full_std"])
    feature: dict[str, Any] = {
        "area": area, "regions": len(plausible),
        "red_fraction": round(red_fraction, 5),
        "gain": round(gain, 3), "best": best, "candidates": regions[:5],
        "std": round(std, 3), "confidence": round(confidence, 3), "size": list(gray.shape),
    }
    belief, words = ramp_belief(area, p["low"], p["high"], p["max_support"], p["max_against"], confidence)
    found = (f"largest plausible red region {area:.2%} of the frame (aspect {best['aspect']:.2f}, "
             f"solidity {best['solidity']:.2f})" if best else
             f"no plausible red region ({len(regions)} red region(s) rejected by size or shape)")
    mapping = (f"auto-gain x{gain:.2f}; {found}; confidence from gray std {std:.1f} (none at "
               f"{p['min_std']:g}, full at {p['full_std']:g}); {words}")
    return Extraction(belief, feature, mapping)


# --------------------------------------------------------------------------------------------
# Fault injectors (faults.yaml): each takes a SensorQuery with the frames of the cameras it
# concerns and returns an Injection with their frames transformed.
# --------------------------------------------------------------------------------------------

#: The colour camcorder's auto-gain set-point: the paper's measured mean of the darkened colour
#: image (Figure 5b: "Average pixel value is for color image: 113.089714").
AUTO_GAIN_TARGET = 113.09
#: The camcorder's largest gain.
AUTO_GAIN_MAX = 8.0
#: Halvings of the auto-gain's bisection (see :func:`auto_gain`).
AUTO_GAIN_HALVINGS = 28


def auto_gain(image: np.ndarray, target: float = AUTO_GAIN_TARGET,
              max_gain: float = AUTO_GAIN_MAX) -> np.ndarray:
    """The camcorder's auto-gain: one global gain, clipped to 255, that brings the gray mean to
    ``target`` (found by bisection, as a gain-control loop would settle; capped at ``max_gain``,
    so in the dark the frame stays dark)."""

    def mean_at(gain: float) -> float:
        gray, _ = _gray(cv2.convertScaleAbs(image, alpha=gain))
        return float(cv2.mean(gray)[0])

    # The frame seen with gain a is round(v * a) per channel value v: a step function of a, with
    # its steps at (k + 1/2) / v, at least 1 / (2 * 255 * 255) apart (and at least 1 / 510 from 0
    # and from an integer max_gain).  Bisection keeps the crossing between low and high; once
    # they are closer than a step, low and high are on the steps beside it whatever the further
    # halvings, so 8 / 2**28 (about 3e-8) gives the frame any finer bisection would.
    low, high = 0.0, max_gain
    for _ in range(AUTO_GAIN_HALVINGS):
        mid = (low + high) / 2
        low, high = (mid, high) if mean_at(mid) < target else (low, mid)
    gain = low if abs(mean_at(low) - target) <= abs(mean_at(high) - target) else high
    return cv2.convertScaleAbs(image, alpha=gain)


def _injected(query: SensorQuery, transform: Callable[[str, np.ndarray], np.ndarray]
              ) -> Injection:
    """Every frame of every camera in ``query.sensors`` through ``transform(camera, frame)``."""
    frames = {}
    for camera in query.sensors:
        found, _, why = _frames(query, camera)
        if found is None:
            raise ValueError(f"{camera}: {why}")
        frames[camera] = [transform(camera, np.asarray(frame)) for frame in found]
    return Injection(frames=frames)


def _seeded(query: SensorQuery) -> np.random.Generator:
    """numpy's generator seeded with the ``seed`` parameter (default 0): the same parameters
    give the same frames."""
    seed = query.params.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"parameter seed must be an integer of at least 0, got {seed!r}")
    return np.random.default_rng(seed)


def _reached(query: SensorQuery, count: int) -> int:
    """How many of the newest frames a fault reaches: ``frames`` (default all of them)."""
    value = query.params.get("frames")
    if value is None:
        return count
    return min(count, int(_number(query.params, "frames", 1, 1, MAX_FRAMES)))


def _newest(query: SensorQuery, transform: Callable[[str, int, np.ndarray], np.ndarray]
            ) -> Injection:
    """The newest ``frames`` frames of every camera queried through ``transform(camera, k,
    frame)`` (``k`` counting them, 0 the oldest one reached); older frames are kept as sent."""
    frames = {}
    for camera in query.sensors:
        found, _, why = _frames(query, camera)
        if found is None:
            raise ValueError(f"{camera}: {why}")
        reached = _reached(query, len(found))
        first = len(found) - reached
        frames[camera] = [np.asarray(frame) if i < first else
                          transform(camera, i - first, np.asarray(frame))
                          for i, frame in enumerate(found)]
    return Injection(frames=frames)


def _read_noise(frame: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """A frame with Gaussian read noise of ``sigma`` gray levels, rounded and clipped to uint8:
    the noise every live sensor adds after the optics, whatever the light."""
    if sigma <= 0:
        return frame
    noisy = rng.normal(0.0, sigma, frame.shape)
    noisy += frame  # in place: the same sums as frame + noise, without two more arrays
    np.rint(noisy, out=noisy)
    np.clip(noisy, 0, 255, out=noisy)
    return noisy.astype(np.uint8)


#: The most frames an injector's ``frames`` parameter may name.
MAX_FRAMES = 64


@accepts(params={"compressions": int, "factor": float, "auto_gain": list,
                 "max_gain": float, "target": float, "noise": float, "seed": int, "frames": int})
def dim_lights(query: SensorQuery) -> Injection:
    """The lights dim: the newest ``frames`` frames (default all) of every camera queried are
    darkened as the paper darkened its images (``compressions`` histogram compressions by
    ``factor``, :func:`darken`; defaults 2 and 0.75), then the cameras listed in ``auto_gain``
    (default none; hallway_door lists the colour camcorder) apply the camcorder's auto-gain
    (:func:`auto_gain`, up to ``max_gain``, default 8, towards the mean ``target``, default
    113.09), so a little dimming leaves their mean where it was and a lot leaves them dark.
    ``noise`` (default 0, gray levels) is the sensor's read noise, added after the darkening
    and the gain (seeded with ``seed``): darkening a photograph also darkens its noise, but a
    live sensor in the dark keeps its own."""
    compressions = int(_number(query.params, "compressions", 2, 0, 64))
    factor = _number(query.params, "factor", DEFAULT_COMPRESSION_FACTOR, 0.0, 1.0)
    gained = query.params.get("auto_gain", [])
    if not isinstance(gained, (list, tuple)) or not all(isinstance(c, str) for c in gained):
        raise ValueError(f"parameter auto_gain must be a list of camera ids, got {gained!r}")
    max_gain = _number(query.params, "max_gain", AUTO_GAIN_MAX, 1.0, 255.0)
    target = _number(query.params, "target", AUTO_GAIN_TARGET, 0.0, 255.0)
    noise = _number(query.params, "noise", 0.0, 0.0, 64.0)
    rng = _seeded(query)

    def dimmed(camera: str, k: int, frame: np.ndarray) -> np.ndarray:
        dark = darken(frame, compressions, factor)
        return _read_noise(auto_gain(dark, target, max_gain) if camera in gained else dark,
                           noise, rng)

    return _newest(query, dimmed)


@accepts(params={"sigma": float, "noise": float, "seed": int, "frames": int})
def blur(query: SensorQuery) -> Injection:
    """A defocused or fogged lens: the newest ``frames`` frames (default all) blurred by a
    Gaussian of ``sigma`` pixels (default 3), then the sensor's read noise of ``noise`` gray
    levels (default 2; it arises after the optics, so it is not blurred), seeded with
    ``seed``."""
    sigma = _number(query.params, "sigma", 3.0, 0.1, 64.0)
    noise = _number(query.params, "noise", 2.0, 0.0, 64.0)
    rng = _seeded(query)

    def blurred(camera: str, k: int, frame: np.ndarray) -> np.ndarray:
        return _read_noise(cv2.GaussianBlur(frame, (0, 0), sigma), noise, rng)

    return _newest(query, blurred)


@accepts(params={"sigma": float, "seed": int, "frames": int})
def video_noise(query: SensorQuery) -> Injection:
    """Video noise (a failing sensor, interference on the video line): Gaussian noise of
    ``sigma`` gray levels (default 20) added to every pixel and channel of the newest
    ``frames`` frames (default all), seeded with ``seed``."""
    sigma = _number(query.params, "sigma", 20.0, 0.0, 255.0)
    rng = _seeded(query)
    return _newest(query, lambda camera, k, frame: _read_noise(frame, sigma, rng))


@accepts(params={"channel": int, "gain": float, "frames": int})
def colour_cast(query: SensorQuery) -> Injection:
    """A colour cast (a white balance gone wrong, a weak chroma channel): channel ``channel``
    (0 blue, 1 green, 2 red, in OpenCV's BGR order; default 2) of the newest ``frames`` frames
    (default all) of each colour camera multiplied by ``gain`` (default 0.4), saturated to
    [0, 255].  A gray frame has no colour to cast and is refused (ValueError)."""
    channel = int(_number(query.params, "channel", 2, 0, 2))
    gain = _number(query.params, "gain", 0.4, 0.0, 16.0)

    def cast(camera: str, k: int, frame: np.ndarray) -> np.ndarray:
        if frame.ndim != 3 or frame.shape[2] < 3:
            raise ValueError(f"{camera}: a colour cast needs colour frames, got shape {frame.shape}")
        out = frame.copy()
        out[..., channel] = cv2.convertScaleAbs(np.ascontiguousarray(frame[..., channel]), alpha=gain)
        return out

    return _newest(query, cast)


@accepts(params={"fraction": float, "side": str, "level": float, "frames": int})
def partial_blackout(query: SensorQuery) -> Injection:
    """Part of the sensor goes dead (a failed readout amplifier, a cut half of the video
    signal): a band of ``fraction`` (default 0.5) of the frame's rows or columns on ``side``
    (``top``, ``bottom``, ``left`` or ``right``; default ``bottom``) of the newest ``frames``
    frames (default all) becomes the exact flat value ``level`` (default 0)."""
    fraction = _number(query.params, "fraction", 0.5, 0.0, 1.0)
    side = query.params.get("side", "bottom")
    if side not in ("top", "bottom", "left", "right"):
        raise ValueError(f"parameter side must be top, bottom, left or right, got {side!r}")
    level = int(round(_number(query.params, "level", 0, 0, 255)))

    def blackout(camera: str, k: int, frame: np.ndarray) -> np.ndarray:
        out = frame.copy()
        rows, cols = frame.shape[:2]
        band_rows, band_cols = int(round(rows * fraction)), int(round(cols * fraction))
        if side == "top":
            out[:band_rows] = level
        elif side == "bottom":
            out[rows - band_rows:] = level
        elif side == "left":
            out[:, :band_cols] = level
        else:
            out[:, cols - band_cols:] = level
        return out

    return _newest(query, blackout)


@accepts(params={"amplitude": float, "frames": int})
def flicker(query: SensorQuery) -> Injection:
    """A camera whose brightness jumps from frame to frame (a failing iris or gain control, a
    loose video connector): the newest ``frames`` frames (default all) alternately scaled by
    ``1 - amplitude`` and ``1 + amplitude`` (default 0.4), the newest darkened, saturated
    to [0, 255]."""
    amplitude = _number(query.params, "amplitude", 0.4, 0.0, 1.0)
    out = {}
    for camera in query.sensors:
        found, _, why = _frames(query, camera)
        if found is None:
            raise ValueError(f"{camera}: {why}")
        first = len(found) - _reached(query, len(found))
        newest = len(found) - 1
        out[camera] = [np.asarray(frame) if i < first else cv2.convertScaleAbs(
            np.ascontiguousarray(frame), alpha=1.0 - amplitude * (1 if (newest - i) % 2 == 0 else -1))
            for i, frame in enumerate(found)]
    return Injection(frames=out)


@accepts(params={"level": float})
def blank_frame(query: SensorQuery) -> Injection:
    """A dead camera or a cut video line: every frame becomes one flat gray ``level`` (default 0,
    black), of the frame's own size and channels."""
    level = int(round(_number(query.params, "level", 0, 0, 255)))
    return _injected(query, lambda camera, frame: np.full_like(frame, level))


@accepts(params={"frames": int})
def freeze(query: SensorQuery) -> Injection:
    """A frozen frame grabber: it returns the same buffer again, so the camera's newest frame is
    repeated ``frames`` times (default 2) after the frames it had (the camera diagnostic's
    ``frozen`` test sees two identical frames; the extractors see the stale image)."""
    repeats = int(_number(query.params, "frames", 2, 1, 32))
    out = {}
    for camera in query.sensors:
        found, _, why = _frames(query, camera)
        if found is None:
            raise ValueError(f"{camera}: {why}")
        out[camera] = list(found) + [np.asarray(found[-1])] * repeats
    return Injection(frames=out)


__all__ = [
    "auto_gain", "blank_frame", "blur", "colour_cast", "darken", "diagnostic", "dim_lights",
    "flicker", "freeze", "histogram_compression", "intensity_challenge", "partial_blackout",
    "ramp_belief", "red_region", "vertical_edges", "video_noise",
]

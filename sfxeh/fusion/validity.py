"""The validity of range readings, as ROS REP 117 gives it, kept beside the ranges.

A range sensor's driver says more with a reading than a distance.  REP 117 ("Informational
Distance Measurements") and the ``sensor_msgs/msg/Range`` and ``LaserScan`` definitions fix the
meanings: NaN is an erroneous reading (the measurement failed), ``+inf`` no return (nothing
within range: open space, or an echo that never came back), ``-inf`` an object too close to
measure, and a finite value outside the sensor's ``[min, max]`` is invalid.  Clamping such
readings to the maximum or minimum range, as a sonar firmware of the paper's time did, makes a
dead transducer look like open space and hides "too close" altogether.

So sfxeh keeps the ranges as the driver sent them (NaN and the infinities included, a value
outside the limits left as it is) and, beside every range array, a *validity* array of the same
shape: one :class:`Validity` code (``uint8``) per reading saying whether it is valid and, if not,
why.  The codes are computed once where the data enters (a robot log's message with the limits
it carries, a scenario's range file or an injected fault with the limits sensors.yaml declares
under ``range:``) and reach the sensor modules in ``SensorQuery.validity``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class Validity(IntEnum):
    """Why a range reading is (in)valid; stored as ``uint8`` codes beside the ranges."""

    #: A finite reading within the sensor's limits (any finite reading when none are known).
    VALID = 0
    #: NaN: the driver says the reading is erroneous (REP 117); an empty cell of a range file.
    ERRONEOUS = 1
    #: ``+inf``: no return within range (REP 117).
    NO_RETURN = 2
    #: ``-inf``: an object too close to measure (REP 117).
    TOO_CLOSE = 3
    #: A finite reading below the sensor's minimum range.
    BELOW_MIN = 4
    #: A finite reading above the sensor's maximum range.
    ABOVE_MAX = 5

    @property
    def word(self) -> str:
        """The code's name as the trace and the docs write it: ``no_return``."""
        return self.name.lower()


#: The dtype of validity arrays.
VALIDITY_DTYPE = np.uint8


@dataclass(frozen=True)
class RangeLimits:
    """A range sensor's ``[min, max]`` in metres (sensors.yaml ``range:``, or a message's
    ``range_min``/``range_max``)."""

    min: float
    max: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.min) and math.isfinite(self.max) and 0 <= self.min < self.max):
            raise ValueError(f"range limits need 0 <= min < max, both finite, got "
                             f"[{self.min}, {self.max}]")


def validity_of(ranges: np.ndarray, limits: RangeLimits | None = None) -> np.ndarray:
    """The :class:`Validity` codes of ``ranges`` (any shape), a new read-only ``uint8`` array.

    Without ``limits`` only NaN and the infinities are invalid; with them a finite reading below
    ``limits.min`` or above ``limits.max`` is too (the limits themselves are valid readings).
    """
    values = np.asarray(ranges, dtype=np.float64)
    codes = np.zeros(values.shape, dtype=VALIDITY_DTYPE)
    codes[np.isnan(values)] = Validity.ERRONEOUS
    codes[values == math.inf] = Validity.NO_RETURN
    codes[values == -math.inf] = Validity.TOO_CLOSE
    if limits is not None:
        finite = np.isfinite(values)
        codes[finite & (values < limits.min)] = Validity.BELOW_MIN
        codes[finite & (values > limits.max)] = Validity.ABOVE_MAX
    codes.flags.writeable = False
    return codes


def checked_validity(codes: object, shape: tuple[int, ...]) -> np.ndarray:
    """``codes`` as a fresh read-only validity array of ``shape``; ``ValueError`` saying what is
    wrong (another shape, a code that is not a :class:`Validity`)."""
    array = np.asarray(codes)
    if array.shape != shape:
        raise ValueError(f"validity has shape {array.shape}, the ranges {shape}")
    if array.dtype.kind not in "iu":
        raise ValueError(f"validity has dtype {array.dtype}, not integer codes")
    if array.size and (int(array.min()) < 0 or int(array.max()) > max(Validity)):
        raise ValueError(f"validity holds codes outside 0..{int(max(Validity))} "
                         f"({', '.join(v.word for v in Validity)})")
    out = np.array(array, dtype=VALIDITY_DTYPE, copy=True)
    out.flags.writeable = False
    return out


#: Each code's word, by the code (the codes are 0 to 5).
_WORDS: tuple[str, ...] = tuple(Validity(i).word for i in range(len(Validity)))


def counts(codes: np.ndarray) -> dict[str, int]:
    """How many readings have each code, by :attr:`Validity.word` (codes absent left out; a
    code that is none raises ValueError)."""
    found = np.bincount(np.asarray(codes, dtype=np.int64).reshape(-1),
                        minlength=len(Validity)).tolist()
    words = _WORDS if len(found) == len(_WORDS) else [Validity(i).word
                                                      for i in range(len(found))]
    return {words[i]: n for i, n in enumerate(found) if n}


__all__ = ["RangeLimits", "VALIDITY_DTYPE", "Validity", "checked_validity", "counts",
           "validity_of"]

"""Sensor data over time: the samples a perceptual process is fed, and their checking.

A sample is one message of one sensor at one log time: a camera frame, a range scan (or a block
of scans), a scalar reading (or several), an on-board self-test outcome, or a belief entered from elsewhere.  A source is any
iterable of samples in stamp order (a robot log read by ``sfxeh replay``, a list built by a test).
Samples are checked once, when they are fed, against the knowledge base's sensors, and their
arrays copied and made read-only: a caller's callback may reuse its buffer for the next message
without changing the data a later cycle reads.

Ranges keep REP 117's meanings (:mod:`sfxeh.fusion.validity`): a ranges sample may carry the
validity of its readings as its source worked it out (a robot log's message, against the limits
it carries); one that does not has it worked out from the values and the sensor's ``range:`` in
sensors.yaml.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from ..fusion.belief import Belief
from ..fusion.validity import checked_validity, validity_of
from ..common.errors import BeliefError, InputError
from ..knowledge import KnowledgeBase

#: What a sample may carry.
KINDS = ("image", "ranges", "scalar", "selftest", "belief")
#: The pixel types a frame may have (what cameras send: 8 bits, or 16 for depth and thermal).
FRAME_DTYPES = (np.dtype(np.uint8), np.dtype(np.uint16))
#: The sensors.yaml ``data`` each kind of world data belongs to.
_DATA_OF = {"image": "image", "ranges": "ranges", "scalar": "scalar"}
#: The kinds of sample that are a sensor's readings (kept over a window, one per reading).
READINGS = ("image", "ranges", "scalar")


@dataclass(frozen=True)
class Sample:
    """One message of one sensor.

    ``data`` is, by ``kind``: ``image`` a uint8 or uint16 HxW (gray) or HxWx3 (BGR) array, as
    the camera sent it; ``ranges`` an ``(n_transducers,)`` scan or ``(n_scans, n_transducers)``
    scans in metres, oldest first, as the driver sent them (NaN, ``+inf``, ``-inf`` and values
    outside the sensor's limits included); ``scalar`` one number or a 1-D array of readings,
    oldest first, as the sensor sent them (NaN and the infinities an invalid reading);
    ``selftest`` ``"pass"`` or ``"fail"``; ``belief`` a
    :class:`~sfxeh.fusion.belief.Belief` (or its three masses).  ``validity``, for ranges only:
    the :class:`~sfxeh.fusion.validity.Validity` codes of ``data``, of its shape (None: from the
    values and the sensor's ``range:``).
    """

    stamp: float        # seconds, log time
    sensor: str         # a sensor id of the knowledge base
    kind: str
    data: Any
    validity: Any = None


@dataclass(frozen=True)
class Scans:
    """A ranges sample as the process keeps it: ``(n_scans, n_transducers)`` read-only ranges
    and their read-only validity codes of the same shape."""

    ranges: np.ndarray
    validity: np.ndarray


Source = Iterable[Sample]


def checked(kb: KnowledgeBase, sample: Sample) -> Any:
    """The sample's data as the process keeps it (read-only arrays, a Belief), or InputError
    naming the sensor, the stamp and what is wrong."""
    if not isinstance(sample, Sample):
        raise InputError(f"a perceptual process is fed Sample objects, got {type(sample).__name__}")
    stamp = sample.stamp
    if isinstance(stamp, bool) or not isinstance(stamp, (int, float)) or not math.isfinite(stamp):
        raise InputError(f"sample of sensor {sample.sensor!r}: stamp must be a finite number of "
                         f"seconds, got {stamp!r}")
    where = f"sample of sensor {sample.sensor!r} at {float(stamp):.6f} s"
    if sample.sensor not in kb.sensors:
        raise InputError(f"{where}: the sensor is not declared in knowledge base {kb.name!r} "
                         f"(sensors: {', '.join(kb.sensors)})")
    if sample.kind not in KINDS:
        raise InputError(f"{where}: kind must be one of {', '.join(KINDS)}, got {sample.kind!r}")
    spec = kb.sensors[sample.sensor]
    data = sample.data
    if sample.kind in _DATA_OF and spec.data != _DATA_OF[sample.kind]:
        raise InputError(f"{where}: the sensor's data is {spec.data} (sensors.yaml), not "
                         f"{sample.kind}")
    if sample.validity is not None and sample.kind != "ranges":
        raise InputError(f"{where}: only a ranges sample carries validity")
    if sample.kind == "image":
        if (not isinstance(data, np.ndarray) or data.dtype not in FRAME_DTYPES or not (
                data.ndim == 2 or data.ndim == 3 and data.shape[2] == 3) or data.size == 0):
            what = (f"a {data.dtype} array of shape {data.shape}" if isinstance(data, np.ndarray)
                    else type(data).__name__)
            raise InputError(f"{where}: an image must be a non-empty uint8 or uint16 HxW or "
                             f"HxWx3 (BGR) array, got {what}")
        return _frozen(data)
    if sample.kind == "ranges":
        try:
            raw = np.asarray(data, dtype=np.float64)  # no copy yet of a float64 array
        except (TypeError, ValueError) as exc:
            raise InputError(f"{where}: ranges must be numbers in metres: {exc}") from None
        if raw.ndim == 1:  # one scan: copied once into a (1, n) block, no view onto a base
            scans = np.empty((1, raw.size))
            scans[0] = raw
        else:
            scans = np.array(raw)  # a copy of its own, whatever data is
        if scans.ndim != 2 or scans.size == 0:
            raise InputError(f"{where}: ranges must be an (n_transducers,) or (n_scans, "
                             f"n_transducers) array, got shape {scans.shape}")
        scans.flags.writeable = False
        if sample.validity is None:
            return Scans(scans, validity_of(scans, spec.range))
        try:
            codes = np.asarray(sample.validity)
            codes = checked_validity(codes.reshape(scans.shape) if codes.size == scans.size
                                     else codes, scans.shape)
        except ValueError as exc:
            raise InputError(f"{where}: {exc}") from None
        return Scans(scans, codes)
    if sample.kind == "scalar":
        try:
            readings = np.array(data, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{where}: a scalar reading must be a number: {exc}") from None
        if readings.size == 0 or np.ndim(data) > 1:
            raise InputError(f"{where}: a scalar sample is one number or a 1-D array of "
                             f"readings, got shape {np.shape(data)}")
        readings.flags.writeable = False
        return readings
    if sample.kind == "selftest":
        if data not in ("pass", "fail"):
            raise InputError(f"{where}: a self-test outcome is 'pass' or 'fail', got {data!r}")
        return data
    if isinstance(data, Belief):
        return data
    try:
        return Belief.of(data, sample.sensor)
    except (BeliefError, TypeError, ValueError) as exc:
        raise InputError(f"{where}: not a belief: {exc}") from None


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out


__all__ = ["FRAME_DTYPES", "KINDS", "READINGS", "Sample", "Scans", "Source", "checked"]

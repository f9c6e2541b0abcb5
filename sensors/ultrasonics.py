"""Ultrasonics sensor module: the sonar-ring diagnostic, the "cornerness" feature extractor, and a
sonar-ring stand-in from a laser scan.

``diagnostic(query)``
    One sonar sensor (a ring, or an arc, of transducers) in ``query.sensors``.  ``query.scans[sensor]``
    is an ``(n_scans, n_transducers)`` float array of ranges in metres, oldest scan first, newest
    last (a 1-D array is taken as a single scan).  ``query.selftest.get(sensor)`` may be ``"pass"``
    or ``"fail"``.

    Params and defaults, and why:

    - ``min_range`` 0.15, ``max_range`` 10.0: the Polaroid 6500 ranging module of the paper's
      Denning ring measures from about 15 cm (the transducer rings down before it can hear an
      echo) to about 10.7 m; the ring firmware reports "no echo" as the maximum range, 10.0 here.
    - ``stuck_scans`` 3: a transducer reading exactly the same value in 3 consecutive scans while
      the others change.  This is the knowledge base's value and it is sensitive: a transducer
      facing a wall parallel to the robot's path legitimately reads the same distance scan after
      scan, and at a range resolution of a few centimetres so does one that sees little change.
      On the real-data stand-in (rings derived from the MIT Killian Court laser log, see
      ``scenarios/data/README.md``) 30 % of healthy 3-scan windows of the 24-transducer ring show
      such a run; 13 % of 4-scan windows with ``stuck_scans`` 4, 6 % with 5, 3 % with 6.  A
      planted stuck transducer is found in every case.  Use 5 or more where the window allows.
    - ``stuck_others`` 0.5: "the others change" means at least this fraction (and at least one)
      of the other transducers that were not at max range throughout the run changed within it.
      When the whole ring is still (the robot has stopped) nothing can be concluded about one
      transducer, so the stuck test does not fire.
    - ``max_dropout`` 0.25: a dropout is a reading of NaN or exactly 0 (no measurement), or one
      its validity (``query.validity``, REP 117) marks below the minimum of its message or of
      the sensor's ``range:``: the driver says it is no measurement.  A reading it marks above
      the maximum is the driver's over-range value, no return, and counts as max range.  The
      ring is faulty when more than a quarter of all readings in the window dropped out.

    Faults (``evidence["fault"]`` the first, ``evidence["faults"]`` all):

    - ``selftest_fail``: the on-board self-test reported ``"fail"``;
    - ``out_of_range``: a finite reading (that is not a dropout) is negative, below
      ``min_range`` or above ``max_range``, in any scan of the window; ``+inf`` (REP 117: no
      return) counts as max range, ``-inf`` (too close) as neither;
    - ``no_echo``: every transducer of the newest scan reads max range (the ring hears nothing: a
      dead transmitter, as even an open hallway returns some echoes from its walls);
    - ``stuck``: see ``stuck_scans``.  Readings at max range are ignored for it, because an open
      direction legitimately reads max range scan after scan.  A transducer that drops out (NaN
      or 0) in every scan of the run is stuck too: it is dead;
    - ``dropout``: see ``max_dropout``.

    Outcome ``confirmed`` (``sensors=(sensor,)``) when any fault is found, else ``denied``.
    Evidence: ``n_scans``, ``n_transducers``, ``selftest``, ``out_of_range`` (transducer indices),
    ``out_of_range_count`` (readings), ``no_echo`` (bool), ``at_max_newest`` (count), ``stuck``
    (indices), ``stuck_values`` (the value each is stuck at, None for NaN), ``stuck_run`` (the
    length in scans of each one's longest stuck run), ``dropouts`` (indices with any dropout),
    ``dropout_count``, ``dropout_fraction``.

    No scan array for the sensor in the query gives an ``error`` finding (unless the self-test
    failed, which confirms the malfunction on its own).  Unlike a camera whose grabber returns no
    frame, an absent array here means the handler was given no ultrasonic data for this sensor
    at all: a problem with the query (a scenario without range data, a wrong sensor id), not
    evidence about the sonar, and calling it a malfunction would prune a sensor on no evidence.
    An array that is not numeric, not 1-D/2-D, or empty is an ``error`` for the same reason.
    Bad parameters are an ``error`` too.

``echo_challenge(query)``
    The challenge of the environmental pre-condition "the surfaces in each transducer's beam echo
    its ping back" for the sonar sensors in ``query.sensors``, corroborated by a laser range
    finder used actively (the first sensor of ``query.uses`` with scans).  A sonar hears no echo
    from a smooth surface met at a grazing angle (the ping is reflected away, specularly) nor
    from a sound-absorbing one, and reads its maximum range; the laser's beam is scattered back
    by the same surface.  So a transducer is *silent* when it reads max range in the newest scan
    while the laser's newest scan shows a surface nearer than ``surface_within`` in the
    transducer's sector (sectors as ``ring_from_laser``'s).  See its docstring for parameters.

``cornerness(query)``
    The feature extractor of the "cornerness" description: from the newest scan of one sonar,
    wall segments by split-and-merge and how well two of them meet at a right-angled corner near
    the expected ``bearing``; returns an :class:`Extraction` (belief, feature, mapping) through
    :func:`ramp_belief`, with a confidence from the number of valid readings and the share of
    them on walls.  See its docstring for the parameters (``CORNERNESS_DEFAULTS``).

``ring_from_laser(ranges, angles, n_transducers, max_range, *, span=None)``
    A sonar-ring stand-in built from one laser scan, for testing on real range data: each
    transducer reads the minimum laser range within its angular sector (a sonar reports its
    first echo within its beam).  See its docstring for the sector layout.

The module is loaded by file path, so it is self-contained: it imports only numpy and
``sfxeh.sensing``.  Nothing here raises on bad data (the extractor gives (0, 0, 1) and
``feature["problem"]``).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from sfxeh.sensing import (Extraction, Finding, Injection, SensorQuery, Validity, accepts,
                           ramp_belief, required, unit_ramp, validity_of)
from sfxeh.sensing.purity import inputs_only

DEFAULT_MIN_RANGE = 0.15
DEFAULT_MAX_RANGE = 10.0
DEFAULT_STUCK_SCANS = 3
DEFAULT_STUCK_OTHERS = 0.5
DEFAULT_MAX_DROPOUT = 0.25
#: A run of at least DEFAULT_MIN_RUN neighbouring transducers hearing nothing since a scan in
#: which each heard an echo nearer than DEFAULT_NEAR metres is a dead arc (:func:`_vanished`):
#: over every pair of consecutive scans of the Killian log a run of two happens in 0.15 % (a run
#: of one in 3.4 %, the robot passing a doorway), a run of three never; over its 6-scan windows
#: the test fires in 0.47 % of them.
DEFAULT_NEAR = 3.0
DEFAULT_MIN_RUN = 2
#: In-range noise: the median second difference over time above DEFAULT_MAX_TEMPORAL metres and
#: over the ring above DEFAULT_MAX_SPATIAL (:func:`_noise_statistics`).  Over every 6-scan window
#: of the Killian log both exceed them in 1.0-1.1 % of healthy windows (turns); Gaussian noise of
#: 0.3 m is found in 41 % of windows, 0.5 m in 96 %, 0.1 m in 2 %.
DEFAULT_MAX_TEMPORAL = 0.6
DEFAULT_MAX_SPATIAL = 0.5

#: Readings within this distance of max_range count as "at max range" (floating-point slack for
#: values that went through text files); readings more than this above it are out of range.
MAX_RANGE_TOLERANCE = 1e-6


# --------------------------------------------------------------------------------------------
# Helper
# --------------------------------------------------------------------------------------------


def ring_from_laser(
    ranges: np.ndarray,
    angles: np.ndarray,
    n_transducers: int,
    max_range: float,
    *,
    span: tuple[float, float] | None = None,
    validity: np.ndarray | None = None,
) -> np.ndarray:
    """A sonar-ring reading from one laser scan: per transducer, the minimum range in its sector.

    Layout: the angular interval ``span = (low, high)`` (radians, in the laser's frame, angles
    increasing counter-clockwise, so from the robot's right to its left for a forward-facing
    laser) is cut into ``n_transducers`` equal sectors; transducer ``i`` covers
    ``[low + i*w, low + (i+1)*w)`` with ``w = (high - low) / n_transducers``.  A beam on a
    boundary (to within 1e-9 of a sector, so that rounding in the logged angles does not decide)
    belongs to the sector above it; the last sector also takes a beam exactly at ``high``.
    Transducer 0 is the rightmost.  By default the span is the beams' own extent padded by half
    the beam step on either side, so every beam has its full angular bin: for the Killian log's
    180 beams at 1 degree from -90 degrees that is [-90.5, 89.5) degrees, and 24 transducers get
    7.5 degrees each, alternately 7 and 8 beams (transducer 0: beams 0-6, 1: beams 7-14, ...).
    This squeezes a 24-transducer ring into the laser's half circle (the real Polaroid ring
    spaces 24 transducers 15 degrees apart all round); pass ``span=(-pi, pi)`` for a full circle,
    where the sectors behind the laser have no beam and read ``max_range``.

    ``validity`` gives each beam's :class:`Validity` code (REP 117, as ``SensorQuery.validity``
    does); without it only NaN and the infinities are invalid.  Beams that are invalid or not
    positive give no position; beams beyond ``max_range`` read ``max_range``, as a sonar that
    hears no echo does.  A sector none of whose beams gives a position keeps REP 117's meaning
    of its beams: ``-inf`` (too close) if any beam was too close, else ``+inf`` (no return) if any
    had no return or read beyond the laser's maximum, else NaN (erroneous: it only had
    erroneous readings or ones below the laser's minimum).  A sector without any beam (behind the
    laser, with a full-circle span) reads ``max_range``.  Beams outside the span are ignored.

    Returns a float64 array of ``n_transducers`` ranges in metres.  Raises ``ValueError`` for
    mismatched or non-1-D inputs, ``n_transducers < 1``, a non-positive ``max_range`` or an empty
    span; this is a data-preparation helper, not a sensor-module function.
    """
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    if r.ndim != 1 or a.shape != r.shape:
        raise ValueError(f"ranges and angles must be 1-D of one length, got {r.shape} and {a.shape}")
    if not isinstance(n_transducers, (int, np.integer)) or n_transducers < 1:
        raise ValueError(f"n_transducers must be a positive int, got {n_transducers!r}")
    if not (math.isfinite(max_range) and max_range > 0):
        raise ValueError(f"max_range must be positive, got {max_range!r}")
    if span is None:
        finite = a[np.isfinite(a)]
        if finite.size == 0:
            raise ValueError("no finite beam angle to derive the span from")
        steps = np.diff(np.unique(finite))
        half = float(np.median(steps)) / 2 if steps.size else 0.5 * math.pi / 180
        low, high = float(finite.min()) - half, float(finite.max()) + half
    else:
        low, high = float(span[0]), float(span[1])
    if not (math.isfinite(low) and math.isfinite(high) and high > low):
        raise ValueError(f"span must be an increasing pair of angles, got {(low, high)!r}")

    codes = validity_of(r) if validity is None else np.asarray(validity).reshape(-1)
    if codes.shape != r.shape:
        raise ValueError(f"validity has shape {codes.shape}, the ranges {r.shape}")
    n = int(n_transducers)
    width = (high - low) / n
    ring = np.full(n, np.inf)
    inside = np.isfinite(a) & (a >= low) & (a <= high)
    with np.errstate(invalid="ignore"):
        valid = inside & (codes == Validity.VALID) & (r > 0)
    sector_of = np.zeros(r.shape, dtype=np.int64)
    sector_of[inside] = np.minimum(np.floor((a[inside] - low) / width + 1e-9).astype(np.int64),
                                   n - 1)
    np.minimum.at(ring, sector_of[valid], np.minimum(r[valid], float(max_range)))
    has_beam = np.bincount(sector_of[inside], minlength=n) > 0
    near = np.bincount(sector_of[inside & (codes == Validity.TOO_CLOSE)], minlength=n) > 0
    far = np.bincount(sector_of[inside & ((codes == Validity.NO_RETURN)
                                          | (codes == Validity.ABOVE_MAX))], minlength=n) > 0
    empty = np.isinf(ring)
    ring[empty & ~has_beam] = float(max_range)
    ring[empty & has_beam] = np.where(near, -np.inf, np.where(far, np.inf, np.nan))[
        empty & has_beam]
    return ring


# --------------------------------------------------------------------------------------------
# Internals
# --------------------------------------------------------------------------------------------


def ring_from_scan(query: SensorQuery) -> np.ndarray:
    """A robot log's laser scan as this sonar ring: the topic transform a knowledge base names
    (sensors.yaml ``topic: {name: /scan, transform: ultrasonics:ring_from_scan}``).

    ``query.scans`` holds the sensor's scan, (n_beams,) or (1, n_beams) metres as the laser sent
    it, ``query.validity`` its beams' validity against the scan's own limits; ``query.params``
    the scan's geometry as the log gives it (``angle_min``, ``angle_increment``, radians) and the
    knowledge base's ``n_transducers`` (24) and ``max_range`` (10.0 m, the Polaroid sonar's).
    Returns the ring as :func:`ring_from_laser` builds it (a sector of invalid beams keeps their
    REP 117 meaning), so the log's rings equal the shipped ``ring*.csv`` files made from the
    same scans.
    """
    ((sensor, scan),) = query.scans.items()
    beams = np.asarray(scan, dtype=np.float64).reshape(-1)
    codes = query.validity.get(sensor)
    params = query.params
    n = int(params.get("n_transducers", 24))
    max_range = float(params.get("max_range", 10.0))
    angles = float(params["angle_min"]) + float(params["angle_increment"]) * np.arange(beams.size)
    return ring_from_laser(beams, angles, n, max_range,
                           validity=None if codes is None else np.asarray(codes).reshape(-1))


def _number(params: Mapping[str, Any], name: str, default: float) -> float:
    value = params.get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"parameter {name} must be a number, got {value!r}")
    return float(value)


def _params(params: Mapping[str, Any]) -> tuple[float, float, int, float, float]:
    min_range = _number(params, "min_range", DEFAULT_MIN_RANGE)
    max_range = _number(params, "max_range", DEFAULT_MAX_RANGE)
    stuck_scans = params.get("stuck_scans", DEFAULT_STUCK_SCANS)
    stuck_others = _number(params, "stuck_others", DEFAULT_STUCK_OTHERS)
    max_dropout = _number(params, "max_dropout", DEFAULT_MAX_DROPOUT)
    if not 0 <= min_range < max_range:
        raise ValueError(f"need 0 <= min_range < max_range, got {min_range:g} and {max_range:g}")
    if isinstance(stuck_scans, bool) or not isinstance(stuck_scans, int) or stuck_scans < 2:
        raise ValueError(f"parameter stuck_scans must be an int >= 2, got {stuck_scans!r}")
    if not 0 <= stuck_others <= 1:
        raise ValueError(f"parameter stuck_others must be in [0, 1], got {stuck_others:g}")
    if not 0 <= max_dropout <= 1:
        raise ValueError(f"parameter max_dropout must be in [0, 1], got {max_dropout:g}")
    return min_range, max_range, stuck_scans, stuck_others, max_dropout


def _scans(raw: object) -> tuple[np.ndarray | None, str]:
    """The scans as a 2-D float64 array, or None and why not."""
    if raw is None:
        return None, "no scans"
    try:
        array = np.asarray(raw)
    except Exception as exc:  # ragged nested lists and the like
        return None, f"scans are not an array ({type(exc).__name__})"
    if array.dtype.kind not in "iuf":
        return None, f"scans have dtype {array.dtype}, not numbers"
    if array.ndim == 1:
        array = array[np.newaxis, :]
    if array.ndim != 2:
        return None, f"scans have {array.ndim} dimensions (expected (n_scans, n_transducers))"
    if array.size == 0:
        return None, f"scans are empty (shape {array.shape})"
    return array.astype(np.float64, copy=False), ""


def _validity(query: SensorQuery, sensor: str, x: np.ndarray) -> np.ndarray:
    """The Validity codes of ``sensor``'s scans ``x`` (2-D, as :func:`_scans` gives them): the
    query's (``SensorQuery.validity``), or worked out from the values when it has none of that
    shape (NaN and the infinities only)."""
    given = getattr(query, "validity", None)
    codes = given.get(sensor) if isinstance(given, Mapping) else None
    if isinstance(codes, np.ndarray) and codes.size == x.size:
        return codes.reshape(x.shape)
    return validity_of(x)


def _same(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Elementwise equality where NaN equals NaN."""
    return (a == b) | (np.isnan(a) & np.isnan(b))


def _stuck(
    x: np.ndarray, at_max: np.ndarray, stuck_scans: int, stuck_others: float
) -> dict[int, tuple[float, int]]:
    """Stuck transducers: index -> (value, length of its longest qualifying run)."""
    n_scans, n_transducers = x.shape
    found: dict[int, tuple[float, int]] = {}
    if n_scans < stuck_scans:
        return found
    # repeat[t, j]: scan t repeats scan t-1 for transducer j, at a reading that is not max range.
    repeat = _same(x[1:], x[:-1]) & ~at_max[1:]
    for j in np.flatnonzero(repeat.sum(axis=0) >= stuck_scans - 1):
        t = 0
        while t < n_scans - 1:
            if not repeat[t, j]:
                t += 1
                continue
            start = t
            while t < n_scans - 1 and repeat[t, j]:
                t += 1
            first, last = start, t  # scans first..last (inclusive) all read the same
            length = last - first + 1
            if length < stuck_scans:
                continue
            window = x[first : last + 1]
            others = np.ones(n_transducers, dtype=bool)
            others[j] = False
            eligible = others & ~at_max[first : last + 1].all(axis=0)
            changed = eligible & ~_same(window, window[:1]).all(axis=0)
            needed = max(1, math.ceil(stuck_others * int(eligible.sum())))
            if int(changed.sum()) >= needed and length > found.get(int(j), (0.0, 0))[1]:
                found[int(j)] = (float(x[first, j]), length)
    return found


# --------------------------------------------------------------------------------------------
# Sensor-module function
# --------------------------------------------------------------------------------------------


def _noise_statistics(x: np.ndarray, valid: np.ndarray) -> tuple[float | None, float | None]:
    """How much the ring's readings disagree with their neighbours, in metres: the median
    absolute second difference over time (each transducer's three consecutive valid readings;
    the robot's motion between scans is nearly linear, so it cancels) and over the ring (three
    neighbouring valid readings of the newest scan; a wall's readings vary smoothly).  None
    where too few readings are valid (6 over time, 4 over the ring)."""
    temporal = spatial = None
    if x.shape[0] >= 3:
        with np.errstate(invalid="ignore"):
            d2 = np.abs(x[2:] - 2 * x[1:-1] + x[:-2])
        ok = valid[2:] & valid[1:-1] & valid[:-2]
        if int(ok.sum()) >= 6:
            temporal = float(np.median(d2[ok]))
    r, v = x[-1], valid[-1]
    ok = v[2:] & v[1:-1] & v[:-2]
    if int(ok.sum()) >= 4:
        with np.errstate(invalid="ignore"):
            spatial = float(np.median(np.abs(r[2:] - 2 * r[1:-1] + r[:-2])[ok]))
    return temporal, spatial


def _vanished(x: np.ndarray, silent: np.ndarray, near: float, min_run: int) -> list[list[int]]:
    """Runs (round the ring) of at least ``min_run`` neighbouring transducers that have heard
    nothing since a scan of the window in which each had an echo nearer than ``near``: a
    surface that close does not vanish from a sector between two scans, and a run of them is a
    dead arc."""
    n_scans, n = x.shape
    if n_scans < 2:
        return []
    gone = np.zeros(n, dtype=bool)
    for i in range(n):
        quiet = 0
        while quiet < n_scans and silent[n_scans - 1 - quiet, i]:
            quiet += 1
        if 0 < quiet < n_scans:
            before = x[n_scans - 1 - quiet, i]
            gone[i] = bool(0 < before < near)
    if gone.all():
        return [list(range(n))]
    runs: list[list[int]] = []
    start = int(np.flatnonzero(~gone)[0]) + 1 if (~gone).any() else 0
    current: list[int] = []
    for k in range(n):
        i = (start + k) % n
        if gone[i]:
            current.append(i)
        else:
            if len(current) >= min_run:
                runs.append(current)
            current = []
    if len(current) >= min_run:
        runs.append(current)
    return runs


@inputs_only
@accepts(params={"min_range": float, "max_range": float, "stuck_scans": int,
                 "stuck_others": float, "max_dropout": float, "near": float, "min_run": int,
                 "max_temporal": float, "max_spatial": float})
def diagnostic(query: SensorQuery) -> Finding:
    """Diagnose the one sonar sensor in ``query.sensors`` from its scans and self-test.

    See the module docstring for params, faults, evidence keys and the missing-data policy.
    """
    sensors = tuple(query.sensors)
    if len(sensors) != 1 or not isinstance(sensors[0], str):
        return Finding("error", reason=f"a diagnostic examines exactly one sensor, got {sensors!r}")
    sensor = sensors[0]
    params = query.params if isinstance(query.params, Mapping) else {}
    try:
        min_range, max_range, stuck_scans, stuck_others, max_dropout = _params(params)
    except ValueError as exc:
        return Finding("error", reason=str(exc))

    selftest_map = query.selftest if isinstance(query.selftest, Mapping) else {}
    selftest = selftest_map.get(sensor)
    selftest = selftest if isinstance(selftest, str) else None
    faults: list[tuple[str, str]] = []
    evidence: dict[str, Any] = {"selftest": selftest}
    if selftest == "fail":
        faults.append(("selftest_fail", "on-board self-test failed"))

    scans_map = query.scans if isinstance(query.scans, Mapping) else {}
    x, why = _scans(scans_map.get(sensor))
    if x is None:
        if faults:
            evidence["fault"], evidence["faults"] = "selftest_fail", ["selftest_fail"]
            return Finding("confirmed", (sensor,), (), evidence, f"{sensor}: on-board self-test failed")
        return Finding(
            "error",
            (),
            (),
            evidence,
            f"{sensor}: {why}: the query carries no usable range data for this sensor, "
            "which says nothing about whether it works",
        )

    try:
        near = _number(params, "near", DEFAULT_NEAR)
        min_run = params.get("min_run", DEFAULT_MIN_RUN)
        if isinstance(min_run, bool) or not isinstance(min_run, int) or min_run < 1:
            raise ValueError(f"parameter min_run must be an int >= 1, got {min_run!r}")
        max_temporal = _number(params, "max_temporal", DEFAULT_MAX_TEMPORAL)
        max_spatial = _number(params, "max_spatial", DEFAULT_MAX_SPATIAL)
    except ValueError as exc:
        return Finding("error", reason=str(exc))
    n_scans, n_transducers = x.shape
    evidence.update(n_scans=n_scans, n_transducers=n_transducers)
    nan = np.isnan(x)
    # a reading the driver marks erroneous (REP 117: NaN) or below its own minimum is a
    # dropout, a missing reading, as a 0 is
    codes = _validity(query, sensor, x)
    dropout = nan | (x == 0) | (codes == Validity.BELOW_MIN)
    # REP 117: +inf is no return (as the firmware's max range), -inf an object too close.  A
    # reading above the driver's own maximum is its over-range value, what a ranger reports
    # when nothing echoes within range (a CARMEN laser: beyond 50 m; ring_from_laser reads it
    # so too): no return, not a failure.  On the Killian log a healthy laser has up to 28 % of
    # a scan's beams there (median 0.6 %), near walls too (glass, grazing angles).
    at_max = ~nan & ((np.abs(x - max_range) <= MAX_RANGE_TOLERANCE) | np.isposinf(x)
                     | (codes == Validity.ABOVE_MAX))
    too_close = np.isneginf(x)
    with np.errstate(invalid="ignore"):
        out = ~dropout & ~at_max & ~too_close & ((x < min_range) | (x > max_range + MAX_RANGE_TOLERANCE))

    out_idx = np.flatnonzero(out.any(axis=0))
    evidence["out_of_range"] = [int(i) for i in out_idx]
    evidence["out_of_range_count"] = int(out.sum())
    if out_idx.size:
        values = x[out]
        faults.append(
            (
                "out_of_range",
                f"{int(out.sum())} reading(s) outside [{min_range:g}, {max_range:g}] m on transducer(s) "
                f"{', '.join(map(str, out_idx))} (from {float(values.min()):g} to {float(values.max()):g})",
            )
        )

    at_max_newest = int(at_max[-1].sum())
    evidence["at_max_newest"] = at_max_newest
    evidence["no_echo"] = at_max_newest == n_transducers
    if evidence["no_echo"]:
        faults.append(("no_echo", f"all {n_transducers} transducers read max range {max_range:g} m: no echoes"))

    stuck = _stuck(x, at_max, stuck_scans, stuck_others)
    evidence["stuck"] = sorted(stuck)
    evidence["stuck_values"] = [
        None if math.isnan(stuck[j][0]) else stuck[j][0] for j in sorted(stuck)
    ]
    evidence["stuck_run"] = [stuck[j][1] for j in sorted(stuck)]
    if stuck:
        described = ", ".join(
            f"{j} at {stuck[j][0]:g} m for {stuck[j][1]} scans" for j in sorted(stuck)
        )
        faults.append(("stuck", f"stuck transducer(s) while the others change: {described}"))

    dropout_count = int(dropout.sum())
    fraction = dropout_count / x.size
    evidence["dropouts"] = [int(i) for i in np.flatnonzero(dropout.any(axis=0))]
    evidence["dropout_count"] = dropout_count
    evidence["dropout_fraction"] = round(fraction, 4)
    if fraction > max_dropout:
        faults.append(
            ("dropout", f"{fraction:.0%} of readings dropped out (NaN or 0), more than {max_dropout:.0%}")
        )
    invalid_newest = [int(i) for i in np.flatnonzero(dropout[-1])]
    evidence["invalid_newest"] = invalid_newest
    if invalid_newest and fraction <= max_dropout:
        faults.append(("invalid", f"transducer(s) {', '.join(map(str, invalid_newest))} report no "
                       "valid reading (NaN or 0) in the newest scan"))

    runs = _vanished(x, at_max, near, min_run)
    evidence["vanished"] = runs
    if runs and not evidence["no_echo"]:
        described = "; ".join(f"{r[0]}-{r[-1]}" if len(r) > 1 else str(r[0]) for r in runs)
        faults.append(("dead_arc", f"transducer(s) {described} hear nothing in the newest scan "
                       f"though each had an echo nearer than {near:g} m in the scan before"))

    with np.errstate(invalid="ignore"):
        valid = ~dropout & ~at_max & ~too_close & ~out
    temporal, spatial = _noise_statistics(x, valid)
    evidence["disagreement"] = {"temporal": None if temporal is None else round(temporal, 3),
                                "spatial": None if spatial is None else round(spatial, 3)}
    if temporal is not None and spatial is not None and temporal > max_temporal \
            and spatial > max_spatial:
        faults.append(("noisy", f"readings disagree with their neighbours over time (median "
                       f"{temporal:.2f} m > {max_temporal:g}) and over the ring ({spatial:.2f} m > "
                       f"{max_spatial:g})"))

    if faults:
        evidence["fault"] = faults[0][0]
        evidence["faults"] = [code for code, _ in faults]
        return Finding(
            "confirmed", (sensor,), (), evidence, f"{sensor}: " + "; ".join(t for _, t in faults)
        )
    return Finding(
        "denied",
        (),
        (),
        evidence,
        f"{sensor} works: {n_scans} scan(s) of {n_transducers} transducers in range, "
        f"{at_max_newest} open (max range) in the newest, {fraction:.0%} dropouts, none stuck",
    )


def _span(value: object, name: str) -> tuple[float, float]:
    """An increasing pair of finite angles in degrees, as radians; ValueError naming ``name``."""
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise ValueError(f"{name} must be two numbers [low, high] in degrees, got {value!r}")
    low, high = float(value[0]), float(value[1])
    if not (math.isfinite(low) and math.isfinite(high) and high > low):
        raise ValueError(f"{name} must be an increasing pair of angles, got {value!r}")
    return math.radians(low), math.radians(high)


@inputs_only
@accepts(params={"max_range": float, "surface_within": float, "laser_span": list},
         expected={"span": required(list), "max_silent": int})
def echo_challenge(query: SensorQuery) -> Finding:
    """Challenge the echo pre-condition for the sonars in ``query.sensors`` with a laser.

    ``query.params["expected"][sonar]``: ``span`` (degrees [low, high], the sectors its
    transducers cover, as its extractor's ``span``) and ``max_silent`` (how many silent
    transducers are tolerated, default 1: one can be a doorway's open gap the laser sees into
    at a slant).  Params: ``max_range`` (the sonar's, 10.0), ``laser_span`` (degrees, the laser
    beams' extent padded by half a step; default [-90.5, 89.5], the Killian log's 180 beams at
    1 degree from -90), ``surface_within`` (metres, 9.0: only a surface clearly within the sonar's
    range should have echoed).

    Outcome per sonar: *violated* (``confirmed``, in ``sensors``) when more than ``max_silent``
    transducers are silent; *inconclusive* when every transducer reads max range (a dead sonar
    reads so too: its diagnostic decides) or its scans are unusable; otherwise it holds.  The
    whole challenge is ``inconclusive`` without a laser scan to corroborate, ``error`` without a
    sensor in ``query.uses`` or with bad parameters.
    """
    params = query.params if isinstance(query.params, Mapping) else {}
    expected = params.get("expected") if isinstance(params.get("expected"), Mapping) else {}
    scans = query.scans if isinstance(query.scans, Mapping) else {}
    sonars = tuple(query.sensors)
    if not query.uses:
        return Finding("error", reason="the echo challenge needs a laser range finder in 'uses'")
    try:
        max_range = _number(params, "max_range", DEFAULT_MAX_RANGE)
        within = _number(params, "surface_within", 0.9 * max_range)
        laser_low, laser_high = _span(params.get("laser_span", (-90.5, 89.5)), "laser_span")
        if not 0 < within <= max_range:
            raise ValueError(f"need 0 < surface_within <= max_range, got {within:g}")
        per_sonar = {}
        for sonar in sonars:
            entry = expected.get(sonar) if isinstance(expected.get(sonar), Mapping) else {}
            tolerated = entry.get("max_silent", 1)
            if isinstance(tolerated, bool) or not isinstance(tolerated, int) or tolerated < 0:
                raise ValueError(f"expected {sonar}: max_silent must be an int >= 0, got "
                                 f"{tolerated!r}")
            per_sonar[sonar] = (_span(entry.get("span"), f"expected {sonar}: span"), tolerated)
    except ValueError as exc:
        return Finding("error", reason=str(exc))

    laser, laser_scans = None, None
    for user in query.uses:
        array, _ = _scans(scans.get(user))
        if array is not None:
            laser, laser_scans = user, array
            break
    if laser is None or laser_scans is None:
        return Finding("inconclusive", inconclusive=sonars,
                       reason=f"no scan of {', '.join(query.uses)} to corroborate the sonars with")
    newest = laser_scans[-1]
    step = (laser_high - laser_low) / newest.size
    angles = laser_low + step * (np.arange(newest.size) + 0.5)

    evidence: dict[str, Any] = {"laser": laser, "silent": {}, "laser_ranges": {}}
    violated, unsure, notes = [], [], []
    for sonar in sonars:
        (low, high), tolerated = per_sonar[sonar]
        x, why = _scans(scans.get(sonar))
        if x is None:
            unsure.append(sonar)
            notes.append(f"{sonar}: {why}")
            continue
        reading = x[-1]
        seen = ring_from_laser(newest, angles, reading.size, max_range, span=(low, high))
        # no echo: the firmware's max range, or REP 117's +inf (no return)
        quiet = (np.abs(reading - max_range) <= MAX_RANGE_TOLERANCE) | (reading == np.inf)
        silent = np.flatnonzero(quiet & (seen < within))
        evidence["silent"][sonar] = [int(i) for i in silent]
        evidence["laser_ranges"][sonar] = [round(float(seen[i]), 2) for i in silent]
        if quiet.all():
            unsure.append(sonar)
            notes.append(f"{sonar} hears nothing at all, as a dead sonar would: its diagnostic decides")
        elif silent.size > tolerated:
            violated.append(sonar)
            where = ", ".join(f"{i} ({seen[i]:.2f} m)" for i in silent)
            notes.append(f"{sonar}: {silent.size} transducer(s) hear no echo from surfaces "
                         f"{laser} sees: {where}; at most {tolerated} expected")
        else:
            notes.append(f"{sonar}: {silent.size} silent transducer(s), at most {tolerated} "
                         "expected")
    reason = "; ".join(notes)
    if violated:
        return Finding("confirmed", tuple(violated), tuple(unsure), evidence, reason)
    if unsure:
        return Finding("inconclusive", (), tuple(unsure), evidence, reason)
    return Finding("denied", (), (), evidence, reason)


# --------------------------------------------------------------------------------------------
# Feature extractor: from a ring scan to a body of evidence's belief
# --------------------------------------------------------------------------------------------

#: Defaults of the cornerness parameters; each can be overridden in ``query.params``.
CORNERNESS_DEFAULTS: dict[str, Any] = {
    "bearing": 0.0,            # degrees (counter-clockwise, 0 ahead): where the corner is expected
    "tolerance": 45.0,         # degrees either side of ``bearing`` the corner may be
    "span": (-90.5, 89.5),     # degrees covered by the transducers, as ring_from_laser's default
    "bearings": None,          # or one bearing (degrees) per transducer, overriding span
    "min_range": DEFAULT_MIN_RANGE, "max_range": DEFAULT_MAX_RANGE,
    "split_tolerance": 0.1,    # metres: a point this far off a wall (plus split_ratio x its
    "split_ratio": 0.05,       # range, the ring's angular blur) splits the wall there
    "min_points": 3,           # readings a wall needs
    "angle_tolerance": 30.0,   # degrees off a right angle at which the angle quality reaches 0
    "gap_tolerance": 0.3,      # metres (plus gap_ratio x the corner's range) at which the
    "gap_ratio": 0.25,         # meeting quality reaches 0
    "low": 0.3, "high": 0.6, "max_support": 0.9, "max_against": 0.8,
    "min_valid": 4, "full_valid": 10,        # valid readings for no / full confidence
    "min_coverage": 0.3, "full_coverage": 0.7,  # share of them on walls for no / full confidence
    "min_known": 0.5, "full_known": 0.9,     # share of readings not missing for no / full confidence
}


def _cornerness_params(params: object, n_transducers: int) -> tuple[dict[str, Any], np.ndarray]:
    """The parameters over their defaults, and each transducer's bearing (radians)."""
    given = params if isinstance(params, Mapping) else {}
    unknown = sorted(set(given) - set(CORNERNESS_DEFAULTS))
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(map(str, unknown))}")
    p: dict[str, Any] = {}
    for name, default in CORNERNESS_DEFAULTS.items():
        if name in ("span", "bearings"):
            continue
        p[name] = _number(given, name, default)
    for name in ("tolerance", "split_tolerance", "split_ratio", "min_points", "angle_tolerance",
                 "gap_tolerance", "gap_ratio", "max_support", "max_against"):
        if p[name] < 0 or (name in ("max_support", "max_against") and p[name] > 1):
            raise ValueError(f"parameter {name} out of range: {p[name]:g}")
    if p["min_points"] < 2:
        raise ValueError(f"parameter min_points must be at least 2, got {p['min_points']:g}")
    if not p["low"] < p["high"]:
        raise ValueError(f"need low < high, got {p['low']:g} and {p['high']:g}")
    if not 0 <= p["min_range"] < p["max_range"]:
        raise ValueError(f"need 0 <= min_range < max_range, got {p['min_range']:g} and {p['max_range']:g}")
    if given.get("bearings") is not None:
        try:
            bearings = np.asarray(given["bearings"], dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError("parameter bearings must be a list of numbers") from None
        if bearings.shape != (n_transducers,) or not np.all(np.isfinite(bearings)):
            raise ValueError(f"parameter bearings must list {n_transducers} finite bearings, one per transducer")
        return p, np.radians(bearings)
    span = given.get("span", CORNERNESS_DEFAULTS["span"])
    try:
        low, high = (float(v) for v in span)
    except (TypeError, ValueError):
        raise ValueError(f"parameter span must be [low, high] in degrees, got {span!r}") from None
    if not (math.isfinite(low) and math.isfinite(high) and high > low):
        raise ValueError(f"parameter span must be an increasing pair of bearings, got {span!r}")
    width = (high - low) / n_transducers
    return p, np.radians(low + (np.arange(n_transducers) + 0.5) * width)


def _fit(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Total least squares line: (centroid, unit direction, residuals, rms)."""
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid)
    residuals = (points - centroid) @ vt[1]
    return centroid, vt[0], residuals, float(np.sqrt(np.mean(residuals**2)))


def _split(points: np.ndarray, ranges: np.ndarray, run: list[int], tol: float, ratio: float) -> list[list[int]]:
    """Iterative end-point fit: split ``run`` (indices into points) at its point farthest from the
    chord while that is more than ``tol + ratio * range`` off; the split point joins both halves."""
    if len(run) <= 2:
        return [run]
    a, b = points[run[0]], points[run[-1]]
    chord = b - a
    length = math.hypot(chord[0], chord[1])
    rel = points[run] - a
    off = np.abs(rel[:, 0] * chord[1] - rel[:, 1] * chord[0]) / length if length > 1e-9 else np.hypot(rel[:, 0], rel[:, 1])
    k = int(np.argmax(off[1:-1])) + 1
    if off[k] <= tol + ratio * ranges[run[k]]:
        return [run]
    return _split(points, ranges, run[: k + 1], tol, ratio) + _split(points, ranges, run[k:], tol, ratio)


def _walls(points: np.ndarray, ranges: np.ndarray, place: np.ndarray, p: Mapping[str, Any]) -> list[list[int]]:
    """Wall segments (lists of indices into points, in bearing order) by split-and-merge.

    ``place`` is each point's transducer's place in the bearing order of all transducers.  Runs
    of valid readings from neighbouring transducers (a reading at max range, out of range or
    dropped out ends a run: nothing was heard there; the first and last transducers are not
    neighbours even on a full ring) are split by :func:`_split`; neighbouring
    pieces sharing a point merge again while every point stays within tolerance of their joint
    line fit.  Pieces of fewer than ``min_points`` are not walls.
    """
    runs: list[list[int]] = []
    for i, where in enumerate(place):
        if runs and where == place[runs[-1][-1]] + 1:
            runs[-1].append(i)
        else:
            runs.append([i])
    tol, ratio = p["split_tolerance"], p["split_ratio"]
    walls: list[list[int]] = []
    for run in runs:
        pieces = _split(points, ranges, run, tol, ratio)
        merged = True
        while merged and len(pieces) > 1:
            merged = False
            for j in range(len(pieces) - 1):
                joint = pieces[j] + pieces[j + 1][1:]
                _, _, residuals, _ = _fit(points[joint])
                if np.all(np.abs(residuals) <= tol + ratio * ranges[joint]):
                    pieces[j : j + 2] = [joint]
                    merged = True
                    break
        walls.extend(piece for piece in pieces if len(piece) >= p["min_points"])
    return walls


def _corner(points: np.ndarray, walls: list[list[int]], p: Mapping[str, Any]) -> dict[str, Any] | None:
    """The best corner two walls make within the bearing tolerance, or None.

    For each pair of walls: the angle between their lines gives ``angle_quality``
    ``1 - |90 - angle| / angle_tolerance`` (clipped at 0), and their lines' intersection, the
    corner, gives ``meet_quality`` ``1 - gap / (gap_tolerance + gap_ratio * range)`` (clipped),
    where ``gap`` is the larger of the two walls' distances from their nearer end to the corner
    and ``range`` the corner's distance from the ring.  A corner whose bearing is more than
    ``tolerance`` from ``bearing`` is not considered.  ``quality`` = angle x meet quality.
    """
    fits = []
    for wall in walls:
        centroid, direction, _, rms = _fit(points[wall])
        along = (points[wall] - centroid) @ direction
        ends = (centroid + direction * along.min(), centroid + direction * along.max())
        fits.append((centroid, direction, ends, rms))
    best: dict[str, Any] | None = None
    for i in range(len(walls)):
        for j in range(i + 1, len(walls)):
            (ca, da, ends_a, _), (cb, db, ends_b, _) = fits[i], fits[j]
            angle = math.degrees(math.acos(min(1.0, abs(float(da @ db)))))
            angle_quality = max(0.0, 1.0 - abs(90.0 - angle) / p["angle_tolerance"]) if p["angle_tolerance"] else float(angle == 90.0)
            if angle_quality <= 0:
                continue
            t = np.linalg.solve(np.column_stack([da, -db]), cb - ca)
            corner = ca + da * t[0]
            bearing = math.degrees(math.atan2(corner[1], corner[0]))
            off = (bearing - p["bearing"] + 180.0) % 360.0 - 180.0
            if abs(off) > p["tolerance"]:
                continue
            distance = math.hypot(corner[0], corner[1])
            gap = max(min(float(np.hypot(*(corner - e))) for e in ends) for ends in (ends_a, ends_b))
            meet_quality = max(0.0, 1.0 - gap / (p["gap_tolerance"] + p["gap_ratio"] * distance))
            quality = angle_quality * meet_quality
            if quality > (best["quality"] if best else 0.0):
                best = {"quality": round(quality, 4), "bearing": round(bearing, 2), "range": round(distance, 3),
                        "angle": round(angle, 2), "gap": round(gap, 3),
                        "angle_quality": round(angle_quality, 4), "meet_quality": round(meet_quality, 4),
                        "walls": [i, j]}
    return best


def _no_belief(why: str, feature: dict[str, Any] | None = None) -> Extraction:
    """Total ignorance, with the reason: what poor or missing data gives."""
    feature = dict(feature or {})
    feature["problem"] = why
    return Extraction((0.0, 0.0, 1.0), feature, f"{why}: no evidence either way -> (0.00, 0.00, 1.00)")


@inputs_only
@accepts(params={name: (list, None) if name == "bearings" else list if name == "span" else float
                 for name in CORNERNESS_DEFAULTS})
def cornerness(query: SensorQuery) -> Extraction:
    """The sonar ring's "cornerness" belief: how well two walls meet at a corner near ``bearing``.

    Data: the newest scan (last row) of ``query.scans[sensor]`` for the one sensor in
    ``query.sensors``.  Transducer ``i`` of ``n`` looks along bearing ``bearings[i]`` (degrees,
    counter-clockwise, 0 straight ahead) if given, else the centre of the ``i``-th of ``n``
    equal sectors of ``span`` (default [-90.5, 89.5]: the sector layout of
    :func:`ring_from_laser` for the Killian log, transducer 0 at the right).  For an arc of the
    ring give its own span (the right half of that ring: [-90.5, -0.5]).

    Readings, by their validity (``query.validity[sensor]``, REP 117; worked out from the values
    when the query has none): a *point* is a valid reading in [``min_range``, ``max_range``)
    (0.15 and 10 m); *open* is no echo, a valid reading at max range or ``+inf`` (no return);
    *near* is ``-inf`` (too close to measure); *missing* is an invalid reading (NaN, erroneous;
    outside the sensor's limits; or outside [``min_range``, ``max_range``]).  Missing readings are
    not taken for open space: they lower the confidence (below).

    Feature: valid readings become points (x ahead, y left); walls are fitted by split-and-merge
    (:func:`_walls`: a point more than ``split_tolerance`` 0.1 m + ``split_ratio`` 0.05 x its
    range off the chord splits a run, the ring's 7.5-degree sectors blurring a point sideways by
    about 0.065 x its range; walls need ``min_points`` 3 readings); every pair of walls is scored
    as a corner (:func:`_corner`: right-angle quality, with ``angle_tolerance`` 30 degrees, times
    meeting quality, with ``gap_tolerance`` 0.3 m + ``gap_ratio`` 0.25 x range); ``cornerness``
    is the best score of a corner within ``tolerance`` 45 degrees of ``bearing`` 0 (0 if none).
    Seven-and-a-half-degree sectors put few readings on a wall far ahead (a corridor's end wall
    7 m away falls in two sectors, too few for a wall), so cornerness is mostly a near-corner
    feature: over the Killian log it is high within a few scans of 56 of the 65 turns, and at 8 %
    of the scans in straight corridor (doorways, recesses).

    Mapping: :func:`ramp_belief` of ``cornerness`` with ``low`` 0.3, ``high`` 0.6,
    ``max_support`` 0.9, ``max_against`` 0.8; confidence = ramp of the number of valid readings
    (none at ``min_valid`` 4, full at ``full_valid`` 10) x ramp of the share of them on walls
    (none at ``min_coverage`` 0.3, full at ``full_coverage`` 0.7) x ramp of the share of readings
    that are not missing (none at ``min_known`` 0.5, full at ``full_known`` 0.9).  A dead ring
    (all at max range), a dead arc (its readings missing), heavy dropout or clutter thus raises
    dontknow instead of claiming "no corner".
    No scans, an unreadable array or a bad parameter give (0, 0, 1) and ``feature["problem"]``.

    Feature keys: ``cornerness``, ``corner`` (the best corner: ``bearing``, ``range``, ``angle``,
    ``gap``, ``angle_quality``, ``meet_quality``, ``quality``, ``walls``) or None, ``walls``
    (per wall: ``transducers`` [first, last], ``points``, ``length``, ``rms``, ``direction``
    in degrees), ``valid`` (points), ``open``, ``near``, ``missing`` (counts of the newest
    scan's readings), ``transducers``, ``coverage``, ``confidence``.
    """
    sensors = tuple(query.sensors)
    if len(sensors) != 1 or not isinstance(sensors[0], str):
        return _no_belief(f"an extractor reads exactly one sensor, got {sensors!r}")
    sensor = sensors[0]
    scans_map = query.scans if isinstance(query.scans, Mapping) else {}
    x, why = _scans(scans_map.get(sensor))
    if x is None:
        return _no_belief(f"{sensor}: {why}")
    ring = x[-1]
    try:
        p, bearings = _cornerness_params(query.params, ring.size)
    except ValueError as exc:
        return _no_belief(f"cornerness: {exc}")
    codes = _validity(query, sensor, x)[-1]
    with np.errstate(invalid="ignore"):
        valid = (codes == Validity.VALID) & (ring >= p["min_range"]) \
            & (ring < p["max_range"] - MAX_RANGE_TOLERANCE)
        open_ = ((codes == Validity.VALID) & (np.abs(ring - p["max_range"]) <= MAX_RANGE_TOLERANCE)
                 ) | (codes == Validity.NO_RETURN)
    near = codes == Validity.TOO_CLOSE
    missing = ~(valid | open_ | near)
    known = 1.0 - int(missing.sum()) / ring.size
    place = np.empty(ring.size, dtype=np.int64)
    place[np.argsort(bearings, kind="stable")] = np.arange(ring.size)
    order = np.flatnonzero(valid)
    order = order[np.argsort(place[order], kind="stable")]  # the valid transducers in bearing order
    ranges = ring[order]
    points = np.column_stack([ranges * np.cos(bearings[order]), ranges * np.sin(bearings[order])])
    walls = _walls(points, ranges, place[order], p) if order.size >= 2 else []
    on_walls = len({i for wall in walls for i in wall})
    coverage = on_walls / order.size if order.size else 0.0
    corner = _corner(points, walls, p)
    value = corner["quality"] if corner else 0.0
    confidence = unit_ramp(order.size, p["min_valid"], p["full_valid"]) * unit_ramp(
        coverage, p["min_coverage"], p["full_coverage"]
    ) * unit_ramp(known, p["min_known"], p["full_known"])
    described = []
    for wall in walls:
        _, direction, _, rms = _fit(points[wall])
        described.append({
            "transducers": [int(order[wall[0]]), int(order[wall[-1]])],
            "points": len(wall),
            "length": round(float(np.hypot(*(points[wall[-1]] - points[wall[0]]))), 3),
            "rms": round(rms, 3),
            "direction": round(math.degrees(math.atan2(direction[1], direction[0])) % 180.0, 1),
        })
    feature: dict[str, Any] = {
        "cornerness": value,
        "corner": corner,
        "walls": described,
        "valid": int(order.size),
        "open": int(open_.sum()),
        "near": int(near.sum()),
        "missing": int(missing.sum()),
        "transducers": int(ring.size),
        "coverage": round(coverage, 3),
        "confidence": round(confidence, 3),
    }
    belief, words = ramp_belief(value, p["low"], p["high"], p["max_support"], p["max_against"], confidence)
    found = (
        f"best corner at bearing {corner['bearing']:.0f} deg, {corner['range']:.2f} m, walls at "
        f"{corner['angle']:.0f} deg meeting within {corner['gap']:.2f} m" if corner
        else f"no corner within {p['tolerance']:g} deg of bearing {p['bearing']:g}"
    )
    mapping = (
        f"cornerness {value:.2f} ({found}; {len(walls)} wall(s) from {order.size} of {ring.size} "
        f"readings valid, {coverage:.0%} on walls, {int(missing.sum())} missing); confidence from "
        f"valid readings (none at {p['min_valid']:g}, full at {p['full_valid']:g}) x share on "
        f"walls (none at {p['min_coverage']:g}, full at {p['full_coverage']:g}) x share not "
        f"missing (none at {p['min_known']:g}, full at {p['full_known']:g}); {words}"
    )
    return Extraction(belief, feature, mapping)


# --------------------------------------------------------------------------------------------
# Fault injectors (faults.yaml): each takes a SensorQuery with the scans (or self-test) of the
# range sensors it concerns and returns an Injection with them transformed.
# --------------------------------------------------------------------------------------------


def _integer(params: Mapping[str, Any], name: str, default: int, low: int, high: int) -> int:
    value = params.get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value) \
            or not low <= value <= high:
        raise ValueError(f"parameter {name} must be an integer in [{low}, {high}], got {value!r}")
    return int(value)


def _each_ring(query: SensorQuery, transform: Any) -> Injection:
    """Every range sensor of ``query.sensors`` through ``transform(copy of its scans)``."""
    out = {}
    for sensor in query.sensors:
        scans, why = _scans(query.scans.get(sensor))
        if scans is None:
            raise ValueError(f"{sensor}: {why}")
        out[sensor] = transform(np.array(scans, dtype=np.float64, copy=True))
    return Injection(scans=out)


@accepts(params={"transducer": int, "value": float})
def stuck_transducer(query: SensorQuery) -> Injection:
    """A stuck transducer: transducer ``transducer`` (default 0; counted modulo the ring's size)
    reads the same range in every scan, ``value`` if given, else its reading in the first scan,
    as a transducer whose echo timer stopped updating."""
    def stuck(scans: np.ndarray) -> np.ndarray:
        index = _integer(query.params, "transducer", 0, 0, 1_000_000) % scans.shape[1]
        value = query.params.get("value")
        scans[:, index] = scans[0, index] if value is None else _number(query.params, "value", 0)
        return scans

    return _each_ring(query, stuck)


#: What a dead transducer reads, by the ``reading`` parameter of the injectors: the firmware's
#: maximum range ("no echo"), zero (a driver's "no measurement"), and REP 117's NaN (an
#: erroneous reading) and +inf (no return).
DEAD_READINGS = ("max", "zero", "nan", "inf")


def _dead_value(params: Mapping[str, Any], max_range: float) -> float:
    reading = params.get("reading", "max")
    if reading not in DEAD_READINGS:
        raise ValueError(f"parameter reading must be one of {', '.join(DEAD_READINGS)}, got {reading!r}")
    return {"max": max_range, "zero": 0.0, "nan": math.nan, "inf": math.inf}[reading]


def _newest_scans(params: Mapping[str, Any], n_scans: int) -> int:
    """The first scan a fault reaches: the newest ``scans`` scans (default all)."""
    if params.get("scans") is None:
        return 0
    return n_scans - min(n_scans, _integer(params, "scans", 1, 1, 1_000_000))


@accepts(params={"first": int, "count": int, "max_range": float, "reading": str, "scans": int})
def dead_transducers(query: SensorQuery) -> Injection:
    """Dead transducers (one, or an arc of the ring): ``count`` neighbours (default 1) from
    ``first`` (default 0), wrapping round the ring, hear nothing in the newest ``scans`` scans
    (default all) and read what their driver reports then, ``reading``: ``max`` (default: the
    firmware's ``max_range``, default 10 m, the Polaroid ring's), ``zero``, ``nan`` or ``inf``
    (REP 117's erroneous reading and no return)."""
    def dead(scans: np.ndarray) -> np.ndarray:
        n = scans.shape[1]
        first = _integer(query.params, "first", 0, 0, 1_000_000)
        count = _integer(query.params, "count", 1, 1, n)
        value = _dead_value(query.params, _number(query.params, "max_range", DEFAULT_MAX_RANGE))
        scans[_newest_scans(query.params, scans.shape[0]):, [(first + k) % n for k in range(count)]] = value
        return scans

    return _each_ring(query, dead)


@accepts(params={"first": int, "count": int, "rate": float, "seed": int})
def dropouts(query: SensorQuery) -> Injection:
    """Intermittent zero readings (a transducer that misses pings, a flaky driver): each reading
    of ``count`` neighbouring transducers (default 1) from ``first`` (default 0, wrapping round
    the ring) is 0 with the chance ``rate`` (default 0.5), drawn from numpy's generator seeded
    with ``seed`` (default 0); in the newest scan, where the extractor looks, every one of them
    reads 0."""
    rate = _number(query.params, "rate", 0.5)
    if not 0 <= rate <= 1:
        raise ValueError(f"parameter rate must be in [0, 1], got {rate:g}")
    rng = np.random.default_rng(_integer(query.params, "seed", 0, 0, 2**63 - 1))

    def dropped(scans: np.ndarray) -> np.ndarray:
        n = scans.shape[1]
        first = _integer(query.params, "first", 0, 0, 1_000_000)
        count = _integer(query.params, "count", 1, 1, n)
        columns = [(first + k) % n for k in range(count)]
        zero = rng.random((scans.shape[0], count)) < rate
        zero[-1] = True
        block = scans[:, columns]
        block[zero] = 0.0
        scans[:, columns] = block
        return scans

    return _each_ring(query, dropped)


@accepts(params={"sigma": float, "seed": int, "max_range": float})
def noisy_ranges(query: SensorQuery) -> Injection:
    """Noisy ranges (crosstalk, a loose connector): every reading below ``max_range`` (default
    10 m) gets Gaussian noise of ``sigma`` metres (default 0.1), drawn from numpy's generator
    seeded with ``seed`` (default 0, so the same parameters give the same scans), clipped to
    [0, max_range]; readings at max range (no echo) stay there."""
    sigma = _number(query.params, "sigma", 0.1)
    max_range = _number(query.params, "max_range", DEFAULT_MAX_RANGE)
    seed = _integer(query.params, "seed", 0, 0, 2**63 - 1)
    if sigma < 0:
        raise ValueError(f"parameter sigma must be >= 0, got {sigma:g}")
    rng = np.random.default_rng(seed)

    def noisy(scans: np.ndarray) -> np.ndarray:
        echo = scans < max_range - MAX_RANGE_TOLERANCE
        scans[echo] = np.clip(scans[echo] + rng.normal(0.0, sigma, int(echo.sum())), 0.0,
                              max_range)
        return scans

    return _each_ring(query, noisy)


@accepts(params={})
def fail_selftest(query: SensorQuery) -> Injection:
    """The on-board self-test fails (the driver reports an error) for every sensor queried; the
    readings are left as they were."""
    return Injection(selftest={sensor: "fail" for sensor in query.sensors})


__all__ = ["cornerness", "dead_transducers", "diagnostic", "dropouts", "fail_selftest", "noisy_ranges",
           "ramp_belief", "ring_from_laser", "stuck_transducer"]

"""Scalar sensor module: a sensor that sends one number per reading (sensors.yaml ``data:
scalar``), such as a weight plate's load in kilograms or a thermometer's temperature.

``query.values[sensor]`` is a read-only 1-D float64 array of the sensor's readings, oldest
first, the current one last (``SensorQuery``'s docstring); a reading that is not finite (NaN,
``+inf``, ``-inf``) is one the sensor did not give, as REP 117 has it for ranges, and is never
read as a number.  A sensor that keeps a history (``history: N``) has its earlier readings in
``query.history[sensor].values`` too.  A scenario gives one current reading (``world.values``)
and the earlier ones in ``world.history``; a perceptual process gives the newest readings in
``values`` (strategy.yaml ``history`` of them), which its history repeats.  So the extractor
and the diagnostic read the history before the query's readings only when the query holds one
reading; the injectors transform both.

``level(query)``
    The feature extractor: the newest valid reading of the query as the feature, mapped to a belief by
    :func:`ramp_belief` (``low`` and ``high``: against at or below ``low``, support at or above
    ``high``; a weight plate under a pallet reads its load, an empty one about 0).  Params and
    defaults: ``low`` 0.0 and ``high`` 1.0 (in the sensor's unit: give them for the sensor),
    ``max_support`` 0.9, ``max_against`` 0.9.  No valid reading gives total ignorance and
    ``feature["problem"]``; an invalid newest reading lowers the confidence by the share of
    invalid readings.

``diagnostic(query)``
    One scalar sensor in ``query.sensors``.  Params and defaults, and why:

    - ``min`` and ``max`` (default none): the physical range of the sensor (a 2,000 kg plate
      cannot read 2,500 kg, a load cell never reads much below zero); a finite reading outside
      them is ``out_of_range``;
    - ``stuck_readings`` 5: a sensor whose last 5 readings are exactly the
      same number is ``stuck``: a live transducer's least significant digits move with its
      noise even under a constant load; fewer readings than this say nothing of it;
    - ``max_invalid`` 0.5: more than half of the readings not finite is ``dropout`` (the driver
      stopped reading the transducer);
    - a self-test ``"fail"`` is ``selftest_fail``.

    Outcome ``confirmed`` (``sensors=(sensor,)``) when any fault is found, else ``denied``;
    evidence ``n_readings``, ``newest``, ``invalid_count``, ``invalid_fraction``, ``stuck``
    (bool), ``stuck_run``, ``out_of_range_count`` and the faults found.  No readings for the
    sensor in the query is an ``error`` (the query has no data for it: no evidence about the
    sensor).

Fault injectors (sensors.yaml-free: a fault model's ``injector:``), each transforming the
readings of every scalar sensor of ``query.sensors`` (and its history, when it has one) and
leaving the others alone; every default is stated here and in knowledge/README.md:

``stuck(query)``
    The sensor repeats one number: ``value`` if given, else its oldest reading in the query
    (history first), in every reading of the query and of its history.
``dropout(query)``
    Readings the driver no longer gives: the newest ``count`` readings (default: every one)
    become NaN, the history's too when ``count`` reaches into it.
``offset(query)``
    A calibration drift, with noise: every valid reading plus ``offset`` (default 0.0) plus
    Gaussian noise of ``sigma`` (default 0.0), drawn from numpy's generator seeded with ``seed``
    (default 0, so the same parameters give the same readings); invalid readings stay invalid.

The module is loaded by file path, so it is self-contained: it imports only numpy and
``sfxeh.sensing``.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from sfxeh.sensing import (Extraction, Finding, History, Injection, SensorQuery, accepts,
                           ramp_belief)

DEFAULT_STUCK_READINGS = 5
DEFAULT_MAX_INVALID = 0.5


def _number(params: Mapping[str, Any], name: str, default: float | None) -> float | None:
    value = params.get(name, default)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"parameter {name} must be a finite number, got {value!r}")
    return float(value)


def _readings(query: SensorQuery, sensor: str, every: bool = False) -> np.ndarray | None:
    """The sensor's readings, oldest first (None: none): the query's, after its history's when
    the query holds one reading (or ``every``: always)."""
    current = query.values.get(sensor)
    if current is None:
        return None
    current = np.asarray(current, dtype=np.float64).reshape(-1)
    past = query.history.get(sensor)
    if past is None or past.values is None or (current.size > 1 and not every):
        return current
    return np.concatenate([np.asarray(past.values, dtype=np.float64), current])


@accepts(params={"low": float, "high": float, "max_support": float, "max_against": float})
def level(query: SensorQuery) -> Extraction:
    """The belief of the sensor's newest valid reading (see the module)."""
    sensor = query.sensors[0]
    given = query.values.get(sensor)
    current = np.asarray(given if given is not None else (), dtype=np.float64).reshape(-1)
    if current.size == 0:
        return Extraction((0.0, 0.0, 1.0), {"problem": f"no readings for {sensor}"},
                          "no data: total ignorance")
    params = query.params
    low, high = _number(params, "low", 0.0), _number(params, "high", 1.0)
    assert low is not None and high is not None
    if high <= low:
        raise ValueError(f"parameter high ({high:g}) must be above low ({low:g})")
    valid = current[np.isfinite(current)]
    invalid = int(current.size - valid.size)
    if valid.size == 0:
        return Extraction((0.0, 0.0, 1.0), {"problem": "no valid reading", "invalid": invalid},
                          "no valid reading: total ignorance")
    value = float(valid[-1])
    confidence = 1.0 if math.isfinite(current[-1]) else valid.size / current.size
    belief, words = ramp_belief(value, low, high, _number(params, "max_support", 0.9) or 0.0,
                                _number(params, "max_against", 0.9) or 0.0, confidence)
    return Extraction(belief, {"value": value, "invalid": invalid}, words)


@accepts(params={"min": float, "max": float, "stuck_readings": int, "max_invalid": float})
def diagnostic(query: SensorQuery) -> Finding:
    """Whether the scalar sensor malfunctions (see the module)."""
    sensor = query.sensors[0]
    readings = _readings(query, sensor)
    if readings is None or readings.size == 0:
        return Finding("error", reason=f"no readings for {sensor} in the query")
    params = query.params
    low, high = _number(params, "min", None), _number(params, "max", None)
    run_needed = int(_number(params, "stuck_readings", DEFAULT_STUCK_READINGS) or 0)
    max_invalid = _number(params, "max_invalid", DEFAULT_MAX_INVALID)
    finite = np.isfinite(readings)
    invalid = int(readings.size - finite.sum())
    outside = finite & (((readings < low) if low is not None else False)
                        | ((readings > high) if high is not None else False))
    run = 1
    for before, after in zip(readings[-2::-1], readings[::-1]):
        if not (math.isfinite(before) and before == after):
            break
        run += 1
    if not math.isfinite(readings[-1]):
        run = 0
    faults = []
    if query.selftest.get(sensor) == "fail":
        faults.append("selftest_fail")
    if outside.any():
        faults.append("out_of_range")
    if run_needed > 1 and run >= run_needed:
        faults.append("stuck")
    if max_invalid is not None and invalid / readings.size > max_invalid:
        faults.append("dropout")
    newest = float(readings[-1])
    evidence = {"n_readings": int(readings.size),
                "newest": newest if math.isfinite(newest) else str(newest),
                "invalid_count": invalid, "invalid_fraction": round(invalid / readings.size, 4),
                "stuck": "stuck" in faults, "stuck_run": run,
                "out_of_range_count": int(outside.sum()), "faults": faults,
                "fault": faults[0] if faults else None}
    if faults:
        return Finding("confirmed", (sensor,), evidence=evidence,
                       reason=f"{sensor}: {', '.join(faults)}")
    return Finding("denied", evidence=evidence, reason=f"{sensor}: its readings look healthy")


def _each(query: SensorQuery, transform: Any) -> Injection:
    """Every scalar sensor of ``query.sensors`` through ``transform(readings, n_earlier)``, its
    history's readings and the query's as one array oldest first (a copy)."""
    values: dict[str, np.ndarray] = {}
    history: dict[str, History] = {}
    for sensor in query.sensors:
        readings = _readings(query, sensor, every=True)
        if readings is None:
            continue
        past = query.history.get(sensor)
        earlier = len(past) if past is not None and past.values is not None else 0
        changed = transform(readings.copy(), earlier)
        values[sensor] = changed[earlier:]
        if earlier and past is not None:
            history[sensor] = History(past.ages, values=changed[:earlier])
    if not values:
        raise ValueError(f"none of {', '.join(query.sensors)} has scalar readings")
    return Injection(values=values, history=history)


@accepts(params={"value": float})
def stuck(query: SensorQuery) -> Injection:
    """The sensor repeats one number: ``value``, or its oldest reading (see the module)."""
    value = _number(query.params, "value", None)

    def repeat(readings: np.ndarray, earlier: int) -> np.ndarray:
        readings[:] = readings[0] if value is None else value
        return readings

    return _each(query, repeat)


@accepts(params={"count": int})
def dropout(query: SensorQuery) -> Injection:
    """The newest ``count`` readings (default: all) become NaN (see the module)."""
    count = query.params.get("count")
    if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 1):
        raise ValueError(f"parameter count must be a whole number >= 1, got {count!r}")

    def drop(readings: np.ndarray, earlier: int) -> np.ndarray:
        readings[-(count or readings.size):] = math.nan
        return readings

    return _each(query, drop)


@accepts(params={"offset": float, "sigma": float, "seed": int})
def offset(query: SensorQuery) -> Injection:
    """Every valid reading plus ``offset`` and Gaussian noise of ``sigma`` (see the module)."""
    shift = _number(query.params, "offset", 0.0) or 0.0
    sigma = _number(query.params, "sigma", 0.0) or 0.0
    seed = query.params.get("seed", 0)
    if sigma < 0:
        raise ValueError(f"parameter sigma must be >= 0, got {sigma:g}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"parameter seed must be a whole number >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)

    def drift(readings: np.ndarray, earlier: int) -> np.ndarray:
        valid = np.isfinite(readings)
        readings[valid] += shift + rng.normal(0.0, sigma, int(valid.sum()))
        return readings

    return _each(query, drift)


__all__ = ["diagnostic", "dropout", "level", "offset", "stuck"]

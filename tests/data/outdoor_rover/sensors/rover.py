"""Sensor-module functions of the outdoor rover test knowledge base (readings as CSV rows)."""

from __future__ import annotations

import numpy as np

from sfxeh.sensormodule import Finding, SensorQuery


def rain_challenge(query: SensorQuery) -> Finding:
    """Rain rate from the gauge (used actively) against each dependent sensor's maximum."""
    readings = query.scans.get("rain_gauge")
    if readings is None or readings.size == 0:
        return Finding("inconclusive", inconclusive=query.sensors, reason="no rain gauge reading")
    rate = float(readings[-1, 0])
    expected = query.params["expected"]
    violators = tuple(s for s in query.sensors if rate > float(expected[s]["max"]))
    evidence = {"rain_mm_h": rate}
    if violators:
        return Finding("confirmed", sensors=violators, evidence=evidence,
                       reason=f"rain {rate} mm/h degrades {', '.join(violators)}")
    return Finding("denied", evidence=evidence, reason=f"rain {rate} mm/h is acceptable")


def satellite_challenge(query: SensorQuery) -> Finding:
    """Satellites in view, from the GPS's own data (first column)."""
    sensor = query.sensors[0]
    rows = query.scans.get(sensor)
    if rows is None or rows.size == 0:
        return Finding("inconclusive", inconclusive=(sensor,), reason="no GPS status")
    visible = int(rows[-1, 0])
    if visible < int(query.params["expected"][sensor]["min"]):
        return Finding("confirmed", sensors=(sensor,), evidence={"satellites": visible},
                       reason=f"only {visible} satellites in view")
    return Finding("denied", evidence={"satellites": visible}, reason=f"{visible} satellites")


def flatline_diagnostic(query: SensorQuery) -> Finding:
    """A sensor whose readings do not change at all across samples is stuck."""
    sensor = query.sensors[0]
    rows = query.scans.get(sensor)
    if rows is None or len(rows) < 2:
        return Finding("inconclusive", reason="fewer than two samples")
    if np.all(rows == rows[0]):
        return Finding("confirmed", sensors=(sensor,), evidence={"samples": len(rows)},
                       reason=f"{sensor} readings flat across {len(rows)} samples")
    return Finding("denied", reason=f"{sensor} readings vary")


def gauge_diagnostic(query: SensorQuery) -> Finding:
    sensor = query.sensors[0]
    if query.selftest.get(sensor) == "fail":
        return Finding("confirmed", sensors=(sensor,), reason="rain gauge self-test failed")
    rows = query.scans.get(sensor)
    if rows is None or rows.size == 0 or np.any(rows < 0):
        return Finding("confirmed", sensors=(sensor,), reason="rain gauge reads nothing valid")
    return Finding("denied", reason="rain gauge self-test passed")

"""A laser range finder's diagnostic that will not clear a laser it cannot judge.

A beam stuck on one reading shows only over several scans while the others change; with fewer
scans than the stuck test needs (``stuck_scans``), a laser whose readings are all in range may
still be stuck, so this diagnostic says *inconclusive* rather than *denied*.  With enough scans
it is the shipped range-sensor diagnostic (``ultrasonics.diagnostic``) with the same parameters.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from sfxeh.sensing import Finding, SensorQuery

from . import ultrasonics


def diagnostic(query: SensorQuery) -> Finding:
    """``inconclusive`` with fewer scans than ``params.stuck_scans``, else the shipped diagnostic."""
    if len(query.sensors) != 1:
        return Finding("error", reason=f"a diagnostic examines exactly one sensor, got "
                                       f"{tuple(query.sensors)!r}")
    sensor = query.sensors[0]
    params = query.params if isinstance(query.params, Mapping) else {}
    needed = params.get("stuck_scans", 5)
    if not isinstance(needed, int) or isinstance(needed, bool) or needed < 2:
        return Finding("error", reason=f"stuck_scans must be an integer of at least 2, got "
                                       f"{needed!r}")
    scans = query.scans.get(sensor) if isinstance(query.scans, Mapping) else None
    if scans is None:
        return ultrasonics.diagnostic(query)
    have = int(np.atleast_2d(np.asarray(scans)).shape[0])
    if have < needed:
        return Finding("inconclusive", (), (sensor,), {"n_scans": have, "stuck_scans": needed},
                       f"{sensor}: {have} scan(s), fewer than the {needed} a stuck beam needs to "
                       "show: the laser cannot be cleared")
    return ultrasonics.diagnostic(query)

"""A sensor's history: its readings at earlier cycles, for tests judged over time.

The paper's plan is a one-step plan ("a configuration of sensors which collect data in one
instant in time"), and its tests look at the data of that instant.  Some faults only show over
time: a transducer that is stuck reads a plausible range, a frozen camera a plausible frame, and
only the same reading cycle after cycle gives them away.  So a sensor may declare in
sensors.yaml how many earlier readings to keep (``history: N``, default 0: none, and nothing is
kept for it), and a sensor-module function finds them in ``SensorQuery.history[sensor]``.

An earlier reading is what the sensor modules saw of the sensor at an earlier cycle: its newest
frame (a camera), its newest scan with that scan's validity (a range sensor) or its newest
value (a scalar sensor).  A perceptual
process records one per cycle in which the sensor had new data (a cycle that reused the reading
before it adds nothing, so a slow sensor never looks frozen); a scenario file lists them under
``world.history``.  The current reading is never part of its history.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .validity import checked_validity


@dataclass(frozen=True)
class History:
    """One sensor's earlier readings, oldest first (the current one is not among them).

    ``ages`` are seconds before the current cycle, one per reading, decreasing (in a process the
    cycle's stamp less the reading's; in a scenario ``k / rate`` for the reading ``k`` cycles
    back).  A camera's history has ``frames`` (read-only uint8 or uint16 arrays as the camera
    sent them); a range sensor's has ``scans``, a read-only ``(k, n_transducers)`` float64 array
    of metres, and ``validity``, its ``(k, n_transducers)`` :class:`~sfxeh.fusion.validity.Validity`
    codes; a scalar sensor's has ``values``, a read-only ``(k,)`` float64 array.
    """

    ages: tuple[float, ...]
    frames: tuple[np.ndarray, ...] = ()
    scans: np.ndarray | None = None
    validity: np.ndarray | None = None
    values: np.ndarray | None = None

    def __post_init__(self) -> None:
        ages = tuple(float(a) for a in self.ages)
        if any(not math.isfinite(a) or a < 0 for a in ages):
            raise ValueError(f"history ages must be finite seconds >= 0, got {ages}")
        object.__setattr__(self, "ages", ages)
        if self.scans is not None:
            scans = np.asarray(self.scans, dtype=np.float64)
            if scans.flags.writeable:
                scans = scans.copy()
            if scans.ndim != 2 or scans.shape[0] != len(ages):
                raise ValueError(f"history scans have shape {scans.shape}, expected "
                                 f"({len(ages)}, n_transducers)")
            scans.flags.writeable = False
            object.__setattr__(self, "scans", scans)
            if self.validity is None:
                raise ValueError("history scans need their validity")
            object.__setattr__(self, "validity", checked_validity(self.validity, scans.shape))
        elif self.validity is not None:
            raise ValueError("history validity without scans")
        if self.frames:
            if self.scans is not None:
                raise ValueError("a history holds frames or scans, not both")
            if len(self.frames) != len(ages):
                raise ValueError(f"history has {len(self.frames)} frames and {len(ages)} ages")
            object.__setattr__(self, "frames", tuple(_frozen(f) for f in self.frames))
        if self.values is not None:
            if self.scans is not None or self.frames:
                raise ValueError("a history holds frames, scans or values, one of them")
            values = np.array(self.values, dtype=np.float64)
            if values.ndim != 1 or values.size != len(ages):
                raise ValueError(f"history values have shape {values.shape}, expected "
                                 f"({len(ages)},)")
            values.flags.writeable = False
            object.__setattr__(self, "values", values)
        elif self.scans is None and not self.frames and ages:
            raise ValueError("a history with ages holds frames, scans or values")

    def __len__(self) -> int:
        return len(self.ages)

    @staticmethod
    def of_frames(frames: Sequence[np.ndarray], ages: Sequence[float]) -> "History":
        return History(tuple(ages), frames=tuple(frames))

    @staticmethod
    def of_values(values: Sequence[float], ages: Sequence[float]) -> "History":
        """From one scalar reading per earlier reading."""
        return History(tuple(ages), values=np.asarray(values, dtype=np.float64))

    @staticmethod
    def of_scans(scans: Sequence[np.ndarray], validity: Sequence[np.ndarray],
                 ages: Sequence[float]) -> "History":
        """From one scan (and its validity row) per earlier reading."""
        return History(tuple(ages), scans=np.vstack(scans), validity=np.vstack(validity))


def _frozen(frame: np.ndarray) -> np.ndarray:
    if not frame.flags.writeable:
        return frame
    view = frame.view()
    view.flags.writeable = False
    return view


__all__ = ["History"]

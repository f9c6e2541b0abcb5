"""What the sensor modules read when tests run: the world as the robot's sensors last saw it.

The world's arrays are read-only (views with numpy's write flag off, made once when the world is
built; the caller's own arrays are left as they are), so no sensor-module function can change
the frames or scans that another test, a later exception or the shell's next run reads: a write
into one raises ``ValueError: assignment destination is read-only``, which the boundary
(``sfxeh.sensing``) turns into that test's ``error`` outcome.  A function could still set
the flag back on its view; in a worker process (``isolation: process``) the data is mapped
read-only by the operating system, so not even that reaches the handler.

Every range sensor's scans have their validity beside them (:mod:`sfxeh.fusion.validity`: why
each reading is or is not valid, as REP 117 gives it); a world built without it works it out
from the values (NaN and the infinities; the sensor's limits are the caller's to apply).  A
sensor that declares a ``history`` has its earlier readings in :attr:`World.history`.  A scalar
sensor's readings (a weight plate's load) are in :attr:`World.values`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Iterable, Mapping, Sequence

import numpy as np

from .history import History
from .validity import checked_validity, validity_of


@dataclass(frozen=True)
class World:
    #: Per camera: frames oldest to newest (the current one last).
    frames: Mapping[str, tuple[np.ndarray, ...]] = field(default_factory=dict)
    #: Per range sensor: (n_scans, n_transducers) ranges in metres, newest last.
    scans: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: On-board self-test outcomes ("pass" / "fail").
    selftest: Mapping[str, str] = field(default_factory=dict)
    #: Known pre-condition states ("ok" / "violated"), for plan selection.
    environment: Mapping[str, str] = field(default_factory=dict)
    #: Sensors available to the robot; None means every declared sensor.
    available: frozenset[str] | None = None
    #: Where each sensor's data came from (file paths), for the trace and for saving.
    sources: Mapping[str, object] = field(default_factory=dict)
    #: Per range sensor: the Validity codes (uint8) of its scans, of the same shape.
    validity: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: Per sensor that declares a history: its readings at earlier cycles.
    history: Mapping[str, History] = field(default_factory=dict)
    #: Per scalar sensor: its readings, a 1-D float64 array oldest to newest (the current last),
    #: as the sensor sent them (NaN and the infinities kept: a reading that is not finite is
    #: invalid).
    values: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        values = {s: read_only(a) for s, a in self.values.items()}
        if any(values[s] is not a for s, a in self.values.items()):
            object.__setattr__(self, "values", MappingProxyType(values))
        frames = {s: _read_only_frames(f) for s, f in self.frames.items()}
        if any(frames[s] is not f for s, f in self.frames.items()):
            object.__setattr__(self, "frames", MappingProxyType(frames))
        scans = {s: read_only(a) for s, a in self.scans.items()}
        if any(scans[s] is not a for s, a in self.scans.items()):
            object.__setattr__(self, "scans", MappingProxyType(scans))
        validity = dict(self.validity)
        changed = False
        for sensor, array in self.scans.items():
            if not isinstance(array, np.ndarray):
                continue
            given = validity.get(sensor)
            if given is None:
                validity[sensor], changed = _codes(array), True
            elif (not isinstance(given, np.ndarray) or given.shape != array.shape
                  or given.flags.writeable or given.dtype != np.uint8):
                validity[sensor], changed = checked_validity(given, array.shape), True
        stray = [s for s in validity if s not in self.scans]
        for sensor in stray:
            del validity[sensor]
        if changed or stray:
            object.__setattr__(self, "validity", MappingProxyType(validity))

    def available_sensors(self, declared: Iterable[str]) -> tuple[str, ...]:
        declared = tuple(declared)
        if self.available is None:
            return declared
        return tuple(s for s in declared if s in self.available)

    def data_of(self, sensors: Iterable[str]) -> dict[str, Mapping[str, object]]:
        """The data of ``sensors`` as a SensorQuery's fields (``frames``, ``scans``,
        ``validity``, ``values``, ``history``, ``selftest``): each sensor's entries where it has
        them."""
        chosen = tuple(dict.fromkeys(sensors))
        return {
            "frames": {s: self.frames[s] for s in chosen if s in self.frames},
            "scans": {s: self.scans[s] for s in chosen if s in self.scans},
            "values": {s: self.values[s] for s in chosen if s in self.values},
            "validity": {s: self.validity[s] for s in chosen if s in self.validity},
            "history": {s: self.history[s] for s in chosen if s in self.history},
            "selftest": {s: self.selftest[s] for s in chosen if s in self.selftest},
        }

    def with_environment(self, updates: Mapping[str, str]) -> "World":
        env = dict(self.environment)
        env.update(updates)
        return replace(self, environment=MappingProxyType(env))

    def with_frames(self, sensor: str, frames: Sequence[np.ndarray], source: object) -> "World":
        new = dict(self.frames)
        new[sensor] = tuple(frames)
        sources = dict(self.sources)
        sources[f"images.{sensor}"] = source
        return replace(self, frames=MappingProxyType(new), sources=MappingProxyType(sources))

    def with_scans(self, sensor: str, scans: np.ndarray, source: object,
                   validity: np.ndarray | None = None) -> "World":
        """The world with ``sensor``'s scans (and their validity: by default from the values)."""
        new = dict(self.scans)
        new[sensor] = scans
        sources = dict(self.sources)
        sources[f"ranges.{sensor}"] = source
        codes = dict(self.validity)
        codes.pop(sensor, None)
        if validity is not None:
            codes[sensor] = validity
        return replace(self, scans=MappingProxyType(new), sources=MappingProxyType(sources),
                       validity=MappingProxyType(codes))

    def with_values(self, sensor: str, values: np.ndarray, source: object) -> "World":
        """The world with scalar ``sensor``'s readings (1-D, oldest first)."""
        new = dict(self.values)
        new[sensor] = values
        sources = dict(self.sources)
        sources[f"values.{sensor}"] = source
        return replace(self, values=MappingProxyType(new), sources=MappingProxyType(sources))

    def with_history(self, sensor: str, history: History, source: object = None) -> "World":
        new = dict(self.history)
        new[sensor] = history
        sources = dict(self.sources)
        if source is not None:
            sources[f"history.{sensor}"] = source
        return replace(self, history=MappingProxyType(new), sources=MappingProxyType(sources))

    def with_selftest(self, sensor: str, outcome: str) -> "World":
        new = dict(self.selftest)
        new[sensor] = outcome
        return replace(self, selftest=MappingProxyType(new))


def read_only(array: object) -> object:
    """``array`` itself if it is read-only already, else a read-only view of it (anything that is
    not an array is left alone: a sensor module reports it as unreadable data)."""
    if not isinstance(array, np.ndarray) or not array.flags.writeable:
        return array
    view = array.view()
    view.flags.writeable = False
    return view


def _codes(array: np.ndarray) -> np.ndarray:
    try:
        return validity_of(array)
    except (TypeError, ValueError):  # not numbers: the sensor module reports unreadable data
        return np.zeros(array.shape, dtype=np.uint8)


def _read_only_frames(frames: object) -> object:
    if not isinstance(frames, (tuple, list)):
        return read_only(frames)
    views: dict[int, object] = {}  # a frame listed many times stays one array (one view)
    for frame in frames:
        if id(frame) not in views:
            views[id(frame)] = read_only(frame)
    out = tuple(views[id(frame)] for frame in frames)
    return frames if isinstance(frames, tuple) and all(a is b for a, b in zip(out, frames)) \
        else out


__all__ = ["World", "read_only"]

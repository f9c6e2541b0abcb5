"""What the sensor modules read when tests run: the world as the robot's sensors last saw it.

The world's arrays are read-only (views with numpy's write flag off, made once when the world is
built; the caller's own arrays are left as they are), so no sensor-module function can change
the frames or scans that another test, a later exception or the shell's next run reads: a write
into one raises ``ValueError: assignment destination is read-only``, which the boundary
(``sfxeh.sensing``) turns into that test's ``error`` outcome.  A function could still set
the flag back on its view; in a worker process (``isolation: process``) the data is mapped
read-only by the operating system, so not even that reaches the handler.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Iterable, Mapping, Sequence

import numpy as np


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

    def __post_init__(self) -> None:
        frames = {s: _read_only_frames(f) for s, f in self.frames.items()}
        if any(frames[s] is not f for s, f in self.frames.items()):
            object.__setattr__(self, "frames", MappingProxyType(frames))
        scans = {s: read_only(a) for s, a in self.scans.items()}
        if any(scans[s] is not a for s, a in self.scans.items()):
            object.__setattr__(self, "scans", MappingProxyType(scans))

    def available_sensors(self, declared: Iterable[str]) -> tuple[str, ...]:
        declared = tuple(declared)
        if self.available is None:
            return declared
        return tuple(s for s in declared if s in self.available)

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

    def with_scans(self, sensor: str, scans: np.ndarray, source: object) -> "World":
        new = dict(self.scans)
        new[sensor] = scans
        sources = dict(self.sources)
        sources[f"ranges.{sensor}"] = source
        return replace(self, scans=MappingProxyType(new), sources=MappingProxyType(sources))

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

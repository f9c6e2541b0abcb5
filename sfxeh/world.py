"""What the sensor modules read when tests run: the world as the robot's sensors last saw it."""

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


__all__ = ["World"]

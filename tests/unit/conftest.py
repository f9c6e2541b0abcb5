"""A stand-in for ``sfxeh.stream`` (the perceptual process's Sample), used only until the real
module is on main: the rosbag tests then run against the real one unchanged."""

from __future__ import annotations

import importlib.util
import sys
import types
from dataclasses import dataclass
from typing import Any, Iterable

if importlib.util.find_spec("sfxeh.stream") is None:

    @dataclass(frozen=True)
    class Sample:
        stamp: float
        sensor: str
        kind: str
        data: Any

    _stream = types.ModuleType("sfxeh.stream")
    _stream.Sample = Sample  # type: ignore[attr-defined]
    _stream.Source = Iterable[Sample]  # type: ignore[attr-defined]
    sys.modules["sfxeh.stream"] = _stream


if importlib.util.find_spec("sfxeh.process") is None:
    import json
    from typing import Iterator

    @dataclass(frozen=True)
    class CycleRecord:
        stamp: float
        plan: str
        beliefs: dict
        fused: Any
        status: str
        failure: Any
        causes: list
        recovery: Any
        restored: list
        stale: list
        elapsed_ms: float

        def to_json(self) -> str:
            return json.dumps(self.__dict__)

    class PerceptualProcess:
        """Cycles at ``rate`` in log time; a sensor whose self-test fails is the cause of a
        failure and is removed, and restored after its self-test passes again.  Only enough
        behaviour to drive the replay command's outputs."""

        def __init__(self, kb: Any, plan: Any = None, *, rate: float | None = None,
                     method: str | None = None, cases: Any = None, start: Any = None) -> None:
            self.kb, self.rate = kb, rate or 1.0
            self.plan = list(kb.strategy.initial_plan.sensors)
            self.removed: list[str] = []
            self.newest: dict[str, Any] = {}
            self.next: float | None = None

        def feed(self, sample: Any) -> None:
            self.newest[sample.sensor] = sample

        def _cycle(self, stamp: float) -> CycleRecord:
            causes, restored, recovery, failure = [], [], None, None
            for sid in list(self.plan):
                s = self.newest.get(sid)
                if s is not None and s.kind == "selftest" and s.data == "fail":
                    self.plan.remove(sid)
                    self.removed.append(sid)
                    causes.append({"type": "sensor_malfunction", "sensors": [sid]})
                    failure = {"step": "fusion", "errors": [{"kind": "selftest", "sensors": [sid]}]}
                    recovery = {"action": "remove", "removed": [sid], "added": []}
            for sid in list(self.removed):
                s = self.newest.get(sid)
                if s is not None and s.kind == "selftest" and s.data == "pass":
                    self.removed.remove(sid)
                    self.plan.append(sid)
                    restored.append({"sensor": sid, "plan": "p"})
            stale = [sid for sid in self.plan
                     if sid not in self.newest or stamp - self.newest[sid].stamp > 5.0]
            return CycleRecord(stamp, {"id": "p" + str(len(self.plan)), "sensors": list(self.plan)},
                               {sid: {"belief": [0.9, 0.0, 0.1]} for sid in self.plan
                                if sid not in stale},
                               {"support": 0.9, "against": 0.0, "dontknow": 0.1}, "recovered" if failure else "no_failure",
                               failure, causes, recovery, restored, stale, 0.1)

        def run(self, source: Iterable[Any]) -> Iterator[CycleRecord]:
            for sample in source:
                if self.next is None:
                    self.next = sample.stamp
                while sample.stamp >= self.next:
                    yield self._cycle(self.next)
                    self.next += 1.0 / self.rate
                self.feed(sample)

    _process = types.ModuleType("sfxeh.process")
    _process.PerceptualProcess = PerceptualProcess  # type: ignore[attr-defined]
    _process.CycleRecord = CycleRecord  # type: ignore[attr-defined]
    _process.STAND_IN = True  # type: ignore[attr-defined]
    sys.modules["sfxeh.process"] = _process

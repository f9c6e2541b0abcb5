"""A robot log's ground truth, and how a replay's cycle records score against it.

A ground truth (YAML, beside a scripted log such as the Killian replay log of
``scenarios/data/make_bag.py``) says what happened when, in seconds from ``t0`` (the log time of
its first message)::

    t0: 1790000000.0
    events:                      # each: what was wrong, from onset to end (end excluded)
      - {event: dim_lights, onset: 22.0, end: 50.0, cause: environmental_change, sensor: bw_camera}
    present:                     # optional: when the percept is really there
      - [19.3, 24.6]

Scoring reads the records through their JSON form only (as :mod:`sfxeh.io.cyclerecord` does).  Per event:
the first cycle within it whose classified causes name the event's cause type and sensor
(*detection*; its delay from the onset in seconds and in cycles), the repair applied then, every
other cause classified during it, and the first cycle at or after its end that returns the sensor
to its plan (*restoration*; its delay from the end) and any return *during* the event (flapping).
A *healthy* cycle lies outside every event and its aftermath (until the sensor's restoration, or
``settle`` seconds after the end when it is never restored).  On healthy cycles, a **false alarm**
is a classified cause other than an errant expectation, or a repair that changed the plan; a
failure that the handler rightly hands to the planner as an errant expectation, with the plan left
as it is, is not a false alarm but is listed (``healthy_failures``): SFX fails on a real sensor's
own uncertain reading, and saying so is the handler's job.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from ..common.errors import InputError
from .cyclerecord import belief_of, listed, record_data

__all__ = ["Event", "GroundTruth", "EventScore", "TruthScore", "load_truth", "score"]


@dataclass(frozen=True)
class Event:
    """One scripted fault: ``cause`` (a cause type) of ``sensor`` from ``onset`` to ``end``."""

    name: str
    onset: float
    end: float
    cause: str
    sensor: str


@dataclass(frozen=True)
class GroundTruth:
    t0: float
    events: tuple[Event, ...]
    #: Intervals (seconds from t0) when the percept is really there; None when not stated.
    present: tuple[tuple[float, float], ...] | None = None


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{where}: expected a finite number of seconds, got {value!r}")
    return float(value)


def _text(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise InputError(f"{where}: expected a non-empty name, got {value!r}")
    return value


def load_truth(path: str | os.PathLike[str]) -> GroundTruth:
    """Read a ground-truth YAML file; InputError naming the file and the field when it is wrong."""
    from ..common.located import line_of, load_yaml

    name = str(path)
    data, problems = load_yaml(Path(path), name)
    if problems:
        first = problems[0]
        raise InputError(f"ground truth {first.file}{f':{first.line}' if first.line else ''}: "
                         f"{first.message}")
    if not isinstance(data, Mapping):
        raise InputError(f"ground truth {name}: expected a mapping with t0 and events")
    unknown = sorted(set(data) - {"t0", "events", "present"})
    if unknown:
        raise InputError(f"ground truth {name}: unknown field(s) {', '.join(map(str, unknown))} "
                         "(fields: t0, events, present)")
    t0 = _number(data.get("t0"), f"ground truth {name}: t0")
    raw = data.get("events")
    if not isinstance(raw, list) or not raw:
        raise InputError(f"ground truth {name}: events: expected a non-empty list")
    events: list[Event] = []
    for i, item in enumerate(raw):
        where = f"ground truth {name}:{line_of(raw, i)}: events[{i}]"
        if not isinstance(item, Mapping):
            raise InputError(f"{where}: expected a mapping with event, onset, end, cause, sensor")
        missing = [k for k in ("event", "onset", "end", "cause", "sensor") if k not in item]
        if missing:
            raise InputError(f"{where}: missing {', '.join(missing)}")
        event = Event(_text(item["event"], f"{where}.event"),
                      _number(item["onset"], f"{where}.onset"),
                      _number(item["end"], f"{where}.end"),
                      _text(item["cause"], f"{where}.cause"),
                      _text(item["sensor"], f"{where}.sensor"))
        if event.end <= event.onset:
            raise InputError(f"{where}: end {event.end} is not after onset {event.onset}")
        events.append(event)
    present = None
    if data.get("present") is not None:
        if not isinstance(data["present"], list):
            raise InputError(f"ground truth {name}: present: expected a list of [from, to]")
        spans = []
        for i, span in enumerate(data["present"]):
            where = f"ground truth {name}:{line_of(data['present'], i)}: present[{i}]"
            if not isinstance(span, list) or len(span) != 2:
                raise InputError(f"{where}: expected [from, to] in seconds")
            low, high = _number(span[0], where), _number(span[1], where)
            if high < low:
                raise InputError(f"{where}: to {high} is before from {low}")
            spans.append((low, high))
        present = tuple(spans)
    return GroundTruth(t0, tuple(events), present)


@dataclass
class EventScore:
    event: Event
    detected_at: float | None = None
    detection_delay: float | None = None
    detection_cycles: int | None = None
    repair: str | None = None
    #: Causes classified during the event that are not the event's (type, sensors), with counts.
    other_causes: dict[str, int] = field(default_factory=dict)
    restored_at: float | None = None
    restoration_delay: float | None = None
    restoration_cycles: int | None = None
    #: Returns of the sensor to its plan while the event went on.
    flapped: int = 0

    def to_json(self) -> dict[str, Any]:
        def rounded(value: float | None) -> float | None:
            return None if value is None else round(value, 3)

        return {"event": self.event.name, "cause": self.event.cause, "sensor": self.event.sensor,
                "onset": self.event.onset, "end": self.event.end,
                "detected": self.detected_at is not None,
                "detection_delay_s": rounded(self.detection_delay),
                "detection_cycles": self.detection_cycles, "repair": self.repair,
                "other_causes": dict(sorted(self.other_causes.items())),
                "restored": self.restored_at is not None,
                "restoration_delay_s": rounded(self.restoration_delay),
                "restoration_cycles": self.restoration_cycles, "flapped": self.flapped}


@dataclass
class TruthScore:
    events: list[EventScore]
    healthy_cycles: int = 0
    #: (seconds from t0, failure kinds, causes, the cycle's place in the replay) of failures on
    #: healthy cycles.
    healthy_failures: list[tuple[float, list[str], list[str], int]] = field(default_factory=list)
    #: (seconds from t0, what) of false alarms on healthy cycles.
    false_alarms: list[tuple[float, str]] = field(default_factory=list)
    #: Cycles that fused, and of those, how many on the true side of the percept.
    fused_cycles: int = 0
    percept_correct: int | None = None

    @property
    def passed(self) -> bool:
        """Every event detected, classified and restored without flapping; no false alarm."""
        return (not self.false_alarms and
                all(e.detected_at is not None and e.restored_at is not None and not e.flapped
                    for e in self.events))

    def to_json(self) -> dict[str, Any]:
        return {"passed": self.passed, "events": [e.to_json() for e in self.events],
                "healthy_cycles": self.healthy_cycles,
                "healthy_failures": _spans(self.healthy_failures),
                "false_alarms": [{"at_s": round(t, 3), "what": what}
                                 for t, what in self.false_alarms],
                "fused_cycles": self.fused_cycles, "percept_correct": self.percept_correct}

    def lines(self) -> list[str]:
        out = []
        for e in self.events:
            ev = e.event
            found = (f"detected after {e.detection_delay:.1f} s ({e.detection_cycles} cycles), "
                     f"{e.repair}" if e.detection_delay is not None else "NOT detected")
            back = (f"restored {e.restoration_delay:.1f} s after its end" if
                    e.restoration_delay is not None else "NOT restored")
            extra = ("; also classified: " + ", ".join(f"{k} x{v}" for k, v in
                                                        sorted(e.other_causes.items()))
                     if e.other_causes else "")
            flap = f"; returned {e.flapped} time(s) while it lasted" if e.flapped else ""
            out.append(f"{ev.name} ({ev.cause} of {ev.sensor}, {ev.onset:g}-{ev.end:g} s): "
                       f"{found}; {back}{extra}{flap}")
        spans = _spans(self.healthy_failures)
        out.append(f"healthy stretches: {self.healthy_cycles} cycles, {len(self.false_alarms)} "
                   f"false alarm(s), {len(self.healthy_failures)} failure(s) handed to the planner"
                   + (": " + "; ".join(f"{s['from_s']:g}-{s['to_s']:g} s {'/'.join(s['failures'])}"
                                        f" -> {'/'.join(s['causes'])}" for s in spans)
                      if spans else ""))
        for t, what in self.false_alarms[:10]:
            out.append(f"  false alarm at {t:.1f} s: {what}")
        if self.percept_correct is not None:
            share = self.percept_correct / self.fused_cycles if self.fused_cycles else 0.0
            out.append(f"percept on the true side in {self.percept_correct} of "
                       f"{self.fused_cycles} fused cycles ({share:.0%})")
        if not self.passed:
            out.append("ground truth: NOT met")
        return out


def _spans(failures: Sequence[tuple[float, list[str], list[str], int]]
           ) -> list[dict[str, Any]]:
    """Failures of the same kinds and causes on consecutive cycles, as spans (a readable list):
    a cycle without that failure between two (a healthy fused cycle, an event's stretch) ends a
    span, so "8-231.4 s" never stands for scattered failures."""
    out: list[dict[str, Any]] = []
    last = -2
    for t, kinds, causes, index in failures:
        if out and index == last + 1 and out[-1]["failures"] == kinds \
                and out[-1]["causes"] == causes:
            out[-1]["to_s"] = round(t, 3)
            out[-1]["cycles"] += 1
        else:
            out.append({"from_s": round(t, 3), "to_s": round(t, 3), "cycles": 1,
                        "failures": kinds, "causes": causes})
        last = index
    return out


def _cause_key(cause: Any) -> tuple[str, tuple[str, ...]]:
    if isinstance(cause, Mapping):
        return str(cause.get("type") or cause.get("kind") or ""), tuple(
            str(s) for s in listed(cause.get("sensors")))
    return str(cause), ()


def _restored(record: Mapping[str, Any]) -> set[str]:
    return {str(r.get("sensor")) for r in listed(record.get("restored")) if isinstance(r, Mapping)}


def _repaired(record: Mapping[str, Any]) -> bool:
    recovery = record.get("recovery")
    return isinstance(recovery, Mapping) and bool(recovery.get("removed") or recovery.get("added"))


def score(records: Iterable[Any], truth: GroundTruth, settle: float = 10.0) -> TruthScore:
    """Score cycle records (CycleRecord or their JSON) against ``truth``; ``settle``: seconds
    after an event's end that still count as its aftermath when its sensor is never restored."""
    data = [record_data(r) for r in records]
    rel = [float(d.get("stamp", 0.0)) - truth.t0 for d in data]
    scores = [EventScore(e) for e in truth.events]
    for s in scores:
        ev = s.event
        inside = [i for i, t in enumerate(rel) if ev.onset <= t < ev.end]
        for k, i in enumerate(inside):
            for cause in listed(data[i].get("causes")):
                kind, sensors = _cause_key(cause)
                if kind == ev.cause and ev.sensor in sensors:
                    if s.detected_at is None:
                        s.detected_at = rel[i]
                        s.detection_delay = rel[i] - ev.onset
                        s.detection_cycles = k
                        s.repair = (str(cause.get("scheme")) if isinstance(cause, Mapping)
                                    and cause.get("scheme") else None)
                elif kind != "errant_expectation":
                    label = f"{kind}:{','.join(sensors)}" if sensors else kind
                    s.other_causes[label] = s.other_causes.get(label, 0) + 1
            if s.detected_at is not None and rel[i] > s.detected_at and ev.sensor in _restored(data[i]):
                s.flapped += 1
        after = [i for i, t in enumerate(rel) if t >= ev.end]
        for k, i in enumerate(after):
            if ev.sensor in _restored(data[i]):
                s.restored_at = rel[i]
                s.restoration_delay = rel[i] - ev.end
                s.restoration_cycles = k
                break
    result = TruthScore(scores)
    for index, (d, t) in enumerate(zip(data, rel)):
        if any(s.event.onset <= t < (s.restored_at if s.restored_at is not None
                                     else s.event.end + settle) for s in scores):
            continue
        result.healthy_cycles += 1
        causes = [_cause_key(c) for c in listed(d.get("causes"))]
        if d.get("failure"):
            kinds = sorted({str(e.get("kind")) for e in listed((d["failure"] or {}).get("errors"))
                            if isinstance(e, Mapping)})
            result.healthy_failures.append(
                (t, kinds, [f"{k}:{','.join(ss)}" if ss else k for k, ss in causes], index))
        wrong = [f"{k}:{','.join(ss)}" for k, ss in causes if k != "errant_expectation"]
        if wrong:
            result.false_alarms.append((t, "classified " + ", ".join(wrong)))
        elif _repaired(d):
            result.false_alarms.append((t, "repaired the plan"))
    if truth.present is not None:
        result.percept_correct = 0
        for d, t in zip(data, rel):
            fused = belief_of(d.get("fused"))
            if fused is None or fused[0] == fused[1]:
                continue
            result.fused_cycles += 1
            really = any(low <= t < high for low, high in truth.present)
            result.percept_correct += int((fused[0] > fused[1]) == really)
    return result

"""A replay's account: what a perceptual process's cycle records add up to over a log.

The records are read through their JSON form (``CycleRecord.to_json()``), so the summary, the
timeline picture and the ``/diagnostics`` writer depend only on what a record says, not on how the
process builds it.  :class:`Summary` counts cycles, failures by kind, classified causes, repairs
(recovery schemes applied), restorations and the time spent in each sensing plan, and measures
cycles per second of wall-clock time.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence


def record_data(record: Any) -> dict[str, Any]:
    """A cycle record as plain data: its ``to_json()`` (a str or a dict), or a mapping as is."""
    data = record.to_json() if hasattr(record, "to_json") else record
    return dict(json.loads(data) if isinstance(data, str) else data)


def belief_of(value: Any) -> tuple[float, float, float] | None:
    """(support, against, dontknow) of a belief given as a triple or a mapping, else None."""
    if isinstance(value, Mapping):
        if "belief" in value:
            return belief_of(value["belief"])
        try:
            return (float(value["support"]), float(value["against"]), float(value["dontknow"]))
        except (KeyError, TypeError, ValueError):
            return None
    if isinstance(value, (list, tuple)) and len(value) == 3:
        try:
            return (float(value[0]), float(value[1]), float(value[2]))
        except (TypeError, ValueError):
            return None
    return None


def plan_name(plan: Any) -> str:
    if isinstance(plan, Mapping):
        return str(plan.get("id") or plan.get("name") or "")
    return "" if plan is None else str(plan)


def plan_label(record: Mapping[str, Any]) -> str:
    """The plan in force as its name and sensors ("door: ultrasonics+color_camera"): a plan
    pruned or given a replacement keeps its name, so the sensors tell the repairs apart."""
    name = plan_name(record.get("plan"))
    sensors = plan_sensors(record)
    return f"{name}: {'+'.join(sensors)}" if sensors else name


def plan_sensors(record: Mapping[str, Any]) -> tuple[str, ...]:
    """The sensors of the plan in force: the plan's ``sensors`` when the record gives them, else
    the sensors that contributed a belief."""
    plan = record.get("plan")
    if isinstance(plan, Mapping) and isinstance(plan.get("sensors"), (list, tuple)):
        return tuple(str(s) for s in plan["sensors"])
    return tuple(str(s) for s in (record.get("beliefs") or {}))


def kind_of(item: Any) -> str:
    """The kind of a failure or cause given as text or as a mapping with ``kind``/``type``."""
    if isinstance(item, Mapping):
        errors = item.get("errors")
        if isinstance(errors, (list, tuple)) and errors:  # a failure report: its errors' kinds
            return "+".join(sorted({kind_of(e) for e in errors}))
        for key in ("kind", "type", "action", "cause", "scheme", "name"):
            if item.get(key):
                return str(item[key])
        return "unknown"
    return str(item)


def sensors_of(item: Any) -> tuple[str, ...]:
    """The sensors a cause, a recovery or a restoration names."""
    if isinstance(item, str):
        return (item,)
    if isinstance(item, Mapping):
        found: list[str] = []
        for key in ("sensor", "sensors", "removed", "added", "replaced", "restored"):
            value = item.get(key)
            if isinstance(value, str):
                found.append(value)
            elif isinstance(value, (list, tuple)):
                found.extend(str(v) for v in value)
        return tuple(found)
    if isinstance(item, (list, tuple)):
        return tuple(s for i in item for s in sensors_of(i))
    return ()


def listed(value: Any) -> list[Any]:
    if value is None or value == "" or value is False:
        return []
    return list(value) if isinstance(value, (list, tuple)) else [value]


@dataclass
class Summary:
    """Running totals of a replay; :meth:`add` each record as it comes."""

    cycles: int = 0
    failures: Counter[str] = field(default_factory=Counter)
    causes: Counter[str] = field(default_factory=Counter)
    repairs: Counter[str] = field(default_factory=Counter)
    restorations: Counter[str] = field(default_factory=Counter)
    plan_time: dict[str, float] = field(default_factory=dict)
    skipped: int = 0
    first: float | None = None
    last: float | None = None
    _previous: tuple[float, str] | None = None
    _started: float = field(default_factory=time.perf_counter)

    def add(self, record: Any) -> dict[str, Any]:
        data = record_data(record)
        stamp = float(data.get("stamp", 0.0))
        plan = plan_label(data)
        self.cycles += 1
        self.first = stamp if self.first is None else self.first
        if self._previous is not None:
            then, was = self._previous
            self.plan_time[was] = self.plan_time.get(was, 0.0) + max(0.0, stamp - then)
        self.plan_time.setdefault(plan, 0.0)
        self._previous = (stamp, plan)
        self.last = stamp
        if data.get("failure"):
            self.failures[kind_of(data["failure"])] += 1
        for cause in listed(data.get("causes")):
            self.causes[kind_of(cause)] += 1
        for scheme in listed(data.get("recovery")):
            self.repairs[kind_of(scheme)] += 1
        for restored in listed(data.get("restored")):
            for sensor in sensors_of(restored) or (kind_of(restored),):
                self.restorations[sensor] += 1
        return data

    def to_json(self) -> dict[str, Any]:
        elapsed = time.perf_counter() - self._started
        return {
            "cycles": self.cycles,
            "log_seconds": round((self.last or 0.0) - (self.first or 0.0), 3),
            "failures": dict(self.failures), "causes": dict(self.causes),
            "repairs": dict(self.repairs), "restorations": dict(self.restorations),
            "plan_seconds": {k: round(v, 3) for k, v in self.plan_time.items()},
            "skipped_messages": self.skipped,
            "cycles_per_second": round(self.cycles / elapsed, 1) if elapsed > 0 else None,
        }

    def lines(self) -> list[str]:
        """The summary in words."""
        data = self.to_json()

        def counts(mapping: Mapping[str, Any]) -> str:
            return ", ".join(f"{k} {v}" for k, v in sorted(mapping.items())) or "none"

        return [
            f"cycles: {data['cycles']} over {data['log_seconds']} s of log "
            f"({data['cycles_per_second']} cycles per second)",
            f"failures: {counts(data['failures'])}",
            f"causes: {counts(data['causes'])}",
            f"repairs: {counts(data['repairs'])}",
            f"restorations: {counts(data['restorations'])}",
            f"time in each plan (s): {counts(data['plan_seconds'])}",
            f"messages skipped (sensor stale meanwhile): {data['skipped_messages']}",
        ]


def cycle_line(data: Mapping[str, Any], start: float) -> str | None:
    """One line for a cycle in which something happened (failure, cause, repair, restoration,
    a stale sensor appearing), else None."""
    parts = []
    if data.get("failure"):
        parts.append(f"failure {kind_of(data['failure'])}")
    causes = listed(data.get("causes"))
    if causes:
        parts.append("cause " + ", ".join(
            f"{kind_of(c)}" + (f" ({', '.join(sensors_of(c))})" if sensors_of(c) else "")
            for c in causes))
    if listed(data.get("recovery")):
        parts.append("recovery " + ", ".join(kind_of(r) for r in listed(data["recovery"])))
    if listed(data.get("restored")):
        parts.append("restored " + ", ".join(s for r in listed(data["restored"])
                                             for s in (sensors_of(r) or (kind_of(r),))))
    if not parts:
        return None
    stamp = float(data.get("stamp", 0.0)) - start
    return f"t={stamp:8.2f} s  plan {plan_name(data.get('plan'))}: {'; '.join(parts)}"


def lanes(records: Sequence[Mapping[str, Any]], sensors: Sequence[str]) -> dict[str, list[bool]]:
    """Per sensor, whether it was in the plan in force at each record."""
    members = [set(plan_sensors(r)) for r in records]
    return {s: [s in m for m in members] for s in sensors}


__all__ = ["Summary", "record_data", "belief_of", "plan_name", "plan_sensors", "kind_of",
           "sensors_of", "cycle_line", "lanes"]

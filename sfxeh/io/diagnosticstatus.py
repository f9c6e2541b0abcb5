"""The statuses a perceptual process reports to a robot's monitors, cycle after cycle.

One ``diagnostic_msgs/msg/DiagnosticStatus`` per sensor and one for the percept, computed here
for both places sfxeh reports them: the live ROS 2 node's ``/diagnostics``
(:mod:`sfxeh.running.node`) and the ``/diagnostics`` a replay writes into its copy of the log
(:func:`sfxeh.io.rosbag.write_diagnostics`).  The statuses follow the records of the cycles in
order (:meth:`DiagnosticStatuses.update`), because what a monitor must show outlasts the cycle that
found it: a sensor removed for a cause stays ERROR until it is restored.

Names are hierarchical, as the ROS diagnostic aggregator groups them: ``<prefix>/<percept>`` for
the percept and ``<prefix>/<percept>/<sensor>`` for each sensor (``prefix`` is the node's name,
``sfxeh`` by default), so two percepts' sensors never collide.

Levels, as monitors read them (``rqt_runtime_monitor``, Foxglove's diagnostics panel):

========  ===================================================================================
sensor
OK        in the plan in force, with fresh data ("in the plan"); or merely outside the plan
          ("not in the plan": the sensing plan does not use it, nothing is wrong with it)
ERROR     removed from the plan or replaced because of a cause (sensor malfunction,
          environmental change), with that cause, held until it is restored; or named as a
          cause in this cycle while still in the plan
STALE     its topic is silent: no data newer than its ``stale_after`` (held as long as it stays
          silent; a sensor also out for a cause says both, and is STALE while silent)
percept
STALE     no cycle has run yet (no sensor has sent data)
OK        fusing on the plan it was configured with
WARN      fusing on a repaired plan (a sensor pruned or replaced, a plan re-selected from the
          sensing strategy), until every repair is restored
ERROR     the planner was alerted (errant expectation, or a recovery that failed), held until a
          cycle fuses without failure
========  ===================================================================================

Each status carries key/values for ``belief``, ``cause``, ``recovery`` and ``plan`` (and a few
more, :data:`SENSOR_KEYS` and :data:`PERCEPT_KEYS`); values are text, JSON where they are data.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from .cyclerecord import belief_of, kind_of, plan_name, record_data, sensors_of
from .rosmsg import ERROR, OK, STALE, WARN

#: The keys of a sensor's status, always present (empty text when they say nothing).
SENSOR_KEYS = ("belief", "in_plan", "plan", "cause", "recovery", "since", "restore", "stale")
#: The keys of the percept's status, always present.
PERCEPT_KEYS = ("belief", "status", "plan", "sensors", "cause", "recovery", "restored", "alert",
                "stamp")
#: A level's name, as monitors show it.
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


@dataclass(frozen=True)
class Status:
    """One DiagnosticStatus as plain data."""

    name: str
    level: int
    message: str
    hardware_id: str
    values: tuple[tuple[str, str], ...]

    @property
    def value(self) -> dict[str, str]:
        return dict(self.values)

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "level": self.level, "message": self.message,
                "hardware_id": self.hardware_id, "values": self.value}


def _text(value: Any) -> str:
    if value is None:
        return ""
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True, default=str)


@dataclass
class _Out:
    """A sensor out of the plan because of a cause, until restored."""

    cause: Mapping[str, Any]
    since: float
    scheme: str


class DiagnosticStatuses:
    """The statuses of one percept's sensors over a run of cycle records (see the module)."""

    def __init__(self, percept: str, sensors: Sequence[str], *, prefix: str = "sfxeh") -> None:
        self.percept = percept
        self.sensors = tuple(sensors)
        self.prefix = prefix.strip("/") or "sfxeh"
        self._out: dict[str, _Out] = {}
        self._configured: tuple[str, tuple[str, ...]] | None = None
        self._alerted = False

    def name_of(self, sensor: str | None = None) -> str:
        base = f"{self.prefix}/{self.percept}"
        return base if sensor is None else f"{base}/{sensor}"

    def update(self, record: Any, reasons: Mapping[str, str] | None = None) -> list[Status]:
        """The statuses after this cycle (records in stamp order): one per sensor, the
        percept's last.  ``reasons``: why a sensor's messages were skipped, if any (a stale
        sensor's status gives it)."""
        data = record_data(record)
        reasons = reasons or {}
        plan = data.get("plan") or {}
        after = data.get("plan_after") or plan
        plan_id = plan_name(after) or plan_name(plan)
        in_plan = tuple(str(s) for s in (after.get("sensors") if isinstance(after, Mapping)
                                         else None) or plan.get("sensors") or ())
        if self._configured is None:
            self._configured = (plan_name(plan), tuple(plan.get("sensors") or in_plan))
        causes = [c for c in (data.get("causes") or []) if isinstance(c, Mapping)]
        status = str(data.get("status", ""))
        stamp = float(data.get("stamp", 0.0))
        for restored in data.get("restored") or []:
            for sid in sensors_of(restored if isinstance(restored, Mapping) else str(restored)):
                self._out.pop(sid, None)
        for sid in list(self._out):
            if sid in in_plan:  # back in a plan (a plan re-selected, a restoration)
                del self._out[sid]
        scheme = kind_of(data["recovery"]) if data.get("recovery") else ""
        for cause in causes:
            if cause.get("type") not in ("sensor_malfunction", "environmental_change"):
                continue
            for sid in sensors_of(cause.get("sensors") or []):
                if sid not in in_plan and sid not in self._out:
                    self._out[sid] = _Out(cause, stamp, str(cause.get("scheme") or scheme))
        retests = {str(r.get("sensor")): r for r in data.get("retests") or []
                   if isinstance(r, Mapping)}
        beliefs = data.get("beliefs") or {}
        stale_list = set(data.get("stale") or [])
        statuses = [self._sensor(sid, beliefs.get(sid), sid in in_plan, plan_id, causes,
                                 sid in stale_list, reasons.get(sid), retests.get(sid))
                    for sid in self.sensors]
        statuses.append(self._percept(data, status, plan_id, in_plan, causes, stamp))
        return statuses

    def waiting(self, plan: str, in_plan: Sequence[str], stamp: float) -> list[Status]:
        """The statuses before the first cycle (no data yet): every sensor STALE, the percept
        STALE too; nothing is remembered."""
        statuses = [self._sensor(sid, None, sid in in_plan, plan, (), False, "no data yet", None)
                    for sid in self.sensors]
        values = dict.fromkeys(PERCEPT_KEYS, "")
        values.update(status="no_data", plan=plan, sensors="+".join(in_plan),
                      stamp=f"{stamp:.3f}")
        statuses.append(Status(self.name_of(), STALE, "no data yet: no cycle has run",
                               self.prefix, tuple((k, values[k]) for k in PERCEPT_KEYS)))
        return statuses

    def _sensor(self, sid: str, entry: Any, in_plan: bool, plan_id: str,
                causes: Sequence[Mapping[str, Any]], listed_stale: bool, skipped: str | None,
                retest: Mapping[str, Any] | None) -> Status:
        out = self._out.get(sid)
        named = [c for c in causes if sid in sensors_of(c.get("sensors") or [])]
        source = entry.get("source") if isinstance(entry, Mapping) else None
        silent = listed_stale or source == "stale" or entry is None
        stale_why = ""
        if silent:
            error = entry.get("error") if isinstance(entry, Mapping) else None
            stale_why = skipped or (str(error) if error else "no fresh data")
            if stale_why.startswith("stale: "):
                stale_why = stale_why[len("stale: "):]
        cause = out.cause if out is not None else (named[0] if named else None)
        values = {
            "belief": _text(belief_of(entry)) if belief_of(entry) is not None and not silent else "",
            "in_plan": "true" if in_plan else "false",
            "plan": plan_id,
            "cause": _text(cause),
            "recovery": out.scheme if out is not None else "",
            "since": f"{out.since:.3f}" if out is not None else "",
            "restore": (f"{retest.get('passes', 0)}/{retest.get('needed', '?')} passes of "
                        f"{retest.get('test', '?')}" if retest is not None else ""),
            "stale": stale_why,
        }
        if silent:
            level, message = STALE, f"stale: {stale_why}"
            if out is not None:
                message += f"; out of the plan for {_cause_words(out.cause)}"
        elif out is not None:
            level = ERROR
            message = (f"{_cause_words(out.cause)}: {out.scheme or 'removed'}, out of the plan "
                       "until restored")
        elif named:
            level, message = ERROR, f"cause: {', '.join(_cause_words(c) for c in named)}"
        elif not in_plan:
            level, message = OK, "not in the plan"
        else:
            level, message = OK, "in the plan"
        return Status(self.name_of(sid), level, message, sid,
                      tuple((k, values[k]) for k in SENSOR_KEYS))

    def _percept(self, data: Mapping[str, Any], status: str, plan_id: str,
                 in_plan: tuple[str, ...], causes: Sequence[Mapping[str, Any]],
                 stamp: float) -> Status:
        if status == "planner_alerted":
            self._alerted = True
        elif status == "no_failure":
            self._alerted = False
        configured = self._configured or ("", ())
        repaired = bool(self._out) or (plan_id, tuple(sorted(in_plan))) != (
            configured[0], tuple(sorted(configured[1])))
        alert = data.get("alert")
        if self._alerted:
            level = ERROR
            message = "planner alerted" + (f": {alert}" if alert and status == "planner_alerted"
                                           else " (no cycle has fused without failure since)")
        elif repaired:
            level = WARN
            message = f"fusing on a repaired plan: {plan_id} ({'+'.join(in_plan)})"
        else:
            level, message = OK, f"fusing on plan {plan_id}"
        failure = data.get("failure")
        if failure and status != "planner_alerted":
            message += f"; {status}: {kind_of(failure)}"
        values = {
            "belief": _text(belief_of(data.get("fused"))),
            "status": status,
            "plan": plan_id,
            "sensors": "+".join(in_plan),
            "cause": _text(list(causes)) if causes else "",
            "recovery": _text(data.get("recovery")),
            "restored": _text(data.get("restored") or []) if data.get("restored") else "",
            "alert": _text(alert),
            "stamp": f"{stamp:.3f}",
        }
        return Status(self.name_of(), level, message, self.prefix,
                      tuple((k, values[k]) for k in PERCEPT_KEYS))


def _cause_words(cause: Mapping[str, Any]) -> str:
    kind = str(cause.get("type") or kind_of(cause))
    pre = cause.get("precondition")
    return f"{kind} ({pre})" if pre else kind


def changed(before: Sequence[Status] | None, after: Sequence[Status]) -> bool:
    """Whether a monitor would see a change: a status's level or message, or the set of names
    (beliefs moving every cycle are not a change)."""
    if before is None:
        return True
    return [(s.name, s.level, s.message) for s in before] != \
        [(s.name, s.level, s.message) for s in after]


__all__ = ["DiagnosticStatuses", "LEVEL_NAMES", "PERCEPT_KEYS", "SENSOR_KEYS", "Status", "changed"]

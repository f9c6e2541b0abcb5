"""The exception handling knowledge structure (EHKS), section 3.2.1.

A frame of six slots: the failure step, the errors, the bodies of evidence (each with its sensor
data), the environmental pre-conditions (attribute, expected value, the sensors that share it),
the sensing plan in force and the history of tests already run in this exception.  It is built
from a failure report, the plan, the knowledge base and the world, and asserted as facts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

from . import facts as F
from ..fusion.belief import Belief
from ..fusion.execution import FailureReport
from ..knowledge import KnowledgeBase
from ..fusion.plan import SensingPlan
from ..common.located import plain
from ..fusion.validity import Validity, counts
from ..fusion.world import World


@dataclass(frozen=True)
class BodyFrame:
    index: int
    description: str
    sensor: str
    type: str
    belief: Belief | None
    status: str
    data: Mapping[str, Any]


@dataclass(frozen=True)
class PreconditionFrame:
    id: str
    attribute: str
    expected: Mapping[str, Any]
    sensors: tuple[str, ...]         # the plan's sensors that share this pre-condition
    uses: tuple[str, ...]


@dataclass(frozen=True)
class HistoryEntry:
    name: str
    outcome: str
    #: sensors it found violating or malfunctioning that were not suspects then (findings)
    found: tuple[str, ...] = ()
    reason: str = ""
    kind: str = ""                   # "environment" or "diagnostic" (the test record's)
    target: str = ""                 # the pre-condition or the sensor it tested


def suspected_under(step: str, errors: Iterable[tuple[str, Sequence[str]]],
                    sensors: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """Step 1's own rule: for each sensor of the plan (``sensors``) that a failure involves, the
    failure kinds under which its body is a suspect.  Missing data and high uncertainty involve
    the failed body; a fusion step's high conflict every body, not the ones listed; a conflict
    within a set of like sensors (pre-processing) that body's sensors only.  Only these
    suspects' failures can be explained by a cause: a violation or malfunction found anywhere
    else is a finding."""
    kinds_of: dict[str, list[str]] = {}
    for kind, listed in errors:
        involved = sensors if kind == "high_conflict" and step == "fusion" else listed
        for s in involved:
            if kind not in kinds_of.setdefault(s, []):
                kinds_of[s].append(kind)
    return {s: tuple(k) for s, k in kinds_of.items()}


@dataclass(frozen=True)
class EHKS:
    failure_step: str
    errors: tuple[tuple[str, tuple[str, ...]], ...]
    bodies: tuple[BodyFrame, ...]
    preconditions: tuple[PreconditionFrame, ...]
    plan: SensingPlan
    history: tuple[HistoryEntry, ...] = ()
    #: on-board self-test outcomes of the world, for sensors that have one
    selftest: Mapping[str, str] = field(default_factory=dict)

    def facts(self, kb: KnowledgeBase) -> list[Any]:
        """The frame as engine facts."""
        out: list[Any] = [F.FailureStep(step=self.failure_step)]
        for kind, sensors in self.errors:
            out.append(F.FailureKind(kind=kind))
            if kind != "high_conflict" or self.failure_step != "fusion":
                out.extend(F.Error(kind=kind, sensor=s) for s in sensors)
        kinds_of = suspected_under(self.failure_step, self.errors, [b.sensor for b in self.bodies])
        depends: dict[str, list[str]] = {}
        for pre in self.preconditions:
            for s in pre.sensors:
                depends.setdefault(s, []).append(pre.id)
        for body in self.bodies:
            out.append(F.BodyOfEvidence(sensor=body.sensor, type=body.type,
                                        description=body.description, index=body.index,
                                        status=body.status,
                                        has_diagnostic=body.type in kb.diagnostics,
                                        preconditions=tuple(depends.get(body.sensor, ())),
                                        kinds=kinds_of.get(body.sensor, ())))
        for index, pre in enumerate(self.preconditions):
            out.append(F.Precondition(id=pre.id, index=index, attribute=pre.attribute,
                                      sensors=pre.sensors, uses=pre.uses))
            for j, user in enumerate(pre.uses):
                out.append(F.ActiveUse(precondition=pre.id, sensor=user, index=j,
                                       has_diagnostic=kb.sensors[user].type in kb.diagnostics,
                                       selftest=self.selftest.get(user, "")
                                       if kb.sensors[user].selftest else ""))
        out.extend(F.PastTest(name=h.name, outcome=h.outcome) for h in self.history)
        # A sensor whose diagnostic failed in an earlier handling round stays unfit to
        # corroborate: the diagnostic is not run again, so nothing else would say so.
        out.extend(F.Faulty(sensor=h.target,
                            reason=f"{F.DIAGNOSTIC_FAILED[h.outcome]} in an earlier handling round")
                   for h in self.history
                   if h.kind == "diagnostic" and h.outcome in F.DIAGNOSTIC_FAILED)
        return out

    def as_dict(self) -> dict[str, Any]:
        return {
            "failure_step": self.failure_step,
            "errors": [{"kind": k, "sensors": list(s)} for k, s in self.errors],
            "bodies_of_evidence": [
                {"index": b.index, "description": b.description, "sensor": b.sensor,
                 "type": b.type, "status": b.status,
                 "belief": list(b.belief.as_tuple()) if b.belief else None, "data": dict(b.data)}
                for b in self.bodies
            ],
            "environmental_preconditions": [
                {"id": p.id, "attribute": p.attribute, "expected": plain(p.expected),
                 "sensors": list(p.sensors), "uses": list(p.uses)}
                for p in self.preconditions
            ],
            "plan": self.plan.id,
            "history": [{"name": h.name, "outcome": h.outcome, "found": list(h.found)}
                        for h in self.history],
        }


def _data_summary(kb: KnowledgeBase, sensor: str, world: World) -> dict[str, Any]:
    spec = kb.sensors[sensor]
    summary: dict[str, Any] = {"kind": spec.data}
    if sensor in world.frames:
        frames = world.frames[sensor]
        summary["frames"] = len(frames)
        if frames:
            summary["shape"] = list(getattr(frames[-1], "shape", ()))
    if sensor in world.scans:
        summary["scans"] = list(getattr(world.scans[sensor], "shape", ()))
        codes = world.validity.get(sensor)
        if codes is not None and codes.size:
            # the newest scan's readings that are not valid, by why (REP 117): {"erroneous": 7}
            invalid = {k: n for k, n in counts(codes[-1]).items() if k != Validity.VALID.word}
            if invalid:
                summary["invalid"] = invalid
    if sensor in world.values:
        readings = world.values[sensor]
        summary["values"] = int(readings.size)
        if readings.size:
            newest = float(readings[-1])
            summary["newest"] = newest if math.isfinite(newest) else str(newest)
    if sensor in world.history:
        summary["history"] = len(world.history[sensor])
    if sensor in world.selftest:
        summary["selftest"] = world.selftest[sensor]
    source = world.sources.get(f"images.{sensor}") or world.sources.get(f"ranges.{sensor}")
    if source is not None:
        summary["source"] = str(source)
    return summary


def build_ehks(
    report: FailureReport,
    plan: SensingPlan,
    kb: KnowledgeBase,
    world: World,
    history: tuple[HistoryEntry, ...] = (),
) -> EHKS:
    bodies = []
    index = 0
    report_of: dict[str, Any] = {}
    for reported in report.bodies:
        for sensor in reported.sensors:
            report_of.setdefault(sensor, reported)  # the first body that names the sensor
    for body in plan.bodies:
        for sensor in body.sensors:
            # The sensor's own belief and status, not its set's: in a set of like sensors only
            # the one whose reading failed is suspected (section 4.3).
            report_body = report_of.get(sensor)
            bodies.append(BodyFrame(index, body.description, sensor, kb.sensors[sensor].type,
                                    report_body.belief_of(sensor) if report_body else None,
                                    report_body.status_of(sensor) if report_body else "ok",
                                    _data_summary(kb, sensor, world)))
            index += 1
    in_plan = set(plan.sensors)
    preconditions = tuple(
        PreconditionFrame(p.id, p.attribute, p.expected,
                          tuple(s for s in p.sensors if s in in_plan), p.uses)
        for p in kb.preconditions.values()
        if any(s in in_plan for s in p.sensors)
    )
    errors = tuple((e.kind, e.sensors) for e in report.errors)
    selftest = {s: v for s, v in world.selftest.items() if s in kb.sensors and kb.sensors[s].selftest}
    return EHKS(report.step, errors, tuple(bodies), preconditions, plan, history, selftest)


__all__ = ["BodyFrame", "EHKS", "HistoryEntry", "PreconditionFrame", "build_ehks",
           "suspected_under"]

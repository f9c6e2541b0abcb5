"""A handling result as JSON-ready data with stable keys: the record other tools read.

The JSON keys are a contract with other tools (see the README): ``scenario``, ``percept``,
``status``, ``failure``, ``suspects``, ``tests``, ``causes``, ``recovery``, ``fused`` and, when
there was more than one handling round, ``rounds``.  Extra keys may be added, never renamed.
Renderers (:mod:`sfxeh.render`) read this record; they never parse text.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Mapping

from ..common.jsonsafe import bounded
from ..fusion.execution import Execution, FailureReport, Fused

if TYPE_CHECKING:
    from .result import Result, Round


def _num(value: float | None) -> float | None:
    if value is None:
        return None
    if math.isinf(value) or math.isnan(value):
        return None
    return round(float(value), 6)


def fused_json(fused: Fused | None) -> dict[str, Any] | None:
    if fused is None:
        return None
    return {"support": _num(fused.support), "against": _num(fused.against),
            "dontknow": _num(fused.dontknow), "conflict": _num(fused.conflict)}


def failure_json(failure: FailureReport | None) -> dict[str, Any] | None:
    if failure is None:
        return None
    return {"step": failure.step,
            "errors": [{"kind": e.kind, "sensors": list(e.sensors)} for e in failure.errors],
            "conflict": _num(failure.conflict)}


def execution_json(execution: Execution) -> dict[str, Any]:
    return {
        "plan": execution.plan.id,
        "bodies": [
            {"description": b.description, "sensors": list(b.sensors),
             "belief": list(map(_num, b.belief.as_tuple())) if b.belief else None,
             "status": b.status, "conflict": _num(b.conflict),
             # Each like sensor's own reading, checked before they are combined.
             "like_sensors": [
                 {"sensor": s, "belief": list(map(_num, b.belief_of(s).as_tuple())),
                  "status": b.status_of(s)}
                 for s in b.sensors] if b.sensor_beliefs else []}
            for b in execution.bodies
        ],
        "failure": failure_json(execution.failure),
        "fused": fused_json(execution.fused),
    }


def _round_json(rnd: "Round") -> dict[str, Any]:
    c, r = rnd.classification, rnd.recovery
    return {
        "round": rnd.index,
        "plan": rnd.plan.id,
        "failure": failure_json(rnd.execution.failure),
        "suspects": list(c.suspects),
        "suspect_rounds": [list(r) for r in c.suspect_rounds],
        "hypotheses": [{"name": h.name, "kind": h.kind, "target": h.target, "why": h.why}
                       for h in c.hypotheses],
        "tests": [
            {"name": t.name, "kind": t.kind, "target": t.target, "sensors": list(t.sensors),
             "outcome": t.outcome,
             "implicated": list(t.implicated), "inconclusive": list(t.inconclusive),
             "evidence": bounded(t.evidence), "reason": bounded(t.reason), "why": t.why,
             "round": t.round, "elapsed_ms": t.elapsed_ms, "found": list(t.found),
             "not_run": t.not_run or None, "blocked_by": t.blocked_by or None}
            for t in c.tests
        ],
        "confirmed": list(c.confirmed),
        "findings": [{"test": f.test, "type": f.type, "sensor": f.sensor,
                      "precondition": f.precondition, "reason": f.reason} for f in c.findings],
        "widened": list(c.widened),
        "reused": [u.text for u in c.reused],
        # The same, as records: what renderers read (the sentences above are only shown).
        "reuses": [{"test": u.test, "kind": u.kind, "target": u.target or None,
                    "detail": u.detail, "sensor": u.sensor or None,
                    "outcome": u.outcome or None} for u in c.reused],
        "causes": [
            {"type": k.type, "sensors": list(k.sensors), "precondition": k.precondition,
             "scheme": next((s for key, s in r.schemes if key == k.key), None),
             "case": k.case.where if k.case else None}
            for k in c.causes
        ],
        "deadline_reached": c.deadline_reached,
        "recovery": {
            "action": r.action, "removed": list(r.removed), "added": list(r.added),
            "plan": r.plan_after.id if r.plan_after else None,
            "plan_before": _plan_json(r.plan_before),
            "plan_after": _plan_json(r.plan_after) if r.plan_after else None,
            "reason": r.reason, "steps": list(r.steps), "checks": list(r.checks),
            # The plans the sensing strategy passed over before the one it selected, and why.
            "refused": [{"plan": pid, "why": why}
                        for pid, why in (r.selection.refused if r.selection else ())],
            "candidates": [c.as_dict() for c in r.candidates],
        },
        "ehks": rnd.ehks.as_dict(),
        "resumed": execution_json(rnd.resumed) if rnd.resumed else None,
        "fused": fused_json(rnd.resumed.fused) if rnd.resumed else None,
        "note": rnd.note or None,
        "memory": rnd.memory or None,
    }


def _plan_json(plan: Any) -> dict[str, Any]:
    return {"id": plan.id,
            "bodies": [{"description": b.description, "sensors": list(b.sensors)}
                       for b in plan.bodies]}


def result_json(result: "Result", scenario: str | None = None) -> dict[str, Any]:
    rounds = [_round_json(r) for r in result.rounds]
    suspects: list[str] = []
    tests: list[dict[str, Any]] = []
    causes: list[dict[str, Any]] = []
    findings: list[dict[str, Any]] = []
    for rnd in rounds:
        suspects.extend(s for s in rnd["suspects"] if s not in suspects)
        tests.extend(rnd["tests"])
        causes.extend(c for c in rnd["causes"] if c not in causes)
        findings.extend(f for f in rnd["findings"] if f not in findings)
    if rounds:
        last = rounds[-1]["recovery"]
        removed: list[str] = []
        added: list[str] = []
        for rnd in rounds:
            removed.extend(s for s in rnd["recovery"]["removed"] if s not in removed)
            added.extend(s for s in rnd["recovery"]["added"] if s not in added)
        action = last["action"]
        if action != "alert_planner" and any(r["recovery"]["action"] == "new_plan" for r in rounds):
            action = "new_plan"
        recovery = {"action": action, "removed": removed, "added": added,
                    "plan": result.final_plan.id if action != "alert_planner" else None,
                    "reason": last["reason"]}
    else:
        recovery = {"action": "none", "removed": [], "added": [], "plan": result.plan.id,
                    "reason": "no failure"}
    out: dict[str, Any] = {
        "scenario": scenario,
        "method": result.method,
        "percept": result.percept,
        "status": result.status,
        "plan": result.plan.id,
        "failure": failure_json(result.execution.failure),
        "execution": execution_json(result.execution),
        "suspects": suspects,
        "tests": tests,
        "causes": causes,
        "findings": findings,
        "recovery": recovery,
        "fused": fused_json(result.fused),
        "alert": result.alert,
        "rounds": rounds if len(rounds) > 1 else [],
        "elapsed_ms": result.elapsed_ms,
    }
    if len(rounds) == 1:
        out["trace"] = rounds[0]
    return out



def beliefs_json(entries: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Each sensor's belief with where it came from; its extractor's feature, mapping and error
    (which a sensor module wrote) bounded like evidence."""
    return {sensor: {key: bounded(value) if key in ("feature", "mapping", "error") else value
                     for key, value in entry.items()} for sensor, entry in entries.items()}


__all__ = ["beliefs_json", "execution_json", "failure_json", "fused_json", "result_json"]

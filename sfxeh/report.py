"""A handling result as JSON-ready data (stable keys) and as a readable account in the paper's order.

The JSON keys are a contract with other tools (see the README): ``scenario``, ``percept``,
``status``, ``failure``, ``suspects``, ``tests``, ``causes``, ``recovery``, ``fused`` and, when
there was more than one handling round, ``rounds``.  Extra keys may be added, never renamed.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Mapping

from .execution import Execution, FailureReport, Fused

if TYPE_CHECKING:
    from .result import Result, Round
    from .knowledge import KnowledgeBase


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
        "hypotheses": [{"name": n, "kind": k, "why": w} for n, k, w in c.hypotheses],
        "tests": [
            {"name": t.name, "kind": t.kind, "sensors": list(t.sensors), "outcome": t.outcome,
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
        "reuses": [{"test": u.test, "kind": u.kind, "detail": u.detail, "sensor": u.sensor or None,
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


#: What evidence and features may put into the output: the first MAX_ITEMS items of a list or
#: entries of a mapping, the first MAX_TEXT characters of a string, MAX_DEPTH levels of nesting
#: and MAX_VALUES values in all.  Whatever is cut is replaced by a marker string beginning with
#: TRUNCATED that says how much was left out.
MAX_ITEMS = 100
MAX_TEXT = 1000
MAX_DEPTH = 8
MAX_VALUES = 2000
TRUNCATED = "...[truncated]"


def bounded(value: Any) -> Any:
    """Evidence or features as JSON-ready data of bounded size (sensor modules return anything:
    numpy arrays and scalars, sets, whole frames, cycles).  Non-finite numbers stay as they are:
    :func:`finite` turns them into nulls with a note."""
    return _Bounder().convert(value, 0)


class _Bounder:
    def __init__(self) -> None:
        self.left = MAX_VALUES
        self.open: set[int] = set()  # containers being converted: a cycle comes back to one

    def convert(self, value: Any, depth: int) -> Any:
        self.left -= 1
        if self.left < 0:
            return f"{TRUNCATED} more than {MAX_VALUES} values"
        if isinstance(value, (bool, int)) or value is None:
            return value
        if isinstance(value, float):
            return round(value, 6) if math.isfinite(value) else value
        if isinstance(value, str):
            if len(value) <= MAX_TEXT:
                return value
            return value[:MAX_TEXT] + f"{TRUNCATED} {len(value):,} characters in all"
        try:
            import numpy as np

            if isinstance(value, np.generic):
                return self.convert(value.item(), depth)
            if isinstance(value, np.ndarray):
                if value.size <= MAX_ITEMS:
                    return self.convert(value.tolist(), depth)
                return [self.convert(v, depth + 1) for v in value.ravel()[:MAX_ITEMS].tolist()] + [
                    f"{TRUNCATED} array of shape {list(value.shape)}, {value.size:,} values in all"]
        except ImportError:  # pragma: no cover
            pass
        if not isinstance(value, (Mapping, list, tuple, set, frozenset)):
            try:
                text = repr(value)
            except Exception:  # an object whose repr fails still gets a line in the output
                text = f"<{type(value).__name__}>"
            return self.convert(text, depth)
        if id(value) in self.open:
            return f"{TRUNCATED} a reference back to a containing {type(value).__name__}"
        if depth >= MAX_DEPTH:
            return f"{TRUNCATED} nested deeper than {MAX_DEPTH} levels"
        self.open.add(id(value))
        try:
            return self.container(value, depth)
        finally:
            self.open.discard(id(value))

    def container(self, value: Any, depth: int) -> Any:
        if isinstance(value, Mapping):
            out: dict[str, Any] = {}
            for index, (key, inner) in enumerate(value.items()):
                if index == MAX_ITEMS:
                    out[TRUNCATED] = f"{len(value):,} entries in all"
                    break
                name = self.convert(key if isinstance(key, str) else str(key), depth + 1)
                out[name] = self.convert(inner, depth + 1)
            return out
        items = sorted(value, key=repr) if isinstance(value, (set, frozenset)) else value
        listed = [self.convert(v, depth + 1) for _, v in zip(range(MAX_ITEMS), items)]
        if len(value) > MAX_ITEMS:
            listed.append(f"{TRUNCATED} {len(value):,} items in all")
        return listed


def finite(data: Any) -> tuple[Any, list[str]]:
    """``data`` with every non-finite number (NaN, infinities) replaced by null, and a note for
    each saying where: JSON has no such numbers (``json.dumps`` would write ``NaN``, which
    strict parsers refuse).  Numbers come from sensor modules' evidence and features and from
    knowledge-base values; the handler's own (a total conflict's weight) are null already."""
    notes: list[str] = []

    def walk(value: Any, path: str) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            notes.append(f"{path or '$'}: {value!r} has no JSON form; given as null")
            return None
        if isinstance(value, dict):
            return {key: walk(inner, f"{path}.{key}" if path else str(key))
                    for key, inner in value.items()}
        if isinstance(value, (list, tuple)):
            return [walk(inner, f"{path}[{index}]") for index, inner in enumerate(value)]
        return value

    return walk(data, ""), notes


def beliefs_json(entries: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Each sensor's belief with where it came from; its extractor's feature, mapping and error
    (which a sensor module wrote) bounded like evidence."""
    return {sensor: {key: bounded(value) if key in ("feature", "mapping", "error") else value
                     for key, value in entry.items()} for sensor, entry in entries.items()}


# -- the readable account ----------------------------------------------------------------------


def _belief_line(values: list[float | None] | None) -> str:
    if values is None:
        return "total conflict among like sensors"
    s, a, d = (v if v is not None else float("nan") for v in values)
    return f"Support: {s:.2f}  Against: {a:.2f}  Don't know: {d:.2f}"


def _fused_line(fused: dict[str, Any] | None) -> str:
    if fused is None:
        return "none"
    return (f"Support: {fused['support']:.2f}  Against: {fused['against']:.2f}  "
            f"Don't know: {fused['dontknow']:.2f}  Conflict: {fused['conflict']:.2f}")


def _labels(kb: "KnowledgeBase | None", sensors: list[str]) -> str:
    if kb is None:
        return ", ".join(sensors)
    return ", ".join(kb.sensors[s].label if s in kb.sensors else s for s in sensors)


def _execution_text(lines: list[str], execution: dict[str, Any], kb: "KnowledgeBase | None",
                    percept: str) -> None:
    lines.append(f"  plan {execution['plan']}")
    for body in execution["bodies"]:
        description = kb.description_label(body["description"]) if kb else body["description"]
        within = (f" (conflict among like sensors {body['conflict']:.2f})"
                  if body["status"] == "high_conflict" and body["belief"] is not None else "")
        lines.append(f"  {description} ({_labels(kb, body['sensors'])}): "
                     f"{_belief_line(body['belief'])}{within}  [{body['status'].upper()}]")
        for own in body.get("like_sensors") or ():
            if own["belief"] != body["belief"] or own["status"] != body["status"]:
                lines.append(f"    {_labels(kb, [own['sensor']])}: {_belief_line(own['belief'])}"
                             f"  [{own['status'].upper()}]")
    failure = execution["failure"]
    if failure is None:
        lines.append(f"  {percept}: {_fused_line(execution['fused'])}  [NO FAILURE]")
    else:
        for error in failure["errors"]:
            lines.append(f"  Failure ({failure['step']} step): {error['kind'].upper()} on "
                         f"{', '.join(error['sensors'])}"
                         + (f" (conflict {failure['conflict']:.2f})"
                            if error["kind"] == "high_conflict" and failure["conflict"] is not None
                            else ""))


def render_text(data: dict[str, Any], kb: "KnowledgeBase | None" = None) -> str:
    """The account of one handled scenario, in the order of the paper's Figures 5-6."""
    lines: list[str] = []
    percept = (kb.percept_label or data["percept"]) if kb is not None else data["percept"]
    title = data.get("name") or data.get("scenario") or data["percept"]
    lines.append(f"== {title}")
    if data.get("method") == "paper":
        lines.append("Method: paper (the paper's SFX-EH exactly, none of sfxeh's extensions)")
    extracted = {s: b for s, b in (data.get("beliefs") or {}).items()
                 if b.get("source") == "extracted"}
    if extracted:
        lines.append("Beliefs from sensor data")
        for sensor, entry in extracted.items():
            label = kb.sensors[sensor].label if kb is not None and sensor in kb.sensors else sensor
            detail = entry.get("error") or entry.get("mapping") or ""
            lines.append(f"  {label} ({entry.get('extractor')}): {_belief_line(entry['belief'])}")
            if detail:
                lines.append(f"    {detail}")
    lines.append("SFX execution")
    _execution_text(lines, data["execution"], kb, percept)
    rounds = data["rounds"] or ([data["trace"]] if data.get("trace") else [])
    for rnd in rounds:
        if len(rounds) > 1:
            lines.append(f"-- handling round {rnd['round']} (plan {rnd['plan']})")
        lines.append("Error classification")
        lines.append(f"  Step 1, suspects: {', '.join(rnd['suspects']) or 'none'}")
        for widened in rnd.get("widened") or []:
            lines.append(f"    {widened}")
        lines.append("  Step 2, ordered hypotheses (tests):")
        for number, hyp in enumerate(rnd["hypotheses"], 1):
            lines.append(f"    {number}. {hyp['name']}  ({hyp['why']})")
        lines.append("  Step 3, test execution:")
        for test in rnd["tests"]:
            lines.append(f"    {test['name']}: {test['outcome'].upper()}  {test['reason']}")
        for reused in rnd.get("reused") or []:
            lines.append(f"    reused: {reused}")
        confirmed = rnd["confirmed"]
        lines.append(f"  Confirmed: {', '.join(confirmed) if confirmed else 'nothing'}")
        for cause in rnd["causes"]:
            detail = f" of {cause['precondition']}" if cause["precondition"] else ""
            sensors = f" on {', '.join(cause['sensors'])}" if cause["sensors"] else ""
            lines.append(f"  Cause: {cause['type']}{detail}{sensors}  -> {_scheme_words(cause)}")
        for finding in rnd.get("findings") or []:
            what = (f"violates {finding['precondition']}" if finding["precondition"]
                    else "malfunctions")
            lines.append(f"  Finding: {finding['sensor']} {what} ({finding['test']}: "
                         f"{finding['reason']}); not a suspect, so not a cause: passed to the "
                         "planner")
        if rnd["deadline_reached"]:
            lines.append("  (the handling deadline was reached: decided with what was confirmed)")
        rec = rnd["recovery"]
        lines.append("Error recovery")
        before = rec["plan_before"]
        lines.append(f"  plan before: {before['id']}: "
                     + ", ".join(f"{b['description']}/{'+'.join(b['sensors'])}" for b in before["bodies"]))
        candidates = rec.get("candidates") or []
        if len(candidates) > 1:
            lines.append("  candidate repairs:")
            for cand in candidates:
                mark = "*" if cand["chosen"] else " "
                schemes = ", ".join(f"{k}: {s}" for k, s in cand["schemes"].items())
                lines.append(f"   {mark} {schemes} - {_prediction(cand)}; {_why_alone(cand)}")
        for step in rec["steps"]:
            lines.append(f"  - {step}")
        for refused in rec.get("refused") or ():
            lines.append(f"    plan {refused['plan']} refused: {refused['why']}")
        after = rec["plan_after"]
        if after:
            lines.append(f"  plan after:  {after['id']}: "
                         + ", ".join(f"{b['description']}/{'+'.join(b['sensors'])}" for b in after["bodies"]))
        lines.append(f"  action: {rec['action']}" + (f" (removed {', '.join(rec['removed'])})"
                                                      if rec["removed"] else "")
                     + (f" (added {', '.join(rec['added'])})" if rec["added"] else ""))
        if rnd["resumed"]:
            lines.append("Resumed fusion")
            _execution_text(lines, rnd["resumed"], kb, percept)
        if rnd["note"]:
            lines.append(f"  note: {rnd['note']}")
        if rnd.get("memory"):
            lines.append(f"  {rnd['memory']}")
    lines.append(f"Status: {data['status']}" + (f" - planner alerted: {data['alert']}"
                                               if data["status"] == "planner_alerted" else ""))
    if data["fused"] is not None:
        lines.append(f"Total belief in {percept}: {_fused_line(data['fused'])}")
    return "\n".join(lines)


#: The renderings of a result: sfxeh's account (the default) and the paper's transcript.
STYLES = ("sfxeh", "paper")


def render(data: dict[str, Any], kb: "KnowledgeBase | None" = None, style: str = "sfxeh") -> str:
    """The result in ``style``: :func:`render_text`, or the paper's simulator transcript
    (:func:`sfxeh.transcript.render_paper`)."""
    if style == "paper":
        from .transcript import render_paper

        return render_paper(data, kb)
    if style != "sfxeh":
        raise ValueError(f"unknown style {style!r} (styles: {', '.join(STYLES)})")
    return render_text(data, kb)


def render_differences(paper: dict[str, Any], sfxeh: dict[str, Any]) -> str:
    """In a few lines, what sfxeh's own method does differently from the paper's on one input
    (both results as JSON data, from the same scenario)."""
    lines = ["What sfxeh's own method does differently on the same input "
             "(sfxeh demo --method sfxeh shows it whole):"]
    ran = {t["name"]: t["outcome"] for t in paper["tests"] if t["outcome"] != "skipped"}
    more = [t for t in sfxeh["tests"] if t["outcome"] != "skipped" and t["name"] not in ran]
    if more:
        lines.append("  - testing: it stops early only when the confirmed environmental changes "
                     "explain every suspect, so it also runs "
                     + ", ".join(f"{t['name']} ({t['outcome']})" for t in more))
    fewer = [name for name in ran if name not in {t["name"] for t in sfxeh["tests"]
                                                  if t["outcome"] != "skipped"}]
    if fewer:
        lines.append(f"  - testing: it does not run {', '.join(fewer)}")
    trace = sfxeh.get("trace") or (sfxeh["rounds"][0] if sfxeh["rounds"] else None)
    candidates = (trace or {}).get("recovery", {}).get("candidates") or []
    if len(candidates) > 1:
        weighed = []
        for cand in candidates:
            schemes = "+".join(cand["schemes"].values())
            predicted = cand["predicted"]
            weighed.append(f"{schemes} ({'chosen, ' if cand['chosen'] else ''}"
                           + (_prediction(cand) if cand.get("would_fail")
                              else f"predicted support {predicted['support']:.2f}, dontknow "
                              f"{predicted['dontknow']:.2f}" if predicted
                              else _why_alone(cand)) + ")")
        lines.append("  - recovery: it weighs every scheme the case lists (a repair of the plan "
                     "in force before a new plan, then the certainty the repaired plan is "
                     "predicted to leave): " + "; ".join(weighed))
    same = []
    for key, what in (("causes", "causes"), ("status", "status")):
        if paper[key] == sfxeh[key]:
            same.append(what)
        else:
            lines.append(f"  - {what}: {_short(sfxeh[key])} (paper: {_short(paper[key])})")
    paper_recovery = {k: paper["recovery"][k] for k in ("action", "removed", "added")}
    sfxeh_recovery = {k: sfxeh["recovery"][k] for k in ("action", "removed", "added")}
    if paper_recovery == sfxeh_recovery:
        same.append("recovery")
    else:
        lines.append(f"  - recovery: {_short(sfxeh_recovery)} (paper: {_short(paper_recovery)})")
    if paper["fused"] == sfxeh["fused"]:
        same.append("resumed fusion")
    else:
        lines.append(f"  - resumed fusion: {_fused_line(sfxeh['fused'])} "
                     f"(paper: {_fused_line(paper['fused'])})")
    if same:
        lines.append(f"  - the same {', '.join(same)} as the paper's method here")
    return "\n".join(lines)


def _short(value: Any) -> str:
    if isinstance(value, list) and value and isinstance(value[0], dict) and "type" in value[0]:
        return "; ".join(f"{c['type']}" + (f" of {c['precondition']}" if c.get("precondition")
                                           else "")
                         + (f" on {', '.join(c['sensors'])}" if c.get("sensors") else "")
                         for c in value)
    if isinstance(value, dict):
        return ", ".join(f"{k} {v if not isinstance(v, list) else ', '.join(v) or 'none'}"
                         for k, v in value.items())
    return str(value)


def _scheme_words(cause: dict[str, Any]) -> str:
    """What recovery did for one cause, in words (JSON ``causes[].scheme``)."""
    scheme = cause["scheme"]
    if scheme == "alert_planner":
        return ("no recovery case matches: the planner is alerted" if cause["case"] is None
                else "the planner is alerted")
    if scheme == "none":
        return "nothing to repair: none of its sensors is in the plan"
    if scheme is None:
        return "no scheme applied"
    return f"scheme {scheme}"


def _prediction(candidate: dict[str, Any]) -> str:
    """A candidate's predicted outcome: the fused belief, or the failure it would meet again."""
    predicted = candidate["predicted"]
    belief = (f"s={predicted['support']:.2f} d={predicted['dontknow']:.2f}" if predicted else "")
    if candidate.get("would_fail"):
        kinds = ", ".join(candidate.get("fails_with") or ()) or "a failure"
        return f"predicted to fail again ({kinds}{'; ' + belief if belief else ''})"
    return f"predicted {belief}" if predicted else "no prediction"


def _why_alone(candidate: dict[str, Any]) -> str:
    """A one-cause candidate's reason without the cause and scheme its line already names (nor
    the failure its prediction already states): recovery's ``detail``, not a parse of ``why``."""
    return str(candidate["detail"])


__all__ = ["MAX_DEPTH", "MAX_ITEMS", "MAX_TEXT", "MAX_VALUES", "STYLES", "TRUNCATED",
           "beliefs_json", "bounded", "execution_json", "failure_json", "finite", "fused_json",
           "render", "render_differences", "render_text", "result_json"]

"""A handling result as a readable account in the paper's order (and the two methods' differences).

It reads the result's JSON record (:mod:`sfxeh.handling.record`), never the result objects.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..knowledge import KnowledgeBase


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
            features = entry.get("feature")
            if isinstance(features, dict) and features:
                lines.append("    features: " + ", ".join(f"{k}={_feature(v)}"
                                                        for k, v in features.items()))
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
                         f"{finding['reason']}); it explains no suspect's failure, so it is "
                         "not a cause: passed to the planner")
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
    (:func:`sfxeh.render.transcript.render_paper`)."""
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


#: Items of a list a feature line shows before it says how many more there are.
FEATURE_ITEMS = 4


def _feature(value: Any, depth: int = 0) -> str:
    """A feature value as the account shows it: numbers to 3 decimals, long lists cut short
    with their length, a mapping by its values, a mapping within one by its size."""
    if isinstance(value, bool) or value is None:
        return "null" if value is None else str(value).lower()
    if isinstance(value, float):
        return f"{value:.3f}".rstrip("0").rstrip(".") if value == value else "nan"
    if isinstance(value, (list, tuple)):
        shown = [_feature(v, depth + 1) for v in value[:FEATURE_ITEMS]]
        more = f", ... {len(value)} in all" if len(value) > FEATURE_ITEMS else ""
        return "[" + ", ".join(shown) + more + "]"
    if isinstance(value, dict):
        if depth >= 1:  # inside a list or another mapping: its size only (JSON has it all)
            return f"{{{len(value)} keys}}"
        return "{" + ", ".join(f"{k}: {_feature(v, depth + 1)}" for k, v in value.items()) + "}"
    return str(value)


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


__all__ = ["STYLES", "render", "render_differences", "render_text"]

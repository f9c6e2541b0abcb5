"""The handling as the paper's simulator printed it (Figures 5a, 5b, 6a and 6b).

``sfxeh run/demo/shell --style paper`` renders the same JSON-ready result as the default account
(:func:`sfxeh.render.account.render_text`), in the layout and the words of the paper's screen output:
"Welcome to error classification!!!", "STEP 1: Identification of suspect bodies of evidence",
"returnval for ... is: 0x2", "Welcome (bienvenidos) to error recovery!!!", "BEGIN SFX
EXECUTION", "Failure Status: NO_PS_FAILURE", "******NO EXCEPTIONS*******".  The figures show one
confirmed challenge; what they do not show (a denied, inconclusive, failed or timed-out test, a
test not run, a return to step 1, several handling rounds, an alerted planner) is said in the
same voice.

Every name comes from the knowledge base, never from this module: a body of evidence's sensor
type is its sensor's label in lower case ("black and white camera"), a challenge is "Check" and
its pre-condition's id in words ("Check light intensity"), a diagnostic is its sensor's label
and "diagnostic", and a confirmed violation is the implicated sensor's label with the bound of
the pre-condition it broke ("MINIMUM LIGHT INTENSITY THRESHOLD" for ``{min: 110}``).  The
challenge's evidence is printed key by key as the sensor module returned it, its ``thresholds``
first as in Figure 5b, and its ``bitmask`` as the return value in hex.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from functools import lru_cache
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..knowledge import KnowledgeBase

#: The lines that frame each part, as the figures print them.
CLASSIFICATION_BEGIN = "Welcome to error classification!!!"
CLASSIFICATION_END = "ERROR CLASSIFICATION COMPLETE!!!"
RECOVERY_BEGIN = "Welcome (bienvenidos) to error recovery!!!"
RECOVERY_END = "ERROR RECOVERY COMPLETE"
EXECUTION_BEGIN = "BEGIN SFX EXECUTION"
NO_EXCEPTIONS = "******NO EXCEPTIONS*******"

_FAILURE_WORDS = {"missing_data": "MISSING DATA", "high_uncertainty": "HIGH UNCERTAINTY",
                  "high_conflict": "HIGH CONFLICT"}
_BOUND_WORDS = {"min": "MINIMUM", "max": "MAXIMUM"}
#: Why a listed test was not run, in the figures' words, by the engine's code (``not_run``); the
#: engine's reason for the other codes.
_NOT_RUN = {"stopped_at_change": "testing complete",
            "every_suspect_explained": "testing complete, every suspect is explained",
            "explained": "explained by a confirmed environmental change",
            "deadline": "the handling deadline was reached"}


def render_paper(data: Mapping[str, Any], kb: "KnowledgeBase | None" = None) -> str:
    """One handled scenario (``result_json`` data) as the paper's simulator transcript."""
    out = _Transcript(kb)
    if data.get("scenario"):
        out.say(f"== {data.get('name') or data['scenario']}")
        out.say(f"Method: {data.get('method') or 'sfxeh'}")
    first = data.get("execution")      # absent for a failure detected outside sfxeh's SFX
    if first is not None:
        out.entries(data.get("beliefs") or {}, first)
        out.execution(first, data["percept"])
    rounds = data.get("rounds") or ([data["trace"]] if data.get("trace") else [])
    for rnd in rounds:
        if len(rounds) > 1:
            out.say(f"EXCEPTION HANDLING ROUND {rnd['round']} OF {len(rounds)}")
        out.classification(rnd)
        out.recovery(rnd)
        if rnd.get("resumed"):
            out.execution(rnd["resumed"], data["percept"])
        for note in (rnd.get("note"), rnd.get("memory")):
            if note:
                out.say(f"Note: {note}")
    if data["status"] == "planner_alerted":
        out.say("PLANNER ALERTED!!!")
        out.say(str(data["alert"]))
    return "\n".join(out.lines)


def belief_entry(values: Iterable[float | None]) -> str:
    """A belief as Figure 5a echoes it after "Enter belief for Cornerness (Ultrasonics):"."""
    s, a, d = (_value(v) for v in values)
    return f"Support: {s}  Against: {a}  Don't know: {d}"


def _value(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


@lru_cache(maxsize=1024)
def _lower(label: str) -> str:
    """A label in the figures' lower case ("Black and White Camera" -> "black and white
    camera"); a word with several capitals is an acronym and keeps them ("IR Camera" -> "IR
    camera")."""
    return " ".join(w if sum(c.isupper() for c in w) > 1 else w.lower() for w in label.split())


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:]


def _unsentence(text: str) -> str:
    """The first letter in lower case, unless it begins an acronym."""
    return text if text[1:2].isupper() else text[:1].lower() + text[1:]


def _words(identifier: str) -> str:
    return identifier.replace("_", " ").replace("-", " ")


def _flat(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}" if abs(value) >= 1e5 else f"{value:.6f}".rstrip("0").rstrip(".")
    if isinstance(value, (list, tuple)):
        return ", ".join(_flat(v) for v in value) if value else "none"
    if isinstance(value, Mapping):
        return " ".join(f"{k}: {_flat(v)}" for k, v in value.items())
    return str(value)


def _empty(value: Any) -> bool:
    return value is None or (isinstance(value, (list, tuple, Mapping, str)) and not value)


class _Transcript:
    """The lines so far, and the knowledge base the names come from."""

    def __init__(self, kb: "KnowledgeBase | None") -> None:
        self.kb = kb
        self.lines: list[str] = []

    def say(self, line: str) -> None:
        self.lines.append(line)

    # -- names from the knowledge base -------------------------------------------------------------

    def label(self, sensor: str) -> str:
        kb = self.kb
        return kb.sensors[sensor].label if kb is not None and sensor in kb.sensors else sensor

    def sensors_lower(self, sensors: Iterable[str]) -> str:
        return ", ".join(_lower(self.label(s)) for s in sensors)

    def description(self, description: str) -> str:
        return self.kb.description_label(description) if self.kb is not None else description

    def percept(self, percept: str) -> str:
        return (self.kb.percept_label or percept) if self.kb is not None else percept

    def test_name(self, test: Mapping[str, Any]) -> str:
        """"Check light intensity" for a challenge, "Ultrasonics diagnostic" for a diagnostic."""
        kind, target = test["kind"], test["target"]
        if kind == "environment":
            return f"Check {_words(target)}"
        return _sentence(f"{_lower(self.label(target))} diagnostic")

    def cause_words(self, test_or_cause: Mapping[str, Any]) -> str:
        """What a confirmed test or a cause says happened: "Light intensity change",
        "Ultrasonics malfunction"."""
        if test_or_cause.get("type") == "errant_expectation":
            return "Errant expectation"
        precondition = test_or_cause.get("precondition")
        if precondition is None and test_or_cause.get("kind") == "environment":
            precondition = test_or_cause["target"]
        if precondition:
            return _sentence(f"{_words(precondition)} change")
        sensors = test_or_cause.get("sensors") or []
        if test_or_cause.get("kind") == "diagnostic":
            sensors = [test_or_cause["target"]]
        return _sentence(f"{self.sensors_lower(sensors)} malfunction")

    def bound(self, precondition: str, sensor: str) -> str:
        """The words for the bound of ``precondition`` that ``sensor`` violates."""
        kb = self.kb
        spec = kb.preconditions.get(precondition) if kb is not None else None
        expected = spec.expected.get(sensor) if spec is not None else None
        words = _words(precondition).upper()
        if isinstance(expected, Mapping):
            bounds = [_BOUND_WORDS[k] for k in expected if k in _BOUND_WORDS]
            if bounds:
                return f"{'/'.join(bounds)} {words} THRESHOLD"
        return words

    def gated(self, sensor: str) -> list[str]:
        """The pre-conditions whose challenge uses ``sensor`` actively."""
        kb = self.kb
        if kb is None:
            return []
        return [p.id for p in kb.preconditions.values() if sensor in p.uses]

    # -- Figure 5a: the beliefs entered ----------------------------------------------------------------

    def entries(self, beliefs: Mapping[str, Any], execution: Mapping[str, Any]) -> None:
        for body in execution["bodies"]:
            for sensor in body["sensors"]:
                entry = beliefs.get(sensor)
                if entry is None:
                    continue
                subject = f"{self.description(body['description'])} ({self.label(sensor)})"
                if entry.get("source") == "extracted":
                    self.say(f"Belief for {subject} from sensor data ({entry.get('extractor')}):")
                else:
                    self.say(f"Enter belief for {subject}:")
                self.say(belief_entry(entry["belief"]))
                detail = entry.get("error") or entry.get("mapping")
                if detail and entry.get("source") == "extracted":
                    self.say(str(detail))

    # -- Figure 6b: an SFX execution -------------------------------------------------------------------

    def execution(self, execution: Mapping[str, Any], percept: str) -> None:
        failure = execution.get("failure")
        in_conflict: set[str] = set()
        if failure is not None and failure["step"] == "fusion":
            for error in failure["errors"]:
                in_conflict.update(error["sensors"])
        self.say(EXECUTION_BEGIN)
        for body in execution["bodies"]:
            self.say("Type: description")
            self.say(f"Description: {self.description(body['description'])}")
            self.say(f"Sensor: {', '.join(self.label(s) for s in body['sensors'])}")
            for like in body.get("like_sensors") or []:   # each checked before they combine
                self.say(f"Like sensor: {self.label(like['sensor'])}")
                self.belief("Belief:", like["belief"], None, conflict_line=False)
                self.say(f"Failure Status: {_ps_status(like['status'], False)}")
            self.belief("Belief:", body["belief"], body.get("conflict"))
            self.say("Failure Status: " + _ps_status(
                body["status"], bool(in_conflict.intersection(body["sensors"]))))
        kinds = ", ".join(_FAILURE_WORDS.get(e["kind"], e["kind"].upper())
                          for e in (failure or {}).get("errors", []))
        if failure is not None and failure["step"] != "fusion":
            self.say("Pre-processing step returned FAILURE")
            self.say(f"******EXCEPTION: {kinds}*******")
            return
        if failure is None:
            self.say("No failures")
        self.say(f"Fusion step returned {'SUCCESS' if failure is None else 'FAILURE'}")
        self.say("Type: percept")
        self.say(f"Name: {self.percept(percept)}")
        fused = execution.get("fused")
        if fused is not None:
            self.belief("Total Belief:", [fused["support"], fused["against"], fused["dontknow"]],
                        fused["conflict"])
        else:
            self.say("Total Belief: none")
            if failure is not None and failure.get("conflict") is not None:
                self.say(f"Conflict: {failure['conflict']:.2f}")
        if failure is None:
            self.say("Failure Status: NO_FS_FAILURE")
            self.say(NO_EXCEPTIONS)
        else:
            self.say(f"Failure Status: {kinds}")
            self.say(f"******EXCEPTION: {kinds}*******")

    def belief(self, title: str, values: list[float | None] | None,
               conflict: float | None, conflict_line: bool = True) -> None:
        self.say(title)
        if values is None:       # total conflict among a body's like sensors
            values = [None, None, None]
            conflict = 1.0 if conflict is None else conflict
        s, a, d = (_value(v) for v in values)
        self.say(f"Support: {s}")
        self.say(f"Against: {a}")
        self.say(f"Don't Know: {d}")
        if conflict_line:
            self.say(f"Conflict: {_value(conflict if conflict is not None else 0.0)}")

    # -- Figure 5b: error classification --------------------------------------------------------------

    def classification(self, rnd: Mapping[str, Any]) -> None:
        plan = rnd["recovery"]["plan_before"]["bodies"]
        index = {s: i for i, body in enumerate(plan) for s in body["sensors"]}
        tests = rnd["tests"]
        suspect_rounds = rnd.get("suspect_rounds") or [rnd["suspects"]]
        self.say(CLASSIFICATION_BEGIN)
        for i, body in enumerate(plan):
            self.say(f"Body of evidence {i}: Sensor type is {self.sensors_lower(body['sensors'])}")
        number = 0
        for step1, suspects in enumerate(suspect_rounds, 1):
            listed = [t for t in tests if t.get("round", 1) == step1]
            if step1 > 1:
                self.say("No hypothesis confirmed: return to STEP 1 with more suspects")
            self.say("STEP 1: Identification of suspect bodies of evidence")
            for sensor in suspects:
                where = index.get(sensor)
                alone = where is not None and len(plan[where]["sensors"]) == 1
                self.say(f"Suspect body of evidence: {where if where is not None else '-'}"
                         + ("" if alone else f" ({_lower(self.label(sensor))})"))
            self.say("STEP 2: Generation of candidate hypotheses (tests)")
            for test in listed:
                self.hypothesis(test, rnd["suspects"])
            if not listed:
                self.say("No candidate hypotheses: every test was run before")
            if step1 == len(suspect_rounds):
                for reuse in rnd.get("reuses") or []:
                    self.say(self.reused(reuse))
            self.say("STEP 3: Execution of tests")
            for test in listed:
                number += 1
                self.test(number, test)
        self.confirmed(rnd)
        self.say(CLASSIFICATION_END)

    def hypothesis(self, test: Mapping[str, Any], suspects: list[str]) -> None:
        self.say(self.test_name(test))
        if test["kind"] == "environment":
            self.say("This test challenges an environmental pre_cond")
            return
        sensor = test["target"]
        gated = self.gated(sensor)
        if sensor not in suspects and gated:
            self.say("This diagnostic checks a sensor used actively by "
                     + ", ".join(f"the {_words(p)} challenge" for p in gated))
        else:
            self.say("This is a suspect sensor diagnostic")

    def test(self, number: int, test: Mapping[str, Any]) -> None:
        outcome = test["outcome"]
        if test.get("not_run"):
            # skipped, or blocked before it ran (a corroborating sensor failed its diagnostic)
            verdict = "" if outcome == "skipped" else f" ({outcome})"
            self.say(f"Test {number}: {_unsentence(self.test_name(test))} not run{verdict}: "
                     f"{self.not_run(test)}")
            return
        target = test["target"]
        if test["kind"] == "environment":
            self.say(f"Test {number}: testing for environmental change")
            self.say(f"This is {_article(_words(target))} {_words(target)} challenge function")
        else:
            self.say(f"Test {number}: testing for sensor malfunction")
            words = _lower(self.label(target))
            self.say(f"This is {_article(words)} {words} diagnostic function")
        evidence = dict(test["evidence"] or {})
        bitmask = evidence.pop("bitmask", None)
        keys = sorted(evidence, key=lambda k: k != "thresholds")   # thresholds first (Figure 5b)
        for key in keys:
            if not _empty(evidence[key]):
                value = evidence[key]
                self.say(f"{key} {_flat(value)}" if isinstance(value, Mapping)
                         else f"{key}: {_flat(value)}")
        found = test.get("found") or []
        if test["kind"] == "environment":
            for sensor in [*test["implicated"], *found]:
                self.say(f"*****VIOLATION: {self.label(sensor).upper()} "
                         f"{self.bound(target, sensor)}"
                         f"{' (NOT A SUSPECT)' if sensor in found else ''}*****")
        elif outcome == "confirmed":
            self.say(f"*****MALFUNCTION: {self.label(target).upper()}"
                     f"{' (NOT A SUSPECT)' if target in found else ''}*****")
        for sensor in test["inconclusive"]:
            self.say(f"*****INCONCLUSIVE: {self.label(sensor).upper()}*****")
        if outcome not in ("confirmed", "denied") or test["kind"] == "diagnostic" or found:
            self.say(test["reason"])
        if isinstance(bitmask, int) and not isinstance(bitmask, bool):
            self.say(f"returnval for {_words(target)} is: {bitmask:#x}")
        if outcome != "confirmed":     # a confirmed test is named in the confirmed test list
            what = self.cause_words(test)
            self.say({"denied": f"{what} denied", "inconclusive": f"{what} inconclusive",
                      "error": f"Test {number} failed to run",
                      "timeout": f"Test {number} timed out"}.get(outcome,
                                                                 f"Test {number}: {outcome}"))

    def not_run(self, test: Mapping[str, Any]) -> str:
        words = _NOT_RUN.get(test["not_run"])
        return words if words is not None else str(test["reason"])  # the corroborator codes

    def reused(self, reuse: Mapping[str, Any]) -> str:
        """A test not run again ("Check light intensity not run again: ..."), named as in
        STEP 2 (a self-test by its name)."""
        name = reuse["test"]
        if reuse["kind"] not in ("environment", "diagnostic"):
            return f"{name} {reuse['detail']}"
        return f"{self.test_name({'kind': reuse['kind'], 'target': reuse['target']})} {reuse['detail']}"

    def confirmed(self, rnd: Mapping[str, Any]) -> None:
        self.say("******CONFIRMED TEST LIST******")
        # The engine's list of the round's confirmed tests decides: it holds a finding that became
        # a cause after a return to step 1 (its test's outcome may stay denied) and leaves out a
        # confirmed test whose only finding is on a sensor that never became a suspect.
        names = rnd.get("confirmed")
        confirmed = [t for t in rnd["tests"]
                     if (t["name"] in names if names is not None else t["outcome"] == "confirmed")]
        for test in confirmed:
            self.say(f"{self.cause_words(test)} confirmed")
        if not confirmed:
            self.say("No test confirmed")
        for finding in rnd.get("findings") or []:
            where = (f" on {_lower(self.label(finding['sensor']))}" if finding.get("precondition")
                     else "")
            self.say(f"{self.cause_words({**finding, 'sensors': [finding['sensor']]})} found"
                     f"{where}, not a suspect: a finding for the planner")
        if rnd.get("deadline_reached"):
            self.say("Handling deadline reached: testing stopped")
        explained = any(c["type"] != "errant_expectation" for c in rnd["causes"])
        self.say(f"Testing {'incomplete' if rnd.get('deadline_reached') else 'complete'}/"
                 f"{'successful' if confirmed or explained else 'unsuccessful'}")
        if any(c["type"] == "errant_expectation" for c in rnd["causes"]):
            self.say("Cause not identified: errant expectation assumed")

    # -- Figure 6a: error recovery -----------------------------------------------------------------------

    def recovery(self, rnd: Mapping[str, Any]) -> None:
        rec = rnd["recovery"]
        causes = [c for c in rnd["causes"] if c["type"] != "errant_expectation"]
        if not causes:       # an errant expectation is the planner's to resolve (section 3.2)
            return
        self.say(RECOVERY_BEGIN)
        self.say("Description/sensor nodes in original sensing plan")
        self.nodes(rec["plan_before"])
        for cause in causes:
            self.say(f"{self.cause_words(cause)} recovery")
        action = rec["action"]
        if action == "alert_planner":
            self.say("No recovery scheme applicable")
            self.say("ERROR RECOVERY FAILED")
            return
        # What recovery did besides applying the causes' schemes (a backup's diagnostic, ...).
        for step in rec.get("checks") or []:
            self.say(_sentence(step))
        if rec["added"] and action == "replace":
            self.say(f"Replacing {self.sensors_lower(rec['removed'])} with backup "
                     f"{self.sensors_lower(rec['added'])}")
        after = rec["plan_after"]
        if action == "new_plan":
            self.say(f"New sensing plan {after['id']} selected from the sensing strategy")
            self.say("Description/sensor nodes in new sensing plan")
        else:
            self.say("Description/sensor nodes in repaired sensing plan")
        self.nodes(after)
        self.say(RECOVERY_END)

    def nodes(self, plan: Mapping[str, Any] | None) -> None:
        for i, body in enumerate((plan or {}).get("bodies", [])):
            self.say(f"Desc/sensor node: {i} {self.sensors_lower(body['sensors'])}")


def _ps_status(status: str, in_conflict: bool) -> str:
    """A body's (or like sensor's) pre-processing status; one in a fusion step's high conflict
    shows the conflict, as Figure 5a does."""
    if status != "ok":
        return _FAILURE_WORDS.get(status, status.upper())
    return _FAILURE_WORDS["high_conflict"] if in_conflict else "NO_PS_FAILURE"


def _article(words: str) -> str:
    return "an" if words[:1].lower() in "aeiou" else "a"


__all__ = ["CLASSIFICATION_BEGIN", "CLASSIFICATION_END", "EXECUTION_BEGIN", "NO_EXCEPTIONS",
           "RECOVERY_BEGIN", "RECOVERY_END", "belief_entry", "render_paper"]

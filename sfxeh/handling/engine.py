"""The exception-handling engine: SFX-EH's generate-and-test classification and case selection.

One experta ``KnowledgeEngine`` class is built per knowledge base, *before* it is instantiated
(experta collects rules from the class when the engine is created; rules added afterwards never
fire).  Its rule sets are mixins, one per step of the paper, and each step has its own band of
salience, so a step's rules fire only once no rule of an earlier step can (the agenda is the
control; there is no phase fact for every rule to join):

``SuspectRules``              identify suspect bodies of evidence
``build_hypothesis_rules``    candidate hypotheses, one rule per candidate cause of the
                              knowledge base; ``OrderingRules`` adds the diagnostics that gate
                              actively used sensors and numbers the test list
``TestRules``                 run the tests in order through the sensor modules until the
                              termination rule (``ExplainSuspectsTermination`` or
                              ``PaperTermination``) says stop
``ClassificationRules``       return to step 1, or assume an errant expectation
``build_recovery_rules``      pick a recovery case per cause (``RecoveryRules``: none matched)

A round of generate-and-test starts with a ``Round`` fact; each listed test is a ``Planned`` fact
until it has its outcome, and a ``Tested`` fact says the round's list is done.  Rules with equal
salience fire in an order experta derives from fact recency, so every place where order matters
is made explicit: steps by band, the test list by ``rank`` (declared so that recency follows it),
recovery cases by specificity then their place in the file.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, NamedTuple

from . import facts as F
from .adapter import AS, FORALL, MATCH, NOT, KnowledgeEngine, L, P, PlainDepthStrategy, Rule
from .adapter import ExpertaFact as _ExpertaFact
from .fastrete import FastEngineMixin, TypedReteMatcher
from .ehks import EHKS, HistoryEntry
from ..knowledge import FAILURE_KINDS, KnowledgeBase, RecoveryCase, SchemeCondition
from ..sensing import Finding, SensorQuery, new_runner
from ..fusion.vocabulary import CauseType, NotRun, Outcome, challenge_name, diagnostic_name
from ..fusion.world import World

# Salience bands, one per step (higher fires first).  experta's depth strategy orders the agenda
# by salience before anything else, so an activation of a later step waits, whenever it was
# created, until no rule of an earlier step can fire.
_SUSPECTS = 9_000_000
_GENERATE = 8_000_000
_ORDER = 7_000_000
_STOP = 6_100_000          # termination and the deadline, checked before every test
_BLOCK = 6_050_000         # why a test need not or cannot run
_SKIP = 6_000_000          # listed tests that are blocked
_TEST = 5_000_000
_LISTED = 4_500_000        # the round's list is done
_RETURN = 4_100_000        # back to step 1
_CLASSIFY = 4_000_000      # errant expectation
_RECOVER = 3_000_000       # recovery cases: + specificity band - place in the file
_NO_CASE = 1_000_000

OUTCOMES = tuple(word.value for word in Outcome)

#: A test of the round's one hand-off that the deadline kept from starting.
_NOT_STARTED = object()

# Why a listed test was not run (``TestRecord.not_run``): renderers read these codes, never the
# reason's words, which are only shown.
STOPPED_AT_CHANGE = NotRun.STOPPED_AT_CHANGE
EVERY_SUSPECT_EXPLAINED = NotRun.EVERY_SUSPECT_EXPLAINED
EXPLAINED = NotRun.EXPLAINED
DEADLINE = NotRun.DEADLINE
UNFIT_CORROBORATOR = NotRun.UNFIT_CORROBORATOR
UNCHECKED_CORROBORATOR = NotRun.UNCHECKED_CORROBORATOR
NOT_RUN = tuple(NotRun)


class Hypothesis(NamedTuple):
    """A candidate hypothesis of the test list: its test's name, kind (environment or
    diagnostic), why it was generated, and its target (the pre-condition or the sensor)."""

    name: str
    kind: str
    why: str
    target: str


class Generated(NamedTuple):
    """A hypothesis as generated (step 2), before ``number_tests`` lists it: its test's name,
    kind and target, its rank in the test list, why, the challenge it gates (a diagnostic of a
    corroborating sensor) and the generate-and-test round."""

    name: str
    kind: str
    target: str
    rank: tuple[int, ...]
    why: str
    gates: str
    round: int


@dataclass(frozen=True)
class TestRecord:
    index: int
    name: str
    kind: str                      # "environment" or "diagnostic"
    target: str                    # the pre-condition or the sensor
    sensors: tuple[str, ...]       # the sensors the test was about
    outcome: str
    implicated: tuple[str, ...]    # violating / malfunctioning suspects (confirmed only)
    inconclusive: tuple[str, ...]
    evidence: dict[str, Any]
    reason: str
    why: str
    round: int
    elapsed_ms: float
    #: sensors the test found violating or malfunctioning that are not suspects (a finding for
    #: the trace and the planner, not a cause)
    found: tuple[str, ...] = ()
    #: why it was not run, one of ``NOT_RUN`` ("" when it ran, even if it timed out)
    not_run: str = ""
    #: the corroborating sensor that kept it from running (``*_CORROBORATOR`` only)
    blocked_by: str = ""


@dataclass(frozen=True)
class FindingRecord:
    """What a test established about a sensor that was not a suspect when it ran.

    A confirmed violation explains only the suspects it implicates, and a corroborating sensor's
    failed diagnostic is a check of the corroborator, not a hypothesis about the failure: both
    are findings, passed to the planner, and become causes only if the sensor becomes a suspect
    (a return to step 1, or a later handling round), where the test is reused, not run again.
    """

    test: str
    type: str                      # environmental_change or sensor_malfunction
    sensor: str
    precondition: str | None
    reason: str
    round: int                     # the generate-and-test round it was found in (0: earlier)
    kind: str = ""                 # the test's kind: environment, diagnostic or selftest


@dataclass(frozen=True)
class Reuse:
    """An earlier test a round used instead of running it again: a finding reused as a cause,
    or a test listed before (before the return to step 1, or in an earlier handling round)."""

    test: str
    kind: str                      # the test's kind: environment, diagnostic or selftest
    detail: str                    # what became of it, in words, to follow the test's name
    sensor: str = ""               # the suspect a reused finding is the cause of
    outcome: str = ""              # a test listed before: its outcome ("" if not run yet)
    target: str = ""               # the pre-condition or the sensor it tests (a self-test: "")

    @property
    def text(self) -> str:
        return f"{self.test} {self.detail}"


@dataclass(frozen=True)
class CauseRecord:
    key: str
    type: str                      # environmental_change, sensor_malfunction, errant_expectation
    sensors: tuple[str, ...]
    precondition: str | None
    case: RecoveryCase | None
    schemes: tuple[str, ...]

    def condition(self, index: int) -> SchemeCondition:
        return self.case.condition(index) if self.case else SchemeCondition()


@dataclass(frozen=True)
class Classification:
    suspects: tuple[str, ...]
    suspect_rounds: tuple[tuple[str, ...], ...]
    hypotheses: tuple[Hypothesis, ...]               # in test order
    tests: tuple[TestRecord, ...]
    confirmed: tuple[str, ...]
    causes: tuple[CauseRecord, ...]
    deadline_reached: bool
    fired: tuple[str, ...] = field(default=(), repr=False)
    findings: tuple[FindingRecord, ...] = ()
    #: per generate-and-test round after the first: why the suspects widened
    widened: tuple[str, ...] = ()
    #: earlier tests a round used instead of running them again
    reused: tuple[Reuse, ...] = ()


class _Base(FastEngineMixin, KnowledgeEngine):
    """State and helpers shared by the rule mixins (no rules here)."""

    __strategy__ = PlainDepthStrategy
    __matcher__ = TypedReteMatcher
    kb: KnowledgeBase

    #: The fact classes a rule matches or the engine scans (build_engine_class), and whether
    #: only the EHKS facts of those classes are declared (off: every fact of the frame).
    _matched: frozenset[type] = frozenset()
    _only_matched: bool = True
    #: Whether a round's remaining diagnostics go to the runner in one hand-off
    #: (_hand_over_diagnostics); off, each test is a hand-off of its own.
    _round_hand_off: bool = True

    def __init__(self) -> None:
        super().__init__()
        # One runner per engine: a slow test of one perceptual process never queues another's.
        self._runner = new_runner()  # a thread or a worker process, as the isolation setting says
        weakref.finalize(self, self._runner.close)  # the runner's thread ends with its engine
        self._runner.warm()  # a worker process's start-up is not charged to the first deadline
        self._begin(None, World(), float("inf"))

    def _begin(self, ehks: EHKS | None, world: World, deadline_at: float,
               remembered: tuple[str, ...] = ()) -> None:
        self._remembered = remembered
        self._ehks = ehks
        self._world = world
        self._deadline_at = deadline_at
        self._plan_sensors: frozenset[str] = frozenset(ehks.plan.sensors) if ehks else frozenset()
        self._precondition_order: dict[str, int] = (
            {p.id: i for i, p in enumerate(ehks.preconditions)} if ehks else {})
        self._kinds: tuple[str, ...] = (
            tuple(dict.fromkeys(kind for kind, _ in ehks.errors)) if ehks else ())
        # The hypotheses generated so far, in the order generated (number_tests lists them).
        self._hypotheses: list[Generated] = []
        # Per pre-condition: (sensor, place) of each sensor its challenge uses actively that has
        # a diagnostic, which runs before the challenge.
        self._gated: dict[str, tuple[tuple[str, int], ...]] = {} if ehks is None else {
            pre.id: tuple((user, j) for j, user in enumerate(pre.uses)
                          if self.kb.sensors[user].type in self.kb.diagnostics)
            for pre in ehks.preconditions if pre.uses}
        #: the BodyOfEvidence facts of the EHKS in its order, declared or not (``_bodies``)
        self._body_facts: list[Any] = []
        #: sensors some challenge of the EHKS uses actively: a Faulty fact on any other sensor
        #: matches no rule (``_declares``)
        self._active_users: frozenset[str] = frozenset(
            u for pre in ehks.preconditions for u in pre.uses) if ehks else frozenset()
        self._tests: list[TestRecord] = []
        # The ordered test list: index -> (name, kind, target, why, round).
        self._pending: dict[int, tuple[str, str, str, str, int]] = {}
        self._suspects: dict[str, int] = {}
        #: the Suspect facts in the order suspected, declared or not (the hypothesis rules)
        self._suspect_facts: list[Any] = []
        #: per suspect, the causes that may explain it: those the knowledge base lists for the
        #: failure kinds under which step 1's own rule suspects its body (none for a body
        #: suspected on a return to step 1: it took no part in the failure)
        self._explains: dict[str, frozenset[str]] = {}
        self._causes: dict[str, dict[str, Any]] = {}
        self._chosen: dict[str, int] = {}
        self._deadline_reached = False
        self._planned: dict[int, Any] = {}   # index -> its Planned fact, while not yet run
        # index -> (query, budget, answer, timed_out, elapsed ms) of a listed test that ran in
        # the round's one hand-off (_hand_over_diagnostics), until the engine takes it
        self._ahead: dict[int, tuple[SensorQuery, float, Any, bool, float]] = {}
        self._brought: set[str] = set()  # pre-conditions some suspect depends on
        self._fired: list[str] = []
        self._findings: list[FindingRecord] = []
        self._widened: list[str] = []
        self._reused: list[Reuse] = []
        self._explained: list[FindingRecord] = []   # findings that became causes (reused)
        # Findings of earlier handling rounds (the EHKS history), by sensor.
        for entry in (ehks.history if ehks else ()):
            for sensor in entry.found:
                self._findings.append(_finding_of(entry, sensor))

    # -- helpers called from rules --------------------------------------------------------------

    def _note(self, rule: str) -> None:
        self._fired.append(rule)

    def _hypothesize_challenge(self, p: str, rank: tuple[int, ...], round_: int, why: str
                               ) -> None:
        """Generate the challenge of pre-condition ``p`` and, before it, the diagnostic of each
        sensor its challenge uses actively that has one: "a sensor used actively must be checked
        out by a sensor diagnostic function first" (section 3.2.1).

        Hypotheses are the engine's own list, read by ``number_tests`` alone, not facts: each
        was a pass through the network that no rule but the gating one matched, and that rule
        fired once per (challenge, corroborating sensor) pair to do what this loop does."""
        self._hypotheses.append(Generated(challenge_name(p), "environment", p, rank, why, "",
                                          round_))
        for user, j in self._gated.get(p, ()):
            self._note("diagnose_corroborating_sensor")
            self._hypotheses.append(Generated(
                diagnostic_name(user), "diagnostic", user, (rank[0], rank[1], 0, j),
                f"{user} is used actively by the {p} challenge, so its diagnostic runs before it",
                challenge_name(p), round_))

    def _suspect(self, body: Any, round_: int) -> None:
        """Suspect the body of evidence ``body`` (a ``BodyOfEvidence`` fact) in round ``round_``.

        A suspect gets the hypotheses of its own failure kinds (the partial causal model is per
        kind); a body that no error names (a return to step 1) is suspected under the kinds of
        the exception.  A finding an earlier test made on the sensor now implicates a suspect:
        it is reused as that suspect's confirmed cause, not run again.
        """
        sensor = body["sensor"]
        self._suspects.setdefault(sensor, round_)
        self._explains.setdefault(sensor, frozenset(
            cause for kind in body["kinds"] for cause in self.kb.hypotheses.get(kind, ())))
        kinds = body["kinds"] or self._kinds
        unchallenged: tuple[str, ...] = ()
        # Only a suspect whose own kinds hypothesize an environmental change brings challenges
        # (another one, suspected under other kinds, must not take them from it).
        if any("environmental_change" in self.kb.hypotheses.get(k, ()) for k in kinds):
            brought = self._brought
            unchallenged = tuple(p for p in body["preconditions"] if p not in brought)
            brought.update(unchallenged)
        suspect = F.Suspect(sensor=sensor, round=round_, index=body["index"],
                            has_diagnostic=body["has_diagnostic"],
                            preconditions=body["preconditions"], unchallenged=unchallenged,
                            kinds=kinds)
        self._suspect_facts.append(suspect)
        if self._declares(suspect):  # the hypothesis rules read the list; termination, facts
            self.declare(suspect)
        if self._findings:  # usually none: a conflict suspects every body in one firing
            for finding in self._findings:
                if finding.sensor == sensor and finding not in self._explained \
                        and self._may_explain(sensor, finding.type):
                    self._reuse(finding, round_)

    def _may_explain(self, sensor: str, cause: str) -> bool:
        """Whether a confirmed ``cause`` (environmental_change, sensor_malfunction) on ``sensor``
        is a cause of this failure: only on a suspect whose body step 1's own rule names for a
        failure kind that lists it (the failed body for missing data and high uncertainty, the
        conflicting bodies for high conflict).  Anywhere else it is a finding."""
        return cause in self._explains.get(sensor, ())

    def _reuse(self, finding: FindingRecord, round_: int) -> None:
        when = ("before the return to step 1" if finding.round else
                "in an earlier handling round")
        what = (f"violating {finding.precondition}" if finding.precondition
                else "malfunctioning")
        self._reused.append(Reuse(
            finding.test, finding.kind, f"found {finding.sensor} {what} {when}, when it was not a "
            "suspect: that finding is its cause now, not run again", sensor=finding.sensor,
            target=(finding.precondition or "") if finding.kind == "environment"
            else finding.sensor if finding.kind == "diagnostic" else ""))
        self._explained.append(finding)
        if finding.type == "environmental_change":
            assert finding.precondition is not None
            self.declare(F.Explained(sensor=finding.sensor))
            self._add_cause(f"environmental_change:{finding.precondition}",
                            "environmental_change", (finding.sensor,), finding.precondition)
        else:
            self._add_cause(f"sensor_malfunction:{finding.sensor}", "sensor_malfunction",
                            (finding.sensor,), "", finding.sensor)

    def _bodies(self, unsuspected: bool = False) -> list[Any]:
        """The BodyOfEvidence facts in the EHKS's order (only those not yet suspected): the
        engine's own list of them, which holds those not declared too (``_declares``)."""
        if not unsuspected:
            return list(self._body_facts)
        suspects = self._suspects
        return [f for f in self._body_facts if f["sensor"] not in suspects]

    def _declares(self, fact: Any) -> bool:
        """Whether ``fact`` is declared: with ``_only_matched``, only a fact some rule can
        match.  A class no rule names is not (``matched_fact_classes``); nor a body of evidence
        whose data showed no failure (the one rule on bodies, ``suspect_failed_body``, matches
        a failed body only; the engine reads every body from its own list, ``_bodies``); nor a
        Faulty fact on a sensor no challenge uses actively (the one rule on Faulty facts,
        ``challenge_without_corroboration``, joins them with an ActiveUse of the same sensor,
        and ActiveUse facts come from the EHKS alone).  Each was a pass through the network
        that no rule matched."""
        if not self._only_matched:
            return True
        kind = type(fact)
        if kind not in self._matched:
            return False
        if kind is F.BodyOfEvidence:
            return fact["status"] != "ok"
        if kind is F.Faulty:
            return fact["sensor"] in self._active_users
        return True

    def _faulty(self, sensor: str, reason: str) -> None:
        """``sensor`` is not fit to corroborate a challenge (declared if one uses it)."""
        fact = F.Faulty(sensor=sensor, reason=reason)
        if self._declares(fact):
            self.declare(fact)

    def _not_run(self, planned: Any, outcome: str, sensors: tuple[str, ...], reason: str,
                 code: str, by: str = "") -> None:
        """The listed test ``planned`` is blocked: recorded with ``outcome`` for ``reason``
        (``code``), not run."""
        if planned["kind"] == "diagnostic":  # a diagnostic not run checks no corroborator out
            self._faulty(planned["target"], F.DIAGNOSTIC_FAILED[Outcome.SKIPPED])
        self._record(planned["index"], outcome, sensors, (), (), {}, reason, 0.0, not_run=code,
                     blocked_by=by)
        self._done(planned)

    def _done(self, planned: Any) -> None:
        """The listed test ``planned`` has its outcome: take it off the list."""
        del self._planned[planned["index"]]
        self.retract(planned)

    def _stop_testing(self, reason: str, code: str) -> None:
        """Record every listed test not run yet as skipped for ``reason`` (``code``), and end the
        list."""
        for index in sorted(self._planned):
            self._record(index, "skipped", (), (), (), {}, reason, 0.0, not_run=code)
            self.retract(self._planned.pop(index))

    def _add_cause(self, key: str, type_: str, sensors: tuple[str, ...], precondition: str,
                   sensor: str = "") -> None:
        entry = self._causes.get(key)
        if entry is None:
            self._causes[key] = {"type": type_, "sensors": list(sensors),
                                 "precondition": precondition or None}
            sensor_type = self.kb.sensors[sensor].type if sensor else ""
            self.declare(F.Cause(key=key, type=type_, precondition=precondition, sensor=sensor,
                                 sensor_type=sensor_type))
        else:
            entry["sensors"].extend(s for s in sensors if s not in entry["sensors"])

    def _run_test(self, planned: Any) -> None:
        index, kind, target = planned["index"], planned["kind"], planned["target"]
        # a test of the round's one hand-off started (or not) when the thread reached it
        ahead = self._ahead.pop(index, None)
        now = time.monotonic()
        if ahead is None and now < self._deadline_at and self._round_hand_off \
                and kind == "diagnostic":
            self._hand_over_diagnostics(index)
            ahead = self._ahead.pop(index, None)
        if ahead is None and now >= self._deadline_at or \
                ahead is not None and ahead[2] is _NOT_STARTED:
            self._deadline_reached = True
            self._record(index, "skipped", (), (), (), {}, "the handling deadline was reached", 0.0,
                         not_run=DEADLINE)
            self._done(planned)
            self.declare(F.DeadlineReached())
            return
        if ahead is not None:
            query, budget, finding, timed_out, elapsed = ahead
        else:
            function, query, budget = build_query(self.kb, self._world, kind, target,
                                                  self._plan_sensors)
            budget = min(budget, max(self._deadline_at - now, 0.0))
            started = time.perf_counter()
            finding, timed_out = self._runner.run(function, query, budget)
            elapsed = (time.perf_counter() - started) * 1000.0
        if timed_out or finding is None:
            self._record(index, "timeout", query.sensors, (), (), {}, no_answer(budget), elapsed)
            if kind == "diagnostic":
                self._faulty(target, F.DIAGNOSTIC_FAILED["timeout"])
        elif kind == "environment":
            self._environment_outcome(index, target, query, finding, elapsed)
        else:
            self._diagnostic_outcome(index, target, query, finding, elapsed)
        self._done(planned)

    def _hand_over_diagnostics(self, index: int) -> None:
        """Run the round's remaining diagnostics in one hand-off to the runner, when nothing
        their outcomes lead to can keep one of them from running (then each is run exactly as
        it would be alone, in the same order, within its own budget and the deadline).

        Once no environmental challenge of the round is left to run, a listed diagnostic is
        kept from running only by a confirmed change explaining its suspect (``Explained``,
        declared by challenges and by findings reused as a suspect is suspected), by a
        termination rule (which needs a confirmed change) or by the deadline; a diagnostic's
        outcome declares none of these (``Faulty`` blocks challenges only, its causes are
        malfunctions).  So the outcomes of the diagnostics still listed change nothing about
        which of them run, and one hand-off serves them all instead of one each (the thread's
        two wake-ups per test: benchmarks/README.md, "Handler latency"); the engine then takes
        their outcomes one by one, as if each had just run.  A blocked one was already taken
        off the list (blocking fires before the next test)."""
        planned = self._planned
        run_many = getattr(self._runner, "run_many", None)
        if run_many is None or index != min(planned) \
                or any(p["kind"] != "diagnostic" for p in planned.values()):
            return
        order = sorted(planned)
        if len(order) < 2:
            return
        calls = []
        for number in order:
            function, query, budget = build_query(self.kb, self._world, "diagnostic",
                                                  planned[number]["target"], self._plan_sensors)
            calls.append((function, query, budget, Finding))
        seconds: list[float] = []
        began = time.monotonic()
        answers = run_many(calls, self._deadline_at, seconds)
        for position, number in enumerate(order):
            _, query, budget, _ = calls[position]
            if position < len(answers):
                finding, timed_out = answers[position]
                elapsed = seconds[position] if position < len(seconds) else 0.0
                # its budget as the deadline left it when it started (a timeout's reason)
                budget = min(budget, max(self._deadline_at - began, 0.0))
                self._ahead[number] = (query, budget, finding, timed_out, elapsed * 1000.0)
                began += elapsed
            else:
                self._ahead[number] = (query, budget, _NOT_STARTED, False, 0.0)
                break

    def _environment_outcome(self, index: int, target: str, query: SensorQuery, finding: Finding,
                             elapsed: float) -> None:
        outcome, reason, violators = challenge_outcome(query, finding)
        explains = [s for s in violators
                    if self._may_explain(s, CauseType.ENVIRONMENTAL_CHANGE)]
        implicated = tuple(explains) if outcome == "confirmed" else ()
        found = tuple(s for s in violators if s not in explains) if outcome == "confirmed" else ()
        if found:
            # A violation explains only the suspects it implicates (it is a finding otherwise).
            reason = (f"{reason}; {', '.join(found)} {'is' if len(found) == 1 else 'are'} not "
                      "a suspect whose failure an environmental change would explain: recorded "
                      "as a finding")
            if not implicated:
                outcome = "denied"
                reason = f"no suspect violates {target}: {reason}"
        inconclusive = tuple(s for s in query.sensors if s in finding.inconclusive)
        self._record(index, outcome, query.sensors, implicated, inconclusive,
                     dict(finding.evidence), reason, elapsed, found)
        for sensor in found:
            self._findings.append(FindingRecord(
                self._pending[index][0], "environmental_change", sensor, target, finding.reason,
                self._pending[index][4], "environment"))
        if implicated:
            for sensor in implicated:
                self.declare(F.Explained(sensor=sensor))
            self._add_cause(f"environmental_change:{target}", "environmental_change", implicated,
                            target)

    def _diagnostic_outcome(self, index: int, target: str, query: SensorQuery, finding: Finding,
                            elapsed: float) -> None:
        outcome = finding.outcome
        suspect = self._may_explain(target, CauseType.SENSOR_MALFUNCTION)
        found = (target,) if outcome == "confirmed" and not suspect else ()
        reason = finding.reason
        if found:
            why = ("it was checked because a challenge uses it actively"
                   if target not in self._suspects else "its body took no part in the failure "
                   "a malfunction would explain")
            reason = (f"{reason}; {target} is not a suspect whose failure a malfunction would "
                      f"explain ({why}): recorded as a finding, not a cause")
        self._record(index, outcome, query.sensors,
                     (target,) if outcome == "confirmed" and suspect else (),
                     tuple(finding.inconclusive), dict(finding.evidence), reason, elapsed, found)
        # A denial is only recorded: no rule matches a healthy sensor, and a fact no rule
        # matches costs a declaration for nothing.
        if not fit_to_corroborate(outcome):
            self._faulty(target, F.DIAGNOSTIC_FAILED[outcome])
        if outcome == "confirmed":
            if suspect:
                self._add_cause(f"sensor_malfunction:{target}", "sensor_malfunction", (target,),
                                "", target)
            else:
                self._findings.append(FindingRecord(
                    self._pending[index][0], "sensor_malfunction", target, None, finding.reason,
                    self._pending[index][4], "diagnostic"))

    def _record(self, index: int, outcome: str, sensors: tuple[str, ...],
                implicated: tuple[str, ...], inconclusive: tuple[str, ...],
                evidence: dict[str, Any], reason: str, elapsed: float,
                found: tuple[str, ...] = (), not_run: str = "", blocked_by: str = "") -> None:
        name, kind, target, why, round_ = self._pending[index]
        self._tests.append(TestRecord(
            index=index, name=name, kind=kind, target=target,
            sensors=sensors or self._default_sensors(kind, target), outcome=outcome,
            implicated=implicated, inconclusive=inconclusive, evidence=evidence, reason=reason,
            why=why, round=round_, elapsed_ms=round(elapsed, 3), found=found, not_run=not_run,
            blocked_by=blocked_by,
        ))

    def _default_sensors(self, kind: str, target: str) -> tuple[str, ...]:
        if kind == "diagnostic":
            return (target,)
        pre = self.kb.preconditions[target]
        return tuple(s for s in pre.sensors if s in self._plan_sensors)


def challenge_outcome(query: SensorQuery, finding: Finding) -> tuple[str, str, tuple[str, ...]]:
    """A challenge's outcome and reason from its sensor module's answer, and the challenged
    sensors it found violating: a change confirmed on none of them is an error, not a finding.
    In classification and in recovery's check of a sensor before it joins the plan alike."""
    violators = tuple(s for s in query.sensors if s in finding.sensors)
    if finding.outcome == "confirmed" and not violators:
        return "error", (f"confirmed a change but named none of the challenged sensors "
                         f"{list(query.sensors)}: {finding.reason}"), ()
    return finding.outcome, finding.reason, violators


def no_answer(budget: float) -> str:
    """Why a test timed out."""
    return f"no answer within its budget of {budget:.3f} s"


#: How a corroborating sensor with no diagnostic for its type was checked (``corroborator_check``).
FIT, SELFTEST_FAILED, UNCHECKED = "fit", "selftest_failed", "unchecked"


def fit_to_corroborate(outcome: str) -> bool:
    """Whether a sensor whose diagnostic had ``outcome`` may be used actively to corroborate a
    challenge: only when the diagnostic denied a malfunction (a sensor used actively "must be
    checked out by a sensor diagnostic function first", section 3.2.1; inconclusive, an error, a
    timeout or a test not run did not check it out).  The one rule for classification and for
    recovery's checks (``unfit_corroborator``)."""
    return outcome == Outcome.DENIED


def corroborator_check(selftest: str) -> tuple[str, str]:
    """Whether a sensor with no diagnostic for its type may corroborate a challenge, from its
    on-board self-test outcome (``pass``, ``fail``; "" when it has none): ``(FIT, "")``, else
    the verdict and why, in words to follow the sensor's name.  A sensor used actively may only
    be relied on when it can be checked; with neither a diagnostic nor a self-test outcome the
    challenge is never silently corroborated.  The one rule for classification (the engine's
    ``check_corroborator_without_diagnostic``) and recovery (a backup's challenge)."""
    if selftest == "pass":
        return FIT, ""
    if selftest == "fail":
        return SELFTEST_FAILED, "failed its on-board self-test"
    return UNCHECKED, ("cannot be checked (no diagnostic for its type and no on-board self-test "
                       "outcome)")


def _finding_of(entry: HistoryEntry, sensor: str) -> FindingRecord:
    """A finding an earlier handling round's test made on ``sensor`` (round 0: earlier)."""
    if entry.kind == "environment":
        return FindingRecord(entry.name, "environmental_change", sensor, entry.target,
                             entry.reason, 0, "environment")
    return FindingRecord(entry.name, "sensor_malfunction", sensor, None, entry.reason, 0,
                         entry.kind)


def build_query(kb: KnowledgeBase, world: World, kind: str, target: str,
                plan_sensors: Iterable[str]) -> tuple[Callable[[SensorQuery], Finding],
                                                      SensorQuery, float]:
    """The sensor-module function, its query (the data of the sensors it concerns, with their
    validity and history) and its time budget for one test."""
    in_plan = plan_sensors if isinstance(plan_sensors, (set, frozenset)) else set(plan_sensors)
    if kind == "environment":
        pre = kb.preconditions[target]
        sensors = tuple(s for s in pre.sensors if s in in_plan)
        params = {"expected": {s: pre.expected[s] for s in sensors}, **pre.params}
        involved = sensors + pre.uses
        function, budget, uses = pre.function, pre.budget, pre.uses
    else:
        diagnostic = kb.diagnostic_for(target)
        if diagnostic is None:
            raise KeyError(f"sensor {target!r} has no diagnostic")
        sensors = (target,)
        params = dict(diagnostic.params)
        involved = sensors
        function, budget, uses = diagnostic.function, kb.budget_of_diagnostic(target), ()
    query = SensorQuery(sensors=sensors, params=params, **world.data_of(involved),
                        bits=kb.bits, types=kb.types, uses=uses)
    return function, query, budget


# -- the rule sets ---------------------------------------------------------------------------------


class SuspectRules:
    """Step 1: identify suspect bodies of evidence.

    The rules bind the body's fact whole rather than each field it copies: in experta every
    field constraint is a node of the alpha network that copies each token passing through.
    """

    @Rule(AS.body << F.BodyOfEvidence(status=~L("ok")), salience=_SUSPECTS)
    def suspect_failed_body(self: _Base, body: Any) -> None:
        """Missing or uncertain data: the body that reported it is the suspect."""
        self._note("suspect_failed_body")
        self._suspect(body, 1)

    @Rule(F.FailureKind(kind="high_conflict"), F.FailureStep(step="fusion"), salience=_SUSPECTS)
    def suspect_every_body_on_conflict(self: _Base) -> None:
        """High conflict in fusion: the culprit is not apparent, so every body is suspect (a
        conflict within one set of like sensors suspects that set, by its sensors' status).

        One firing suspects them all, in the EHKS's order: a firing per body cost experta's
        agenda and run loop a hundred times over on a hundred-body plan.
        """
        self._note("suspect_every_body_on_conflict")
        for body in self._bodies():
            self._suspect(body, 1)


class OrderingRules:
    """Step 2, the order: environmental challenges first, diagnostics gate active sensors."""

    @Rule(F.Round(number=MATCH.r), salience=_ORDER)
    def number_tests(self: _Base, r: int) -> None:
        """Sort this round's hypotheses by rank into the test list, leaving out tests already run
        in this exception (the EHKS history) or listed in an earlier round."""
        self._note("number_tests")
        listed = {entry[0]: (entry[4], "") for entry in self._pending.values()}
        if self._ehks is not None:
            for entry in self._ehks.history:
                listed[entry.name] = (0, entry.outcome)
        best: dict[str, Generated] = {}
        reused: dict[str, tuple[int, str]] = {}
        kinds: dict[str, tuple[str, str]] = {}  # name -> (kind, target)
        for fact in self._hypotheses:
            if fact.name in listed:
                if fact.round == r:  # generated for this round's suspects, already listed
                    reused[fact.name] = listed[fact.name]
                    kinds[fact.name] = (fact.kind, fact.target)
                continue
            seen = best.get(fact.name)
            if seen is None or fact.rank < seen.rank:
                best[fact.name] = fact
        if r > 1 or any(when == 0 for when, _ in reused.values()):
            outcomes = {t.name: t.outcome for t in self._tests}
            for name, (when, outcome) in sorted(reused.items()):
                if when == r or any(f.test == name for f in self._explained):
                    continue  # a reused finding has its own line
                where = ("it ran in an earlier handling round" if when == 0
                         else "it was listed before the return to step 1")
                outcome = outcome or outcomes.get(name, "")
                self._reused.append(Reuse(
                    name, kinds[name][0], f"not run again: {where} ({outcome or 'not run yet'})",
                    outcome=outcome, target=kinds[name][1]))
        start = len(self._pending)
        remembered = set(self._remembered)
        preferred = remembered | {n for n, f in best.items() if f.gates in remembered}

        def key(fact: Generated) -> tuple[Any, ...]:
            # Learning reorders within the environmental challenges (with the diagnostics that
            # gate them) and within the diagnostics, never across: the paper's termination
            # rule depends on challenges coming first.
            return (fact.rank[0], fact.name not in preferred, fact.rank, fact.name)

        ordered = sorted(best.values(), key=key)
        for offset, fact in enumerate(ordered):
            why = fact.why
            if fact.name in preferred:
                group = "challenges" if fact.rank[0] == 0 else "diagnostics"
                why += (f"; moved first among the {group}: the case library remembers this "
                        "cause for the same failure signature")
            self._pending[start + offset] = (fact.name, fact.kind, fact.target, why, r)
        # Declared last test first: the depth strategy fires the newest activation of equal
        # salience first, so run_next_test takes the list in order.
        for offset in range(len(ordered) - 1, -1, -1):
            fact = ordered[offset]
            self._planned[start + offset] = self.declare(F.Planned(
                index=start + offset, name=fact.name, kind=fact.kind, target=fact.target))

    @Rule(F.Round(number=MATCH.r), NOT(F.Cause()), NOT(F.DeadlineReached()), salience=_LISTED)
    def list_done(self: _Base, r: int) -> None:
        """No test of this round's list is left to run (all ran, were skipped or stopped) and
        nothing is confirmed: the rules that read ``Tested`` (back to step 1, the errant
        expectation) fire only then, and a cause is never retracted, so with a cause or the
        deadline reached the fact would match no rule (the firing and the fact, for nothing)."""
        self._note("list_done")
        self.declare(F.Tested(round=r))


class TestRules:
    """Step 3: run the tests in the order of the list, through the sensor modules.

    A listed test is a ``Planned`` fact until it has its outcome.  What keeps a test from running
    is a ``Blocked`` fact, derived as soon as its cause appears (a confirmed change explaining
    the sensor, a failed diagnostic of a corroborating sensor), so a blocked test never runs.
    The list is joined with one kind of fact, on the test's name: each listed test costs a few
    Rete nodes, not a branch per reason it could be blocked.
    """

    @Rule(F.Explained(sensor=MATCH.s),
          AS.planned << F.Planned(kind="diagnostic", target=MATCH.s), salience=_BLOCK)
    def skip_explained_diagnostic(self: _Base, s: str, planned: Any) -> None:
        """A confirmed environmental change already explains this suspect: its listed
        diagnostic is not run.  The rule joins the explanation with the listed diagnostic
        itself (a Blocked fact for blocked_test_not_run was a declaration and a firing more,
        and one for nothing where no diagnostic of the sensor was left to run)."""
        self._note("skip_explained_diagnostic")
        self._not_run(planned, "skipped", (s,),
                      f"{s} is explained by a confirmed environmental change", EXPLAINED)

    @Rule(F.ActiveUse(precondition=MATCH.p, sensor=MATCH.u), F.Faulty(sensor=MATCH.u, reason=MATCH.why),
          salience=_BLOCK)
    def challenge_without_corroboration(self: _Base, p: str, u: str, why: str) -> None:
        """A corroborating sensor is not fit: the challenge cannot confirm anything."""
        self._note("challenge_without_corroboration")
        self.declare(F.Blocked(name=challenge_name(p), outcome="inconclusive", sensors=(),
                               reason=f"corroborating sensor {u} is not fit to corroborate "
                                      f"({why}), so the {p} challenge cannot be trusted",
                               code=UNFIT_CORROBORATOR, by=u))

    @Rule(AS.use << F.ActiveUse(has_diagnostic=False), salience=_BLOCK)
    def check_corroborator_without_diagnostic(self: _Base, use: Any) -> None:
        """A sensor used actively with no diagnostic for its type: its on-board self-test is
        the check (``corroborator_check``)."""
        self._note("check_corroborator_without_diagnostic")
        p, u = use["precondition"], use["sensor"]
        verdict, why = corroborator_check(use["selftest"])
        if verdict == SELFTEST_FAILED:
            self._findings.append(FindingRecord(f"selftest:{u}", "sensor_malfunction", u, None,
                                                "its on-board self-test failed", 0, "selftest"))
            self._faulty(u, "its on-board self-test failed")
        elif verdict == UNCHECKED:
            self.declare(F.Blocked(
                name=challenge_name(p), outcome="inconclusive", sensors=(),
                reason=f"corroborating sensor {u} {why}, so the {p} challenge cannot rely on it",
                code=UNCHECKED_CORROBORATOR, by=u))

    @Rule(AS.planned << F.Planned(name=MATCH.n), AS.blocked << F.Blocked(name=MATCH.n),
          salience=_SKIP)
    def blocked_test_not_run(self: _Base, planned: Any, blocked: Any) -> None:
        self._note("blocked_test_not_run")
        self._not_run(planned, blocked["outcome"], blocked["sensors"], blocked["reason"],
                      blocked["code"], blocked["by"])

    @Rule(AS.planned << F.Planned(), salience=_TEST)
    def run_next_test(self: _Base, planned: Any) -> None:
        self._note("run_next_test")
        self._run_test(planned)

    @Rule(F.DeadlineReached(), salience=_STOP + 10)
    def stop_at_deadline(self: _Base) -> None:
        """Out of time: decide with what has been confirmed so far."""
        self._note("stop_at_deadline")
        self._deadline_reached = True
        self._stop_testing("not run: the handling deadline was reached", DEADLINE)


class ExplainSuspectsTermination:
    """sfxeh's termination: stop early only when confirmed changes explain every suspect.

    The paper stops at the first confirmed environmental change and so missed an independent
    ultrasonics malfunction (section 4.3); here the diagnostics of unexplained suspects still run.
    """

    @Rule(F.Cause(type="environmental_change"),
          FORALL(F.Suspect(sensor=MATCH.s), F.Explained(sensor=MATCH.s)), salience=_STOP)
    def stop_when_changes_explain_every_suspect(self: _Base) -> None:
        """A confirmed change is a Cause of type environmental_change (declared with the
        Explained facts of its test's outcome)."""
        self._note("stop_when_changes_explain_every_suspect")
        self._stop_testing("not run: the confirmed environmental changes explain every suspect",
                           EVERY_SUSPECT_EXPLAINED)


class PaperTermination:
    """The paper's termination: stop as soon as an environmental change is confirmed."""

    @Rule(F.Cause(type="environmental_change"), salience=_STOP)
    def stop_at_first_environmental_change(self: _Base) -> None:
        self._note("stop_at_first_environmental_change")
        self._stop_testing("not run: testing stops at a confirmed environmental change "
                           "(paper's rule)", STOPPED_AT_CHANGE)


class ClassificationRules:
    """Step 4: a confirmed cause ends classification; otherwise back to step 1, then the planner."""

    @Rule(AS.tested << F.Tested(round=1), NOT(F.Cause()), NOT(F.DeadlineReached()),
          salience=_RETURN)
    def return_to_step_one(self: _Base, tested: Any) -> None:
        """Nothing confirmed among the first suspects: every other body becomes a suspect.

        The bodies not yet suspected are found by one scan of the facts, not by a rule joining
        every body with every suspect (experta's nested-loop join would grow with the square of the
        plan); with none left, the errant-expectation rule below decides.
        """
        others = self._bodies(unsuspected=True)
        if not others:
            return
        self._note("return_to_step_one")
        self.retract(tested)  # round 1 no longer decides: the errant expectation waits for round 2
        first = [s for s, r in self._suspects.items() if r == 1]
        self._widened.append(
            f"round 2: no test confirmed a cause among the suspects {', '.join(first)}, so "
            f"(step 4: return to step 1) every other body of evidence becomes a suspect: "
            f"{', '.join(b['sensor'] for b in others)}")
        for body in others:
            self._suspect(body, 2)
        self.declare(F.Round(number=2))

    @Rule(F.Tested(), NOT(F.Cause()), NOT(F.DeadlineReached()), salience=_CLASSIFY)
    def assume_errant_expectation(self: _Base) -> None:
        """No cause found: assume the planner's expectation was wrong (assumption 5)."""
        self._note("assume_errant_expectation")
        self._add_cause("errant_expectation", "errant_expectation", (), "")


class RecoveryRules:
    """A cause with no matching recovery case goes to the planner."""

    @Rule(F.Cause(key=MATCH.k), NOT(F.Chosen(key=MATCH.k)), salience=_NO_CASE)
    def no_recovery_case(self: _Base, k: str) -> None:
        self._note("no_recovery_case")
        self._chosen[k] = -1
        self.declare(F.Chosen(key=k, case=-1))


# -- rules built from the knowledge base -----------------------------------------------------------


def _under_any(kinds: tuple[str, ...]) -> Callable[[tuple[str, ...]], bool]:
    """The test "suspected under one of ``kinds``" on a suspect's ``kinds``."""

    wanted = frozenset(kinds)

    def test(suspected_under: tuple[str, ...]) -> bool:
        return not wanted.isdisjoint(suspected_under)

    test.__name__ = f"under_any_of_{'_'.join(kinds)}"
    return test


def _any_kinds(suspected_under: tuple[str, ...]) -> bool:
    """The test of a cause listed for every failure kind: any suspect passes."""
    return True


def build_hypothesis_rules(kb: KnowledgeBase) -> type:
    """Step 2, generation: one rule per candidate cause of hypotheses.yaml, for the failure kinds
    that list it; a suspect gets one hypothesis per such kind it is suspected under.

    Each rule fires once per generate-and-test round (its ``Round`` fact, which every suspect
    of the round precedes: suspecting is a step of higher salience) and generates the cause's
    hypotheses for each of the round's suspects in turn, as ``suspect_every_body_on_conflict``
    suspects every body in one firing: a firing per suspect cost experta's agenda and run loop
    as many times over (and every Suspect fact a pass through each rule's alpha tests), for
    what the loop does.  A rule that generates nothing is not noted as fired.
    """
    namespace: dict[str, Any] = {"__doc__": "Candidate hypotheses from the knowledge base."}
    kinds_of: dict[str, list[str]] = {}
    for kind in FAILURE_KINDS:
        for cause in kb.hypotheses.get(kind, ()):
            kinds_of.setdefault(cause, []).append(kind)
    for cause, listed in kinds_of.items():
        kinds = tuple(listed)
        # A cause listed for every failure kind needs no test of the suspect's kinds (they are
        # failure kinds).
        under = _any_kinds if set(kinds) >= set(FAILURE_KINDS) else _under_any(kinds)
        if cause == "environmental_change":
            @Rule(F.Round(number=MATCH.r), salience=_GENERATE)
            def challenge(self: _Base, r: int, _kinds: tuple[str, ...] = kinds,
                          _under: Callable[[tuple[str, ...]], bool] = under) -> None:
                """A challenge of each pre-condition a suspect of the round brings (one that
                depends on none, or only on those of earlier suspects, brings none)."""
                order = self._precondition_order
                generated = False
                for suspect in self._suspect_facts:
                    if suspect["round"] != r or not suspect["unchallenged"] \
                            or not _under(suspect["kinds"]):
                        continue
                    generated = True
                    for kind in _kinds:
                        if kind not in suspect["kinds"]:
                            continue
                        for p in suspect["unchallenged"]:
                            self._hypothesize_challenge(p, (0, order[p], 1), r,
                                                        f"{kind}: suspects depend on "
                                                        f"pre-condition {p}; environmental "
                                                        "challenges are tested first")
                if generated:
                    self._note("hypothesize_environmental_change")

            challenge.__name__ = "hypothesize_environmental_change"
            namespace[challenge.__name__] = challenge
        else:
            @Rule(F.Round(number=MATCH.r), salience=_GENERATE)
            def diagnose(self: _Base, r: int, _kinds: tuple[str, ...] = kinds,
                         _under: Callable[[tuple[str, ...]], bool] = under) -> None:
                """The diagnostic of each suspect of the round that has one."""
                generated = False
                for suspect in self._suspect_facts:
                    if suspect["round"] != r or not suspect["has_diagnostic"] \
                            or not _under(suspect["kinds"]):
                        continue
                    generated = True
                    s, i = suspect["sensor"], suspect["index"]
                    for kind in _kinds:
                        if kind in suspect["kinds"]:
                            self._hypotheses.append(Generated(
                                diagnostic_name(s), "diagnostic", s, (1, i),
                                f"{kind}: {s} is a suspect; its diagnostic follows the "
                                "environmental challenges", "", r))
                if generated:
                    self._note("hypothesize_sensor_malfunction")

            diagnose.__name__ = "hypothesize_sensor_malfunction"
            namespace[diagnose.__name__] = diagnose
    return type("HypothesisRules", (), namespace)


def build_recovery_rules(kb: KnowledgeBase) -> type:
    """The cache of recovery cases: one rule per case, the most specific case first, then the
    first in the file."""
    namespace: dict[str, Any] = {"__doc__": "Recovery cases from recovery.yaml."}
    spread = len(kb.cases) + 1
    if _RECOVER + spread * 5 >= _CLASSIFY:  # specificity is at most 4
        raise RuntimeError(f"{len(kb.cases)} recovery cases do not fit the recovery salience band")
    for index, case in enumerate(kb.cases):
        constraints: dict[str, Any] = {"key": MATCH.k, "type": case.cause}
        if case.precondition is not None:
            constraints["precondition"] = case.precondition
        if case.sensor_type is not None:
            constraints["sensor_type"] = case.sensor_type
        if case.sensor is not None:
            constraints["sensor"] = case.sensor

        @Rule(F.Cause(**constraints), NOT(F.Chosen(key=MATCH.k)),
              salience=_RECOVER + spread * (case.specificity + 1) - index)
        def choose(self: _Base, k: str, _index: int = index) -> None:
            self._note(f"recovery_case_{_index + 1}")
            self._chosen[k] = _index
            self.declare(F.Chosen(key=k, case=_index))

        choose.__name__ = f"recovery_case_{index + 1}"
        namespace[choose.__name__] = choose
    return type("RecoveryCaseRules", (), namespace)


def rule_sets(kb: KnowledgeBase) -> tuple[type, ...]:
    """The mixins of the engine for ``kb``, in the order they are composed."""
    termination = PaperTermination if kb.stops_at == "paper" else ExplainSuspectsTermination
    return (SuspectRules, build_hypothesis_rules(kb), OrderingRules, TestRules, termination,
            ClassificationRules, build_recovery_rules(kb), RecoveryRules)


def rule_names(mixins: tuple[type, ...]) -> list[tuple[str, str]]:
    """(mixin, rule name) for every rule, duplicates included: duplicates would shadow silently."""
    out = []
    for mixin in mixins:
        for name, value in vars(mixin).items():
            if isinstance(value, Rule):
                out.append((mixin.__name__, name))
    return out


#: Fact classes the engine reads by scanning its fact list rather than through a rule
#: (``_bodies``, ``number_tests``).
SCANNED = frozenset({F.BodyOfEvidence})


def _fact_classes(element: Any) -> Iterable[type]:
    """The fact classes a rule's left-hand side names (patterns inside NOT, FORALL, AS...)."""
    if isinstance(element, _ExpertaFact):
        yield type(element)
    elif isinstance(element, tuple):  # a rule and every conditional element are tuples
        for part in element:
            yield from _fact_classes(part)


def matched_fact_classes(mixins: tuple[type, ...]) -> frozenset[type]:
    """The fact classes some rule of ``mixins`` matches, with those the engine scans: the
    EHKS facts of any other class (an error's sensor, a pre-condition's attribute: the frame's
    record, which no rule reads) are not declared, a pass through the network for nothing."""
    found: set[type] = set(SCANNED)
    for mixin in mixins:
        for value in vars(mixin).values():
            if isinstance(value, Rule):
                found.update(_fact_classes(value))
    return frozenset(found)


def build_engine_class(kb: KnowledgeBase, mixins: tuple[type, ...] | None = None) -> type:
    mixins = mixins or rule_sets(kb)
    names = [n for _, n in rule_names(mixins)]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise RuntimeError(f"rule names are not unique across rule sets: {duplicates}")
    return type(f"SfxehEngine_{kb.name}", (*mixins, _Base),
                {"kb": kb, "_matched": matched_fact_classes(mixins)})


class Classifier:
    """One engine per knowledge base, built once and ``reset()`` for each exception."""

    def __init__(self, kb: KnowledgeBase) -> None:
        self.kb = kb
        # A class per classifier: experta binds rules to the last instance that touched them,
        # so two classifiers must never share a class (independent perceptual processes).
        self.engine: _Base = build_engine_class(kb)()

    def classify(self, ehks: EHKS, world: World, deadline_at: float | None = None,
                 remembered: tuple[str, ...] = ()) -> Classification:
        """Classify one exception; ``remembered`` names tests of causes the case library recalls."""
        engine = self.engine
        engine.reset()
        engine._begin(ehks, world, deadline_at if deadline_at is not None else float("inf"),
                      remembered)
        facts = ehks.facts(self.kb)
        engine._body_facts = [f for f in facts if type(f) is F.BodyOfEvidence]
        declares = engine._declares
        engine.declare(*[f for f in facts if declares(f)], F.Round(number=1))
        engine.run()
        return self._result(engine)

    def diagnose(self, sensor: str, world: World, deadline_at: float | None = None
                 ) -> tuple[str, str]:
        """Run one sensor's diagnostic outside classification (a backup before it replaces).

        Returns (outcome, reason); anything but "denied" means the sensor is not fit to use.
        """
        if self.kb.diagnostic_for(sensor) is None:
            return "inconclusive", f"{sensor} has no diagnostic, so it cannot be checked first"
        finding = self._run_alone(*build_query(self.kb, world, "diagnostic", sensor, ()),
                                  deadline_at)
        return finding if isinstance(finding, tuple) else (finding.outcome, finding.reason)

    def _run_alone(self, function: Callable[[SensorQuery], Finding], query: SensorQuery,
                   budget: float, deadline_at: float | None) -> Finding | tuple[str, str]:
        """One test outside classification, within its budget and the deadline: the module's
        answer, or ("timeout", why)."""
        if deadline_at is not None:
            budget = min(budget, max(deadline_at - time.monotonic(), 0.0))
        finding, timed_out = self.engine._runner.run(function, query, budget)
        if timed_out or finding is None:
            return "timeout", no_answer(budget)
        return finding

    def _result(self, engine: _Base) -> Classification:
        by_round: dict[int, list[str]] = {}
        for sensor, round_ in engine._suspects.items():
            by_round.setdefault(round_, []).append(sensor)
        order = {b.sensor: b.index for b in engine._ehks.bodies} if engine._ehks else {}
        rounds = tuple(tuple(sorted(v, key=lambda s: order.get(s, 0))) for _, v in sorted(by_round.items()))
        suspects = tuple(s for r in rounds for s in r)
        tests = tuple(sorted(engine._tests, key=lambda t: t.index))
        hypotheses = tuple(Hypothesis(v[0], v[1], v[3], v[2]) for _, v in sorted(engine._pending.items()))
        causes = []
        for key, entry in engine._causes.items():
            case_index = engine._chosen.get(key, -1)
            case = self.kb.cases[case_index] if case_index >= 0 else None
            schemes = case.schemes if case else ("alert_planner",)
            causes.append(CauseRecord(key, entry["type"], tuple(entry["sensors"]),
                                      entry["precondition"], case, schemes))
        first_test = {t.name: t.index for t in tests}
        causes.sort(key=lambda c: (first_test.get(challenge_name(c.precondition),
                                                  first_test.get(diagnostic_name(c.sensors[0]) if c.sensors else "", 10**9)),
                                   c.key))
        confirmed = tuple(t.name for t in tests if t.outcome == "confirmed" and t.implicated)
        confirmed += tuple(sorted({f.test for f in engine._explained} - set(confirmed)))
        return Classification(suspects, rounds, hypotheses, tests, confirmed, tuple(causes),
                              engine._deadline_reached, tuple(engine._fired),
                              tuple(f for f in engine._findings
                                    if f not in engine._explained),
                              tuple(engine._widened),
                              tuple(engine._reused))

    def challenge(self, precondition: str, sensors: Iterable[str], world: World,
                  deadline_at: float | None = None) -> tuple[str, str]:
        """Run one pre-condition's challenge on the data of exactly ``sensors``, outside
        classification (a backup, or a new plan's sensor, before it joins the plan).

        Returns (outcome, reason): "confirmed" when one of ``sensors`` violates the pre-condition,
        "denied" when none does, else "inconclusive", "error" or "timeout"."""
        function, query, budget = build_query(self.kb, world, "environment", precondition,
                                              frozenset(sensors))
        if not query.sensors:
            return "denied", f"none of {sorted(sensors)} depends on {precondition}"
        finding = self._run_alone(function, query, budget, deadline_at)
        if isinstance(finding, tuple):
            return finding
        outcome, reason, _ = challenge_outcome(query, finding)
        if outcome == "denied" and set(query.sensors) & set(finding.inconclusive):
            return "inconclusive", reason
        return outcome, reason


__all__ = [
    "CauseRecord",
    "Classification",
    "FindingRecord",
    "NOT_RUN",
    "Reuse",
    "Classifier",
    "ClassificationRules",
    "ExplainSuspectsTermination",
    "OrderingRules",
    "PaperTermination",
    "RecoveryRules",
    "SuspectRules",
    "TestRecord",
    "TestRules",
    "build_engine_class",
    "challenge_outcome",
    "corroborator_check",
    "fit_to_corroborate",
    "build_hypothesis_rules",
    "build_recovery_rules",
    "rule_names",
    "rule_sets",
]

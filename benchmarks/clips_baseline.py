"""SFX-EH's classification and recovery case selection as a CLIPS program, through ``clipspy``.

The rules mirror ``sfxeh.engine`` one for one (phases by salience, the test list by rank, the
kb's hypotheses and recovery cases as generated rules) so that the benchmark compares two
implementations of one rule program, experta's Rete in Python against CLIPS's in C.  Differences,
each for CLIPS's sake and none changing a result:

* a hypothesis's rank is a number (``key``) instead of a tuple: (0, i, 0, j) -> 1000 i + j,
  (0, i, 1) -> 1000 i + 999, (1, i) -> 10^9 + i (fewer than 999 active uses per pre-condition);
* ordering drops hypotheses already planned or run and those a better-ranked one of the same name
  dominates, with rules, then ``number-tests`` sorts the rest with CLIPS's ``sort``;
* the sensor-module call and the test record are Python functions the rules call
  (``py-run-test``, ``py-record``); they return the outcome and the implicated sensors, and the
  rules assert the consequences (``environment-changed``, ``explained``, ``faulty``, ``cause``).

One CLIPS environment per knowledge base, built once and ``reset`` per exception, as sfxeh does
with its experta engine.  ``ClipsClassifier`` has the signature of ``baseline.classify``, so it
plugs into ``baseline.handle`` and shares its recovery planner.
"""

from __future__ import annotations

import gc
import os
import re
import sys
from typing import Any

import clips

from baseline import Caller, Cause, Classification, Context, Test, inline_call, run_test
from sfxeh.execution import FailureReport
from sfxeh.knowledge import FAILURE_KINDS, KnowledgeBase
from sfxeh.plan import SensingPlan
from sfxeh.world import World

_SYMBOL = re.compile(r"^[A-Za-z][A-Za-z0-9_\-.]*$")

TEMPLATES = """
(deftemplate phase (slot name) (slot round))
(deftemplate failure-kind (slot kind))
(deftemplate error (slot kind) (slot sensor))
(deftemplate body (slot sensor) (slot index) (slot has_diagnostic))
(deftemplate dependency (slot sensor) (slot precondition))
(deftemplate active-use (slot precondition) (slot sensor) (slot index) (slot has_diagnostic))
(deftemplate precondition-order (slot precondition) (slot index))
(deftemplate past-test (slot name))
(deftemplate suspect (slot sensor) (slot round))
(deftemplate hypothesis (slot name) (slot kind) (slot target) (slot key))
(deftemplate planned (slot index) (slot name) (slot kind) (slot target) (slot status) (slot round))
(deftemplate cursor (slot index) (slot count))
(deftemplate faulty (slot sensor))
(deftemplate explained (slot sensor))
(deftemplate environment-changed (slot precondition))
(deftemplate cause (slot key) (slot type) (slot precondition) (slot sensor) (slot sensor_type)
                   (multislot sensors))
(deftemplate chosen (slot key) (slot case))
(deftemplate deadline-reached)
"""

FUNCTIONS = """
(deffunction hypothesis-after (?a ?b)
  (bind ?ka (fact-slot-value ?a key))
  (bind ?kb (fact-slot-value ?b key))
  (if (> ?ka ?kb) then (return TRUE))
  (if (< ?ka ?kb) then (return FALSE))
  (> (str-compare (fact-slot-value ?a name) (fact-slot-value ?b name)) 0))
"""

RULES = """
;; step 1: suspects
(defrule suspect-failed-body
  (phase (name suspects) (round 1))
  (error (kind ?k&~high_conflict) (sensor ?s))
  =>
  (assert (suspect (sensor ?s) (round 1))))

(defrule suspect-every-body-on-conflict
  (phase (name suspects) (round 1))
  (failure-kind (kind high_conflict))
  (body (sensor ?s))
  =>
  (assert (suspect (sensor ?s) (round 1))))

(defrule widen-suspects
  (phase (name suspects) (round ?r&:(> ?r 1)))
  (body (sensor ?s))
  (not (suspect (sensor ?s)))
  =>
  (assert (suspect (sensor ?s) (round ?r))))

(defrule suspects-identified (declare (salience -100))
  ?ph <- (phase (name suspects))
  =>
  (modify ?ph (name generate)))

;; step 2: corroborating sensors are diagnosed before the challenge that uses them
(defrule diagnose-corroborating-sensor
  (phase (name generate))
  (hypothesis (kind environment) (target ?p) (key ?k))
  (active-use (precondition ?p) (sensor ?u) (index ?j) (has_diagnostic TRUE))
  =>
  (assert (hypothesis (name (str-cat "diagnostic:" ?u)) (kind diagnostic) (target ?u)
                      (key (+ (- ?k 999) ?j)))))

(defrule hypotheses-generated (declare (salience -100))
  ?ph <- (phase (name generate))
  =>
  (modify ?ph (name order)))

;; step 2, the order
(defrule drop-planned-hypothesis (declare (salience 10))
  (phase (name order))
  ?h <- (hypothesis (name ?n))
  (planned (name ?n))
  =>
  (retract ?h))

(defrule drop-past-hypothesis (declare (salience 10))
  (phase (name order))
  ?h <- (hypothesis (name ?n))
  (past-test (name ?n))
  =>
  (retract ?h))

(defrule drop-dominated-hypothesis (declare (salience 10))
  (phase (name order))
  ?h <- (hypothesis (name ?n) (key ?k))
  (hypothesis (name ?n) (key ?k2&:(< ?k2 ?k)))
  =>
  (retract ?h))

(defrule number-tests
  ?ph <- (phase (name order) (round ?r))
  ?c <- (cursor (count ?start))
  =>
  (bind ?n ?start)
  (foreach ?h (sort hypothesis-after (find-all-facts ((?f hypothesis)) TRUE))
    (assert (planned (index ?n) (name (fact-slot-value ?h name)) (kind (fact-slot-value ?h kind))
                     (target (fact-slot-value ?h target)) (status pending) (round ?r)))
    (retract ?h)
    (bind ?n (+ ?n 1)))
  (modify ?c (count ?n))
  (modify ?ph (name test)))

;; step 3: run the tests in order
(defrule stop-at-deadline (declare (salience 30))
  ?ph <- (phase (name test))
  (deadline-reached)
  =>
  (modify ?ph (name classified)))

(defrule skip-explained-diagnostic (declare (salience 10))
  (phase (name test))
  ?c <- (cursor (index ?i))
  ?t <- (planned (index ?i) (name ?name) (kind diagnostic) (target ?s) (status pending) (round ?r))
  (explained (sensor ?s))
  =>
  (py-record ?i ?name diagnostic ?s ?r skipped)
  (modify ?t (status skipped))
  (modify ?c (index (+ ?i 1))))

(defrule challenge-without-corroboration (declare (salience 10))
  (phase (name test))
  ?c <- (cursor (index ?i))
  ?t <- (planned (index ?i) (name ?name) (kind environment) (target ?p) (status pending) (round ?r))
  (active-use (precondition ?p) (sensor ?u))
  (faulty (sensor ?u))
  =>
  (py-record ?i ?name environment ?p ?r inconclusive)
  (modify ?t (status inconclusive))
  (modify ?c (index (+ ?i 1))))

(defrule run-next-test
  (phase (name test))
  ?c <- (cursor (index ?i))
  ?t <- (planned (index ?i) (name ?name) (kind ?kind) (target ?target) (status pending) (round ?r))
  (not (deadline-reached))
  =>
  (bind ?result (py-run-test ?i ?name ?kind ?target ?r))
  (bind ?outcome (nth$ 1 ?result))
  (modify ?c (index (+ ?i 1)))
  (if (eq ?outcome deadline) then
    (modify ?t (status skipped))
    (assert (deadline-reached))
   else
    (modify ?t (status ?outcome)))
  (if (eq ?kind environment) then
    (if (eq ?outcome confirmed) then
      (assert (environment-changed (precondition ?target)))
      (foreach ?s (rest$ ?result) (assert (explained (sensor ?s))))
      (assert (cause (key (str-cat "environmental_change:" ?target)) (type environmental_change)
                     (precondition ?target) (sensor nil) (sensor_type nil)
                     (sensors (rest$ ?result)))))
   else
    (if (eq ?outcome confirmed) then
      (assert (faulty (sensor ?target)))
      (assert (cause (key (str-cat "sensor_malfunction:" ?target)) (type sensor_malfunction)
                     (precondition nil) (sensor ?target) (sensor_type (nth$ 2 ?result))
                     (sensors ?target))))
    (if (or (eq ?outcome error) (eq ?outcome timeout)) then
      (assert (faulty (sensor ?target))))))

(defrule stop-when-every-test-ran (declare (salience -10))
  ?ph <- (phase (name test))
  (cursor (index ?n) (count ?n))
  =>
  (modify ?ph (name classified)))

;; step 4
(defrule record-tests-not-run (declare (salience 30))
  (phase (name classified))
  ?t <- (planned (index ?i) (name ?name) (kind ?kind) (target ?target) (status pending) (round ?r))
  =>
  (py-record ?i ?name ?kind ?target ?r skipped)
  (modify ?t (status skipped)))

(defrule return-to-step-one (declare (salience 10))
  ?ph <- (phase (name classified) (round 1))
  (not (cause))
  (not (deadline-reached))
  (exists (body (sensor ?s)) (not (suspect (sensor ?s))))
  =>
  (modify ?ph (name suspects) (round 2)))

(defrule assume-errant-expectation
  (phase (name classified))
  (not (cause))
  (not (deadline-reached))
  =>
  (assert (cause (key "errant_expectation") (type errant_expectation) (precondition nil)
                 (sensor nil) (sensor_type nil))))

(defrule classification-complete (declare (salience -100))
  ?ph <- (phase (name classified))
  =>
  (modify ?ph (name recover)))

;; recovery case selection
(defrule no-recovery-case
  (phase (name recover))
  (cause (key ?k))
  (not (chosen (key ?k)))
  =>
  (assert (chosen (key ?k) (case -1))))

(defrule recovery-cases-chosen (declare (salience -100))
  ?ph <- (phase (name recover))
  =>
  (retract ?ph)
  (halt))
"""

STOP_EXPLAINED = """
(defrule stop-when-changes-explain-every-suspect (declare (salience 20))
  ?ph <- (phase (name test))
  (exists (environment-changed))
  (forall (suspect (sensor ?s)) (explained (sensor ?s)))
  =>
  (modify ?ph (name classified)))
"""

STOP_PAPER = """
(defrule stop-at-first-environmental-change (declare (salience 20))
  ?ph <- (phase (name test))
  (exists (environment-changed))
  =>
  (modify ?ph (name classified)))
"""


def _sym(value: str) -> str:
    if not _SYMBOL.match(value) or value in ("nil", "TRUE", "FALSE"):
        raise ValueError(f"{value!r} cannot be a CLIPS symbol in this benchmark")
    return value


def kb_rules(kb: KnowledgeBase) -> list[str]:
    """The rules generated from the knowledge base: hypotheses per kind, recovery cases."""
    out = []
    for kind in FAILURE_KINDS:
        for cause in kb.hypotheses.get(kind, ()):
            if cause == "environmental_change":
                out.append(f"""
(defrule hypothesize-environmental-change-on-{kind}
  (phase (name generate) (round ?r))
  (failure-kind (kind {kind}))
  (suspect (sensor ?s) (round ?r))
  (dependency (sensor ?s) (precondition ?p))
  (precondition-order (precondition ?p) (index ?i))
  =>
  (assert (hypothesis (name (str-cat "challenge:" ?p)) (kind environment) (target ?p)
                      (key (+ (* 1000 ?i) 999)))))""")
            else:
                out.append(f"""
(defrule hypothesize-sensor-malfunction-on-{kind}
  (phase (name generate) (round ?r))
  (failure-kind (kind {kind}))
  (suspect (sensor ?s) (round ?r))
  (body (sensor ?s) (index ?i) (has_diagnostic TRUE))
  =>
  (assert (hypothesis (name (str-cat "diagnostic:" ?s)) (kind diagnostic) (target ?s)
                      (key (+ 1000000000 ?i)))))""")
    for index, case in enumerate(kb.cases):
        slots = [f"(type {case.cause})"]
        if case.precondition is not None:
            slots.append(f"(precondition {_sym(case.precondition)})")
        if case.sensor_type is not None:
            slots.append(f"(sensor_type {_sym(case.sensor_type)})")
        if case.sensor is not None:
            slots.append(f"(sensor {_sym(case.sensor)})")
        out.append(f"""
(defrule recovery-case-{index + 1} (declare (salience {10 + 10 * case.specificity}))
  (phase (name recover))
  (cause (key ?k) {' '.join(slots)})
  (not (chosen (key ?k)))
  =>
  (assert (chosen (key ?k) (case {index}))))""")
    return out


class _Run:
    """The Python side of one classification: the tests' records, the sensor-module calls."""

    def __init__(self, ctx: Context, world: World, deadline_at: float, call_: Caller) -> None:
        self.ctx, self.world, self.deadline_at, self.call = ctx, world, deadline_at, call_
        self.tests: list[Test] = []
        self.deadline = False

    def _sensors(self, kind: str, target: str) -> tuple[str, ...]:
        return (target,) if kind == "diagnostic" else self.ctx.challenged(target)

    def record(self, index: int, name: str, kind: str, target: str, round_: int,
               outcome: str) -> None:
        kind, target = str(kind), str(target)
        self.tests.append(Test(index, name, kind, target, self._sensors(kind, target),
                               str(outcome), (), (), round_, 0.0))

    def run_test(self, index: int, name: str, kind: str, target: str, round_: int) -> list[Any]:
        kind, target = str(kind), str(target)
        done = run_test(self.ctx, self.world, self.deadline_at, self.call, kind, target)
        if done is None:
            self.deadline = True
            self.record(index, name, kind, target, round_, "skipped")
            return [clips.Symbol("deadline")]
        self.tests.append(Test(index, name, kind, target, done.sensors, done.outcome,
                               done.implicated, done.inconclusive, round_, done.elapsed_ms))
        if kind == "environment":
            return [clips.Symbol(done.outcome), *map(clips.Symbol, done.implicated)]
        return [clips.Symbol(done.outcome), clips.Symbol(self.ctx.kb.sensors[target].type)]


class ClipsClassifier:
    """One CLIPS environment per knowledge base; call it like ``baseline.classify``."""

    #: clipspy 1.0.6 (CLIPS 6.4) keeps about 150 bytes of every fact asserted from Python after
    #: the environment's reset (measured with ``(mem-used)``, even for one template and no rules),
    #: and the environment slows down as it grows: 0.5 to 1.3 ms per paper handling over 3,000
    #: calls.  The benchmark therefore builds a fresh environment after this many handlings,
    #: between timed rounds (``renew_if_due``), so that CLIPS is timed as a fresh engine.
    RENEW_AFTER = 200

    def __init__(self, kb: KnowledgeBase) -> None:
        self.kb = kb
        self._run: _Run | None = None
        self._build()

    def renew_if_due(self) -> None:
        """Build a fresh environment once ``RENEW_AFTER`` handlings have used this one."""
        if self.calls >= self.RENEW_AFTER:
            self._build()

    def _build(self) -> None:
        if getattr(self, "env", None) is not None:
            self._retire()
        self.calls = 0
        self.env = clips.Environment()
        self.env.define_function(self._py_record, "py-record")
        self.env.define_function(self._py_run_test, "py-run-test")
        for construct in (TEMPLATES, FUNCTIONS):
            for part in _constructs(construct):
                self.env.build(part)
        for part in _constructs(RULES) + _constructs(
                STOP_PAPER if self.kb.termination == "paper" else STOP_EXPLAINED) + kb_rules(self.kb):
            self.env.build(part)
        self._templates = {t: self.env.find_template(t) for t in (
            "cause", "chosen", "suspect", "phase", "cursor", "failure-kind", "error", "body",
            "precondition-order", "dependency", "active-use", "past-test")}

    def _retire(self) -> None:
        """Drop the old environment.  CLIPS reports the leaked facts on standard output when an
        environment is destroyed ("[ENVRNMNT8] Environment data not fully deallocated"): that
        report is the leak above, so it is sent to /dev/null rather than into the tables."""
        self._templates = {}
        sys.stdout.flush()
        saved = os.dup(1)
        try:
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), 1)
                self.env = None  # type: ignore[assignment]
                gc.collect()
        finally:
            os.dup2(saved, 1)
            os.close(saved)

    def _py_record(self, index: int, name: str, kind: str, target: str, round_: int,
                   outcome: str) -> None:
        assert self._run is not None
        self._run.record(index, name, kind, target, round_, outcome)

    def _py_run_test(self, index: int, name: str, kind: str, target: str, round_: int) -> list[Any]:
        assert self._run is not None
        return self._run.run_test(index, name, kind, target, round_)

    def assert_facts(self, ctx: Context, failure: FailureReport,
                     history: tuple[tuple[str, str], ...]) -> None:
        """The EHKS as facts (``Template.assert_fact``: parsing an assert string through clipspy's
        routers costs about 60 µs a fact, this about 8)."""
        t = self._templates
        sym = clips.Symbol
        yes, no = sym("TRUE"), sym("FALSE")
        t["phase"].assert_fact(name=sym("suspects"), round=1)
        t["cursor"].assert_fact(index=0, count=0)
        for error in failure.errors:
            t["failure-kind"].assert_fact(kind=sym(error.kind))
            if error.kind != "high_conflict":
                for s in error.sensors:
                    t["error"].assert_fact(kind=sym(error.kind), sensor=sym(_sym(s)))
        for i, s in enumerate(ctx.sensors):
            t["body"].assert_fact(sensor=sym(_sym(s)), index=i,
                                  has_diagnostic=yes if s in ctx.diagnosable else no)
        for i, pre in enumerate(ctx.preconditions):
            pid = sym(_sym(pre.id))
            t["precondition-order"].assert_fact(precondition=pid, index=i)
            for s in pre.sensors:
                if s in ctx.in_plan:
                    t["dependency"].assert_fact(sensor=sym(s), precondition=pid)
            for j, u in enumerate(pre.uses):
                t["active-use"].assert_fact(precondition=pid, sensor=sym(_sym(u)), index=j,
                                            has_diagnostic=yes if u in ctx.diagnosable else no)
        for name, _ in history:
            t["past-test"].assert_fact(name=name)

    def __call__(self, kb: KnowledgeBase, plan: SensingPlan, failure: FailureReport,
                 history: tuple[tuple[str, str], ...], world: World, deadline_at: float,
                 call_: Caller = inline_call) -> Classification:
        assert kb is self.kb or kb == self.kb
        ctx = Context(kb, plan)
        run = self._run = _Run(ctx, world, deadline_at, call_)
        self.calls += 1
        env = self.env
        env.reset()
        self.assert_facts(ctx, failure, history)
        env.run()
        self._run = None

        suspects: dict[int, list[str]] = {}
        for fact in self._templates["suspect"].facts():
            suspects.setdefault(fact["round"], []).append(str(fact["sensor"]))
        rounds = tuple(tuple(sorted(v, key=ctx.body_index.__getitem__))
                       for _, v in sorted(suspects.items()))
        chosen = {str(f["key"]): f["case"] for f in self._templates["chosen"].facts()}
        tests = tuple(sorted(run.tests, key=lambda t: t.index))
        first_test = {t.name: t.index for t in tests}
        causes = []
        for fact in self._templates["cause"].facts():
            key = str(fact["key"])
            case_index = chosen.get(key, -1)
            case = kb.cases[case_index] if case_index >= 0 else None
            pre = fact["precondition"]
            causes.append(Cause(key, str(fact["type"]), tuple(str(s) for s in fact["sensors"]),
                                None if pre == "nil" else str(pre), case,
                                case.schemes if case else ("alert_planner",)))
        causes.sort(key=lambda c: (first_test.get(f"challenge:{c.precondition}",
                                                  first_test.get(f"diagnostic:{c.sensors[0]}"
                                                                 if c.sensors else "", 10**9)),
                                   c.key))
        return Classification(tuple(s for r in rounds for s in r), rounds, tests, tuple(causes),
                              run.deadline)


def _constructs(text: str) -> list[str]:
    """Split a CLIPS source text into top-level constructs (``build`` takes one at a time)."""
    out, depth, start = [], 0, None
    in_string = comment = False
    for i, ch in enumerate(text):
        if comment:
            comment = ch != "\n"
            continue
        if in_string:
            if ch == '"':
                in_string = False
            continue
        if ch == '"':
            in_string = True
        elif ch == ";":
            comment = True
        elif ch == "(":
            if depth == 0:
                start = i
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth == 0 and start is not None:
                out.append(text[start:i + 1])
    return out


__all__ = ["ClipsClassifier", "kb_rules"]

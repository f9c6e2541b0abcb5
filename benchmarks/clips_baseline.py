"""SFX-EH's classification and recovery case selection as a CLIPS program, through ``clipspy``.

The rules state the same method as ``sfxeh.handling.engine`` (steps as phases, ordered by salience, the
test list by rank, the kb's hypotheses and recovery cases as generated rules), written
independently, so that the benchmark compares two implementations of one rule program, experta's
Rete in Python against CLIPS's in C.  What the rules say, step by step:

* suspects: ``body`` facts carry each sensor's own status and failure kinds (the EHKS frame);
  a failed body, or every body on a fusion conflict, becomes a ``suspect`` with its kinds (a
  body suspected on the return to step 1 gets the exception's), and ``reuse-findings`` turns a
  ``finding`` an earlier test made on it into its cause, suspect by suspect in body order;
* hypotheses: one rule per (failure kind, candidate cause) of hypotheses.yaml, matching a
  suspect suspected under that kind;
* tests: the termination rule (salience 20) comes before the rules that decide a listed test
  without running it (salience 10: an explained sensor's diagnostic is skipped, a challenge
  whose corroborating sensor is ``unfit`` or cannot be checked is ``uncorroborated`` and
  inconclusive), which come before the next test runs; a test's named sensors that are suspects
  are implicated (``explained``, ``cause``) when the failure kinds step 1 suspected their body
  under list that cause (``explainsp``), the others are ``finding`` facts.

Differences, each for CLIPS's sake and none changing a result:

* a hypothesis's rank is a number (``key``) instead of a tuple: (0, i, 0, j) -> 1000 i + j,
  (0, i, 1) -> 1000 i + 999, (1, i) -> 10^9 + i (fewer than 999 active uses per pre-condition);
* ordering drops hypotheses already planned or run and those a better-ranked one of the same name
  dominates, with rules, then ``number-tests`` sorts the rest with CLIPS's ``sort``;
* the sensor-module call and the test record are Python functions the rules call
  (``py-run-test``, ``py-ran``, ``py-record``): the call returns the outcome and the sensors the
  test named, and the rules decide what they implicate and assert the consequences.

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

from baseline import (Caller, Cause, Classification, Context, Done, History, Test, body_states,
                      NOT_FIT, explains, inline_call, run_test)
from sfxeh.fusion.execution import FailureReport
from sfxeh.knowledge import FAILURE_KINDS, KnowledgeBase
from sfxeh.fusion.plan import SensingPlan
from sfxeh.fusion.world import World

_SYMBOL = re.compile(r"^[A-Za-z][A-Za-z0-9_\-.]*$")

TEMPLATES = """
(deftemplate phase (slot name) (slot round))
(deftemplate failure-step (slot step))
(deftemplate failure-kind (slot kind))
(deftemplate exception-kinds (multislot kinds))
(deftemplate body (slot sensor) (slot index) (slot type) (slot has_diagnostic) (slot status)
                  (multislot kinds) (multislot explains))
(deftemplate dependency (slot sensor) (slot precondition))
(deftemplate active-use (slot precondition) (slot sensor) (slot index) (slot has_diagnostic)
                        (slot selftest))
(deftemplate precondition-order (slot precondition) (slot index))
(deftemplate past-test (slot name))
(deftemplate suspect (slot sensor) (slot index) (slot type) (slot round) (multislot kinds)
                     (slot settled))
(deftemplate finding (slot test) (slot type) (slot sensor) (slot precondition))
(deftemplate hypothesis (slot name) (slot kind) (slot target) (slot key))
(deftemplate planned (slot index) (slot name) (slot kind) (slot target) (slot status) (slot round))
(deftemplate cursor (slot index) (slot count))
;; a corroborator that failed its check in this classification (as in sfxeh, not remembered
;; from an earlier handling round)
(deftemplate unfit (slot sensor))
(deftemplate uncorroborated (slot precondition))
(deftemplate explained (slot sensor))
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

(deffunction add-cause (?key ?type ?precondition ?sensor ?sensor-type $?sensors)
  (bind ?known nil)
  (do-for-fact ((?c cause)) (eq ?c:key ?key) (bind ?known ?c))
  (if (eq ?known nil) then
    (assert (cause (key ?key) (type ?type) (precondition ?precondition) (sensor ?sensor)
                   (sensor_type ?sensor-type) (sensors ?sensors)))
   else
    (bind ?all (fact-slot-value ?known sensors))
    (foreach ?s ?sensors (if (not (member$ ?s ?all)) then (bind ?all (create$ ?all ?s))))
    (modify ?known (sensors ?all))))

(deffunction suspectp (?s)
  (any-factp ((?x suspect)) (eq ?x:sensor ?s)))

;; whether a confirmed cause of ?type on ?s explains this failure: only on a suspect whose body
;; step 1's own rule names under a failure kind that lists ?type (the body's explains)
(deffunction explainsp (?s ?type)
  (and (suspectp ?s)
       (any-factp ((?b body)) (and (eq ?b:sensor ?s) (member$ ?type ?b:explains)))))

(deffunction kinds-of (?own ?all)
  (if (> (length$ ?own) 0) then (return ?own))
  ?all)
"""

RULES = """
;; step 1: suspects, each with the failure kinds of the errors that involve it
(defrule suspect-failed-body
  (phase (name suspects) (round 1))
  (body (sensor ?s) (index ?i) (type ?t) (status ~ok) (kinds $?k))
  (exception-kinds (kinds $?all))
  =>
  (assert (suspect (sensor ?s) (index ?i) (type ?t) (round 1) (kinds (kinds-of ?k ?all))
                   (settled FALSE))))

(defrule suspect-every-body-on-conflict
  (phase (name suspects) (round 1))
  (failure-step (step fusion))
  (failure-kind (kind high_conflict))
  (body (sensor ?s) (index ?i) (type ?t) (kinds $?k))
  =>
  (assert (suspect (sensor ?s) (index ?i) (type ?t) (round 1) (kinds ?k) (settled FALSE))))

(defrule widen-suspects
  (phase (name suspects) (round ?r&:(> ?r 1)))
  (body (sensor ?s) (index ?i) (type ?t) (kinds $?k))
  (not (suspect (sensor ?s)))
  (exception-kinds (kinds $?all))
  =>
  (assert (suspect (sensor ?s) (index ?i) (type ?t) (round ?r) (kinds (kinds-of ?k ?all))
                   (settled FALSE))))

;; what an earlier test found on a sensor that was not a suspect is its cause once it is one
;; (suspects settled in body order, so a cause lists its sensors in that order)
(defrule reuse-findings (declare (salience -50))
  (phase (name suspects) (round ?r))
  ?x <- (suspect (sensor ?s) (index ?i) (type ?t) (round ?r) (settled FALSE))
  (not (suspect (round ?r) (settled FALSE) (index ?j&:(< ?j ?i))))
  =>
  (do-for-all-facts ((?f finding)) (and (eq ?f:sensor ?s) (explainsp ?s ?f:type))
    (if (eq ?f:type environmental_change) then
      (assert (explained (sensor ?s)))
      (add-cause (str-cat "environmental_change:" ?f:precondition) environmental_change
                 ?f:precondition nil nil ?s)
     else
      (add-cause (str-cat "sensor_malfunction:" ?s) sensor_malfunction nil ?s ?t ?s)))
  (modify ?x (settled TRUE)))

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

;; step 3: before every test the termination rule (salience 20), then the tests that need not
;; or cannot run get their outcome at once (salience 10), then the next test runs
(defrule stop-at-deadline (declare (salience 30))
  ?ph <- (phase (name test))
  (deadline-reached)
  =>
  (modify ?ph (name classified)))

(defrule corroborator-self-test-failed (declare (salience 15))
  (phase (name test))
  (active-use (sensor ?u) (has_diagnostic FALSE) (selftest fail))
  =>
  (assert (unfit (sensor ?u)))
  (assert (finding (test (str-cat "selftest:" ?u)) (type sensor_malfunction) (sensor ?u)
                   (precondition nil))))

(defrule corroborator-cannot-be-checked (declare (salience 15))
  (phase (name test))
  (active-use (precondition ?p) (has_diagnostic FALSE) (selftest ~pass&~fail))
  =>
  (assert (uncorroborated (precondition ?p))))

(defrule corroborator-unfit (declare (salience 15))
  (phase (name test))
  (active-use (precondition ?p) (sensor ?u))
  (unfit (sensor ?u))
  =>
  (assert (uncorroborated (precondition ?p))))

(defrule skip-explained-diagnostic (declare (salience 10))
  (phase (name test))
  ?t <- (planned (index ?i) (name ?name) (kind diagnostic) (target ?s) (status pending) (round ?r))
  (explained (sensor ?s))
  =>
  (assert (unfit (sensor ?s)))  ; a diagnostic not run checks no corroborator out
  (py-record ?i ?name diagnostic ?s ?r skipped)
  (modify ?t (status skipped)))

(defrule challenge-without-corroboration (declare (salience 10))
  (phase (name test))
  ?t <- (planned (index ?i) (name ?name) (kind environment) (target ?p) (status pending) (round ?r))
  (uncorroborated (precondition ?p))
  =>
  (py-record ?i ?name environment ?p ?r inconclusive)
  (modify ?t (status inconclusive)))

(defrule pass-decided-test (declare (salience 5))
  (phase (name test))
  ?c <- (cursor (index ?i))
  (planned (index ?i) (status ~pending))
  =>
  (modify ?c (index (+ ?i 1))))

(defrule run-next-test
  (phase (name test))
  ?c <- (cursor (index ?i))
  ?t <- (planned (index ?i) (name ?name) (kind ?kind) (target ?target) (status pending) (round ?r))
  (not (deadline-reached))
  =>
  (bind ?result (py-run-test ?i ?kind ?target))
  (bind ?outcome (nth$ 1 ?result))
  (modify ?c (index (+ ?i 1)))
  (if (eq ?outcome deadline) then
    (py-record ?i ?name ?kind ?target ?r skipped)
    (modify ?t (status skipped))
    (assert (deadline-reached))
   else
    ;; the sensors it found violating or malfunctioning: suspects are implicated, the others
    ;; are findings (a challenge that implicates no suspect denies the hypothesis)
    (bind ?implicated (create$))
    (bind ?found (create$))
    (foreach ?s (rest$ ?result)
      (if (explainsp ?s (if (eq ?kind environment) then environmental_change
                          else sensor_malfunction))
       then (bind ?implicated (create$ ?implicated ?s))
       else (bind ?found (create$ ?found ?s))))
    (if (and (eq ?kind environment) (> (length$ ?found) 0) (= (length$ ?implicated) 0)) then
      (bind ?outcome denied))
    (py-ran ?i ?name ?kind ?target ?r ?outcome (length$ ?implicated) ?implicated ?found)
    (modify ?t (status ?outcome))
    (if (eq ?kind environment) then
      (foreach ?s ?found
        (assert (finding (test ?name) (type environmental_change) (sensor ?s)
                         (precondition ?target))))
      (if (> (length$ ?implicated) 0) then
        (foreach ?s ?implicated (assert (explained (sensor ?s))))
        (add-cause (str-cat "environmental_change:" ?target) environmental_change ?target nil
                   nil ?implicated))
     else
      (if (neq ?outcome denied) then  ; only a denial checks a corroborator out
        (assert (unfit (sensor ?target))))
      (if (> (length$ ?implicated) 0) then
        (do-for-fact ((?x suspect)) (eq ?x:sensor ?target)
          (add-cause (str-cat "sensor_malfunction:" ?target) sensor_malfunction nil ?target
                     ?x:type ?target)))
      (foreach ?s ?found
        (assert (finding (test ?name) (type sensor_malfunction) (sensor ?s)
                         (precondition nil)))))))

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
  (exists (cause (type environmental_change)))
  (forall (suspect (sensor ?s)) (explained (sensor ?s)))
  =>
  (modify ?ph (name classified)))
"""

STOP_PAPER = """
(defrule stop-at-first-environmental-change (declare (salience 20))
  ?ph <- (phase (name test))
  (exists (cause (type environmental_change)))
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
  (suspect (sensor ?s) (round ?r) (kinds $? {kind} $?))
  (dependency (sensor ?s) (precondition ?p))
  (precondition-order (precondition ?p) (index ?i))
  =>
  (assert (hypothesis (name (str-cat "challenge:" ?p)) (kind environment) (target ?p)
                      (key (+ (* 1000 ?i) 999)))))""")
            else:
                out.append(f"""
(defrule hypothesize-sensor-malfunction-on-{kind}
  (phase (name generate) (round ?r))
  (suspect (sensor ?s) (round ?r) (kinds $? {kind} $?))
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
    """The Python side of one classification: the sensor-module calls and the tests' records."""

    def __init__(self, ctx: Context, world: World, deadline_at: float, call_: Caller) -> None:
        self.ctx, self.world, self.deadline_at, self.call = ctx, world, deadline_at, call_
        self.tests: list[Test] = []
        self.ran: dict[int, Done] = {}
        self.deadline = False

    def _sensors(self, kind: str, target: str) -> tuple[str, ...]:
        return (target,) if kind == "diagnostic" else self.ctx.challenged(target)

    def record(self, index: int, name: str, kind: str, target: str, round_: int,
               outcome: str) -> None:
        """A test that did not run (blocked, stopped, past the deadline)."""
        kind, target = str(kind), str(target)
        self.tests.append(Test(index, name, kind, target, self._sensors(kind, target),
                               str(outcome), (), (), round_, 0.0))

    def run_test(self, index: int, kind: str, target: str) -> list[Any]:
        """Call the test's sensor module: its outcome and the sensors it names, for the rules."""
        kind, target = str(kind), str(target)
        done = run_test(self.ctx, self.world, self.deadline_at, self.call, kind, target)
        if done is None:
            self.deadline = True
            return [clips.Symbol("deadline")]
        self.ran[index] = done
        return [clips.Symbol(done.outcome), *map(clips.Symbol, done.named)]

    def ran_test(self, index: int, name: str, kind: str, target: str, round_: int,
                 outcome: str, implicated: tuple[Any, ...], found: tuple[Any, ...]) -> None:
        """The record of a test that ran, with the outcome the rules concluded."""
        done = self.ran.pop(index)
        self.tests.append(Test(index, name, str(kind), str(target), done.sensors, str(outcome),
                               tuple(map(str, implicated)), done.inconclusive, round_,
                               done.elapsed_ms, done.reason, tuple(map(str, found))))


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
        self.env.define_function(self._py_ran, "py-ran")
        for construct in (TEMPLATES, FUNCTIONS):
            for part in _constructs(construct):
                self.env.build(part)
        for part in _constructs(RULES) + _constructs(
                STOP_PAPER if _stops_at(self.kb) == "paper" else STOP_EXPLAINED) + kb_rules(self.kb):
            self.env.build(part)
        self._templates = {t: self.env.find_template(t) for t in (
            "cause", "chosen", "suspect", "phase", "cursor", "failure-step", "failure-kind",
            "exception-kinds", "body", "precondition-order", "dependency", "active-use",
            "past-test", "finding", "unfit")}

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

    def _py_run_test(self, index: int, kind: str, target: str) -> list[Any]:
        assert self._run is not None
        return self._run.run_test(index, kind, target)

    def _py_ran(self, index: int, name: str, kind: str, target: str, round_: int, outcome: str,
                count: int, *sensors: Any) -> None:
        """CLIPS passes the implicated and found sensors as one flat list, the first ``count``
        of them implicated."""
        assert self._run is not None
        self._run.ran_test(index, name, kind, target, round_, outcome, sensors[:count],
                           sensors[count:])

    def assert_facts(self, ctx: Context, failure: FailureReport, history: History,
                     world: World) -> None:
        """The EHKS as facts (``Template.assert_fact``: parsing an assert string through clipspy's
        routers costs about 60 µs a fact, this about 8)."""
        t = self._templates
        sym = clips.Symbol
        yes, no = sym("TRUE"), sym("FALSE")
        kb = ctx.kb
        t["phase"].assert_fact(name=sym("suspects"), round=1)
        t["cursor"].assert_fact(index=0, count=0)
        t["failure-step"].assert_fact(step=sym(failure.step))
        t["exception-kinds"].assert_fact(kinds=[sym(k) for k in failure.kinds])
        for kind in failure.kinds:
            t["failure-kind"].assert_fact(kind=sym(kind))
        status, kinds = body_states(failure, ctx)
        for i, s in enumerate(ctx.sensors):
            t["body"].assert_fact(sensor=sym(_sym(s)), index=i, type=sym(_sym(kb.sensors[s].type)),
                                  has_diagnostic=yes if s in ctx.diagnosable else no,
                                  status=sym(status[s]), kinds=[sym(k) for k in kinds[s]],
                                  explains=[sym(c) for c in explains(kb, kinds[s])])
        for i, pre in enumerate(ctx.preconditions):
            pid = sym(_sym(pre.id))
            t["precondition-order"].assert_fact(precondition=pid, index=i)
            for s in pre.sensors:
                if s in ctx.in_plan:
                    t["dependency"].assert_fact(sensor=sym(s), precondition=pid)
            for j, u in enumerate(pre.uses):
                selftest = world.selftest.get(u, "") if kb.sensors[u].selftest else ""
                t["active-use"].assert_fact(precondition=pid, sensor=sym(_sym(u)), index=j,
                                            has_diagnostic=yes if u in ctx.diagnosable else no,
                                            selftest=sym(_sym(selftest) if selftest else "none"))
        for name, outcome, found in history:
            t["past-test"].assert_fact(name=name)
            kind, _, target = name.partition(":")
            if kind == "diagnostic" and outcome in NOT_FIT:
                t["unfit"].assert_fact(sensor=sym(_sym(target)))  # not fit in an earlier round
            for s in found:
                if kind == "challenge":
                    t["finding"].assert_fact(test=name, type=sym("environmental_change"),
                                             sensor=sym(s), precondition=sym(target))
                else:
                    t["finding"].assert_fact(test=name, type=sym("sensor_malfunction"),
                                             sensor=sym(s), precondition=sym("nil"))

    def __call__(self, kb: KnowledgeBase, plan: SensingPlan, failure: FailureReport,
                 history: History, world: World, deadline_at: float,
                 call_: Caller = inline_call) -> Classification:
        assert kb is self.kb or kb == self.kb
        ctx = Context(kb, plan)
        run = self._run = _Run(ctx, world, deadline_at, call_)
        self.calls += 1
        env = self.env
        env.reset()
        self.assert_facts(ctx, failure, history, world)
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


def _stops_at(kb: KnowledgeBase) -> str:
    """The termination rule in force (the method's, for an sfxeh that has the method setting)."""
    return str(getattr(kb, "stops_at", kb.termination))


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

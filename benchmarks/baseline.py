"""A plain-Python reference for SFX-EH's classification and recovery, to time sfxeh against.

The same logic as ``sfxeh.handling.engine`` (its rules), ``sfxeh.handling.recovery`` and ``sfxeh.handling.handler``, written
as straightforward functions over lists and dicts, with no rule engine:

1. suspects: every body on a conflict in the fusion step; otherwise each sensor whose own reading
   failed pre-processing (one sensor of a set of like sensors, or the set on a conflict within
   it), each with the failure kinds of the errors that involve it;
2. hypotheses, from the partial causal model of each suspect's own kinds: a challenge per
   pre-condition it depends on (ranked by the pre-condition's order, so environmental challenges
   come first), a diagnostic if it is diagnosable (ranked by body order), and before each
   challenge the diagnostics of the sensors it uses actively; tests already run in this
   exception are not listed again;
3. test execution in that order, the termination rule checked before every test (stop when the
   confirmed changes explain every suspect, or under the paper's rule at the first change); a
   test that need not or cannot run gets its outcome as soon as that is known: a diagnostic of a
   sensor a confirmed change explains is skipped, a challenge is inconclusive when a sensor it
   uses actively failed its diagnostic or its on-board self-test, or has neither a diagnostic nor
   a self-test outcome.  A violation or malfunction found on a sensor that is not a suspect is a
   finding, not a cause (a challenge that implicates no suspect denies the hypothesis); it
   becomes that sensor's cause, without running the test again, if the sensor becomes a suspect
   (a return to step 1, or a later handling round through the history);
4. nothing confirmed in the first round: every other body becomes suspect (with the exception's
   kinds) and steps 2-3 run again; still nothing: errant expectation;
5. the recovery case per cause (most specific first), then recovery.  Under the paper's method
   each cause's first scheme is applied as written, with no prediction.  Otherwise every
   combination of the causes' schemes (prune, replace, new plan, alert) on a copy of the plan,
   its fusion predicted with the beliefs at hand; the best that would not fail again wins, a
   repair of the plan before a new plan; with none, while handling rounds remain and the repaired
   plan has a sensor with a test not yet run or a finding, the best of those predicted to fail
   (fewest sensors its failure implicates, least conflict), and the next round handles the rest.  A backup, and a new plan's sensor not in the failed
   plan, must pass the challenges of its pre-conditions on its own data and its diagnostic.

What it shares with sfxeh is data, not logic: the knowledge-base model, the plan and its pure
repair operations ``prune_sensor`` and ``replace_sensor``, the sensing strategy's ``select``,
SFX execution (``sfxeh.fusion.execution.execute``, whose failure report gives each sensor's own status)
and the sensor-module interface.  Sensor-module functions run inline (``sfxeh.sensing.call``), not through sfxeh's budgeted thread pool; ``handle`` takes
``call`` to change that.  ``classify`` is a parameter of ``handle`` so that the CLIPS version
(``clips_baseline.py``) plugs into the same handling loop.
"""

from __future__ import annotations

import itertools
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

from sfxeh.fusion.belief import Belief
from sfxeh.handling.engine import CauseRecord as Cause  # a plain record; nothing of the engine runs
from sfxeh.common.errors import PlanError
from sfxeh.fusion.execution import Execution, FailureReport, execute
from sfxeh.knowledge import KnowledgeBase, RecoveryCase
from sfxeh.fusion.plan import SensingPlan, prune_sensor, replace_sensor
from sfxeh.sensing import Finding, SensorQuery, call
from sfxeh.fusion.world import World

Caller = Callable[[Callable[[SensorQuery], Finding], SensorQuery, float], tuple[Finding | None, bool]]
#: (test, outcome, sensors found that were not suspects) of the tests earlier handling rounds ran
History = tuple[tuple[str, str, tuple[str, ...]], ...]


def inline_call(function: Callable[[SensorQuery], Finding], query: SensorQuery, budget: float | None
                ) -> tuple[Finding | None, bool]:
    """Run a sensor-module function on this thread; past its budget, its finding is dropped.

    sfxeh abandons an overrunning test once its budget is spent; here the call runs to its end
    and then counts as timed out, which gives the same record.
    """
    started = time.perf_counter()
    finding = call(function, query)
    if budget is not None and time.perf_counter() - started > budget:
        return None, True
    return finding, False


def threaded_call(function: Callable[[SensorQuery], Finding], query: SensorQuery,
                  budget: float | None) -> tuple[Finding | None, bool]:
    """Run a sensor-module function on a thread of its own and give up on it after its budget.

    For the agreement checks, where a scenario's test may hang; the timings use ``inline_call``.
    """
    if budget is None:
        return call(function, query), False
    box: list[Finding] = []
    worker = threading.Thread(target=lambda: box.append(call(function, query)), daemon=True)
    worker.start()
    worker.join(max(budget, 0.0))
    return (box[0], False) if box else (None, True)


@dataclass(frozen=True)
class Test:
    index: int
    name: str
    kind: str
    target: str
    sensors: tuple[str, ...]
    outcome: str
    implicated: tuple[str, ...]
    inconclusive: tuple[str, ...]
    round: int
    elapsed_ms: float
    reason: str = ""
    found: tuple[str, ...] = ()  # violating / malfunctioning sensors that were not suspects


@dataclass(frozen=True)
class Classification:
    suspects: tuple[str, ...]
    suspect_rounds: tuple[tuple[str, ...], ...]
    tests: tuple[Test, ...]
    causes: tuple[Cause, ...]
    deadline_reached: bool


@dataclass(frozen=True)
class Recovery:
    action: str
    removed: tuple[str, ...]
    added: tuple[str, ...]
    plan_after: SensingPlan | None
    reason: str
    schemes: tuple[tuple[str, str], ...]
    environment: Mapping[str, str] = field(default_factory=dict)
    unavailable: tuple[str, ...] = ()


@dataclass(frozen=True)
class Round:
    index: int
    plan: SensingPlan
    failure: FailureReport
    classification: Classification
    recovery: Recovery
    resumed: Execution | None


@dataclass(frozen=True)
class Result:
    status: str
    final_plan: SensingPlan
    rounds: tuple[Round, ...]
    alert: str | None


class Context:
    """What one classification needs about the plan in force, computed once."""

    def __init__(self, kb: KnowledgeBase, plan: SensingPlan) -> None:
        self.kb = kb
        self.plan = plan
        self.sensors = plan.sensors
        self.in_plan = set(self.sensors)
        self.body_index = {s: i for i, s in enumerate(self.sensors)}
        self.preconditions = [p for p in kb.preconditions.values()
                              if any(s in self.in_plan for s in p.sensors)]
        self.pre_index = {p.id: i for i, p in enumerate(self.preconditions)}
        self.depends: dict[str, list[str]] = {s: [] for s in self.sensors}
        for p in self.preconditions:
            for s in p.sensors:
                if s in self.in_plan:
                    self.depends[s].append(p.id)
        self.diagnosable = {s for s in kb.sensors if kb.sensors[s].type in kb.diagnostics}
        self.bits = kb.bits
        self.types = kb.types

    def challenged(self, pre: str) -> tuple[str, ...]:
        return tuple(s for s in self.kb.preconditions[pre].sensors if s in self.in_plan)

    def query(self, kind: str, target: str, world: World
              ) -> tuple[Callable[[SensorQuery], Finding], SensorQuery, float]:
        """The sensor-module function, query and budget of a test, as sfxeh builds them."""
        if kind != "environment":
            return diagnostic_query(self.kb, world, target, self.bits, self.types)
        pre = self.kb.preconditions[target]
        sensors = self.challenged(target)
        params = {"expected": {s: pre.expected[s] for s in sensors}, **pre.params}
        query = _query(world, sensors, params, sensors + pre.uses, self.bits, self.types, pre.uses)
        return pre.function, query, pre.budget


def _query(world: World, sensors: tuple[str, ...], params: dict[str, Any],
           involved: tuple[str, ...], bits: Mapping[str, int], types: Mapping[str, str],
           uses: tuple[str, ...]) -> SensorQuery:
    # the data of the sensors involved as the handler gives it (frames, scans with their
    # validity, self-tests, scalar values, histories): World.data_of, sfxeh's public reader
    return SensorQuery(sensors=sensors, params=params, **world.data_of(involved),
                       bits=bits, types=types, uses=uses)


def diagnostic_query(kb: KnowledgeBase, world: World, sensor: str,
                     bits: Mapping[str, int] | None = None, types: Mapping[str, str] | None = None
                     ) -> tuple[Callable[[SensorQuery], Finding], SensorQuery, float]:
    """The diagnostic's function, query and budget for one sensor."""
    diagnostic = kb.diagnostic_for(sensor)
    assert diagnostic is not None
    query = _query(world, (sensor,), dict(diagnostic.params), (sensor,),
                   kb.bits if bits is None else bits, kb.types if types is None else types, ())
    return diagnostic.function, query, kb.budget_of_diagnostic(sensor)


def body_states(failure: FailureReport, ctx: Context
                ) -> tuple[dict[str, str], dict[str, tuple[str, ...]]]:
    """Each plan sensor's own status (from the first body report that names it) and the failure
    kinds of the errors that involve it (every sensor for a conflict in the fusion step)."""
    status: dict[str, str] = {}
    for body in failure.bodies:
        for s in body.sensors:
            status.setdefault(s, body.status_of(s))
    kinds: dict[str, list[str]] = {s: [] for s in ctx.sensors}
    for error in failure.errors:
        everyone = error.kind == "high_conflict" and failure.step == "fusion"
        for s in ctx.sensors if everyone else error.sensors:
            if s in kinds and error.kind not in kinds[s]:
                kinds[s].append(error.kind)
    return ({s: status.get(s, "ok") for s in ctx.sensors},
            {s: tuple(k) for s, k in kinds.items()})


#: The schemes that repair the plan in force (a new plan is selected when none is viable).
REPAIRS = ("prune", "replace")

#: A corroborator's diagnostic outcomes that leave it unfit to corroborate: all but a denial.
NOT_FIT = ("confirmed", "inconclusive", "error", "timeout", "skipped")


def explains(kb: KnowledgeBase, kinds: Sequence[str]) -> frozenset[str]:
    """The causes that may explain a body's part in the failure: those the partial causal model
    lists for the failure kinds under which step 1 suspects it (none for a body no error
    involves: suspected on the return to step 1, its violation or malfunction is a finding)."""
    return frozenset(c for k in kinds for c in kb.hypotheses.get(k, ()))


def first_suspects(failure: FailureReport, ctx: Context, status: Mapping[str, str]) -> list[str]:
    """Step 1: the suspect bodies of evidence, in the order they are suspected.

    A conflict in the fusion step suspects every body; otherwise each sensor whose own reading
    failed pre-processing is a suspect (one sensor of a set of like sensors, or the whole set on
    a conflict within it).
    """
    if failure.step == "fusion" and "high_conflict" in failure.kinds:
        return list(ctx.sensors)
    return [s for s in ctx.sensors if status[s] != "ok"]


def generate(ctx: Context, kinds_of: Mapping[str, tuple[str, ...]], new: list[str]
             ) -> list[tuple[tuple, str, str, str]]:
    """Step 2: candidate hypotheses (rank, name, kind, target) for this round's suspects, each
    from the partial causal model of its own failure kinds."""
    kb = ctx.kb
    out: list[tuple[tuple, str, str, str]] = []
    for s in new:
        causes = {c for k in kinds_of[s] for c in kb.hypotheses.get(k, ())}
        if "environmental_change" in causes:
            for p in ctx.depends.get(s, ()):
                rank = (0, ctx.pre_index[p], 1)
                out.append((rank, f"challenge:{p}", "environment", p))
                for j, u in enumerate(kb.preconditions[p].uses):
                    if u in ctx.diagnosable:
                        out.append(((0, ctx.pre_index[p], 0, j), f"diagnostic:{u}", "diagnostic", u))
        if "sensor_malfunction" in causes and s in ctx.diagnosable:
            out.append(((1, ctx.body_index[s]), f"diagnostic:{s}", "diagnostic", s))
    return out


def order(hypotheses: list[tuple[tuple, str, str, str]], done: set[str]
          ) -> list[tuple[tuple, str, str, str]]:
    """Step 2, the order: the best rank per test, by rank then name, tests already run left out."""
    best: dict[str, tuple[tuple, str, str, str]] = {}
    for h in hypotheses:
        if h[1] in done:
            continue
        seen = best.get(h[1])
        if seen is None or h[0] < seen[0]:
            best[h[1]] = h
    return sorted(best.values(), key=lambda h: (h[0], h[1]))


@dataclass(frozen=True)
class Done:
    """What a test that ran concluded: ``named`` are the sensors asked about that it found
    violating (a challenge) or malfunctioning (a diagnostic), suspects or not."""

    outcome: str
    sensors: tuple[str, ...]
    named: tuple[str, ...]
    inconclusive: tuple[str, ...]
    elapsed_ms: float
    reason: str


@dataclass(frozen=True)
class Found:
    """A finding: a test established a violation or a malfunction of a sensor that was not a
    suspect; it becomes a cause if that sensor becomes one (the test is not run again)."""

    test: str
    type: str
    sensor: str
    precondition: str | None


def found_by(test: str, sensor: str) -> Found:
    """The finding a test of that name made on ``sensor`` (from the EHKS history)."""
    kind, _, target = test.partition(":")
    if kind == "challenge":
        return Found(test, "environmental_change", sensor, target)
    return Found(test, "sensor_malfunction", sensor, None)


def run_test(ctx: Context, world: World, deadline_at: float, call_: Caller, kind: str,
             target: str) -> Done | None:
    """Run one test's sensor-module function within its budget; None once past the deadline.

    A challenge that confirms a change for none of the sensors it was asked about is an error.
    """
    now = time.monotonic()
    if now >= deadline_at:
        return None
    function, query, budget = ctx.query(kind, target, world)
    budget = min(budget, max(deadline_at - now, 0.0))
    started = time.perf_counter()
    finding, timed_out = call_(function, query, budget)
    elapsed = round((time.perf_counter() - started) * 1000.0, 3)
    if timed_out or finding is None:
        return Done("timeout", query.sensors, (), (), elapsed, "no answer within the budget")
    outcome = finding.outcome
    if kind == "environment":
        violators = tuple(s for s in query.sensors if s in finding.sensors)
        if outcome == "confirmed" and not violators:
            outcome = "error"
        return Done(outcome, query.sensors, violators if outcome == "confirmed" else (),
                    tuple(s for s in query.sensors if s in finding.inconclusive), elapsed,
                    finding.reason)
    return Done(outcome, query.sensors, (target,) if outcome == "confirmed" else (),
                tuple(finding.inconclusive), elapsed, finding.reason)


Planned = tuple[int, str, str, str, int]  # index, name, kind, target, round


class _Classifying:
    """The state of one classification (steps 1-4) and of recovery case selection."""

    def __init__(self, ctx: Context, world: World, deadline_at: float, call_: Caller,
                 history: History) -> None:
        self.ctx, self.world, self.deadline_at, self.call = ctx, world, deadline_at, call_
        self.tests: list[Test] = []
        self.pending: dict[int, Planned] = {}
        self.suspects: dict[str, int] = {}
        self.explained: set[str] = set()
        # Corroborators that failed their check, in this classification or (their diagnostic
        # in the history, not run again) in an earlier handling round.
        self.unfit: set[str] = {name.partition(":")[2] for name, outcome, _ in history
                                if name.startswith("diagnostic:")
                                and outcome in NOT_FIT}
        self.unchecked: set[str] = set()     # challenges with a corroborator that cannot be checked
        self.env_changed = False
        self.deadline = False
        self.causes: dict[str, dict[str, Any]] = {}
        self.findings = [found_by(name, s) for name, _, found in history for s in found]
        #: per sensor, the causes that may explain its part in the failure (``explains``)
        self.explains: dict[str, frozenset[str]] = {}

    def may_explain(self, sensor: str, cause: str) -> bool:
        return sensor in self.suspects and cause in self.explains.get(sensor, ())

    def add_cause(self, key: str, type_: str, sensors: tuple[str, ...], pre: str | None,
                  sensor: str = "") -> None:
        entry = self.causes.get(key)
        if entry is None:
            self.causes[key] = {"type": type_, "sensors": list(sensors), "precondition": pre,
                                "sensor": sensor}
        else:
            entry["sensors"].extend(s for s in sensors if s not in entry["sensors"])
        if type_ == "environmental_change":
            self.env_changed = True

    def suspect(self, sensor: str, round_: int) -> None:
        """Suspect ``sensor``; what earlier tests found on it is its cause now."""
        self.suspects.setdefault(sensor, round_)
        for f in self.findings:
            if f.sensor != sensor or not self.may_explain(sensor, f.type):
                continue
            if f.type == "environmental_change":
                self.explained.add(sensor)
                self.add_cause(f"environmental_change:{f.precondition}", f.type, (sensor,),
                               f.precondition)
            else:
                self.add_cause(f"sensor_malfunction:{sensor}", f.type, (sensor,), None, sensor)

    def check_corroborators(self) -> None:
        """A sensor used actively with no diagnostic is checked by its on-board self-test: a
        failed one makes it unfit (a finding), no outcome leaves its challenges unchecked."""
        kb = self.ctx.kb
        for pre in self.ctx.preconditions:
            for u in pre.uses:
                if u in self.ctx.diagnosable:
                    continue
                outcome = self.world.selftest.get(u, "") if kb.sensors[u].selftest else ""
                if outcome == "fail":
                    self.unfit.add(u)
                    self.findings.append(Found(f"selftest:{u}", "sensor_malfunction", u, None))
                elif outcome != "pass":
                    self.unchecked.add(pre.id)

    def record(self, planned: Planned, outcome: str, sensors: tuple[str, ...] = (),
               implicated: tuple[str, ...] = (), inconclusive: tuple[str, ...] = (),
               elapsed: float = 0.0, reason: str = "", found: tuple[str, ...] = ()) -> None:
        index, name, kind, target, round_ = planned
        if not sensors:
            sensors = (target,) if kind == "diagnostic" else self.ctx.challenged(target)
        self.tests.append(Test(index, name, kind, target, sensors, outcome, implicated,
                               inconclusive, round_, elapsed, reason, found))

    def blocked(self, planned: Planned) -> str:
        """The outcome a listed test gets without running ("" if it may run)."""
        _, _, kind, target, _ = planned
        if kind == "diagnostic":
            return "skipped" if target in self.explained else ""
        if target in self.unchecked or any(
                u in self.unfit for u in self.ctx.kb.preconditions[target].uses):
            return "inconclusive"
        return ""

    def test(self) -> None:
        """Step 3: before every test the termination rule, then the tests that need not or
        cannot run get their outcome at once (not only when their turn comes), then the next."""
        while self.pending:
            if self.stop():
                for index in sorted(self.pending):
                    self.record(self.pending[index], "skipped", reason="not run")
                self.pending.clear()
                return
            for index in sorted(self.pending):
                outcome = self.blocked(self.pending[index])
                if outcome:
                    planned = self.pending.pop(index)
                    if planned[2] == "diagnostic":  # not run: it checks no corroborator out
                        self.unfit.add(planned[3])
                    self.record(planned, outcome, reason="blocked")
            if self.pending:
                self.run(self.pending.pop(min(self.pending)))

    def run(self, planned: Planned) -> None:
        """Run one listed test and draw its consequences."""
        _, name, kind, target, round_ = planned
        done = run_test(self.ctx, self.world, self.deadline_at, self.call, kind, target)
        if done is None:
            self.deadline = True
            self.record(planned, "skipped", reason="the handling deadline was reached")
            return
        cause = "environmental_change" if kind == "environment" else "sensor_malfunction"
        implicated = tuple(s for s in done.named if self.may_explain(s, cause))
        found = tuple(s for s in done.named if s not in implicated)
        # A violation that implicates no suspect is a finding, and the challenge denies the
        # hypothesis; a corroborator's confirmed diagnostic stays confirmed (a finding too).
        outcome = ("denied" if kind == "environment" and found and not implicated
                   else done.outcome)
        self.record(planned, outcome, done.sensors, implicated, done.inconclusive,
                    done.elapsed_ms, done.reason, found)
        if kind == "environment":
            self.findings.extend(Found(name, "environmental_change", s, target) for s in found)
            if implicated:
                self.explained.update(implicated)
                self.add_cause(f"environmental_change:{target}", "environmental_change",
                               implicated, target)
            return
        if done.outcome in NOT_FIT:  # only a denial checks a corroborator out
            self.unfit.add(target)
        if implicated:
            self.add_cause(f"sensor_malfunction:{target}", "sensor_malfunction", (target,),
                           None, target)
        self.findings.extend(Found(name, "sensor_malfunction", s, None) for s in found)

    def stop(self) -> bool:
        """The termination rule, checked before every test."""
        if self.deadline:
            return True
        if not self.env_changed:
            return False
        if getattr(self.ctx.kb, "stops_at", self.ctx.kb.termination) == "paper":
            return True
        return all(s in self.explained for s in self.suspects)


def choose_case(kb: KnowledgeBase, type_: str, precondition: str | None, sensor: str
                ) -> RecoveryCase | None:
    """The most specific recovery case matching a cause (the first of equal specificity)."""
    sensor_type = kb.sensors[sensor].type if sensor else None
    best: RecoveryCase | None = None
    for case in kb.cases:
        if case.cause != type_:
            continue
        if case.precondition is not None and case.precondition != precondition:
            continue
        if case.sensor_type is not None and case.sensor_type != sensor_type:
            continue
        if case.sensor is not None and case.sensor != sensor:
            continue
        if best is None or case.specificity > best.specificity:
            best = case
    return best


def classify(kb: KnowledgeBase, plan: SensingPlan, failure: FailureReport,
             history: History, world: World, deadline_at: float,
             call_: Caller = inline_call) -> Classification:
    """Steps 1-4 of generate-and-test, then the recovery case of each cause.

    ``history`` holds (name, outcome, found) of the tests earlier handling rounds ran.
    """
    ctx = Context(kb, plan)
    state = _Classifying(ctx, world, deadline_at, call_, history)
    status, kinds_of = body_states(failure, ctx)
    state.explains = {s: explains(kb, k) for s, k in kinds_of.items()}
    kinds = {s: k or failure.kinds for s, k in kinds_of.items()}
    done = {entry[0] for entry in history}
    listed = 0
    new = first_suspects(failure, ctx, status)
    round_ = 1
    while True:
        for s in new:
            state.suspect(s, round_)
        for _, name, kind, target in order(generate(ctx, kinds, new), done):
            state.pending[listed] = (listed, name, kind, target, round_)
            listed += 1
            done.add(name)
        if round_ == 1:
            state.check_corroborators()
        state.test()
        if round_ == 1 and not state.causes and not state.deadline:
            new = [s for s in ctx.sensors if s not in state.suspects]
            if new:
                round_ = 2
                continue
        break
    if not state.causes and not state.deadline:
        state.add_cause("errant_expectation", "errant_expectation", (), None)

    by_round: dict[int, list[str]] = {}
    for s, r in state.suspects.items():
        by_round.setdefault(r, []).append(s)
    rounds = tuple(tuple(sorted(v, key=ctx.body_index.__getitem__))
                   for _, v in sorted(by_round.items()))
    tests = tuple(sorted(state.tests, key=lambda t: t.index))
    first_test = {t.name: t.index for t in tests}
    causes = []
    for key, entry in state.causes.items():
        case = choose_case(kb, entry["type"], entry["precondition"], entry["sensor"])
        causes.append(Cause(key, entry["type"], tuple(entry["sensors"]), entry["precondition"],
                            case, case.schemes if case else ("alert_planner",)))
    causes.sort(key=lambda c: (first_test.get(f"challenge:{c.precondition}",
                                              first_test.get(f"diagnostic:{c.sensors[0]}"
                                                             if c.sensors else "", 10**9)), c.key))
    return Classification(tuple(s for r in rounds for s in r), rounds, tests, tuple(causes),
                          state.deadline)


#: Combinations of schemes tried at most, as in sfxeh.handling.recovery.
MAX_COMBINATIONS = 256

Diagnose = Callable[[str], tuple[str, str]]
Challenge = Callable[[str, str], tuple[str, str]]

#: One cause's option: (cause, scheme, its place in the case, its unmet condition or "").
Option = tuple[Cause, str, int, str]


@dataclass
class Candidate:
    """A scheme per cause applied in turn on a copy of the plan, and what fusion would give."""

    combo: tuple[Option, ...]
    applicable: bool
    plan: SensingPlan | None = None
    fused: Any = None
    #: the failure the repaired plan is predicted to meet again (applied only while rounds remain)
    failure: Any = None

    @property
    def new_plan(self) -> bool:
        return any(name == "new_plan" for _, name, _, _ in self.combo)

    @property
    def alerts(self) -> bool:
        """Some cause's scheme alerts the planner (even one after a new plan, which ends the
        repair: the planner is still alerted)."""
        return any(name == "alert_planner" for _, name, _, _ in self.combo)

    @property
    def orders(self) -> tuple[int, ...]:
        return tuple(order for _, _, order, _ in self.combo)


class _Recovering:
    """The state of one recovery: the world as classification left it, the sensors out of
    service, and the checks a sensor passes before it joins the plan (each run once)."""

    def __init__(self, classification: Classification, plan: SensingPlan, kb: KnowledgeBase,
                 world: World, unavailable: tuple[str, ...], beliefs: Mapping[str, Belief],
                 diagnose: Diagnose | None, challenge: Challenge | None,
                 rounds_left: int = 0, history: History = ()) -> None:
        self.plan, self.kb, self.world, self.beliefs = plan, kb, world, beliefs
        self.rounds_left = rounds_left
        # what a next round could reuse: the tests run in this handling, and the findings
        self.ran = {h[0] for h in history} | {t.name for t in classification.tests
                                               if t.outcome != "skipped"}
        causes = {x for c in classification.causes for x in c.sensors}
        self.findings = ({x for h in history for x in h[2]}
                         | {x for t in classification.tests for x in t.found}) - causes
        self.diagnose, self.challenge = diagnose, challenge
        self.causes = classification.causes
        self.environment = dict(world.environment)
        self.out: list[str] = list(unavailable)
        for cause in self.causes:
            if cause.type == "environmental_change" and cause.precondition:
                self.environment[cause.precondition] = "violated"
            if cause.type in ("environmental_change", "sensor_malfunction"):
                self.out.extend(s for s in cause.sensors if s not in self.out)
        # diagnostics classification ran on this world count, not run again
        self.diagnosed: dict[str, str] = {t.target: t.outcome for t in classification.tests
                                          if t.kind == "diagnostic" and t.outcome != "skipped"}
        self.challenged: dict[tuple[str, str], str] = {}
        self.fit: dict[str, bool] = {}

    def alert(self, reason: str) -> Recovery:
        return Recovery("alert_planner", (), (), None, reason, (), self.environment,
                        tuple(self.out))

    # -- checking a sensor before it joins the plan ---------------------------------------------

    def diagnosis(self, sensor: str) -> str:
        if sensor not in self.diagnosed:
            self.diagnosed[sensor] = self.diagnose(sensor)[0] if self.diagnose else "inconclusive"
        return self.diagnosed[sensor]

    def challenge_of(self, pre: str, sensor: str) -> str:
        """The challenge of ``pre`` on ``sensor``'s own data; a corroborating sensor must pass its
        diagnostic first, or, with none for its type, its on-board self-test."""
        key = (pre, sensor)
        if key not in self.challenged:
            if any(not self.corroborates(u) for u in self.kb.preconditions[pre].uses):
                self.challenged[key] = "inconclusive"
            elif self.challenge is None:
                self.challenged[key] = "inconclusive"
            else:
                self.challenged[key] = self.challenge(pre, sensor)[0]
        return self.challenged[key]

    def corroborates(self, sensor: str) -> bool:
        spec = self.kb.sensors[sensor]
        if spec.type not in self.kb.diagnostics and spec.selftest:
            return self.world.selftest.get(sensor) == "pass"
        return self.diagnosis(sensor) == "denied"

    def fits(self, sensor: str) -> bool:
        """A sensor joins the plan only if no challenge of its pre-conditions on its own data
        confirms a violation or leaves it unclear and it passes its diagnostic."""
        if sensor not in self.fit:
            outcomes = []
            for pre in self.kb.preconditions_of(sensor):
                outcomes.append(self.challenge_of(pre.id, sensor))
                if outcomes[-1] == "confirmed":
                    break
            self.fit[sensor] = ("confirmed" not in outcomes and self.diagnosis(sensor) == "denied"
                                and all(o == "denied" for o in outcomes))
        return self.fit[sensor]

    # -- the schemes, on copies of the plan ------------------------------------------------------

    def empties(self, cause: Cause, working: SensingPlan) -> bool:
        """Would removing the cause's sensors leave no body of evidence (the paper's fallback)?"""
        return all(s in cause.sensors for s in working.sensors)

    def pruned(self, cause: Cause, working: SensingPlan) -> SensingPlan | None:
        targets = [s for s in cause.sensors if s in working.sensors]
        for sensor in targets:
            working = prune_sensor(working, sensor)
        return working if targets and working.bodies else None

    def backup_for(self, sensor: str, working: SensingPlan, used: list[str]) -> str | None:
        kb = self.kb
        available = set(self.world.available_sensors(kb.sensors))
        body = working.body_of(sensor)
        others = [s for s in (body.sensors if body else ()) if s != sensor]
        for backup in kb.sensors[sensor].backups:
            if backup not in available or backup in self.out:
                continue
            if backup in working.sensors or backup in used:
                continue
            if (body is not None and kb.sensors[backup].observes == body.description
                    and any(kb.sensors[s].type != kb.sensors[backup].type for s in others)):
                continue  # it would join like sensors of another type
            if any(self.environment.get(p.id) == "violated" for p in kb.preconditions_of(backup)):
                continue
            if backup in self.beliefs and self.fits(backup):
                return backup
        return None

    def replaced(self, cause: Cause, working: SensingPlan) -> SensingPlan | None:
        targets = [s for s in cause.sensors if s in working.sensors]
        used: list[str] = []
        for sensor in targets:
            backup = self.backup_for(sensor, working, used)
            if backup is None:
                return None
            working = replace_sensor(working, sensor, backup, self.kb.sensors[backup].observes)
            used.append(backup)
        return working if targets else None

    def selected(self, working: SensingPlan) -> SensingPlan | None:
        available = [s for s in self.world.available_sensors(self.kb.sensors) if s not in self.out]
        return self.kb.strategy.select(available, self.environment,
                                       exclude=(self.plan.id, working.id),
                                       out_of_service=self.out).plan

    def applied(self, cause: Cause, name: str, working: SensingPlan) -> SensingPlan | None:
        try:
            if name == "none":
                return working
            if name == "prune":
                return self.pruned(cause, working)
            if name == "replace":
                return self.replaced(cause, working)
            if name == "new_plan":
                return self.selected(working)
        except PlanError:
            return None
        return None

    def done(self, working: SensingPlan) -> Recovery:
        """The recovery that puts ``working`` in force."""
        implicated = [s for c in self.causes for s in c.sensors]
        before, after = self.plan.sensors, working.sensors  # properties that walk the plan
        removed = tuple(sorted((s for s in before if s not in after),
                               key=lambda s: implicated.index(s) if s in implicated
                               else len(implicated)))
        added = tuple(s for s in after if s not in before)
        if not removed and not added and working == self.plan:
            return self.alert("the causes concern no sensor of the plan")
        names = self.names
        action = ("new_plan" if "new_plan" in names else "replace" if "replace" in names
                  else "prune")
        return Recovery(action, removed, added, working, action, (), self.environment,
                        tuple(self.out))

    # -- the paper's method: each cause's first scheme, as written ------------------------------

    def as_written(self) -> Recovery:
        working = self.plan
        self.names: set[str] = set()
        for cause in self.causes:
            name = cause.schemes[0] if cause.schemes else "alert_planner"
            unmet = _unmet(cause, 0, self.kb, self.world, self.environment, self.out)
            if name == "alert_planner" or unmet and name not in REPAIRS:
                return self.alert(f"{cause.key}: {name} as written does not repair the plan")
            if not any(s in working.sensors for s in cause.sensors):
                return self.alert(f"{cause.key}: none of its sensors is in the plan")
            if name == "prune" and self.empties(cause, working):
                name = "new_plan"
            repaired = None if unmet else self.applied(cause, name, working)
            if repaired is None and name in REPAIRS:
                # not viable: the configuration module selects a new plan (section 3.2.2)
                repaired = self.applied(cause, "new_plan", working)
                name = "new_plan" if repaired is not None else name
            if repaired is None:
                return self.alert(f"{cause.key}: {name} does not apply")
            self.names.add(name)
            working = repaired
            if name == "new_plan":
                break
        return self.done(working)

    # -- sfxeh's method: every combination of the listed schemes, weighed -----------------------

    def options(self, cause: Cause) -> list[Option]:
        if cause.type != "errant_expectation" and not any(s in self.plan.sensors
                                                            for s in cause.sensors):
            return [(cause, "none", 0, "")]
        specs = list(cause.schemes) or ["alert_planner"]
        opts = [(cause, name, order, _unmet(cause, order, self.kb, self.world, self.environment,
                                             self.out))
                for order, name in enumerate(specs)]
        if set(REPAIRS) & set(specs) and "new_plan" not in specs:
            opts.append((cause, "new_plan", len(specs), ""))
        return opts

    def weigh(self, combo: tuple[Option, ...]) -> Candidate:
        working = self.plan
        for cause, name, order, unmet in combo:
            if unmet:
                return Candidate(combo, False)
            if name == "alert_planner":
                return Candidate(combo, True)
            if name == "new_plan" and order >= len(cause.schemes) \
                    and self.repair_viable(cause, working):
                return Candidate(combo, False)  # the fallback only when no listed repair is viable
            repaired = self.applied(cause, name, working)
            if repaired is None:
                return Candidate(combo, False)
            working = repaired
            if name == "new_plan":
                break
        if any(s not in self.beliefs for s in working.sensors):
            return Candidate(combo, True, working)
        outcome = execute(working, {s: self.beliefs[s] for s in working.sensors})
        if outcome.failure is not None:  # by certainty: only while rounds remain, after the rest
            return Candidate(combo, self.choice != "certainty" or self.rounds_left > 0
                             and self.left_to_find(working), working, outcome.fused,
                             outcome.failure)
        return Candidate(combo, True, working, outcome.fused)

    def repair_viable(self, cause: Cause, working: SensingPlan) -> bool:
        """Whether one of the repairs the cause's case lists applies to ``working``."""
        return any(name in REPAIRS
                   and not _unmet(cause, order, self.kb, self.world, self.environment, self.out)
                   and self.applied(cause, name, working) is not None
                   for order, name in enumerate(cause.schemes))

    def left_to_find(self, working: SensingPlan) -> bool:
        """A sensor of ``working`` with a finding, or with a test not yet run in this handling."""
        for sensor in working.sensors:
            names = [f"challenge:{p.id}" for p in self.kb.preconditions_of(sensor)]
            if self.kb.diagnostic_for(sensor) is not None:
                names.append(f"diagnostic:{sensor}")
            if sensor in self.findings or any(n not in self.ran for n in names):
                return True
        return False

    def preference(self, c: Candidate) -> tuple:
        if self.choice != "certainty":
            return (c.orders,)
        fused, failure = c.fused, c.failure
        left = ((len({s for e in failure.errors for s in e.sensors}),
                 1.0 if failure.conflict is None else round(failure.conflict, 9))
                if failure is not None else (0, 0.0))
        return (failure is not None, 2 if c.alerts else 1 if c.new_plan else 0,
                fused is None and failure is None, *left,
                round(fused.dontknow, 9) if fused else 1.0,
                -round(fused.support, 9) if fused else 0.0, c.orders)

    def weighed(self) -> Recovery:
        combos = itertools.islice(itertools.product(*(self.options(c) for c in self.causes)),
                                  MAX_COMBINATIONS)
        candidates = [self.weigh(combo) for combo in combos]
        while True:
            usable = [c for c in candidates if c.applicable]
            if not usable:
                return self.alert("no recovery scheme is applicable")
            best = min(usable, key=self.preference)
            newcomers = ([s for s in best.plan.sensors if s not in self.plan.sensors]
                         if best.new_plan and best.plan is not None else [])
            failed = next((s for s in newcomers if not self.fits(s)), None)
            if failed is None:
                break
            # a new plan's sensor that fails its checks refuses the plan and goes out of service
            self.out.append(failed)
            at = candidates.index(best)
            candidates[at] = Candidate(best.combo, False)
            candidates.insert(at + 1, self.weigh(best.combo))
        if best.alerts:
            return self.alert("the recovery case alerts the planner")
        assert best.plan is not None
        self.names = {name for _, name, _, _ in best.combo}
        return self.done(best.plan)

    def run(self, deadline_reached: bool) -> Recovery:
        if any(c.type == "errant_expectation" for c in self.causes):
            return self.alert("errant expectation")
        if deadline_reached and not any(c.type == "environmental_change" for c in self.causes):
            return self.alert("the deadline passed with no environmental change confirmed")
        self.choice = getattr(self.kb, "choice", getattr(self.kb, "choose", "certainty"))
        return self.as_written() if self.choice == "as_written" else self.weighed()


def _unmet(cause: Cause, order: int, kb: KnowledgeBase, world: World,
           environment: Mapping[str, str], out: list[str]) -> str:
    """Why the conditions the case sets on its ``order``-th scheme do not hold; "" when they do."""
    condition = cause.condition(order) if hasattr(cause, "condition") else None
    if condition is None:
        return ""
    available = set(world.available_sensors(kb.sensors)) - set(out)
    for sensor in condition.available:
        if sensor not in available:
            return f"needs {sensor}"
    for pre, state in condition.environment:
        if environment.get(pre, "ok") != state:
            return f"needs {pre} {state}"
    return ""


def recover(classification: Classification, plan: SensingPlan, kb: KnowledgeBase, world: World,
            unavailable: tuple[str, ...] = (), beliefs: Mapping[str, Belief] | None = None,
            diagnose: Diagnose | None = None, challenge: Challenge | None = None,
            rounds_left: int = 0, history: History = ()) -> Recovery:
    """The planner.  Under the paper's method (``choice`` ``as_written``) each cause's first
    scheme is applied in turn, with no prediction (a prune that would empty the plan becomes a
    new plan).  Otherwise every combination of the causes' schemes is tried on a copy of the
    plan and its fusion predicted with the beliefs at hand; ``choose: certainty`` keeps the best
    that would not fail again (a repair of the plan over a new plan, either over an alert, then
    a prediction over none, the least uncertainty, the most support, the schemes listed first),
    and while ``rounds_left`` the best predicted to fail again when none would hold,
    ``choose: first`` the schemes listed first.  A backup, and a new plan's sensor not in the
    failed plan, must pass the challenges of its pre-conditions on its own data and its
    diagnostic; a newcomer that fails refuses its plan and the schemes are weighed again.
    """
    return _Recovering(classification, plan, kb, world, unavailable, beliefs or {}, diagnose,
                       challenge, rounds_left, history).run(classification.deadline_reached)


def diagnoser(kb: KnowledgeBase, world: World, deadline_at: float, call_: Caller) -> Diagnose:
    """Runs a sensor's diagnostic before it joins the plan: (outcome, reason)."""
    def diagnose(sensor: str) -> tuple[str, str]:
        if kb.diagnostic_for(sensor) is None:
            return "inconclusive", "no diagnostic"
        function, query, budget = diagnostic_query(kb, world, sensor)
        budget = min(budget, max(deadline_at - time.monotonic(), 0.0))
        finding, timed_out = call_(function, query, budget)
        if timed_out or finding is None:
            return "timeout", "no answer within the budget"
        return finding.outcome, finding.reason
    return diagnose


def challenger(kb: KnowledgeBase, world: World, deadline_at: float, call_: Caller) -> Challenge:
    """Runs a pre-condition's challenge on one sensor's own data before it joins the plan."""
    def challenge(pre_id: str, sensor: str) -> tuple[str, str]:
        pre = kb.preconditions[pre_id]
        sensors = (sensor,) if sensor in pre.sensors else ()
        if not sensors:
            return "denied", f"{sensor} does not depend on {pre_id}"
        params = {"expected": {sensor: pre.expected[sensor]}, **pre.params}
        query = _query(world, sensors, params, sensors + pre.uses, kb.bits, kb.types, pre.uses)
        budget = min(pre.budget, max(deadline_at - time.monotonic(), 0.0))
        finding, timed_out = call_(pre.function, query, budget)
        if timed_out or finding is None:
            return "timeout", "no answer within the budget"
        if finding.outcome == "confirmed" and sensor not in finding.sensors:
            return "error", "confirmed a change for no sensor asked"
        if finding.outcome == "denied" and sensor in finding.inconclusive:
            return "inconclusive", finding.reason
        return finding.outcome, finding.reason
    return challenge


Classify = Callable[[KnowledgeBase, SensingPlan, FailureReport, History, World,
                     float, Caller], Classification]


def handle(kb: KnowledgeBase, plan: SensingPlan, beliefs: Mapping[str, Belief], world: World,
           classify_: Classify = classify, call_: Caller = inline_call) -> Result:
    """One exception: SFX execution, classification, recovery, resumed fusion, for a few rounds."""
    deadline_at = time.monotonic() + kb.deadline
    execution = execute(plan, beliefs)
    if execution.failure is None:
        return Result("no_failure", plan, (), None)
    rounds: list[Round] = []
    current, history, unavailable = plan, (), ()
    for index in range(1, kb.max_rounds + 1):
        failure = execution.failure
        assert failure is not None
        classification = classify_(kb, current, failure, history, world, deadline_at, call_)
        recovery = recover(classification, current, kb, world, unavailable, beliefs,
                           diagnoser(kb, world, deadline_at, call_),
                           challenger(kb, world, deadline_at, call_), kb.max_rounds - index,
                           history)
        history = history + tuple((t.name, t.outcome, t.found) for t in classification.tests
                                  if t.outcome != "skipped")
        if recovery.plan_after is None:
            rounds.append(Round(index, current, failure, classification, recovery, None))
            return Result("planner_alerted", current, tuple(rounds), recovery.reason)
        repaired = recovery.plan_after
        sensors = repaired.sensors
        if any(s not in beliefs for s in sensors):
            rounds.append(Round(index, current, failure, classification, recovery, None))
            return Result("replanned", repaired, tuple(rounds), None)
        resumed = execute(repaired, {s: beliefs[s] for s in sensors})
        rounds.append(Round(index, current, failure, classification, recovery, resumed))
        current = repaired
        world = world.with_environment(recovery.environment)
        unavailable = recovery.unavailable
        if resumed.failure is None:
            replanned = any(r.recovery.action == "new_plan" for r in rounds)
            return Result("replanned" if replanned else "recovered", current, tuple(rounds), None)
        execution = resumed
    return Result("planner_alerted", current, tuple(rounds), "still failing")


__all__ = ["Classification", "Context", "Done", "Result", "classify", "handle", "inline_call",
           "recover", "run_test", "threaded_call"]

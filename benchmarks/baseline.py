"""A plain-Python reference for SFX-EH's classification and recovery, to time sfxeh against.

The same logic as ``sfxeh.engine`` (its rules), ``sfxeh.recovery`` and ``sfxeh.handler``, written
as straightforward functions over lists and dicts, with no rule engine:

1. suspects: the bodies that reported missing or uncertain data, or every body on high conflict;
2. hypotheses: a challenge per pre-condition a suspect depends on (ranked by the pre-condition's
   order, so environmental challenges come first), a diagnostic per diagnosable suspect (ranked by
   body order), and before each challenge the diagnostics of the sensors it uses actively;
3. test execution in that order: a diagnostic of a sensor that a confirmed change explains is
   skipped, a challenge whose corroborating sensor failed is inconclusive; testing stops when the
   confirmed changes explain every suspect (or, under the paper's rule, at the first change);
4. nothing confirmed in the first round: every other body becomes suspect and steps 2-3 run again;
   still nothing: errant expectation;
5. the recovery case per cause (most specific first), then recovery: every combination of the
   causes' schemes (prune, replace by a backup that passes its diagnostic, new plan, alert) on a
   copy of the plan, its fusion predicted with the beliefs at hand; the best that would not
   fail again wins.

What it shares with sfxeh is data, not logic: the knowledge-base model, the plan and its pure
repair operations ``prune_sensor`` and ``replace_sensor``, the sensing strategy's ``select``,
SFX execution (``sfxeh.execution.execute``) and the sensor-module interface.  Sensor-module functions run
inline (``sfxeh.sensormodule.call``), not through sfxeh's budgeted thread pool; ``handle`` takes
``call`` to change that.  ``classify`` is a parameter of ``handle`` so that the CLIPS version
(``clips_baseline.py``) plugs into the same handling loop.
"""

from __future__ import annotations

import itertools
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from sfxeh.belief import Belief
from sfxeh.engine import CauseRecord as Cause  # a plain record; nothing of the engine runs
from sfxeh.errors import PlanError
from sfxeh.execution import Execution, FailureReport, execute
from sfxeh.knowledge import KnowledgeBase, RecoveryCase
from sfxeh.plan import SensingPlan, prune_sensor, replace_sensor
from sfxeh.sensormodule import Finding, SensorQuery, call
from sfxeh.world import World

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
    return SensorQuery(
        sensors=sensors, params=params,
        frames={s: world.frames[s] for s in involved if s in world.frames},
        scans={s: world.scans[s] for s in involved if s in world.scans},
        selftest={s: world.selftest[s] for s in involved if s in world.selftest},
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
        self.unfit: set[str] = set()         # corroborators that failed their check
        self.unchecked: set[str] = set()     # challenges with a corroborator that cannot be checked
        self.env_changed = False
        self.deadline = False
        self.causes: dict[str, dict[str, Any]] = {}
        self.findings = [found_by(name, s) for name, _, found in history for s in found]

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
            if f.sensor != sensor:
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
                    self.record(self.pending.pop(index), outcome, reason="blocked")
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
        implicated = tuple(s for s in done.named if s in self.suspects)
        found = tuple(s for s in done.named if s not in self.suspects)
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
        if done.outcome in ("confirmed", "error", "timeout"):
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


#: Combinations of schemes tried at most, as in sfxeh.recovery.
MAX_COMBINATIONS = 256

Diagnose = Callable[[str], tuple[str, str]]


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
            diagnose: Diagnose | None = None) -> Recovery:
    """The planner: try every combination of the causes' schemes on a copy of the plan, predict
    each repaired plan's fusion with the beliefs at hand, keep the best one that would not fail.

    Best (``choose: certainty``): not one that alerts the planner, then one with a prediction, the
    least uncertainty, the most support, and the schemes listed first.  ``choose: first`` (the
    paper's): the schemes listed first, even if the repaired plan would fail again.  A cause
    whose sensors are outside the plan needs no repair; a prune that would empty the plan falls
    back to a new plan.
    """
    first = getattr(kb, "choice", getattr(kb, "choose", "certainty")) != "certainty"
    beliefs = beliefs or {}
    causes = classification.causes
    environment = dict(world.environment)
    out: list[str] = list(unavailable)
    for cause in causes:
        if cause.type == "environmental_change" and cause.precondition:
            environment[cause.precondition] = "violated"
        if cause.type in ("environmental_change", "sensor_malfunction"):
            out.extend(s for s in cause.sensors if s not in out)
    checked: dict[str, tuple[str, str]] = {}

    def alert(reason: str, schemes: tuple[tuple[str, str], ...] = ()) -> Recovery:
        return Recovery("alert_planner", (), (), None, reason, schemes, environment, tuple(out))

    if any(c.type == "errant_expectation" for c in causes):
        return alert("errant expectation", (("errant_expectation", "alert_planner"),))
    if classification.deadline_reached and not any(c.type == "environmental_change"
                                                   for c in causes):
        return alert("the deadline passed with no environmental change confirmed")

    def pruned(cause: Cause, working: SensingPlan) -> SensingPlan | None:
        current = set(working.sensors)
        targets = [s for s in cause.sensors if s in current]
        for sensor in targets:
            working = prune_sensor(working, sensor)
        return working if targets and working.bodies else None

    def backup_for(sensor: str, working: SensingPlan, used: list[str]) -> str | None:
        available = set(world.available_sensors(kb.sensors))
        current = set(working.sensors)
        for backup in kb.sensors[sensor].backups:
            if backup not in available or backup in out or backup in current \
                    or backup in used or backup not in beliefs:
                continue
            if any(environment.get(p.id) == "violated" for p in kb.preconditions_of(backup)):
                continue
            if backup not in checked:
                checked[backup] = diagnose(backup) if diagnose else ("inconclusive", "")
            if checked[backup][0] == "denied":
                return backup
        return None

    def replaced(cause: Cause, working: SensingPlan) -> SensingPlan | None:
        current = set(working.sensors)
        targets = [s for s in cause.sensors if s in current]
        used: list[str] = []
        for sensor in targets:
            backup = backup_for(sensor, working, used)
            if backup is None:
                return None
            working = replace_sensor(working, sensor, backup, kb.sensors[backup].observes)
            used.append(backup)
        return working if targets else None

    def selected(working: SensingPlan) -> SensingPlan | None:
        available = [s for s in world.available_sensors(kb.sensors) if s not in out]
        return kb.strategy.select(available, environment, exclude=(plan.id, working.id)).plan

    in_plan = set(plan.sensors)
    options = []
    for cause in causes:
        if cause.type != "errant_expectation" and not any(s in in_plan for s in cause.sensors):
            options.append([("none", 0, "")])
            continue
        specs = list(cause.schemes) or ["alert_planner"]
        opts = [(name, order, _unmet(cause, order, kb, world, environment, out))
                for order, name in enumerate(specs)]
        names = {name for name, _, _ in opts}
        if "prune" in names and "new_plan" not in names:
            opts.append(("new_plan", len(specs), ""))
        options.append(opts)

    best: tuple | None = None
    for combo in itertools.islice(itertools.product(*options), MAX_COMBINATIONS):
        working: SensingPlan | None = plan
        alerts = False
        for cause, (name, order, unmet) in zip(causes, combo):
            if unmet:
                working = None
                break
            if name == "alert_planner":
                alerts = True
                break
            assert working is not None
            before = working
            try:
                if name == "none":
                    pass
                elif name == "prune":
                    working = pruned(cause, working)
                elif name == "replace":
                    working = replaced(cause, working)
                elif name == "new_plan":
                    working = selected(working)
                else:
                    working = None
            except PlanError:
                working = None
            if working is None:
                break
            if name == "new_plan":
                if order >= len(cause.schemes):  # the fallback: only if pruning empties the plan
                    emptied = before
                    for sensor in cause.sensors:
                        if sensor in emptied.sensors:
                            emptied = prune_sensor(emptied, sensor)
                    if emptied.bodies:
                        working = None
                break
        if not alerts and working is None:
            continue
        fused = None
        if not alerts:
            assert working is not None
            sensors = working.sensors
            if all(s in beliefs for s in sensors):
                outcome = execute(working, {s: beliefs[s] for s in sensors})
                if outcome.failure is not None and not first:
                    continue
                fused = outcome.fused
        orders = tuple(o for _, o, _ in combo)
        key = (orders,) if first else (alerts, fused is None,
                                       round(fused.dontknow, 9) if fused else 1.0,
                                       -round(fused.support, 9) if fused else 0.0, orders)
        if best is None or key < best[0]:
            best = (key, combo, None if alerts else working)
    if best is None:
        return alert("no recovery scheme is applicable")
    _, combo, working = best
    schemes = tuple((c.key, name) for c, (name, _, _) in zip(causes, combo))
    names = {name for name, _, _ in combo}
    if working is None:
        return alert("the recovery case alerts the planner", schemes)
    implicated = [s for c in causes for s in c.sensors]
    before, after = plan.sensors, working.sensors  # properties that walk the plan: once each
    removed = tuple(sorted((s for s in before if s not in after),
                           key=lambda s: implicated.index(s) if s in implicated else len(implicated)))
    added = tuple(s for s in after if s not in before)
    action = "new_plan" if "new_plan" in names else "replace" if "replace" in names else "prune"
    if not removed and not added and working == plan:
        return alert("the causes concern no sensor of the plan", schemes)
    return Recovery(action, removed, added, working, action, schemes, environment, tuple(out))


def diagnoser(kb: KnowledgeBase, world: World, deadline_at: float, call_: Caller) -> Diagnose:
    """Runs a backup sensor's diagnostic before it replaces a failed one: (outcome, reason)."""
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
                           diagnoser(kb, world, deadline_at, call_))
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

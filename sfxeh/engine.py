"""The exception-handling engine: SFX-EH's generate-and-test classification and case selection.

One experta ``KnowledgeEngine`` class is built per knowledge base, *before* it is instantiated
(experta collects rules from the class when the engine is created; rules added afterwards never
fire).  Its rule sets are mixins, applied in the paper's order through a ``Phase`` fact:

``suspects``  identify suspect bodies of evidence (``SuspectRules``)
``generate``  candidate hypotheses from the knowledge base (``build_hypothesis_rules``) and the
              diagnostics that gate actively used sensors (``OrderingRules``)
``order``     number the test list (``OrderingRules``)
``test``      run the tests in order through the sensor modules (``TestRules``) until the
              termination rule (``ExplainSuspectsTermination`` or ``PaperTermination``) says stop
``classified`` return to step 1 or settle the cause (``ClassificationRules``)
``recover``   pick a recovery case per cause (``build_recovery_rules``)

Rules with equal salience fire in an order experta derives from hashes, so every place where order
matters is made explicit: phases by salience, the test list by ``rank``, results by index.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

from . import facts as F
from .compat import (
    AS, FORALL, MATCH, NOT, FastEngineMixin, KnowledgeEngine, L, PlainDepthStrategy, Rule,
    TypedReteMatcher,
)
from .ehks import EHKS
from .knowledge import FAILURE_KINDS, KnowledgeBase, RecoveryCase, SchemeCondition
from .sensormodule import Finding, Runner, SensorQuery
from .world import World

# Salience bands: within a phase, work first (>= 0), then the phase's exit (< 0).
_EXIT = -100

OUTCOMES = ("confirmed", "denied", "inconclusive", "error", "timeout", "skipped")


@dataclass(frozen=True)
class TestRecord:
    index: int
    name: str
    kind: str                      # "environment" or "diagnostic"
    target: str                    # the pre-condition or the sensor
    sensors: tuple[str, ...]       # the sensors the test was about
    outcome: str
    implicated: tuple[str, ...]    # violating / malfunctioning sensors (confirmed only)
    inconclusive: tuple[str, ...]
    evidence: dict[str, Any]
    reason: str
    why: str
    round: int
    elapsed_ms: float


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
    hypotheses: tuple[tuple[str, str, str], ...]     # (test name, kind, why) in test order
    tests: tuple[TestRecord, ...]
    confirmed: tuple[str, ...]
    causes: tuple[CauseRecord, ...]
    deadline_reached: bool
    fired: tuple[str, ...] = field(default=(), repr=False)


class _Base(FastEngineMixin, KnowledgeEngine):
    """State and helpers shared by the rule mixins (no rules here)."""

    __strategy__ = PlainDepthStrategy
    __matcher__ = TypedReteMatcher
    kb: KnowledgeBase

    def __init__(self) -> None:
        super().__init__()
        # One runner per engine: a slow test of one perceptual process never queues another's.
        self._runner = Runner()
        weakref.finalize(self, self._runner.close)  # the runner's thread ends with its engine
        self._begin(None, World(), float("inf"))

    def _begin(self, ehks: EHKS | None, world: World, deadline_at: float,
               remembered: tuple[str, ...] = ()) -> None:
        self._remembered = remembered
        self._ehks = ehks
        self._world = world
        self._deadline_at = deadline_at
        self._tests: list[TestRecord] = []
        self._pending: dict[int, tuple[str, str, str, str, int]] = {}
        self._suspects: dict[str, int] = {}
        self._causes: dict[str, dict[str, Any]] = {}
        self._chosen: dict[str, int] = {}
        self._deadline_reached = False
        self._fired: list[str] = []

    # -- helpers called from rules --------------------------------------------------------------

    def _why(self, index: int) -> str:
        entry = self._pending.get(index)
        return entry[3] if entry else ""

    def _note(self, rule: str) -> None:
        self._fired.append(rule)

    def _set_phase(self, phase: Any, name: str, round_: int | None = None) -> None:
        self.modify(phase, name=name, round=phase["round"] if round_ is None else round_)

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

    def _query(self, kind: str, target: str) -> tuple[Callable[[SensorQuery], Finding],
                                                       SensorQuery, float]:
        plan_sensors = self._ehks.plan.sensors if self._ehks else ()
        return build_query(self.kb, self._world, kind, target, plan_sensors)

    def _run_test(self, test: Any, cursor: Any) -> None:
        index, name, kind, target = test["index"], test["name"], test["kind"], test["target"]
        why = self._why(index)
        now = time.monotonic()
        if now >= self._deadline_at:
            self._deadline_reached = True
            self._record(test, "skipped", (), (), (), {}, "the handling deadline was reached", why, 0.0)
            self.modify(cursor, index=index + 1)
            self.declare(F.DeadlineReached())
            return
        function, query, budget = self._query(kind, target)
        budget = min(budget, max(self._deadline_at - now, 0.0))
        started = time.perf_counter()
        finding, timed_out = self._runner.run(function, query, budget)
        elapsed = (time.perf_counter() - started) * 1000.0
        if timed_out or finding is None:
            self._record(test, "timeout", query.sensors, (), (), {},
                         f"no answer within its budget of {budget:.3f} s", why, elapsed)
            if kind == "diagnostic":
                self.declare(F.Faulty(sensor=target))
        elif kind == "environment":
            self._environment_outcome(test, query, finding, why, elapsed)
        else:
            self._diagnostic_outcome(test, query, finding, why, elapsed)
        self.modify(cursor, index=index + 1)

    def _environment_outcome(self, test: Any, query: SensorQuery, finding: Finding, why: str,
                             elapsed: float) -> None:
        target = test["target"]
        outcome = finding.outcome
        violators = tuple(s for s in query.sensors if s in finding.sensors)
        reason = finding.reason
        if outcome == "confirmed" and not violators:
            outcome, reason = "error", (f"confirmed a change but named none of the challenged "
                                        f"sensors {list(query.sensors)}: {finding.reason}")
        inconclusive = tuple(s for s in query.sensors if s in finding.inconclusive)
        self._record(test, outcome, query.sensors, violators if outcome == "confirmed" else (),
                     inconclusive, dict(finding.evidence), reason, why, elapsed)
        if outcome == "confirmed":
            self.declare(F.EnvironmentChanged(precondition=target))
            for sensor in violators:
                self.declare(F.Explained(sensor=sensor))
            self._add_cause(f"environmental_change:{target}", "environmental_change", violators,
                            target)

    def _diagnostic_outcome(self, test: Any, query: SensorQuery, finding: Finding, why: str,
                            elapsed: float) -> None:
        target = test["target"]
        outcome = finding.outcome
        self._record(test, outcome, query.sensors, (target,) if outcome == "confirmed" else (),
                     tuple(finding.inconclusive), dict(finding.evidence), finding.reason, why,
                     elapsed)
        if outcome == "confirmed":
            self.declare(F.Faulty(sensor=target))
            self._add_cause(f"sensor_malfunction:{target}", "sensor_malfunction", (target,), "",
                            target)
        elif outcome == "denied":
            self.declare(F.Healthy(sensor=target))
        elif outcome == "error":
            self.declare(F.Faulty(sensor=target))

    def _record(self, test: Any, outcome: str, sensors: tuple[str, ...], implicated: tuple[str, ...],
                inconclusive: tuple[str, ...], evidence: dict[str, Any], reason: str, why: str,
                elapsed: float) -> None:
        self._tests.append(TestRecord(
            index=test["index"], name=test["name"], kind=test["kind"], target=test["target"],
            sensors=sensors or self._default_sensors(test), outcome=outcome, implicated=implicated,
            inconclusive=inconclusive, evidence=evidence, reason=reason, why=why,
            round=self._pending.get(test["index"], ("", "", "", "", 1))[4],
            elapsed_ms=round(elapsed, 3),
        ))
        self.modify(test, status=outcome)

    def _default_sensors(self, test: Any) -> tuple[str, ...]:
        if test["kind"] == "diagnostic":
            return (test["target"],)
        pre = self.kb.preconditions[test["target"]]
        plan_sensors = set(self._ehks.plan.sensors) if self._ehks else set()
        return tuple(s for s in pre.sensors if s in plan_sensors)


def build_query(kb: KnowledgeBase, world: World, kind: str, target: str,
                plan_sensors: Iterable[str]) -> tuple[Callable[[SensorQuery], Finding],
                                                      SensorQuery, float]:
    """The sensor-module function, its query and its time budget for one test."""
    in_plan = set(plan_sensors)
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
    query = SensorQuery(
        sensors=sensors,
        params=params,
        frames={s: world.frames[s] for s in involved if s in world.frames},
        scans={s: world.scans[s] for s in involved if s in world.scans},
        selftest={s: world.selftest[s] for s in involved if s in world.selftest},
        bits=kb.bits,
        types=kb.types,
        uses=uses,
    )
    return function, query, budget


# -- the rule sets ---------------------------------------------------------------------------------


class SuspectRules:
    """Step 1: identify suspect bodies of evidence."""

    @Rule(F.Phase(name="suspects", round=1), F.Error(kind=~L("high_conflict"), sensor=MATCH.s))
    def suspect_failed_body(self, s: str) -> None:
        """Missing or uncertain data: the body that reported it is the suspect."""
        self._note("suspect_failed_body")
        self._suspects.setdefault(s, 1)
        self.declare(F.Suspect(sensor=s, round=1))

    @Rule(F.Phase(name="suspects", round=1), F.FailureKind(kind="high_conflict"),
          F.BodyOfEvidence(sensor=MATCH.s))
    def suspect_every_body_on_conflict(self, s: str) -> None:
        """High conflict: the culprit is not apparent, so every body is suspect."""
        self._note("suspect_every_body_on_conflict")
        self._suspects.setdefault(s, 1)
        self.declare(F.Suspect(sensor=s, round=1))

    @Rule(F.Phase(name="suspects", round=MATCH.r), F.BodyOfEvidence(sensor=MATCH.s),
          NOT(F.Suspect(sensor=MATCH.s)))
    def widen_suspects(self, r: int, s: str) -> None:
        """Back at step 1 with nothing confirmed: every body not yet suspected becomes suspect."""
        if r == 1:
            return
        self._note("widen_suspects")
        self._suspects.setdefault(s, r)
        self.declare(F.Suspect(sensor=s, round=r))



def _phase_exit(current: str, following: str, rule_name: str) -> Any:
    """A rule that moves from ``current`` to ``following`` once no work rule of ``current`` fires."""

    @Rule(AS.phase << F.Phase(name=current), salience=_EXIT)
    def exit_phase(self: _Base, phase: Any) -> None:
        self._note(rule_name)
        self._set_phase(phase, following)

    exit_phase.__name__ = rule_name
    return exit_phase


SuspectRules.suspects_identified = _phase_exit(  # type: ignore[attr-defined]
    "suspects", "generate", "suspects_identified")


class OrderingRules:
    """Step 2, the order: environmental challenges first, diagnostics gate active sensors."""

    @Rule(F.Phase(name="generate"),
          F.Hypothesis(kind="environment", target=MATCH.p, rank=MATCH.rank),
          F.ActiveUse(precondition=MATCH.p, sensor=MATCH.u, index=MATCH.j, has_diagnostic=True))
    def diagnose_corroborating_sensor(self, p: str, rank: tuple, u: str, j: int) -> None:
        """A sensor used actively to test a hypothesis must pass its own diagnostic first."""
        self._note("diagnose_corroborating_sensor")
        self.declare(F.Hypothesis(
            name=f"diagnostic:{u}", kind="diagnostic", target=u, rank=(rank[0], rank[1], 0, j),
            why=f"{u} is used actively by the {p} challenge, so its diagnostic runs before it",
            gates=f"challenge:{p}"))

    generate_done = _phase_exit("generate", "order", "hypotheses_generated")

    @Rule(AS.phase << F.Phase(name="order", round=MATCH.r))
    def number_tests(self, phase: Any, r: int) -> None:
        """Sort this round's hypotheses by rank into the test list, skipping tests already run."""
        self._note("number_tests")
        best: dict[str, Any] = {}
        done = {f["name"] for f in self.facts.values() if isinstance(f, (F.PastTest, F.PlannedTest))}
        for fact in self.facts.values():
            if isinstance(fact, F.Hypothesis) and fact["name"] not in done:
                seen = best.get(fact["name"])
                if seen is None or tuple(fact["rank"]) < tuple(seen["rank"]):
                    best[fact["name"]] = fact
        cursor = next(f for f in self.facts.values() if isinstance(f, F.Cursor))
        start = cursor["count"]
        remembered = set(self._remembered)
        preferred = remembered | {n for n, f in best.items() if f.get("gates") in remembered}

        def key(fact: Any) -> tuple[Any, ...]:
            return (fact["name"] not in preferred, tuple(fact["rank"]), fact["name"])

        ordered = sorted(best.values(), key=key)
        for offset, fact in enumerate(ordered):
            index = start + offset
            why = fact["why"]
            if fact["name"] in preferred:
                why += ("; moved first: the case library remembers this cause for the same "
                        "failure signature")
            self._pending[index] = (fact["name"], fact["kind"], fact["target"], why, r)
            self.declare(F.PlannedTest(index=index, name=fact["name"], kind=fact["kind"],
                                       target=fact["target"], status="pending"))
        self.modify(cursor, count=start + len(ordered))
        self._set_phase(phase, "test")


class TestRules:
    """Step 3: run the tests in the order of the list, through the sensor modules."""

    @Rule(F.Phase(name="test"), AS.cursor << F.Cursor(index=MATCH.i),
          AS.test << F.PlannedTest(index=MATCH.i, kind="diagnostic", target=MATCH.s,
                                      status="pending"),
          F.Explained(sensor=MATCH.s), salience=10)
    def skip_explained_diagnostic(self, cursor: Any, test: Any, s: str) -> None:
        """A confirmed environmental change already explains this suspect."""
        self._note("skip_explained_diagnostic")
        self._record(test, "skipped", (s,), (), (), {},
                     f"{s} is explained by a confirmed environmental change",
                     self._why(test["index"]), 0.0)
        self.modify(cursor, index=cursor["index"] + 1)

    @Rule(F.Phase(name="test"), AS.cursor << F.Cursor(index=MATCH.i),
          AS.test << F.PlannedTest(index=MATCH.i, kind="environment", target=MATCH.p,
                                      status="pending"),
          F.ActiveUse(precondition=MATCH.p, sensor=MATCH.u), F.Faulty(sensor=MATCH.u),
          salience=10)
    def challenge_without_corroboration(self, cursor: Any, test: Any, p: str, u: str) -> None:
        """A corroborating sensor failed its diagnostic: the challenge cannot confirm anything."""
        self._note("challenge_without_corroboration")
        self._record(test, "inconclusive", (), (), (), {},
                     f"corroborating sensor {u} failed its diagnostic, so the {p} challenge "
                     "cannot be trusted", self._why(test["index"]), 0.0)
        self.modify(cursor, index=cursor["index"] + 1)

    @Rule(F.Phase(name="test"), AS.cursor << F.Cursor(index=MATCH.i),
          AS.test << F.PlannedTest(index=MATCH.i, status="pending"),
          NOT(F.DeadlineReached()))
    def run_next_test(self, cursor: Any, test: Any) -> None:
        self._note("run_next_test")
        self._run_test(test, cursor)

    @Rule(AS.phase << F.Phase(name="test"), F.DeadlineReached(), salience=30)
    def stop_at_deadline(self, phase: Any) -> None:
        """Out of time: decide with what has been confirmed so far."""
        self._note("stop_at_deadline")
        self._deadline_reached = True
        self._set_phase(phase, "classified")

    @Rule(AS.phase << F.Phase(name="test"), F.Cursor(index=MATCH.n, count=MATCH.n),
          salience=-10)
    def stop_when_every_test_ran(self, phase: Any) -> None:
        self._note("stop_when_every_test_ran")
        self._set_phase(phase, "classified")


class ExplainSuspectsTermination:
    """sfxeh's termination: stop early only when confirmed changes explain every suspect.

    The paper stops at the first confirmed environmental change and so missed an independent
    ultrasonics malfunction (section 4.3); here the diagnostics of unexplained suspects still run.
    """

    @Rule(AS.phase << F.Phase(name="test"), F.EnvironmentChanged(),
          FORALL(F.Suspect(sensor=MATCH.s), F.Explained(sensor=MATCH.s)), salience=20)
    def stop_when_changes_explain_every_suspect(self, phase: Any) -> None:
        self._note("stop_when_changes_explain_every_suspect")
        self._set_phase(phase, "classified")


class PaperTermination:
    """The paper's termination: stop as soon as an environmental change is confirmed."""

    @Rule(AS.phase << F.Phase(name="test"), F.EnvironmentChanged(), salience=20)
    def stop_at_first_environmental_change(self, phase: Any) -> None:
        self._note("stop_at_first_environmental_change")
        self._set_phase(phase, "classified")


class ClassificationRules:
    """Step 4: a confirmed cause ends classification; otherwise back to step 1, then the planner."""

    @Rule(AS.phase << F.Phase(name="classified", round=1), NOT(F.Cause()),
          NOT(F.DeadlineReached()), F.BodyOfEvidence(sensor=MATCH.s),
          NOT(F.Suspect(sensor=MATCH.s)), salience=10)
    def return_to_step_one(self, phase: Any, s: str) -> None:
        """Nothing confirmed among the first suspects: suspect the other bodies too."""
        self._note("return_to_step_one")
        self._set_phase(phase, "suspects", 2)

    @Rule(F.Phase(name="classified"), NOT(F.Cause()), NOT(F.DeadlineReached()))
    def assume_errant_expectation(self) -> None:
        """No cause found: assume the planner's expectation was wrong (assumption 5)."""
        self._note("assume_errant_expectation")
        self._add_cause("errant_expectation", "errant_expectation", (), "")

    @Rule(F.Phase(name="classified"), AS.test << F.PlannedTest(status="pending"), salience=30)
    def record_tests_not_run(self, test: Any) -> None:
        """Testing stopped before these: say so in the trace rather than dropping them."""
        self._note("record_tests_not_run")
        if self._deadline_reached:
            reason = "not run: the handling deadline was reached"
        elif self.kb.termination == "paper":
            reason = "not run: testing stops at a confirmed environmental change (paper's rule)"
        else:
            reason = "not run: the confirmed environmental changes explain every suspect"
        self._record(test, "skipped", (), (), (), {}, reason, self._why(test["index"]), 0.0)

    classified = _phase_exit("classified", "recover", "classification_complete")


class RecoveryRules:
    """A cause with no matching recovery case goes to the planner."""

    @Rule(F.Phase(name="recover"), F.Cause(key=MATCH.k), NOT(F.Chosen(key=MATCH.k)))
    def no_recovery_case(self, k: str) -> None:
        self._note("no_recovery_case")
        self._chosen[k] = -1
        self.declare(F.Chosen(key=k, case=-1))

    @Rule(AS.phase << F.Phase(name="recover"), salience=_EXIT)
    def recovery_cases_chosen(self, phase: Any) -> None:
        self._note("recovery_cases_chosen")
        self.retract(phase)
        self.halt()


# -- rules built from the knowledge base -----------------------------------------------------------


def build_hypothesis_rules(kb: KnowledgeBase) -> type:
    """Step 2, generation: one rule per (failure kind, candidate cause) of hypotheses.yaml."""
    namespace: dict[str, Any] = {"__doc__": "Candidate hypotheses from the knowledge base."}
    for kind in FAILURE_KINDS:
        for cause in kb.hypotheses.get(kind, ()):
            if cause == "environmental_change":
                @Rule(F.Phase(name="generate", round=MATCH.r), F.FailureKind(kind=kind),
                      F.Suspect(sensor=MATCH.s, round=MATCH.r),
                      F.Dependency(sensor=MATCH.s, precondition=MATCH.p),
                      F.PreconditionOrder(precondition=MATCH.p, index=MATCH.i))
                def challenge(self: _Base, s: str, p: str, i: int, _kind: str = kind) -> None:
                    self._note(f"hypothesize_environmental_change_on_{_kind}")
                    self.declare(F.Hypothesis(
                        name=f"challenge:{p}", kind="environment", target=p, rank=(0, i, 1),
                        why=f"{_kind}: suspects depend on pre-condition {p}; environmental "
                            "challenges are tested first"))

                challenge.__name__ = f"hypothesize_environmental_change_on_{kind}"
                namespace[challenge.__name__] = challenge
            else:
                @Rule(F.Phase(name="generate", round=MATCH.r), F.FailureKind(kind=kind),
                      F.Suspect(sensor=MATCH.s, round=MATCH.r),
                      F.BodyOfEvidence(sensor=MATCH.s, index=MATCH.i, has_diagnostic=True))
                def diagnose(self: _Base, s: str, i: int, _kind: str = kind) -> None:
                    self._note(f"hypothesize_sensor_malfunction_on_{_kind}")
                    self.declare(F.Hypothesis(
                        name=f"diagnostic:{s}", kind="diagnostic", target=s, rank=(1, i),
                        why=f"{_kind}: {s} is a suspect; its diagnostic follows the "
                            "environmental challenges"))

                diagnose.__name__ = f"hypothesize_sensor_malfunction_on_{kind}"
                namespace[diagnose.__name__] = diagnose
    return type("HypothesisRules", (), namespace)


def build_recovery_rules(kb: KnowledgeBase) -> type:
    """The cache of recovery cases: one rule per case, the most specific case first."""
    namespace: dict[str, Any] = {"__doc__": "Recovery cases from recovery.yaml."}
    for index, case in enumerate(kb.cases):
        constraints: dict[str, Any] = {"key": MATCH.k, "type": case.cause}
        if case.precondition is not None:
            constraints["precondition"] = case.precondition
        if case.sensor_type is not None:
            constraints["sensor_type"] = case.sensor_type
        if case.sensor is not None:
            constraints["sensor"] = case.sensor

        @Rule(F.Phase(name="recover"), F.Cause(**constraints), NOT(F.Chosen(key=MATCH.k)),
              salience=10 + 10 * case.specificity - index * 0)
        def choose(self: _Base, k: str, _index: int = index) -> None:
            self._note(f"recovery_case_{_index + 1}")
            self._chosen[k] = _index
            self.declare(F.Chosen(key=k, case=_index))

        choose.__name__ = f"recovery_case_{index + 1}"
        namespace[choose.__name__] = choose
    return type("RecoveryCaseRules", (), namespace)


def rule_sets(kb: KnowledgeBase) -> tuple[type, ...]:
    """The mixins of the engine for ``kb``, in the order they are composed."""
    termination = PaperTermination if kb.termination == "paper" else ExplainSuspectsTermination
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


def build_engine_class(kb: KnowledgeBase, mixins: tuple[type, ...] | None = None) -> type:
    mixins = mixins or rule_sets(kb)
    names = [n for _, n in rule_names(mixins)]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise RuntimeError(f"rule names are not unique across rule sets: {duplicates}")
    return type(f"SfxehEngine_{kb.name}", (*mixins, _Base), {"kb": kb})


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
        engine.declare(*ehks.facts(self.kb))
        engine.declare(F.Cursor(index=0, count=0), F.Phase(name="suspects", round=1))
        engine.run()
        return self._result(engine)

    def diagnose(self, sensor: str, world: World, deadline_at: float | None = None
                 ) -> tuple[str, str]:
        """Run one sensor's diagnostic outside classification (a backup before it replaces).

        Returns (outcome, reason); anything but "denied" means the sensor is not fit to use.
        """
        if self.kb.diagnostic_for(sensor) is None:
            return "inconclusive", f"{sensor} has no diagnostic, so it cannot be checked first"
        function, query, budget = build_query(self.kb, world, "diagnostic", sensor, ())
        if deadline_at is not None:
            budget = min(budget, max(deadline_at - time.monotonic(), 0.0))
        finding, timed_out = self.engine._runner.run(function, query, budget)
        if timed_out or finding is None:
            return "timeout", f"no answer within its budget of {budget:.3f} s"
        return finding.outcome, finding.reason

    def _result(self, engine: _Base) -> Classification:
        by_round: dict[int, list[str]] = {}
        for sensor, round_ in engine._suspects.items():
            by_round.setdefault(round_, []).append(sensor)
        order = {b.sensor: b.index for b in engine._ehks.bodies} if engine._ehks else {}
        rounds = tuple(tuple(sorted(v, key=lambda s: order.get(s, 0))) for _, v in sorted(by_round.items()))
        suspects = tuple(s for r in rounds for s in r)
        tests = tuple(sorted(engine._tests, key=lambda t: t.index))
        hypotheses = tuple((v[0], v[1], v[3]) for _, v in sorted(engine._pending.items()))
        causes = []
        for key, entry in engine._causes.items():
            case_index = engine._chosen.get(key, -1)
            case = self.kb.cases[case_index] if case_index >= 0 else None
            schemes = case.schemes if case else ("alert_planner",)
            causes.append(CauseRecord(key, entry["type"], tuple(entry["sensors"]),
                                      entry["precondition"], case, schemes))
        first_test = {t.name: t.index for t in tests}
        causes.sort(key=lambda c: (first_test.get(f"challenge:{c.precondition}",
                                                  first_test.get(f"diagnostic:{c.sensors[0]}" if c.sensors else "", 10**9)),
                                   c.key))
        confirmed = tuple(t.name for t in tests if t.outcome == "confirmed")
        return Classification(suspects, rounds, hypotheses, tests, confirmed, tuple(causes),
                              engine._deadline_reached, tuple(engine._fired))


__all__ = [
    "CauseRecord",
    "Classification",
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
    "build_hypothesis_rules",
    "build_recovery_rules",
    "rule_names",
    "rule_sets",
]

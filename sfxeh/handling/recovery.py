"""Error recovery: choose and apply a recovery scheme per classified cause (section 3.2.2).

Under the paper's method (``choice`` ``as_written``) recovery is the paper's one-to-one mapping of
error cause to recovery routine: each cause gets the first scheme its case lists, applied as
written, with no prediction and no choice among schemes.  The paper's own fallback stays (a
removal that would leave no body of evidence recommends a new plan from the sensing strategy); a
scheme that does not apply alerts the planner with the reason; a repaired plan that fails again
is handled by the handler in another round.

Beyond the paper, a cause's recovery case may list several schemes (replace, prune, new plan,
alert the planner), each with optional conditions on the robot and the world.  Every combination
of the causes' schemes is tried on a copy of the plan and its fused belief predicted: the
evidence at hand (the beliefs the failed execution had, and any entered for sensors outside the
plan) fused on the repaired plan by the same SFX execution; not fresh sensing.  With ``choose:
certainty`` (the default) the handler prefers, in this order:

1. a repair whose plan would not fail again;
2. fewer schemes that failed before for the same failure signature (case library), then more
   schemes that worked before (a scheme that failed before is evidence it would fail again);
3. a repair of the plan in force (prune, replace) over a new plan, and either over alerting the
   planner: a new plan is the fallback, whatever certainty it is predicted to leave;
4. one with a predicted belief over one without (no evidence at hand for a sensor it brings in);
5. the least uncertainty left (lowest predicted ``dontknow``), then the highest support;
6. the order the knowledge engineer listed the schemes in.

A repair predicted to fail again is not refused for that alone while handling rounds remain: when
no candidate would hold, the best of those predicted to fail is applied and the next round
classifies what is left (the paper's loop back to fusion: a second malfunction that the first
round could not see, since it was no suspect of the first failure, is a suspect of the next).
It is applied only if the next round has something left to find on the repaired plan: a sensor
of it with a test not yet run in this handling (its diagnostic, a challenge of a pre-condition it
depends on) or with a finding that would become its cause; otherwise the next round could only
reuse what was tested and end in an errant expectation, and the repair is refused as before.
Among those, after the order above as far as it applies (a repair of the plan in force before a
new plan), the one whose predicted failure leaves least to handle: the fewest sensors the
failure implicates (the next round's suspects), then the least conflict (a fusion step's; a
pre-processing failure, where fusion did not run, after a known conflict), then the listed order.
On the last round (``max_rounds``) a repair predicted to fail again is refused and the planner
alerted, as no round remains to handle what it leaves.

With ``choose: first`` the first applicable scheme in the listed order is applied without regard
to prediction; a plan that fails again is handled in another round.

Under sfxeh's method no sensor joins the plan unchecked: a backup, and a new plan's sensor that
is not in the failed plan, must pass the challenges of the pre-conditions it depends on, run on
its own data, and then its diagnostic.  A new plan's sensor is checked only when that plan is
about to be chosen; one that fails refuses the plan, goes out of service, and the strategy is
asked again.

Every repair works on copies (the functions of ``sfxeh.fusion.plan`` are pure), so the plan in force is
replaced only when a whole recovery succeeds; one that fails part-way alerts the planner and
leaves the plan as it was.
"""

from __future__ import annotations

import time
import itertools
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Collection, Mapping, Sequence

from ..fusion.belief import Belief
from .engine import CauseRecord, Classification, corroborator_check
from ..common.errors import PlanError
from ..fusion.execution import Execution, Fused, execute
from ..knowledge import KnowledgeBase, SchemeCondition
from ..fusion.plan import SensingPlan, prune_sensor, replace_sensor
from ..fusion.strategy import Selection, StrategyEntry
from ..fusion.world import World
from ..fusion.vocabulary import challenge_name, diagnostic_name

#: Combinations of schemes tried at most (causes × schemes per cause is small in practice).
MAX_COMBINATIONS = 256

#: Runs a sensor's diagnostic: (outcome, reason).
Diagnose = Callable[[str], tuple[str, str]]

#: Runs a pre-condition's challenge on the data of exactly the given sensors: (outcome, reason).
Challenge = Callable[[str, Sequence[str]], tuple[str, str]]

#: One cause's option: (cause, scheme, its place in the case, its unmet condition or "").
Option = tuple[CauseRecord, str, int, str]


@dataclass(frozen=True)
class Candidate:
    """One way to recover: a scheme per cause, applied in turn, with the predicted outcome."""

    schemes: tuple[tuple[str, str], ...]     # (cause key, scheme)
    applicable: bool
    why: str
    plan: SensingPlan | None = None
    #: The fused belief the repaired plan is predicted to give (also when it would fail again)
    predicted: Fused | None = None
    chosen: bool = False
    memory: tuple[str, ...] = ()             # per cause: "worked before", "failed before" or ""
    orders: tuple[int, ...] = ()
    would_fail: bool = False                 # predicted to fail again (chosen only by ``first``)
    selection: Selection | None = None       # the strategy's selection, for a new plan
    #: SFX run on ``plan`` with the evidence at hand: what fusion resumed on the plan will give
    execution: Execution | None = field(default=None, repr=False, compare=False)
    #: The failure kinds the repaired plan is predicted to fail with (``would_fail``)
    fails_with: tuple[str, ...] = ()
    #: ``why`` for a line that names the candidate's one cause and scheme already, without the
    #: failure ``fails_with`` states (a candidate of several causes: ``why`` less that failure)
    detail: str = ""

    @property
    def new_plan(self) -> bool:
        return any(scheme == "new_plan" for _, scheme in self.schemes)

    @property
    def alerts(self) -> bool:
        return any(scheme == "alert_planner" for _, scheme in self.schemes)

    def as_dict(self) -> dict[str, Any]:
        return {
            "schemes": {key: scheme for key, scheme in self.schemes},
            "applicable": self.applicable, "chosen": self.chosen, "why": self.why,
            "plan": self.plan.id if self.plan else None,
            "predicted": self.predicted.as_dict() if self.predicted else None,
            "memory": [m or None for m in self.memory],
            "would_fail": self.would_fail,
            "fails_with": list(self.fails_with),
            "detail": self.detail,
        }


@dataclass(frozen=True)
class CheckRecord:
    """A test recovery ran, or reused, on a sensor before it joined the plan."""

    test: str                  # the test's name (:class:`sfxeh.fusion.vocabulary.TestName`)
    sensor: str
    role: str                  # what the sensor was to become: a backup, a new plan's sensor, ...
    outcome: str
    reason: str
    ran: bool = True           # False: its outcome came from classification, or it could not run
    after_deadline: bool = False  # it ended after the handling deadline had passed


@dataclass(frozen=True)
class Recovery:
    action: str                             # prune, replace, new_plan, alert_planner
    removed: tuple[str, ...]
    added: tuple[str, ...]
    plan_before: SensingPlan
    plan_after: SensingPlan | None          # None when the planner is alerted
    reason: str
    schemes: tuple[tuple[str, str], ...]    # (cause key, scheme applied)
    environment: Mapping[str, str] = field(default_factory=dict)
    unavailable: tuple[str, ...] = ()
    selection: Selection | None = None
    steps: tuple[str, ...] = ()
    candidates: tuple[Candidate, ...] = ()
    #: the steps that tested a sensor before it joined the plan (a backup's challenges and
    #: diagnostic, a new plan's sensors'), in order: the rest of ``steps`` applies the schemes
    checks: tuple[str, ...] = ()
    #: the same checks as records, for drivers that read what ran (a campaign's overruns)
    check_records: tuple[CheckRecord, ...] = ()

    @property
    def alerted(self) -> bool:
        return self.action == "alert_planner"


@dataclass(frozen=True)
class Remembered:
    """What the case library says about this failure signature (see ``sfxeh.handling.caselibrary``)."""

    worked: Mapping[str, str] = field(default_factory=dict)
    failed: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    plans: tuple[StrategyEntry, ...] = ()


def _unmet(condition: SchemeCondition, world: World, kb: KnowledgeBase,
           environment: Mapping[str, str], out_of_service: Sequence[str]) -> str:
    """Why a scheme's own conditions do not hold ("" when they do)."""
    available = set(world.available_sensors(kb.sensors)) - set(out_of_service)
    for sensor in condition.available:
        if sensor not in available:
            return f"its condition needs {sensor} available"
    for precondition, state in condition.environment:
        if environment.get(precondition, "ok") != state:
            return f"its condition needs {precondition} {state}"
    return ""


def fails_again(kinds: Sequence[str]) -> str:
    """How a candidate's reason ends when its repaired plan is predicted to fail again."""
    return f", but the repaired plan is predicted to fail again ({', '.join(kinds)})"


#: Why a repair predicted to fail again was applied (a step of the recovery's account).
ROUNDS_REMAIN = "applied all the same, since rounds remain: the next round handles what is left"

#: Why none was, on the last round (the end of the planner's alert).
LAST_ROUND = ("this is the last handling round (max_rounds in recovery.yaml), so a repair "
              "predicted to fail again is refused")

#: Why none was, with rounds left but nothing left for them to find.
NOTHING_LEFT = ("a next round would find nothing new: every test of the repaired plan's sensors "
                "has run in this handling, so a repair predicted to fail again is refused")


class _Recoverer:
    def __init__(self, classification: Classification, plan: SensingPlan, kb: KnowledgeBase,
                 world: World, beliefs: Mapping[str, Belief], unavailable: Sequence[str],
                 diagnose: Diagnose | None, remembered: Remembered | None,
                 challenge: Challenge | None = None, rounds_left: int = 0,
                 ran_before: Collection[str] = (), deadline_at: float | None = None) -> None:
        self.classification = classification
        self.deadline_at = deadline_at
        #: the tests run in this handling: earlier rounds' and this classification's
        self.ran = set(ran_before) | {t.name for t in classification.tests
                                      if t.outcome != "skipped"}
        #: handling rounds after this one: while any remain, a repair predicted to fail again
        #: may be applied and the next round classifies what is left
        self.rounds_left = rounds_left
        self.plan = plan
        self.kb = kb
        self.world = world
        self.beliefs = beliefs
        self.diagnose = diagnose
        self.challenge = challenge
        self.remembered = remembered or Remembered()
        self.environment = dict(world.environment)
        for cause in classification.causes:
            if cause.type == "environmental_change" and cause.precondition:
                self.environment[cause.precondition] = "violated"
        self.out_of_service = list(unavailable)
        for cause in classification.causes:
            if cause.type in ("environmental_change", "sensor_malfunction"):
                self.out_of_service.extend(s for s in cause.sensors if s not in self.out_of_service)
        self.steps: list[str] = []
        self.checks: list[str] = []   # the steps that checked a sensor (``Recovery.checks``)
        self.check_records: list[CheckRecord] = []
        self.schemes: list[tuple[str, str]] = []
        self.candidates: list[Candidate] = []
        # Diagnostics that classification ran moments ago on the same world are not run again.
        self.classified: dict[str, tuple[str, str]] = {
            t.target: (t.outcome, t.reason) for t in classification.tests
            if t.kind == "diagnostic" and t.outcome != "skipped"}
        self.diagnostics: dict[str, tuple[str, str]] = {}
        self.challenges: dict[tuple[str, str], tuple[str, str]] = {}
        self.fitness: dict[str, str] = {}
        self.combos: dict[tuple[int, ...], Sequence[Option]] = {}

    # -- outcomes ------------------------------------------------------------------------------

    def alert(self, reason: str) -> Recovery:
        # every cause is accounted for: those no scheme was applied to go to the planner
        done = {key for key, _ in self.schemes}
        schemes = self.schemes + [(c.key, "alert_planner") for c in self.classification.causes
                                  if c.key not in done]
        return Recovery("alert_planner", (), (), self.plan, None, reason, tuple(schemes),
                        self.environment, tuple(self.out_of_service), None,
                        tuple(self.steps + [f"alert the planner: {reason}"]),
                        tuple(self.candidates), tuple(self.checks),
                        tuple(self.check_records))

    def alert_for(self, cause: CauseRecord) -> Recovery:
        if cause.case is None:
            return self.alert(f"no recovery case in recovery.yaml matches {cause.key}")
        return self.alert(f"the recovery case for {cause.key} ({cause.case.where}) alerts the "
                          "planner")

    def run(self) -> Recovery:
        causes = self.classification.causes
        if any(c.type == "errant_expectation" for c in causes):
            self.schemes.append(("errant_expectation", "alert_planner"))
            if self.classification.deadline_reached:
                return self.alert("the handling deadline passed before any cause was confirmed")
            return self.alert("no sensor malfunction or environmental change was confirmed: the "
                              "expectation is errant")
        if self.classification.deadline_reached and not any(
                c.type == "environmental_change" for c in causes):
            confirmed = ", ".join(c.key for c in causes) or "nothing confirmed"
            outcomes = ", ".join(f"{t.name} {t.outcome}" for t in self.classification.tests)
            return self.alert("the handling deadline passed with no environmental change "
                              f"confirmed (partial classification: {confirmed}; {outcomes})")
        if self.kb.choice == "as_written":
            return self.as_written(causes)
        options = [self.options(cause) for cause in causes]
        combos = list(itertools.islice(itertools.product(*options), MAX_COMBINATIONS))
        self.candidates = [self.evaluate(combo) for combo in combos]
        best = self.choose(causes)
        if best is None:
            refused = "; ".join(c.why for c in self.candidates)
            last = (f"; {LAST_ROUND if self.rounds_left <= 0 else NOTHING_LEFT}"
                    if self.kb.choice == "certainty"
                    and any(c.would_fail for c in self.candidates) else "")
            return self.alert(f"no recovery scheme is applicable ({refused}){last}")
        self.candidates = [replace(c, chosen=True) if c is best else c for c in self.candidates]
        self.schemes = list(best.schemes)
        self.steps.append(f"{best.why}; {ROUNDS_REMAIN}" if best.would_fail
                          and self.kb.choice == "certainty" else best.why)
        if best.alerts:
            key = next(k for k, s in best.schemes if s == "alert_planner")
            return self.alert_for(next(c for c in causes if c.key == key))
        assert best.plan is not None
        return self.repaired(causes, best.plan, {s for _, s in best.schemes}, best.selection)

    def repaired(self, causes: Sequence[CauseRecord], working: SensingPlan, names: set[str],
                 selection: Selection | None) -> Recovery:
        """The recovery that puts ``working`` in force in place of the plan."""
        implicated = [s for c in causes for s in c.sensors]
        removed = tuple(sorted((s for s in self.plan.sensors if s not in working.sensors),
                               key=lambda s: implicated.index(s) if s in implicated else len(implicated)))
        added = tuple(s for s in working.sensors if s not in self.plan.sensors)
        if "new_plan" in names:
            action, reason = "new_plan", f"recommended plan {working.id!r} from the sensing strategy"
        elif "replace" in names:
            action, reason = "replace", "replaced failed sensors with their backups"
        else:
            action, reason = "prune", "pruned the bodies of evidence of the affected sensors"
        if not removed and not added and working == self.plan:
            return self.alert("the causes found concern no sensor of the plan in force")
        return Recovery(action, removed, added, self.plan, working, reason, tuple(self.schemes),
                        self.environment, tuple(self.out_of_service), selection,
                        tuple(self.steps), tuple(self.candidates), tuple(self.checks),
                        tuple(self.check_records))

    # -- the paper's method: one scheme per cause, as written -----------------------------------

    def as_written(self, causes: Sequence[CauseRecord]) -> Recovery:
        """The paper's one-to-one mapping: each cause's first scheme, applied in turn."""
        working, selection = self.plan, None
        for cause in causes:
            scheme = cause.schemes[0] if cause.schemes else "alert_planner"
            if scheme == "alert_planner":
                self.schemes.clear()
                return self.alert_for(cause)
            where = f" ({cause.case.where})" if cause.case else ""
            unmet = _unmet(cause.condition(0), self.world, self.kb, self.environment,
                           self.out_of_service)
            if unmet:
                self.schemes.clear()
                return self.alert(f"the recovery case for {cause.key}{where} lists {scheme}, but "
                                  f"{unmet}")
            if not any(s in working.sensors for s in cause.sensors):
                self.schemes.clear()
                return self.alert(f"{cause.key}: {scheme} does not apply: none of "
                                  f"{', '.join(cause.sensors)} is in plan {working.id!r}")
            fallback = scheme == "prune" and self.prune_empties(cause, working)
            if fallback:
                scheme = "new_plan"
            try:
                repaired, how, selected = self.apply(cause, scheme, working)
            except PlanError as exc:
                repaired, how, selected = None, f"the repair failed: {exc}", None
            if repaired is None:
                self.schemes.clear()  # nothing is applied: the plan stays as it was
                return self.alert(f"{cause.key}: {scheme} does not apply: {how}")
            if fallback:
                how = "removal would leave no body of evidence, so " + how
            self.schemes.append((cause.key, scheme))
            self.steps.append(f"{cause.key}: {how}")
            working = repaired
            if scheme == "new_plan":
                selection = selected
                break  # a new plan replaces the whole configuration
        return self.repaired(causes, working, {s for _, s in self.schemes}, selection)

    # -- sfxeh's method: every combination of listed schemes, weighed --------------------------

    def options(self, cause: CauseRecord) -> list[Option]:
        """(cause, scheme, order, unmet condition) for each scheme the cause's case lists."""
        if cause.type != "errant_expectation" and not any(s in self.plan.sensors
                                                            for s in cause.sensors):
            # e.g. a corroborating sensor outside the plan did not pass its diagnostic
            return [(cause, "none", 0, "")]
        specs = list(cause.schemes) or ["alert_planner"]
        out = []
        for order, name in enumerate(specs):
            unmet = _unmet(cause.condition(order), self.world, self.kb, self.environment,
                           self.out_of_service)
            out.append((cause, name, order, unmet))
        names = {name for _, name, _, _ in out}
        if "prune" in names and "new_plan" not in names:
            # the paper's fallback when removal would leave no body of evidence
            out.append((cause, "new_plan", len(specs), ""))
        return out

    def evaluate(self, combo: Sequence[Option]) -> Candidate:
        candidate = self.weigh(combo)
        # Keyed by the places of its schemes in their cases, which name one combination: an
        # object's id may be reused once the candidate it named is gone.
        self.combos[candidate.orders] = combo
        return candidate

    def weigh(self, combo: Sequence[Option]) -> Candidate:
        schemes = tuple((cause.key, name) for cause, name, _, _ in combo)
        memory = tuple(self.memory_of(cause.key, name) for cause, name, _, _ in combo)
        orders = tuple(order for _, _, order, _ in combo)

        def candidate(applicable: bool, hows: Sequence[tuple[str, str]], tail: str = "",
                      fails_with: tuple[str, ...] = (), **more: Any) -> Candidate:
            """The candidate, its reason (``why``) built from (cause, how) pairs, and the same
            reason for a line that names its one cause and scheme already (``detail``)."""
            said = "; ".join(f"{lead}: {how}" for lead, how in hows)
            alone = hows[0][1] if len(combo) == 1 else said
            return Candidate(schemes, applicable,
                             f"{said}{tail}{fails_again(fails_with) if fails_with else ''}",
                             memory=memory, orders=orders, detail=f"{alone}{tail}",
                             would_fail=bool(fails_with), fails_with=fails_with, **more)

        working = self.plan
        hows: list[tuple[str, str]] = []
        selection = None
        for cause, name, order, unmet in combo:
            if unmet:
                return candidate(False, [(f"{cause.key} {name}", unmet)])
            if name == "alert_planner":
                return candidate(True, [(cause.key, "the case alerts the planner")])
            fallback = name == "new_plan" and order >= len(cause.schemes)
            if fallback and not self.prune_empties(cause, working):
                # decided before asking the strategy for a plan that would not be used
                return candidate(False, [(f"{cause.key} new_plan", "only when removal would "
                                          "leave no body of evidence (the paper's fallback)")])
            try:
                repaired, how, selected = self.apply(cause, name, working)
            except PlanError as exc:
                repaired, how, selected = None, f"the repair failed: {exc}", None
            if repaired is None:
                return candidate(False, [(f"{cause.key} {name}", how)])
            if fallback:
                how = "removal would leave no body of evidence, so " + how
            hows.append((cause.key, how))
            working = repaired
            if name == "new_plan":
                selection = selected
                break  # a new plan replaces the whole configuration
        lacking = [s for s in working.sensors if s not in self.beliefs]
        if lacking:
            return candidate(True, hows, f"; no evidence at hand for {', '.join(lacking)} to "
                             "predict with", plan=working, selection=selection)
        outcome = execute(working, {s: self.beliefs[s] for s in working.sensors})
        if outcome.failure is not None:
            # With choose: first the scheme is still applied and a repaired plan that fails
            # again is handled in another round; by certainty too while rounds remain (the
            # paper's loop), after every candidate that would hold, and never on the last round.
            return candidate(self.kb.choice != "certainty" or self.rounds_left > 0
                             and self.left_to_find(working), hows,
                             fails_with=tuple(outcome.failure.kinds), plan=working,
                             predicted=outcome.fused, selection=selection, execution=outcome)
        return candidate(True, hows, plan=working, predicted=outcome.fused, selection=selection,
                         execution=outcome)

    def left_to_find(self, working: SensingPlan) -> bool:
        """Could a next round find anything on ``working``?  Its classification tests the
        suspects, then every other body, and reuses what this handling ran: only a test not yet
        run or a finding (which becomes a cause once its sensor is a suspect) can say more."""
        if any(f.sensor in working.sensors for f in self.classification.findings):
            return True
        for sensor in working.sensors:
            names = [challenge_name(p.id) for p in self.kb.preconditions_of(sensor)]
            if self.kb.diagnostic_for(sensor) is not None:
                names.append(diagnostic_name(sensor))
            if any(name not in self.ran for name in names):
                return True
        return False

    def apply(self, cause: CauseRecord, scheme: str, working: SensingPlan
              ) -> tuple[SensingPlan | None, str, Selection | None]:
        """The repaired plan (None: the scheme does not apply), how, and for a new plan the
        strategy's selection that made it."""
        if scheme == "none":
            return working, (f"{', '.join(cause.sensors)} is not in the plan: nothing to "
                             "repair"), None
        if scheme == "prune":
            return (*self.pruned(cause, working), None)
        if scheme == "replace":
            return (*self.replaced(cause, working), None)
        if scheme == "new_plan":
            return self.new_plan(working)
        return None, f"unknown scheme {scheme!r}", None

    def prune_empties(self, cause: CauseRecord, working: SensingPlan) -> bool:
        """Would pruning the cause's sensors leave no body of evidence?  Pruning removes a sensor
        from every body and a body only when it has no sensor left, so exactly when the cause
        names every sensor of the plan (decided without building the pruned copies)."""
        implicated = set(cause.sensors)
        return all(sensor in implicated for sensor in working.sensors)

    def memory_of(self, key: str, scheme: str) -> str:
        if scheme in self.remembered.failed.get(key, ()):
            return "failed before"
        if self.remembered.worked.get(key) == scheme:
            return "worked before"
        return ""

    def pruned(self, cause: CauseRecord, working: SensingPlan) -> tuple[SensingPlan | None, str]:
        targets = [s for s in cause.sensors if s in working.sensors]
        if not targets:
            return None, f"none of {list(cause.sensors)} is in plan {working.id!r}"
        repaired = working
        for sensor in targets:
            repaired = prune_sensor(repaired, sensor)
        if not repaired.bodies:
            return None, "removal would leave the plan with no body of evidence"
        like = [s for s in targets if len(getattr(working.body_of(s), "sensors", ())) > 1]
        how = (f"prune {', '.join(targets)}" + (" (one of a set of like sensors)" if like else ""))
        return repaired, how

    def replaced(self, cause: CauseRecord, working: SensingPlan) -> tuple[SensingPlan | None, str]:
        targets = [s for s in cause.sensors if s in working.sensors]
        if not targets:
            return None, f"none of {list(cause.sensors)} is in plan {working.id!r}"
        repaired = working
        used: list[str] = []
        for sensor in targets:
            backup, why = self.viable_backup(sensor, repaired, used)
            if backup is None:
                return None, why
            repaired = replace_sensor(repaired, sensor, backup, self.kb.sensors[backup].observes)
            used.append(backup)
        return repaired, "replace " + ", ".join(f"{s} with {b}" for s, b in zip(targets, used))

    def viable_backup(self, sensor: str, plan: SensingPlan, used: Sequence[str]
                      ) -> tuple[str | None, str]:
        backups = self.kb.sensors[sensor].backups
        if not backups:
            return None, f"{sensor} has no backup in sensors.yaml"
        available = set(self.world.available_sensors(self.kb.sensors))
        reasons = []
        for backup in backups:
            if backup not in available or backup in self.out_of_service:
                reasons.append(f"{backup} is not available")
                continue
            if backup in plan.sensors or backup in used:
                reasons.append(f"{backup} is already in the plan")
                continue
            body = plan.body_of(sensor)
            others = [s for s in (body.sensors if body else ()) if s != sensor]
            description = self.kb.sensors[backup].observes
            mixed = [s for s in others if self.kb.sensors[s].type != self.kb.sensors[backup].type]
            if body is not None and description == body.description and mixed:
                reasons.append(f"{backup} (type {self.kb.sensors[backup].type}) would join the "
                               f"like sensors {others} of {body.description}, which are of "
                               "another type")
                continue
            violated = [p.id for p in self.kb.preconditions_of(backup)
                        if self.environment.get(p.id) == "violated"]
            if violated:
                reasons.append(f"{backup}'s pre-condition {', '.join(violated)} is violated")
                continue
            if backup not in self.beliefs:
                reasons.append(f"no evidence at hand for {backup}")
                continue
            unfit = self.unfit(backup, "backup")
            if unfit:
                reasons.append(unfit)
                continue
            return backup, ""
        return None, "; ".join(reasons)

    # -- checking a sensor before it joins the plan ---------------------------------------------

    def unfit(self, sensor: str, role: str) -> str:
        """Why ``sensor`` may not join the plan ("" when it may): the challenges of the
        pre-conditions it depends on, run on its own data, then its diagnostic.  Each test's
        outcome goes into the recovery's steps."""
        if sensor not in self.fitness:
            self.fitness[sensor] = self.check(sensor, role)
        return self.fitness[sensor]

    def check(self, sensor: str, role: str) -> str:
        """A confirmed challenge refuses the sensor at once; one that could not clear it
        (inconclusive, error, timeout) refuses it too, but the diagnostic still runs first, as in
        classification, since a malfunction is the likelier reason (a dead camera's blank frame
        says nothing of the light) and says more."""
        unclear = ""
        for precondition in self.kb.preconditions_of(sensor):
            outcome, reason = self.challenged(precondition.id, sensor, role)
            if outcome == "confirmed":
                return f"{sensor}'s own data violates its pre-condition {precondition.id} ({reason})"
            if outcome != "denied" and not unclear:
                unclear = (f"the {precondition.id} challenge on {sensor}'s own data could not "
                           f"clear it ({outcome}: {reason})")
        outcome, reason = self.diagnosed(sensor, role)
        if outcome != "denied":
            return f"{sensor} did not pass its diagnostic ({outcome}: {reason})"
        return unclear

    def challenged(self, precondition: str, sensor: str, role: str) -> tuple[str, str]:
        key = (precondition, sensor)
        if key not in self.challenges:
            uses = self.kb.preconditions[precondition].uses
            doubtful = [(u, why) for u in uses
                        for why in (self.unfit_corroborator(u),) if why]
            if doubtful:
                u, why = doubtful[0]
                result = ("inconclusive", f"corroborating sensor {u} {why}")
            elif self.challenge is None:
                result = ("inconclusive", "no challenge runner given")
            else:
                result = self.challenge(precondition, (sensor,))
            self.challenges[key] = result
            self.checked(f"challenge of {precondition} on {role} {sensor}'s own data: "
                         f"{result[0]} ({result[1]})",
                         CheckRecord(challenge_name(precondition), sensor, role, *result,
                                     ran=not doubtful and self.challenge is not None,
                                     after_deadline=self._past_deadline()))
        return self.challenges[key]

    def unfit_corroborator(self, sensor: str) -> str:
        """Why ``sensor`` cannot corroborate a challenge ("" when it can): it is checked as in
        classification, by its diagnostic, else by its on-board self-test outcome."""
        if self.kb.diagnostic_for(sensor) is None:
            selftest = self.world.selftest.get(sensor, "") if self.kb.sensors[sensor].selftest \
                else ""
            return corroborator_check(selftest)[1]
        outcome, reason = self.diagnosed(sensor, "corroborating sensor")
        return "" if outcome == "denied" else f"did not pass its diagnostic ({outcome}: {reason})"

    def checked(self, step: str, record: CheckRecord) -> None:
        """A test run on a sensor before it joins the plan: a step, and one of the checks."""
        self.steps.append(step)
        self.checks.append(step)
        self.check_records.append(record)

    def _past_deadline(self) -> bool:
        return self.deadline_at is not None and time.monotonic() >= self.deadline_at

    def diagnosed(self, sensor: str, role: str) -> tuple[str, str]:
        if sensor not in self.diagnostics:
            if sensor in self.classified:
                self.diagnostics[sensor] = outcome, reason = self.classified[sensor]
                self.checked(f"diagnostic of {role} {sensor}: {outcome} in classification "
                             f"({reason}), not run again",
                             CheckRecord(diagnostic_name(sensor), sensor, role, outcome, reason,
                                         ran=False))
            elif self.diagnose is None:
                self.diagnostics[sensor] = ("inconclusive", "no diagnostic runner given")
            else:
                self.diagnostics[sensor] = outcome, reason = self.diagnose(sensor)
                self.checked(f"diagnostic of {role} {sensor}: {outcome} ({reason})",
                             CheckRecord(diagnostic_name(sensor), sensor, role, outcome, reason,
                                         after_deadline=self._past_deadline()))
        return self.diagnostics[sensor]

    def new_plan(self, working: SensingPlan) -> tuple[SensingPlan | None, str, Selection]:
        available = [s for s in self.world.available_sensors(self.kb.sensors)
                     if s not in self.out_of_service]
        selection = self.kb.strategy.select(available, self.environment,
                                            exclude=(self.plan.id, working.id),
                                            extra=self.remembered.plans,
                                            out_of_service=self.out_of_service)
        if selection.plan is None:
            refusals = "; ".join(f"{pid}: {why}" for pid, why in selection.refused)
            return (None, f"no plan in the sensing strategy can be activated ({refusals})",
                    selection)
        learned = (" (a repaired plan that worked before)"
                   if any(selection.plan is p for p in self.remembered.plans) else "")
        return selection.plan, f"select plan {selection.plan.id!r}{learned}", selection

    def choose(self, causes: Sequence[CauseRecord]) -> Candidate | None:
        """The best usable candidate.  A new plan's sensors that are not in the failed plan are
        checked only when it is about to be chosen; one that fails refuses that plan, goes out
        of service, and the same schemes are weighed again (the strategy may offer another)."""
        while True:
            usable = [c for c in self.candidates if c.applicable]
            if not usable:
                return None
            best = min(usable, key=self.preference)
            newcomers = ([s for s in best.plan.sensors if s not in self.plan.sensors]
                         if best.new_plan and best.plan is not None else [])
            failed, refusal = next(((s, why) for s in newcomers
                                    for why in (self.unfit(s, "new plan's sensor"),) if why),
                                   ("", ""))
            if not refusal:
                return best
            self.out_of_service.append(failed)
            combo = self.combos[best.orders]
            index = self.candidates.index(best)
            self.candidates[index] = replace(
                best, applicable=False, why=f"{best.why}, refused: {refusal}",
                detail=f"{best.detail}, refused: {refusal}")
            self.candidates.insert(index + 1, self.evaluate(combo))

    def preference(self, c: Candidate) -> tuple[Any, ...]:
        remembered = (sum(m == "failed before" for m in c.memory),
                      -sum(m == "worked before" for m in c.memory))
        if self.kb.choice != "certainty":
            return (*remembered, c.orders)
        predicted = c.predicted
        failure = c.execution.failure if c.would_fail and c.execution is not None else None
        left = ((len({s for e in failure.errors for s in e.sensors}),
                 1.0 if failure.conflict is None else round(failure.conflict, 9))
                if failure is not None else (0, 0.0))
        return (
            c.would_fail,   # only while rounds remain, and after every candidate that would hold
            *remembered,
            2 if c.alerts else 1 if c.new_plan else 0,
            predicted is None and not c.would_fail,
            *left,
            round(predicted.dontknow, 9) if predicted else 1.0,
            -round(predicted.support, 9) if predicted else 0.0,
            c.orders,
        )


def recover(classification: Classification, plan: SensingPlan, kb: KnowledgeBase, world: World,
            unavailable: Sequence[str] = (), beliefs: Mapping[str, Belief] | None = None,
            diagnose: Diagnose | None = None, remembered: Remembered | None = None,
            challenge: Challenge | None = None, rounds_left: int = 0,
            ran_before: Collection[str] = (), deadline_at: float | None = None) -> Recovery:
    """Map each classified cause to its scheme (the paper's: the first as written; sfxeh's: the
    best) and repair or replace the sensing plan.  ``diagnose`` and ``challenge`` run the tests
    a sensor must pass before it joins the plan (``Classifier.diagnose`` and
    ``Classifier.challenge``).  ``rounds_left``: the handling rounds after this one; while any
    remain, sfxeh's choice may apply a repair predicted to fail again (the next round handles
    what is left); with none (the default: a recovery on its own) it is refused.
    ``ran_before``: the names of the tests earlier rounds of this handling ran; ``deadline_at``
    (a ``time.monotonic()`` value): the handling deadline, so that each check's record says
    whether it ended after it."""
    return _Recoverer(classification, plan, kb, world, beliefs or {}, unavailable, diagnose,
                      remembered, challenge, rounds_left, ran_before, deadline_at).run()


__all__ = ["Candidate", "Challenge", "CheckRecord", "Diagnose", "Recovery", "Remembered", "fails_again", "recover"]

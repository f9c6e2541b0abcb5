"""The exception handler: one failure report in, a repaired plan and resumed fusion out.

Flow of one exception (see ARCHITECTURE.md): SFX execution → EHKS → classification and case
selection (engine) → recovery → SFX execution on the repaired plan, for a bounded number of
rounds.  One handler per perceptual process; it owns one engine, reset per exception.
"""

from __future__ import annotations

import logging
import time
from typing import Any, Callable, Mapping, Sequence

from ..fusion.belief import Belief, combine
from .caselibrary import CaseLibrary, Memory, Signature
from .ehks import HistoryEntry, build_ehks
from .engine import Classification, Classifier
from ..common.errors import CaseLibraryError, InputError, PlanError
from ..fusion.execution import BodyReport, Execution, FailureError, FailureReport, execute
from ..knowledge import with_choice, with_method, with_termination
from ..knowledge import FAILURE_KINDS, KnowledgeBase
from ..fusion.plan import SensingPlan, plan_from_dict, plan_to_dict
from .recovery import Recovery, Remembered, recover
from .result import STATUSES, Result, Round
from ..fusion.strategy import Activation, StrategyEntry
from ..fusion.world import World

log = logging.getLogger(__name__)

class ExceptionHandler:
    """SFX-EH for one perceptual process (one knowledge base, one percept)."""

    def __init__(self, kb: KnowledgeBase, cases: CaseLibrary | None = None) -> None:
        self.kb = kb
        self.classifier = Classifier(kb)
        self.cases = cases

    def wrap_runner(self, wrap: Callable[[Any], Any]) -> Any:
        """Put ``wrap(runner)`` in front of the runner every test of this handler goes through
        (classification's, and those run alone: a backup's check, a restore test); the new
        runner, which must answer as a runner does (``run``, ``run_many``, ``warm``, ``close``).
        A driver's way to add something around the calls (sfxeh.sensing.cache) without the
        handler knowing it."""
        engine = self.classifier.engine
        engine._runner = wrap(engine._runner)
        return engine._runner

    # -- learning -----------------------------------------------------------------------------

    def _signature(self, execution: Execution, plan: SensingPlan, world: World) -> Signature:
        failure = execution.failure
        assert failure is not None
        kinds = tuple(sorted(failure.kinds))
        if "high_conflict" in kinds:
            suspects = tuple(sorted(plan.sensors))
        else:
            suspects = tuple(sorted({s for e in failure.errors for s in e.sensors}))
        return Signature(plan.id, kinds, suspects, tuple(sorted(world.environment.items())))

    def _recall(self, signature: Signature) -> tuple[Memory | None, str]:
        if self.cases is None:
            return None, ""
        if self.kb.paper:
            return None, "case library not used: the paper's method does not learn"
        try:
            memory = self.cases.recall(self.kb.name, signature)
        except CaseLibraryError as exc:
            log.warning("%s; handling without memory", exc)
            return None, f"case library unusable, handling without memory: {exc}"
        if memory.empty:
            return memory, "case library: no past case with this failure signature"
        return memory, (f"case library: {memory.cases} past case(s) with this failure signature; "
                        f"worked before: {dict(memory.worked) or 'none'}; failed before: "
                        f"{ {k: list(v) for k, v in memory.failed.items()} or 'none'}")

    def _remembered(self, memory: Memory | None) -> Remembered | None:
        if memory is None or memory.empty and not memory.plans:
            return None
        entries = []
        declared = set(self.kb.sensors)
        for index, stored in enumerate(memory.plans):
            try:
                plan = plan_from_dict(stored, f"learned:{stored.get('id')}#{index + 1}")
            except PlanError as exc:
                log.warning("case library: a stored plan is unusable (%s); ignored", exc)
                continue
            if not set(plan.sensors) <= declared or plan.percept != self.kb.strategy.percept:
                continue
            entries.append(StrategyEntry(plan, Activation(self.kb.strategy.mask(plan.sensors))))
        return Remembered(memory.worked, memory.failed, tuple(entries))

    def _record(self, signature: Signature, classification: Classification, recovery: Recovery,
                resumed: Execution | None) -> tuple[str, int | None]:
        """What to say of the case library, and the stored case's id (None: not stored)."""
        if self.cases is None or self.kb.paper:
            return "", None
        causes = [{"type": c.type, "sensors": list(c.sensors), "precondition": c.precondition}
                  for c in classification.causes]
        success = resumed is not None and resumed.failure is None
        try:
            case_id = self.cases.record(
                self.kb.name, self.kb.strategy.percept, signature, causes, recovery.schemes,
                recovery.action,
                plan_to_dict(recovery.plan_after) if recovery.plan_after and success else None,
                resumed.fused.as_dict() if resumed is not None and resumed.fused else None,
                success)
        except CaseLibraryError as exc:
            log.warning("%s; this case is not remembered", exc)
            return f"case not remembered: {exc}", None
        return f"remembered as case {case_id}", case_id

    def handle(self, plan: SensingPlan, beliefs: Mapping[str, Belief], world: World) -> Result:
        """Run SFX on ``plan`` with ``beliefs``; on a fusion failure, classify and recover."""
        started = time.monotonic()
        first = execute(plan, beliefs)
        if first.failure is None:
            return Result(self.kb.strategy.percept, "no_failure", plan, plan, first, (), None,
                          _ms(started), self.kb.method)
        return self._handle(started, plan, beliefs, world, first)

    def handle_failure(self, plan: SensingPlan, beliefs: Mapping[str, Belief], world: World,
                       errors: Mapping[str, Sequence[str]], step: str | None = None,
                       conflict: float | None = None) -> Result:
        """Classify and recover a failure that another system detected (the paper: SFX-EH "can
        be used with any system capable of detecting a sensing failure").

        ``errors`` maps each failure kind (missing_data, high_uncertainty, high_conflict) to
        the sensors of ``plan`` it involves; ``step`` is where it was detected (by default
        pre-processing for missing data and high uncertainty, fusion for a conflict);
        ``beliefs`` holds each plan sensor's belief as the detector saw it.  sfxeh's own SFX
        execution does not run first: the report is taken as given.  Fusion resumed on the
        repaired plan is sfxeh's SFX execution with those beliefs.
        """
        started = time.monotonic()
        report = external_report(plan, beliefs, errors, step, conflict)
        first = Execution(plan, report.bodies, report, None, report.conflict)
        return self._handle(started, plan, beliefs, world, first)

    def _handle(self, started: float, plan: SensingPlan, beliefs: Mapping[str, Belief],
                world: World, first: Execution) -> Result:
        deadline_at = started + self.kb.deadline
        rounds: list[Round] = []
        current, execution, history = plan, first, ()
        unavailable: tuple[str, ...] = ()
        status, alert = "planner_alerted", None
        for index in range(1, self.kb.max_rounds + 1):
            assert execution.failure is not None
            signature = self._signature(execution, current, world)
            memory, memory_note = self._recall(signature)
            ehks = build_ehks(execution.failure, current, self.kb, world, history)
            classification = self.classifier.classify(
                ehks, world, deadline_at, memory.tests if memory is not None else ())
            recovery = recover(classification, current, self.kb, world, unavailable, beliefs,
                               lambda sensor: self.classifier.diagnose(sensor, world, deadline_at),
                               self._remembered(memory),
                               lambda pre, sensors: self.classifier.challenge(pre, sensors, world,
                                                                              deadline_at),
                               self.kb.max_rounds - index, [h.name for h in history], deadline_at)
            history = history + tuple(HistoryEntry(t.name, t.outcome, t.found, t.reason,
                                                   t.kind, t.target)
                                      for t in classification.tests if t.outcome != "skipped")
            if recovery.alerted or recovery.plan_after is None:
                recorded, case = self._record(signature, classification, recovery, None)
                rounds.append(Round(index, current, execution, ehks, classification, recovery, None,
                                    "", _join(memory_note, recorded), case))
                status, alert = "planner_alerted", recovery.reason + _findings(rounds)
                break
            repaired = recovery.plan_after
            at_hand = {s: beliefs[s] for s in repaired.sensors if s in beliefs}
            lacking = [s for s in repaired.sensors if s not in at_hand]
            if lacking:
                rounds.append(Round(index, current, execution, ehks, classification, recovery,
                                    None, f"no evidence at hand for {', '.join(lacking)}: the new "
                                    "plan must be run on fresh sensing", memory_note))
                current, status = repaired, "replanned"
                break
            resumed = _predicted(recovery, repaired) or execute(repaired, at_hand)
            recorded, case = self._record(signature, classification, recovery, resumed)
            rounds.append(Round(index, current, execution, ehks, classification, recovery, resumed,
                                "", _join(memory_note, recorded), case))
            current = repaired
            if resumed.failure is None:
                replanned = any(r.recovery.action == "new_plan" for r in rounds)
                status = "replanned" if replanned else "recovered"
                break
            # what the next round reads (a World is checked as it is built: not for nothing)
            world = world.with_environment(recovery.environment)
            unavailable = recovery.unavailable
            execution = resumed
        else:
            alert = (f"the repaired plan still fails after {self.kb.max_rounds} round(s) of "
                     "exception handling")
            status = "planner_alerted"
        return Result(self.kb.strategy.percept, status, plan, current, first, tuple(rounds), alert,
                      _ms(started), self.kb.method)


def external_report(plan: SensingPlan, beliefs: Mapping[str, Belief],
                    errors: Mapping[str, Sequence[str]], step: str | None = None,
                    conflict: float | None = None) -> FailureReport:
    """A failure report from an external detector, checked against the plan (InputError names
    what is wrong)."""
    if not isinstance(errors, Mapping) or not errors:
        raise InputError("errors must map at least one failure kind "
                         f"({', '.join(FAILURE_KINDS)}) to the sensors it involves")
    lacking = [s for s in plan.sensors if s not in beliefs]
    if lacking:
        raise InputError(f"no belief for sensor(s) {', '.join(lacking)} of plan {plan.id!r}: "
                         "the EHKS holds every body of evidence")
    in_plan = set(plan.sensors)
    listed: list[FailureError] = []
    for kind, sensors in errors.items():
        if kind not in FAILURE_KINDS:
            raise InputError(f"failure kind {kind!r} is not one of {', '.join(FAILURE_KINDS)}")
        if isinstance(sensors, str) or not sensors:
            raise InputError(f"errors[{kind!r}] must be a non-empty list of sensor ids")
        unknown = [s for s in sensors if s not in in_plan]
        if unknown:
            raise InputError(f"errors[{kind!r}] names {', '.join(map(repr, unknown))}, not in "
                             f"plan {plan.id!r} (sensors: {', '.join(plan.sensors)})")
        descriptions = tuple(dict.fromkeys(b.description for b in plan.bodies
                                           if set(b.sensors) & set(sensors)))
        listed.append(FailureError(kind, tuple(dict.fromkeys(sensors)), descriptions))
    if step is None:
        step = "fusion" if all(e.kind == "high_conflict" for e in listed) else "preprocessing"
    if step not in ("preprocessing", "fusion"):
        raise InputError(f"step must be preprocessing or fusion, got {step!r}")
    if step == "fusion" and any(e.kind != "high_conflict" for e in listed):
        raise InputError("a fusion-step failure is a high conflict; missing data and high "
                         "uncertainty are detected in pre-processing")
    status_of = {s: e.kind for e in listed
                 if e.kind != "high_conflict" or step == "preprocessing" for s in e.sensors}
    bodies = []
    for body in plan.bodies:
        combination = combine([beliefs[s] for s in body.sensors])
        statuses = tuple(status_of.get(s, "ok") for s in body.sensors)
        status = next((st for st in statuses if st != "ok"), "ok")
        bodies.append(BodyReport(body.description, body.sensors, combination.belief,
                                 combination.conflict, status,
                                 tuple(beliefs[s] for s in body.sensors), statuses))
    return FailureReport(step, tuple(listed), tuple(bodies), conflict)


def _predicted(recovery: Recovery, plan: SensingPlan) -> Execution | None:
    """The chosen candidate's SFX run on ``plan``, which is the resumed fusion: recovery ran SFX
    on this very plan with the same beliefs at hand to predict its outcome, and SFX execution is
    a pure function of the plan and the beliefs."""
    chosen = next((c for c in recovery.candidates if c.chosen), None)
    if chosen is None or chosen.execution is None or chosen.execution.plan is not plan:
        return None
    return chosen.execution


def _findings(rounds: list[Round]) -> str:
    """What testing established that explains no suspect's failure (on a sensor that was no
    suspect, or one suspected under a failure kind the finding does not explain), for the
    planner."""
    seen = []
    for rnd in rounds:
        for f in rnd.classification.findings:
            what = f"{f.sensor} violates {f.precondition}" if f.precondition else \
                f"{f.sensor} malfunctions"
            if what not in seen:
                seen.append(what)
    return (f"; findings that explain no suspect's failure (not causes): {'; '.join(seen)}"
            if seen else "")


def _join(*parts: str) -> str:
    return "; ".join(p for p in parts if p)


def _ms(started: float) -> float:
    return round((time.monotonic() - started) * 1000.0, 3)


__all__ = ["ExceptionHandler", "Result", "Round", "STATUSES", "external_report", "with_choice",
           "with_method", "with_termination"]

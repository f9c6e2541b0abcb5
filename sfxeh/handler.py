"""The exception handler: one failure report in, a repaired plan and resumed fusion out.

Flow of one exception (see ARCHITECTURE.md): SFX execution → EHKS → classification and case
selection (engine) → recovery → SFX execution on the repaired plan, for a bounded number of
rounds.  One handler per perceptual process; it owns one engine, reset per exception.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any, Mapping

from .belief import Belief
from .ehks import EHKS, HistoryEntry, build_ehks
from .engine import Classification, Classifier
from .execution import Execution, execute
from .knowledge import KnowledgeBase
from .plan import SensingPlan
from .recovery import Recovery, recover
from .world import World

STATUSES = ("no_failure", "recovered", "replanned", "planner_alerted")


@dataclass(frozen=True)
class Round:
    index: int
    plan: SensingPlan
    execution: Execution
    ehks: EHKS
    classification: Classification
    recovery: Recovery
    resumed: Execution | None
    note: str = ""


@dataclass(frozen=True)
class Result:
    percept: str
    status: str
    plan: SensingPlan                 # the plan in force before handling
    final_plan: SensingPlan           # the plan in force after it
    execution: Execution              # the first SFX execution
    rounds: tuple[Round, ...]
    alert: str | None
    elapsed_ms: float

    @property
    def fused(self) -> Any:
        if not self.rounds:
            return self.execution.fused
        last = self.rounds[-1].resumed
        return last.fused if last is not None else None

    def to_json(self, scenario: str | None = None) -> dict[str, Any]:
        from .report import result_json

        return result_json(self, scenario)


class ExceptionHandler:
    """SFX-EH for one perceptual process (one knowledge base, one percept)."""

    def __init__(self, kb: KnowledgeBase) -> None:
        self.kb = kb
        self.classifier = Classifier(kb)

    def handle(self, plan: SensingPlan, beliefs: Mapping[str, Belief], world: World) -> Result:
        started = time.monotonic()
        deadline_at = started + self.kb.deadline
        first = execute(plan, beliefs)
        if first.failure is None:
            return Result(self.kb.strategy.percept, "no_failure", plan, plan, first, (), None,
                          _ms(started))
        rounds: list[Round] = []
        current, execution, history = plan, first, ()
        unavailable: tuple[str, ...] = ()
        status, alert = "planner_alerted", None
        for index in range(1, self.kb.max_rounds + 1):
            assert execution.failure is not None
            ehks = build_ehks(execution.failure, current, self.kb, world, history)
            classification = self.classifier.classify(ehks, world, deadline_at)
            recovery = recover(classification, current, self.kb, world, unavailable, beliefs,
                               lambda sensor: self.classifier.diagnose(sensor, world, deadline_at))
            history = history + tuple(HistoryEntry(t.name, t.outcome)
                                      for t in classification.tests if t.outcome != "skipped")
            if recovery.alerted or recovery.plan_after is None:
                rounds.append(Round(index, current, execution, ehks, classification, recovery, None))
                status, alert = "planner_alerted", recovery.reason
                break
            repaired = recovery.plan_after
            at_hand = {s: beliefs[s] for s in repaired.sensors if s in beliefs}
            lacking = [s for s in repaired.sensors if s not in at_hand]
            if lacking:
                rounds.append(Round(index, current, execution, ehks, classification, recovery,
                                    None, f"no evidence at hand for {', '.join(lacking)}: the new "
                                    "plan must be run on fresh sensing"))
                current, status = repaired, "replanned"
                break
            resumed = execute(repaired, at_hand)
            rounds.append(Round(index, current, execution, ehks, classification, recovery, resumed))
            current = repaired
            world = world.with_environment(recovery.environment)
            unavailable = recovery.unavailable
            if resumed.failure is None:
                replanned = any(r.recovery.action == "new_plan" for r in rounds)
                status = "replanned" if replanned else "recovered"
                break
            execution = resumed
        else:
            alert = (f"the repaired plan still fails after {self.kb.max_rounds} round(s) of "
                     "exception handling")
            status = "planner_alerted"
        return Result(self.kb.strategy.percept, status, plan, current, first, tuple(rounds), alert,
                      _ms(started))


def _ms(started: float) -> float:
    return round((time.monotonic() - started) * 1000.0, 3)


def with_termination(kb: KnowledgeBase, termination: str) -> KnowledgeBase:
    """The same knowledge base with another termination rule (a scenario may ask for the paper's)."""
    return kb if kb.termination == termination else replace(kb, termination=termination)


__all__ = ["ExceptionHandler", "Result", "Round", "STATUSES", "with_termination"]

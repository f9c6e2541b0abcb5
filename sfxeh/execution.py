"""The SFX execution mechanism: pre-processing per body of evidence, fusion, failure detection.

Pre-processing combines the beliefs of a body's like sensors and flags missing data
(``dontknow >= missing_data``) and high uncertainty (``high_uncertainty <= dontknow <
missing_data``).  Any pre-processing failure stops execution there, as in SFX.  The fusion step
combines every sensor's belief with Dempster's rule; conflict above the plan's threshold, or total
conflict, is a high-conflict failure, which involves every body.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping


from .belief import Belief, combine, combine_rows
from .errors import InputError
from .plan import SensingPlan


@dataclass(frozen=True)
class BodyReport:
    description: str
    sensors: tuple[str, ...]
    belief: Belief | None          # the like sensors combined; None on total conflict between them
    conflict: float                 # conflict among the body's like sensors
    status: str                     # "ok", "missing_data", "high_uncertainty"


@dataclass(frozen=True)
class FailureError:
    kind: str                       # "missing_data", "high_uncertainty", "high_conflict"
    sensors: tuple[str, ...]
    descriptions: tuple[str, ...]


@dataclass(frozen=True)
class FailureReport:
    step: str                       # "preprocessing" or "fusion"
    errors: tuple[FailureError, ...]
    bodies: tuple[BodyReport, ...]
    conflict: float | None

    @property
    def kinds(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(e.kind for e in self.errors))


@dataclass(frozen=True)
class Fused:
    support: float
    against: float
    dontknow: float
    conflict: float
    weight_of_conflict: float

    def as_dict(self) -> dict[str, float]:
        return {"support": self.support, "against": self.against, "dontknow": self.dontknow,
                "conflict": self.conflict}


@dataclass(frozen=True)
class Execution:
    plan: SensingPlan
    bodies: tuple[BodyReport, ...]
    failure: FailureReport | None
    fused: Fused | None
    conflict: float | None


def execute(plan: SensingPlan, beliefs: Mapping[str, Belief]) -> Execution:
    """Run SFX on ``plan`` with the beliefs at hand (one per sensor of the plan)."""
    missing = [s for s in plan.sensors if s not in beliefs]
    if missing:
        raise InputError(f"no belief for sensor(s) {', '.join(missing)} of plan {plan.id!r}")
    t = plan.thresholds
    bodies: list[BodyReport] = []
    errors: list[FailureError] = []
    for body in plan.bodies:
        combination = combine([beliefs[s] for s in body.sensors])
        belief = combination.belief
        status = "ok"
        if belief is not None:
            if belief.dontknow >= t.missing_data - 1e-12:
                status = "missing_data"
            elif belief.dontknow >= t.high_uncertainty - 1e-12:
                status = "high_uncertainty"
        bodies.append(BodyReport(body.description, body.sensors, belief, combination.conflict, status))
        if status != "ok":
            errors.append(FailureError(status, body.sensors, (body.description,)))
    if errors:
        merged = _merge(errors)
        return Execution(plan, tuple(bodies),
                         FailureReport("preprocessing", merged, tuple(bodies), None), None, None)
    total = combine_rows([beliefs[s].as_tuple() for s in plan.sensors])
    if total.belief is None or total.conflict > t.high_conflict:
        error = FailureError("high_conflict", plan.sensors, tuple(b.description for b in plan.bodies))
        return Execution(plan, tuple(bodies),
                         FailureReport("fusion", (error,), tuple(bodies), total.conflict), None,
                         total.conflict)
    b = total.belief
    fused = Fused(b.support, b.against, b.dontknow, total.conflict, total.weight_of_conflict)
    return Execution(plan, tuple(bodies), None, fused, total.conflict)


def _merge(errors: list[FailureError]) -> tuple[FailureError, ...]:
    """One error per kind, listing every body of evidence involved."""
    by_kind: dict[str, FailureError] = {}
    for error in errors:
        seen = by_kind.get(error.kind)
        if seen is None:
            by_kind[error.kind] = error
        else:
            by_kind[error.kind] = FailureError(error.kind, seen.sensors + error.sensors,
                                               seen.descriptions + error.descriptions)
    return tuple(by_kind.values())


__all__ = ["BodyReport", "Execution", "FailureError", "FailureReport", "Fused", "execute"]

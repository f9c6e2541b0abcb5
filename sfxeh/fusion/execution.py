"""The SFX execution mechanism: pre-processing per body of evidence, fusion, failure detection.

Pre-processing checks each body of evidence with the plan's thresholds: missing data
(``dontknow >= missing_data``) and high uncertainty (``high_uncertainty <= dontknow <
missing_data``).  In a set of like sensors each sensor's own reading is checked first, so a dead
or very uncertain sensor cannot hide behind the others once they are combined, and the conflict
among them above ``high_conflict`` (or total conflict) is a high-conflict failure of that body
alone (sections 3.1 and 4.3: recovery can then prune one sensor of the set).  Any pre-processing
failure stops execution there, as in SFX.  The fusion step
combines every sensor's belief with Dempster's rule; conflict above the plan's threshold, or total
conflict, is a high-conflict failure, which involves every body.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping


from .belief import Belief, combine, combine_rows
from ..common.errors import InputError
from .plan import SensingPlan, Thresholds


@dataclass(frozen=True)
class BodyReport:
    description: str
    sensors: tuple[str, ...]
    belief: Belief | None          # the like sensors combined; None on total conflict between them
    conflict: float                 # conflict among the body's like sensors
    status: str                     # "ok", "missing_data", "high_uncertainty", "high_conflict"
    # Per sensor, in the order of ``sensors``: its own belief and status.  Empty for a body built
    # without them (one sensor, or a report from elsewhere): every sensor has the body's.
    sensor_beliefs: tuple[Belief, ...] = ()
    sensor_statuses: tuple[str, ...] = ()

    def status_of(self, sensor: str) -> str:
        """The sensor's own status: what made it fail, or "high_conflict" when its set conflicts."""
        if self.sensor_statuses:
            return self.sensor_statuses[self.sensors.index(sensor)]
        return self.status

    def belief_of(self, sensor: str) -> Belief | None:
        """The sensor's own belief (the body's for a body of one sensor)."""
        if self.sensor_beliefs:
            return self.sensor_beliefs[self.sensors.index(sensor)]
        return self.belief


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
        if len(body.sensors) == 1:
            report = _single(body.description, body.sensors, beliefs[body.sensors[0]], t)
            if report.status != "ok":
                errors.append(FailureError(report.status, body.sensors, (body.description,)))
        else:
            report = _like_sensors(body.description, body.sensors, beliefs, t, errors)
        bodies.append(report)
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


def _status(belief: Belief, t: Thresholds) -> str:
    """One reading's status under the plan's thresholds."""
    if belief.dontknow >= t.missing_data - 1e-12:
        return "missing_data"
    if belief.dontknow >= t.high_uncertainty - 1e-12:
        return "high_uncertainty"
    return "ok"


def _single(description: str, sensors: tuple[str, ...], belief: Belief, t: Thresholds
            ) -> BodyReport:
    """A body of one sensor: its reading is the body's (nothing to combine)."""
    return BodyReport(description, sensors, belief, 0.0, _status(belief, t))


def _like_sensors(description: str, sensors: tuple[str, ...], beliefs: Mapping[str, Belief],
                  t: Thresholds, errors: list[FailureError]) -> BodyReport:
    """A set of like sensors: each sensor's own reading is checked, then the conflict among them.

    An error names only the sensor whose reading failed; a conflict within the set names the
    body's sensors and marks each of them "high_conflict" (unless its own reading failed), so the
    EHKS suspects the set's sensors and no other body.
    """
    own = tuple(beliefs[s] for s in sensors)
    statuses = [_status(b, t) for b in own]
    for sensor, status in zip(sensors, statuses):
        if status != "ok":
            errors.append(FailureError(status, (sensor,), (description,)))
    combination = combine(own)
    belief = combination.belief
    if belief is None or combination.conflict > t.high_conflict:
        statuses = [s if s != "ok" else "high_conflict" for s in statuses]
        errors.append(FailureError("high_conflict", sensors, (description,)))
        status = "high_conflict"
    else:
        # Dempster's rule never leaves the combination more dontknow than any sensor had, so the
        # set is ok exactly when every sensor is (the property tests check it).
        status = next((s for s in statuses if s != "ok"), "ok")
    return BodyReport(description, sensors, belief, combination.conflict, status, own,
                      tuple(statuses))


def _merge(errors: list[FailureError]) -> tuple[FailureError, ...]:
    """One error per kind, listing every body of evidence involved."""
    by_kind: dict[str, FailureError] = {}
    for error in errors:
        seen = by_kind.get(error.kind)
        if seen is None:
            by_kind[error.kind] = error
        else:
            by_kind[error.kind] = FailureError(
                error.kind, seen.sensors + tuple(s for s in error.sensors if s not in seen.sensors),
                seen.descriptions + tuple(d for d in error.descriptions
                                          if d not in seen.descriptions))
    return tuple(by_kind.values())


__all__ = ["BodyReport", "Execution", "FailureError", "FailureReport", "Fused", "execute"]

"""Error recovery: apply the chosen recovery schemes to the plan in force (section 3.2.2).

Every scheme works on copies (the repair functions of ``sfxeh.plan`` are pure), so the plan in
force is only replaced by the caller once a whole recovery has succeeded; a recovery that fails
part-way reports ``alert_planner`` and leaves the plan as it was.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

from .engine import CauseRecord, Classification
from .errors import PlanError
from .knowledge import KnowledgeBase
from .plan import SensingPlan, prune_sensor
from .strategy import Selection
from .world import World


@dataclass(frozen=True)
class Recovery:
    action: str                             # prune, replace, new_plan, alert_planner, none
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

    @property
    def alerted(self) -> bool:
        return self.action == "alert_planner"


def _alert(plan: SensingPlan, reason: str, schemes: list[tuple[str, str]], steps: list[str],
           environment: Mapping[str, str], unavailable: tuple[str, ...] = (),
           selection: Selection | None = None) -> Recovery:
    return Recovery("alert_planner", (), (), plan, None, reason, tuple(schemes), environment,
                    unavailable, selection, tuple(steps + [f"alert the planner: {reason}"]))


def recover(classification: Classification, plan: SensingPlan, kb: KnowledgeBase,
            world: World, unavailable: tuple[str, ...] = ()) -> Recovery:
    """Map each classified cause to its scheme and repair or replace the sensing plan."""
    environment = dict(world.environment)
    for cause in classification.causes:
        if cause.type == "environmental_change" and cause.precondition:
            environment[cause.precondition] = "violated"
    out_of_service = list(unavailable)
    for cause in classification.causes:
        if cause.type in ("environmental_change", "sensor_malfunction"):
            out_of_service.extend(s for s in cause.sensors if s not in out_of_service)
    steps: list[str] = []
    schemes: list[tuple[str, str]] = []

    if any(c.type == "errant_expectation" for c in classification.causes):
        schemes.append(("errant_expectation", "alert_planner"))
        reason = ("the handling deadline passed before any cause was confirmed"
                  if classification.deadline_reached else
                  "no sensor malfunction or environmental change was confirmed: the expectation "
                  "is errant")
        return _alert(plan, reason, schemes, steps, environment, tuple(out_of_service))

    removals: list[str] = []
    wants_new_plan = False
    for cause in classification.causes:
        scheme = _applicable_scheme(cause)
        schemes.append((cause.key, scheme))
        if scheme == "alert_planner":
            return _alert(plan, f"the recovery case for {cause.key} alerts the planner", schemes,
                          steps, environment, tuple(out_of_service))
        if scheme == "new_plan":
            wants_new_plan = True
            steps.append(f"{cause.key}: ask the sensing strategy for a new plan")
            continue
        # prune (and, until replacement lands, replace) removes the affected sensors
        for sensor in cause.sensors:
            if sensor in plan.sensors and sensor not in removals:
                removals.append(sensor)
                steps.append(f"{cause.key}: prune {sensor}")

    repaired = plan
    try:
        for sensor in removals:
            body = repaired.body_of(sensor)
            repaired = prune_sensor(repaired, sensor)
            if body is not None and len(body.sensors) > 1:
                steps.append(f"pruned {sensor} from the like sensors {list(body.sensors)} of "
                             f"{body.description}")
            else:
                steps.append(f"pruned the body of evidence {body.description if body else '?'}"
                             f"/{sensor}")
    except PlanError as exc:
        return _alert(plan, f"recovery failed, plan left unchanged: {exc}", schemes, steps,
                      environment, tuple(out_of_service))

    if repaired.bodies and not wants_new_plan:
        if not removals:
            return _alert(plan, "the causes found concern no sensor of the plan in force", schemes,
                          steps, environment, tuple(out_of_service))
        return Recovery("prune", tuple(removals), (), plan, repaired,
                        "pruned the bodies of evidence of the affected sensors", tuple(schemes),
                        environment, tuple(out_of_service), None, tuple(steps))

    if not repaired.bodies:
        steps.append("removal would leave no body of evidence: ask the sensing strategy for a "
                     "new plan")
    declared = tuple(kb.sensors)
    available = [s for s in world.available_sensors(declared) if s not in out_of_service]
    selection = kb.strategy.select(available, environment, exclude=(plan.id,))
    if selection.plan is None:
        refusals = "; ".join(f"{pid}: {why}" for pid, why in selection.refused)
        return _alert(plan, f"no plan in the sensing strategy can be activated ({refusals})",
                      schemes, steps, environment, tuple(out_of_service), selection)
    steps.append(f"selected plan {selection.plan.id!r}")
    added = tuple(s for s in selection.plan.sensors if s not in plan.sensors)
    removed = tuple(s for s in plan.sensors if s not in selection.plan.sensors)
    return Recovery("new_plan", removed, added, plan, selection.plan,
                    f"recommended plan {selection.plan.id!r} from the sensing strategy",
                    tuple(schemes), environment, tuple(out_of_service), selection, tuple(steps))


def _applicable_scheme(cause: CauseRecord) -> str:
    """The first scheme of the cause's case that this version can apply."""
    for scheme in cause.schemes:
        if scheme in ("prune", "new_plan", "alert_planner"):
            return scheme
        if scheme == "replace":
            return "prune"
    return "alert_planner"


__all__ = ["Recovery", "recover"]

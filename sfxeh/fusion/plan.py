"""Sensing plans: the DAG percept → descriptions → sensors, and the pure repair operations on it.

A description-sensor pair is a body of evidence.  Several sensors of one type may observe one
description redundantly (a set of like sensors); they form one body whose beliefs are combined first.
Repairs never mutate a plan: each returns a new :class:`SensingPlan`, so the plan in force is only
replaced when a whole recovery succeeds.
"""

from __future__ import annotations

from functools import cached_property
from dataclasses import dataclass, field, replace
from typing import Iterable, Iterator, Mapping

from ..common.errors import PlanError


@dataclass(frozen=True)
class Thresholds:
    """Failure-detection thresholds; they belong to the sensing plan (paper values by default)."""

    missing_data: float = 1.0
    high_uncertainty: float = 0.7
    high_conflict: float = 0.5


@dataclass(frozen=True)
class Body:
    """A body of evidence: one description observed by one sensor or a set of like sensors."""

    description: str
    sensors: tuple[str, ...]


@dataclass(frozen=True)
class SensingPlan:
    """A sensing plan as a DAG.

    ``graph`` maps each inner node (the percept, then descriptions, possibly nested) to its
    children, in order; sensors are the leaves.  ``bodies`` is derived from it.
    """

    id: str
    percept: str
    graph: tuple[tuple[str, tuple[str, ...]], ...]
    thresholds: Thresholds = field(default_factory=Thresholds)

    @cached_property
    def bodies(self) -> tuple[Body, ...]:
        return _bodies(self.percept, dict(self.graph))

    @cached_property
    def sensors(self) -> tuple[str, ...]:
        seen: dict[str, None] = {}
        for body in self.bodies:
            for sensor in body.sensors:
                seen.setdefault(sensor, None)
        return tuple(seen)

    def children(self, node: str) -> tuple[str, ...]:
        return dict(self.graph).get(node, ())

    def body_of(self, sensor: str) -> Body | None:
        for body in self.bodies:
            if sensor in body.sensors:
                return body
        return None

    def with_id(self, plan_id: str) -> "SensingPlan":
        return replace(self, id=plan_id)


def _bodies(percept: str, graph: Mapping[str, tuple[str, ...]]) -> tuple[Body, ...]:
    """Bodies in depth-first order: every inner node with leaf children is a body's description."""
    out: list[Body] = []
    seen: set[str] = set()
    stack = [percept]
    while stack:  # pre-order, children in their order (pushed reversed)
        node = stack.pop()
        if node in seen:
            continue
        seen.add(node)
        children = graph.get(node, ())
        leaves = tuple([c for c in children if c not in graph])
        if leaves and node != percept:
            out.append(Body(node, leaves))
        stack.extend([c for c in reversed(children) if c in graph])
    return tuple(out)


def build_plan(
    plan_id: str,
    percept: str,
    bodies: Iterable[Body],
    thresholds: Thresholds | None = None,
) -> SensingPlan:
    """A flat plan (percept → descriptions → sensors) from its bodies of evidence."""
    bodies = list(bodies)
    graph: list[tuple[str, tuple[str, ...]]] = [(percept, tuple(b.description for b in bodies))]
    graph += [(b.description, tuple(b.sensors)) for b in bodies]
    return SensingPlan(plan_id, percept, tuple(graph), thresholds or Thresholds())


def find_cycle(root: str, graph: Mapping[str, Iterable[str]]) -> list[str] | None:
    """A cycle reachable from ``root`` as a node path, or None: the plan-is-a-DAG check.

    Depth-first with an explicit stack (a plan nested thousands deep must not exhaust Python's
    recursion limit): the first back edge found, in the order of a recursive search.
    """
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for start in [root, *graph]:
        if state.get(start) is not None:
            continue
        path: list[str] = [start]
        pending: list[Iterator[str]] = [iter(graph.get(start, ()))]
        state[start] = 1
        while pending:
            child = next(pending[-1], None)
            if child is None:
                state[path.pop()] = 2
                pending.pop()
                continue
            if state.get(child) == 1:
                return path[path.index(child):] + [child]
            if state.get(child) is None:
                state[child] = 1
                path.append(child)
                pending.append(iter(graph.get(child, ())))
    return None


def _drop(plan: SensingPlan, remove: Mapping[str, set[str]]) -> SensingPlan:
    """Remove child edges; inner nodes left without children are removed from their parents.

    Emptied nodes are followed up through their parents only (a plan of a hundred bodies is
    pruned several times per handling while recovery weighs its candidates).
    """
    graph = {node: [c for c in children if c not in remove[node]] if node in remove
             else list(children) for node, children in plan.graph}
    parents: dict[str, list[str]] = {}
    for node, children in graph.items():
        for child in children:
            parents.setdefault(child, []).append(node)
    empty = [n for n, children in graph.items() if not children and n != plan.percept]
    while empty:
        node = empty.pop()
        if node not in graph:
            continue
        del graph[node]
        for parent in parents.get(node, ()):
            kept = graph.get(parent)
            if kept is None or node not in kept:
                continue
            kept[:] = [c for c in kept if c != node]
            if not kept and parent != plan.percept:
                empty.append(parent)
    return replace(plan, graph=tuple((n, tuple(ch)) for n, ch in graph.items()))


def prune_body(plan: SensingPlan, description: str) -> SensingPlan:
    """Remove a body of evidence (its description-sensor subgraph)."""
    body = next((b for b in plan.bodies if b.description == description), None)
    if body is None:
        raise PlanError(f"plan {plan.id!r} has no body of evidence for description {description!r}")
    return _drop(plan, {description: set(body.sensors)})


#: How many pruned copies a plan keeps (``prune_sensor``): a plan's sensors, as a rule.
PRUNED_KEPT = 64


def prune_sensor(plan: SensingPlan, sensor: str) -> SensingPlan:
    """Remove one sensor; from a set of like sensors only that one, else its whole body.

    A sensor observing several descriptions is removed from every body it is in.

    A plan is immutable and the pruned copy a function of it and the sensor alone, so the copy
    is kept on the plan (up to :data:`PRUNED_KEPT` of them) and the next pruning of the same
    sensor returns it, with the bodies and sensors it has worked out already: recovery prunes
    the plan in force while it weighs its candidates in every handling of the same plan.
    """
    kept: dict[str, SensingPlan] = plan.__dict__.setdefault("_pruned", {})
    pruned = kept.get(sensor)
    if pruned is not None:
        return pruned
    bodies = [b for b in plan.bodies if sensor in b.sensors]
    if not bodies:
        raise PlanError(f"sensor {sensor!r} is not in plan {plan.id!r}")
    pruned = _drop(plan, {b.description: {sensor} for b in bodies})
    if len(kept) < PRUNED_KEPT:
        kept[sensor] = pruned
    return pruned


def replace_sensor(plan: SensingPlan, sensor: str, backup: str, description: str) -> SensingPlan:
    """Replace ``sensor`` with ``backup``, which observes ``description``.

    When the backup observes what the sensor did (the sensor's one body has that description),
    it takes the sensor's place in that body, so the plan keeps its shape and order; otherwise
    the sensor is pruned and the backup attached under the percept (``attach``).
    """
    bodies = [b for b in plan.bodies if sensor in b.sensors]
    if not bodies:
        raise PlanError(f"sensor {sensor!r} is not in plan {plan.id!r}")
    if len(bodies) > 1 or bodies[0].description != description:
        return attach(prune_sensor(plan, sensor), description, [backup])
    graph = dict(plan.graph)
    if backup in plan.sensors or backup in graph or backup == plan.percept:
        raise PlanError(f"backup {backup!r} is already a node of plan {plan.id!r}")
    swapped = tuple(backup if c == sensor else c for c in graph[description])
    return replace(plan, graph=tuple((n, swapped if n == description else ch)
                                     for n, ch in plan.graph))


def attach(
    plan: SensingPlan, description: str, sensors: Iterable[str], parent: str | None = None
) -> SensingPlan:
    """Attach a description-sensor subgraph under ``parent`` (the percept by default).

    Attaching to a description the plan already has adds the sensors to that body.
    """
    sensors = tuple(sensors)
    if not sensors:
        raise PlanError(f"cannot attach description {description!r} with no sensors")
    parent = parent or plan.percept
    graph = {node: list(children) for node, children in plan.graph}
    if parent not in graph:
        raise PlanError(f"plan {plan.id!r} has no node {parent!r} to attach {description!r} under")
    present = set(plan.sensors)
    clash = [s for s in sensors if s in present or s in graph or sensors.count(s) > 1]
    if clash:
        raise PlanError(f"sensor(s) {clash} already in plan {plan.id!r} or named twice")
    if description == plan.percept or description in present:
        raise PlanError(f"description {description!r} clashes with a node of plan {plan.id!r}")
    if description in graph:
        graph[description].extend(sensors)
    else:
        graph[parent].append(description)
        graph[description] = list(sensors)
    return replace(plan, graph=tuple((n, tuple(ch)) for n, ch in graph.items()))


__all__ = [
    "Body",
    "SensingPlan",
    "Thresholds",
    "attach",
    "build_plan",
    "find_cycle",
    "prune_body",
    "prune_sensor",
    "replace_sensor",
]


def plan_to_dict(plan: SensingPlan) -> dict[str, object]:
    """A plan as JSON-ready data (the case library stores repaired plans this way)."""
    return {"id": plan.id, "percept": plan.percept,
            "graph": [[node, list(children)] for node, children in plan.graph],
            "thresholds": {"missing_data": plan.thresholds.missing_data,
                           "high_uncertainty": plan.thresholds.high_uncertainty,
                           "high_conflict": plan.thresholds.high_conflict}}


def plan_from_dict(data: Mapping[str, object], plan_id: str | None = None) -> SensingPlan:
    """The inverse of :func:`plan_to_dict`; raises PlanError on anything malformed or cyclic."""
    try:
        graph = tuple((str(node), tuple(str(c) for c in children))
                      for node, children in data["graph"])  # type: ignore[union-attr]
        thresholds = Thresholds(**{k: float(v) for k, v in dict(data.get("thresholds") or {}).items()})  # type: ignore[arg-type]
        plan = SensingPlan(plan_id or str(data["id"]), str(data["percept"]), graph, thresholds)
    except (KeyError, TypeError, ValueError) as exc:
        raise PlanError(f"stored plan is malformed: {exc}") from exc
    if find_cycle(plan.percept, dict(plan.graph)) or not plan.bodies:
        raise PlanError(f"stored plan {plan.id!r} is not a DAG with bodies of evidence")
    return plan


__all__ += ["plan_from_dict", "plan_to_dict"]

"""The sensing strategy: plans with activation conditions and an initial-plan pointer.

Activation conditions are the paper's two kinds: sensor availability as a bitmask over the robot's
sensors (bit *i* is the *i*-th sensor declared in the knowledge base) and environmental
pre-conditions with the state they must be in.  An unknown pre-condition state counts as
``"ok"``: at configuration time the environment is assumed to be as expected.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping

from .plan import SensingPlan

PRECONDITION_STATES = ("ok", "violated")


@dataclass(frozen=True)
class Activation:
    """When a plan may be selected."""

    sensor_mask: int
    environment: tuple[tuple[str, str], ...] = ()

    def holds(self, available_mask: int, environment: Mapping[str, str]) -> bool:
        return self.unmet(available_mask, environment) == ""

    def unmet(self, available_mask: int, environment: Mapping[str, str]) -> str:
        """Why the conditions do not hold ("" when they do)."""
        missing = self.sensor_mask & ~available_mask
        if missing:
            return f"needs sensors 0x{self.sensor_mask:x}, missing 0x{missing:x}"
        for precondition, wanted in self.environment:
            state = environment.get(precondition, "ok")
            if state != wanted:
                return f"needs {precondition} {wanted}, it is {state}"
        return ""


@dataclass(frozen=True)
class StrategyEntry:
    plan: SensingPlan
    activation: Activation


@dataclass(frozen=True)
class Selection:
    """Outcome of plan selection: a plan, or None with the reason each candidate was refused."""

    plan: SensingPlan | None
    refused: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class SensingStrategy:
    percept: str
    entries: tuple[StrategyEntry, ...]
    initial: str
    sensor_bits: tuple[tuple[str, int], ...]

    def plan(self, plan_id: str) -> SensingPlan:
        for entry in self.entries:
            if entry.plan.id == plan_id:
                return entry.plan
        raise KeyError(plan_id)

    def has_plan(self, plan_id: str) -> bool:
        return any(e.plan.id == plan_id for e in self.entries)

    @property
    def plan_ids(self) -> tuple[str, ...]:
        return tuple(e.plan.id for e in self.entries)

    @property
    def initial_plan(self) -> SensingPlan:
        return self.plan(self.initial)

    def mask(self, sensors: Iterable[str]) -> int:
        bits = dict(self.sensor_bits)
        value = 0
        for sensor in sensors:
            value |= bits[sensor]
        return value

    def select(
        self,
        available: Iterable[str],
        environment: Mapping[str, str],
        exclude: Iterable[str] = (),
        extra: Iterable[StrategyEntry] = (),
        out_of_service: Iterable[str] = (),
    ) -> Selection:
        """The first plan (declaration order, then ``extra`` candidates) whose conditions hold.

        A plan that uses an ``out_of_service`` sensor is refused even when its activation mask
        does not name that sensor (recovery must never bring a failed sensor back).
        """
        available_mask = self.mask(available)
        skip = set(exclude)
        broken = set(out_of_service)
        refused: list[tuple[str, str]] = []
        for entry in (*self.entries, *extra):
            if entry.plan.id in skip:
                refused.append((entry.plan.id, "excluded"))
                continue
            unusable = [s for s in entry.plan.sensors if s in broken]
            if unusable:
                refused.append((entry.plan.id, f"uses out-of-service {', '.join(unusable)}"))
                continue
            why = entry.activation.unmet(available_mask, environment)
            if not why:
                return Selection(entry.plan, tuple(refused))
            refused.append((entry.plan.id, why))
        return Selection(None, tuple(refused))


__all__ = ["Activation", "PRECONDITION_STATES", "Selection", "SensingStrategy", "StrategyEntry"]

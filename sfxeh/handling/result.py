"""The result of handling one exception: its rounds, status, plans and resumed fusion.

Its own module so that the imports run one way: the handler builds results, a result turns
itself into its JSON record (:mod:`.record`), and the renderers read that record.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .ehks import EHKS
from .engine import Classification
from ..fusion.execution import Execution
from ..fusion.plan import SensingPlan
from .recovery import Recovery
from .record import result_json
from ..fusion.vocabulary import Status

STATUSES = tuple(Status)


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
    memory: str = ""        # what the case library recalled and whether this round was stored
    case: int | None = None  # the id under which the case library stored this round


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
    method: str = "sfxeh"             # the method that handled it (``paper`` or ``sfxeh``)

    @property
    def fused(self) -> Any:
        if not self.rounds:
            return self.execution.fused
        last = self.rounds[-1].resumed
        return last.fused if last is not None else None

    def to_json(self, scenario: str | None = None) -> dict[str, Any]:
        """The result as JSON-ready data with the stable keys of the README."""
        return result_json(self, scenario)


__all__ = ["Result", "Round", "STATUSES"]

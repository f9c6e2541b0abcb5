"""From raw sensor data to beliefs: run the knowledge base's feature extractors.

SFX's sensing algorithms were not integrated when the paper's demonstrations ran, so beliefs were
typed in by hand.  A sensor may declare an ``extractor`` (``module:function`` with parameters) in
``sensors.yaml``; given the world data the extractor computes the body of evidence's belief.
Hand-entered beliefs win where both are given.  An extractor that fails, overruns its budget or
returns something that is not a mass function gives total ignorance (0, 0, 1) with the reason:
no data is missing data, which SFX-EH then handles like any other failure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

from ..fusion.belief import Belief
from ..common.errors import BeliefError
from ..knowledge import DEFAULT_BUDGET, KnowledgeBase
from ..sensing.calling import Call, Runner
from ..sensing.contract import Extraction, SensorQuery
from ..sensing.runners import new_runner
from ..fusion.world import World


@dataclass(frozen=True)
class ExtractedBelief:
    sensor: str
    belief: Belief
    extractor: str
    feature: Mapping[str, Any] = field(default_factory=dict)
    mapping: str = ""
    error: str = ""
    #: the extractor gave no answer within its budget (the belief is then (0, 0, 1)): a fact
    #: about the machine's load at that moment, not about the data
    timed_out: bool = False

    def as_dict(self) -> dict[str, Any]:
        return {"belief": list(self.belief.as_tuple()), "source": "extracted",
                "extractor": self.extractor, "feature": dict(self.feature),
                "mapping": self.mapping, "error": self.error or None}


def has_data(world: World, sensor: str) -> bool:
    return bool(world.frames.get(sensor)) or sensor in world.scans or sensor in world.values


def extract_beliefs(kb: KnowledgeBase, world: World, sensors: Iterable[str],
                    runner: Runner | None = None) -> dict[str, ExtractedBelief]:
    """Beliefs for those of ``sensors`` that have an extractor and data in ``world``."""
    runner = runner or new_runner()
    chosen: list[tuple[str, str, float]] = []
    calls: list[Call] = []
    for sensor in sensors:
        spec = kb.sensors[sensor]
        if spec.extractor_function is None or not has_data(world, sensor):
            continue
        query, budget = extractor_query(kb, world, sensor)
        chosen.append((sensor, spec.extractor or "", budget))
        calls.append((spec.extractor_function, query, budget, Extraction))
    # One hand-off for them all, each within its own budget (Runner.run_many).
    outcomes = runner.run_many(calls) if calls else []
    return {sensor: extracted_belief(sensor, reference, result, timed_out, budget)
            for (sensor, reference, budget), (result, timed_out) in zip(chosen, outcomes)}


def extractor_query(kb: KnowledgeBase, world: World, sensor: str) -> tuple[SensorQuery, float]:
    """The query a sensor's feature extractor is given (its own data with its validity and
    history, its ``params``) and its time budget (the sensor's ``budget``, else the default)."""
    spec = kb.sensors[sensor]
    query = SensorQuery(sensors=(sensor,), params=dict(spec.extractor_params),
                        **world.data_of((sensor,)), bits=kb.bits, types=kb.types)
    return query, spec.budget if spec.budget is not None else DEFAULT_BUDGET


def extracted_belief(sensor: str, reference: str, result: Any, timed_out: bool, budget: float
                     ) -> ExtractedBelief:
    """What a run makes of an extractor's answer (``sfxeh try`` shows the same): its belief,
    or total ignorance with the reason when it overran, failed or gave no mass function."""
    vacuous = Belief.vacuous()
    if timed_out:
        return ExtractedBelief(sensor, vacuous, reference,
                               error=f"no answer within its budget of {budget:.3f} s",
                               timed_out=True)
    if not isinstance(result, Extraction):
        reason = getattr(result, "reason", "") if result is not None else ""
        what = f"returned {type(result).__name__}, not an Extraction"
        return ExtractedBelief(sensor, vacuous, reference, error=reason or what)
    feature = dict(result.feature) if isinstance(result.feature, Mapping) else {}
    mapping = result.mapping if isinstance(result.mapping, str) else ""
    if not isinstance(result.feature, Mapping):
        return ExtractedBelief(sensor, vacuous, reference, {}, mapping,
                               error=f"feature is {type(result.feature).__name__}, not a mapping")
    try:
        values = [float(v) for v in result.belief]
        if any(not math.isfinite(v) for v in values):
            raise BeliefError(f"belief {values} is not finite")
        belief = Belief.of(values, sensor)
    except (BeliefError, TypeError, ValueError, OverflowError) as exc:
        return ExtractedBelief(sensor, vacuous, reference, feature, mapping,
                               error=f"not a mass function: {exc}")
    return ExtractedBelief(sensor, belief, reference, feature, mapping)


__all__ = ["ExtractedBelief", "extract_beliefs", "extracted_belief", "extractor_query",
           "has_data"]

"""One sensor-module function tried alone, as the knowledge base would call it (``sfxeh try``).

A function reference (``module:function``) is named in a knowledge base as a pre-condition's
challenge, a sensor type's diagnostic or a sensor's feature extractor (or several of these).
Each place is a :class:`Trial`: the function, the :class:`~sfxeh.sensing.SensorQuery` the
handler would build for it from a world (the same builders: :func:`sfxeh.handling.engine.build_query` for
tests, :func:`sfxeh.io.extraction.extractor_query` for extractors) and its time budget.
:func:`query_for` gives one such query, for a knowledge engineer's unit tests of their own
sensor module; :func:`run_trial` runs a trial through the boundary the handler uses
(:func:`sfxeh.sensing.new_runner`, thread or process isolation).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from ..handling.engine import build_query
from ..common.errors import InputError
from ..io.extraction import extractor_query
from ..knowledge import KnowledgeBase, load_knowledge
from ..sensing.contract import Extraction, Finding, SensorQuery
from ..sensing.checking import fields_of
from ..sensing.runners import new_runner
from ..common.located import plain
from ..fusion.world import World

#: What a function can be in a knowledge base, in the order trials are listed.
ROLES = ("challenge", "diagnostic", "extractor")


@dataclass(frozen=True)
class Trial:
    """One place a knowledge base names a function, with what the handler would pass it."""

    #: ``challenge`` (of pre-condition ``target``), ``diagnostic`` (for sensor type ``target``)
    #: or ``extractor`` (of sensor ``target``).
    role: str
    target: str
    #: Where the knowledge base names the function, in words.
    where: str
    function: Callable[[SensorQuery], Any]
    query: SensorQuery
    budget: float
    #: What the function must return: Finding (a challenge or a diagnostic) or Extraction.
    expected: type


@dataclass(frozen=True)
class TrialResult:
    trial: Trial
    #: The checked Finding or Extraction; an error Finding for anything the function did wrong.
    result: Finding | Extraction | None
    timed_out: bool
    elapsed_ms: float

    @property
    def failed(self) -> bool:
        """It overran its budget, or ended in an error outcome."""
        return self.timed_out or (isinstance(self.result, Finding)
                                  and self.result.outcome == "error")

    def as_json(self) -> dict[str, Any]:
        trial = self.trial
        return {"role": trial.role, "target": trial.target, "where": trial.where,
                "query": query_json(trial.query), "budget": trial.budget,
                "timed_out": self.timed_out, "elapsed_ms": round(self.elapsed_ms, 3),
                "result": None if self.result is None else fields_of(self.result)}


def _knowledge(kb: KnowledgeBase | str | Path) -> KnowledgeBase:
    return kb if isinstance(kb, KnowledgeBase) else load_knowledge(kb)


def _names(reference: str, kb: KnowledgeBase) -> list[tuple[str, str, str]]:
    """(role, target, where) for every place ``kb`` names ``reference``."""
    places = []
    for pre in kb.preconditions.values():
        if pre.challenge == reference:
            places.append(("challenge", pre.id,
                           f"the challenge of pre-condition {pre.id!r} (preconditions.yaml)"))
    for diagnostic in kb.diagnostics.values():
        if diagnostic.reference == reference:
            places.append(("diagnostic", diagnostic.type,
                           f"the diagnostic for sensor type {diagnostic.type!r} "
                           "(diagnostics.yaml)"))
    for spec in kb.sensors.values():
        if spec.extractor == reference:
            places.append(("extractor", spec.id,
                           f"the feature extractor of sensor {spec.id!r} (sensors.yaml)"))
    return places


def trials(kb: KnowledgeBase | str | Path, reference: str, world: World | None = None,
           sensors: Iterable[str] | None = None) -> list[Trial]:
    """Every call the knowledge base would make of ``reference`` on ``world``'s data.

    A challenge is called once, on the sensors that depend on its pre-condition (those of
    ``sensors`` when given; the data of its ``uses`` sensors is passed too); a diagnostic once
    per sensor of its type; an extractor once, for its sensor.  ``sensors`` narrows them: a
    place none of them concerns is left out.  :class:`~sfxeh.common.errors.InputError` when the
    knowledge base does not name ``reference``, a sensor is not declared, or none of ``sensors``
    concerns it.
    """
    kb = _knowledge(kb)
    world = world or World()
    chosen = tuple(dict.fromkeys(sensors)) if sensors is not None else None
    for sensor in chosen or ():
        if sensor not in kb.sensors:
            raise InputError(f"sensor {sensor!r} is not declared in {kb.root / 'sensors.yaml'} "
                             f"(sensors: {', '.join(kb.sensors)})")
    places = _names(reference, kb)
    if not places:
        named = sorted({p.challenge for p in kb.preconditions.values()}
                       | {d.reference for d in kb.diagnostics.values()}
                       | {s.extractor for s in kb.sensors.values() if s.extractor})
        raise InputError(f"function {reference!r} is not named in knowledge base {kb.root} as a "
                         f"challenge, a diagnostic or an extractor (it names: {', '.join(named)})")
    found: list[Trial] = []
    concerned: set[str] = set()
    for role, target, where in places:
        if role == "challenge":
            pre = kb.preconditions[target]
            picked = [s for s in pre.sensors if chosen is None or s in chosen]
            concerned.update(pre.sensors)
            if picked:
                function, query, budget = build_query(kb, world, "environment", target, picked)
                found.append(Trial(role, target, where, function, query, budget, Finding))
        elif role == "diagnostic":
            of_type = [s for s in kb.sensors if kb.sensors[s].type == target]
            concerned.update(of_type)
            for sensor in of_type:
                if chosen is None or sensor in chosen:
                    function, query, budget = build_query(kb, world, "diagnostic", sensor, ())
                    found.append(Trial(role, target, f"{where}, on sensor {sensor!r}", function,
                                       query, budget, Finding))
        else:
            concerned.add(target)
            if chosen is None or target in chosen:
                query, budget = extractor_query(kb, world, target)
                found.append(Trial(role, target, where, kb.sensors[target].extractor_function,
                                   query, budget, Extraction))
    strays = [s for s in chosen or () if s not in concerned]
    if strays or not found:
        raise InputError(f"sensor(s) {', '.join(strays or chosen or ())} not concerned by "
                         f"{reference!r}: the knowledge base calls it on "
                         f"{', '.join(s for s in kb.sensors if s in concerned)}")
    return found


def query_for(kb: KnowledgeBase | str | Path, reference: str, world: World | None = None,
              sensors: Iterable[str] | None = None) -> SensorQuery:
    """The :class:`~sfxeh.sensing.SensorQuery` the handler would give ``reference`` (a
    ``module:function`` the knowledge base names) on ``world``'s data; for unit tests of one's
    own sensor modules.  When the knowledge base calls it several times (a diagnostic of a type
    with several sensors), ``sensors`` must pick one call."""
    found = trials(kb, reference, world, sensors)
    if len(found) > 1:
        raise InputError(f"{reference!r} is called {len(found)} times: "
                         + "; ".join(t.where for t in found)
                         + " (give sensors to pick one)")
    return found[0].query


def run_trial(trial: Trial, runner: Any = None) -> TrialResult:
    """Run one trial within its budget, through the handler's boundary (a runner of the
    isolation in force unless ``runner`` is given)."""
    own = runner is None
    runner = runner or new_runner()
    try:
        started = time.perf_counter()
        result, timed_out = runner.run(trial.function, trial.query, trial.budget, trial.expected)
        elapsed = (time.perf_counter() - started) * 1000.0
    finally:
        if own:
            runner.close()
    return TrialResult(trial, result, timed_out or result is None, elapsed)


def data_words(query: SensorQuery) -> list[str]:
    """What world data a query carries, one line per sensor: "bw_camera: 1 frame, 240x320
    gray uint8"."""
    lines = []
    for sensor, frames in query.frames.items():
        shapes = sorted({_shape(f) for f in frames})
        lines.append(f"{sensor}: {len(frames)} frame{'' if len(frames) == 1 else 's'}, "
                     f"{', '.join(shapes)}")
    for sensor, scans in query.scans.items():
        lines.append(f"{sensor}: scans {_shape(scans)}")
    for sensor, outcome in query.selftest.items():
        lines.append(f"{sensor}: self-test {outcome}")
    return lines


def _shape(array: object) -> str:
    if not isinstance(array, np.ndarray):
        return type(array).__name__
    if array.ndim == 2 and array.dtype == np.uint8:
        return f"{array.shape[0]}x{array.shape[1]} gray uint8"
    if array.ndim == 3 and array.dtype == np.uint8:
        return f"{array.shape[0]}x{array.shape[1]}x{array.shape[2]} BGR uint8"
    return f"{'x'.join(map(str, array.shape))} {array.dtype}"


def query_json(query: SensorQuery) -> dict[str, Any]:
    """A query as plain data, its arrays by shape and dtype."""
    return {"sensors": list(query.sensors), "params": plain(query.params),
            "frames": {s: [{"shape": list(f.shape), "dtype": str(f.dtype)}
                           for f in frames if isinstance(f, np.ndarray)]
                       for s, frames in query.frames.items()},
            "scans": {s: {"shape": list(a.shape), "dtype": str(a.dtype)}
                      for s, a in query.scans.items() if isinstance(a, np.ndarray)},
            "selftest": dict(query.selftest), "uses": list(query.uses)}


__all__ = ["ROLES", "Trial", "TrialResult", "data_words", "query_for", "query_json",
           "run_trial", "trials"]

"""One sensor-module function tried alone, as the knowledge base would call it (``sfxeh try``).

A function reference (``module:function``) is named in a knowledge base as a pre-condition's
challenge, a sensor type's diagnostic or a sensor's feature extractor (or several of these), or
in its fault model (faults.yaml) as a fault's injector.
Each place is a :class:`Trial`: the function, the :class:`~sfxeh.sensing.SensorQuery` the
handler would build for it from a world (the same builders: :func:`sfxeh.handling.engine.build_query` for
tests, :func:`sfxeh.io.extraction.extractor_query` for extractors) and its time budget.
:func:`query_for` gives one such query, for a knowledge engineer's unit tests of their own
sensor module; :func:`run_trial` runs a trial through the boundary the handler uses
(:func:`sfxeh.sensing.new_runner`, thread or process isolation).

A trial's result is judged as a run would judge it (:class:`Verdict`): a challenge's through the
engine's own rule (a change confirmed on none of the challenged sensors is an error), an
extractor's through the extraction's (a belief that is not a mass function is total ignorance),
an injector's through the injection's (data for a sensor it was not asked about, or of another
shape, is an injection error), so ``try`` is never more lenient than ``run`` or ``campaign``.
An injector is given its fault's parameters at their middle value (:func:`representative`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from ..handling.engine import build_query, challenge_outcome
from ..common.errors import InputError
from ..io.extraction import extracted_belief, extractor_query, has_data
from ..knowledge import KnowledgeBase, load_knowledge
from ..knowledge.model import Draw, FaultSpec
from ..sensing.contract import Extraction, Finding, Injection, SensorQuery
from ..sensing.checking import fields_of
from ..sensing.runners import new_runner
from ..common.located import plain
from ..fusion.validity import counts
from ..fusion.world import World

#: What a function can be in a knowledge base, in the order trials are listed.
ROLES = ("challenge", "diagnostic", "extractor", "injector")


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
    #: What the function must return: Finding (a challenge or a diagnostic), Extraction or
    #: Injection.
    expected: type
    #: An injector's: its fault, the sensors it is given and its parameters, and the world it
    #: transforms.
    fault: Any = None
    world: World | None = None
    kb: KnowledgeBase | None = None


@dataclass(frozen=True)
class Verdict:
    """What a run makes of a trial's result, after the run's own checks.

    ``outcome``: for a test, the outcome the run records (``confirmed``, ``denied``,
    ``inconclusive``, ``error``, ``timeout``); for an extractor, ``belief`` or ``ignorance``;
    for an injector, ``injected`` or ``error``.  ``words`` says it and why; ``belief`` is the
    extractor's belief as the run fuses it; ``summary`` the injected data, per sensor."""

    outcome: str
    words: str
    belief: tuple[float, float, float] | None = None
    summary: tuple[str, ...] = ()

    @property
    def failed(self) -> bool:
        return self.outcome in ("error", "timeout", "ignorance")

    def as_json(self) -> dict[str, Any]:
        return {"outcome": self.outcome, "words": self.words,
                "belief": list(self.belief) if self.belief is not None else None,
                "summary": list(self.summary)}


@dataclass(frozen=True)
class TrialResult:
    trial: Trial
    #: The checked Finding or Extraction; an error Finding for anything the function did wrong
    #: (an injector's: None, its verdict says what it did).
    result: Finding | Extraction | None
    timed_out: bool
    elapsed_ms: float
    #: What a run makes of it.
    verdict: Verdict = Verdict("", "")

    @property
    def failed(self) -> bool:
        """It overran its budget, ended in an error outcome, or a run would not use what it
        returned (a test's error, an extractor's total ignorance, an injection error)."""
        return self.timed_out or self.verdict.failed or (
            isinstance(self.result, Finding) and self.result.outcome == "error")

    def as_json(self) -> dict[str, Any]:
        trial = self.trial
        result = None if self.result is None else fields_of(self.result)
        return {"role": trial.role, "target": trial.target, "where": trial.where,
                "query": query_json(trial.query), "budget": trial.budget,
                "timed_out": self.timed_out, "elapsed_ms": round(self.elapsed_ms, 3),
                "result": result, "run": self.verdict.as_json()}


def _knowledge(kb: KnowledgeBase | str | Path) -> KnowledgeBase:
    return kb if isinstance(kb, KnowledgeBase) else load_knowledge(kb)


def _names(reference: str, kb: KnowledgeBase, faults: Iterable[FaultSpec] = ()
           ) -> list[tuple[str, str, str]]:
    """(role, target, where) for every place ``kb`` (and its fault model's ``faults``) names
    ``reference``."""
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
    for fault in faults:
        if fault.injector == reference:
            places.append(("injector", fault.id,
                           f"the injector of fault {fault.id!r} (faults.yaml)"))
    return places


def representative(draw: Draw) -> Any:
    """A fault parameter's value for ``try``: a constant as written, a drawn one at the middle
    of its range (an integer: rounded down), a choice its first."""
    if draw.draw == "uniform":
        low, high = draw.value
        return (float(low) + float(high)) / 2.0
    if draw.draw == "integer":
        low, high = draw.value
        return (int(low) + int(high)) // 2
    if draw.draw == "choice":
        return draw.value[0]
    return draw.value


def _fault_model(kb: KnowledgeBase) -> Any:
    """The knowledge base's fault model, when it has a faults.yaml; None otherwise."""
    from .faults import faults_path, load_faults

    return load_faults(kb) if faults_path(kb).is_file() else None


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
    model = _fault_model(kb)
    chosen = tuple(dict.fromkeys(sensors)) if sensors is not None else None
    for sensor in chosen or ():
        if sensor not in kb.sensors:
            raise InputError(f"sensor {sensor!r} is not declared in {kb.root / 'sensors.yaml'} "
                             f"(sensors: {', '.join(kb.sensors)})")
    faults = model.faults if model is not None else ()
    places = _names(reference, kb, faults)
    if not places:
        named = sorted({p.challenge for p in kb.preconditions.values()}
                       | {d.reference for d in kb.diagnostics.values()}
                       | {s.extractor for s in kb.sensors.values() if s.extractor}
                       | {f.injector for f in faults if f.injector})
        raise InputError(f"function {reference!r} is not named in knowledge base {kb.root} as a "
                         "challenge, a diagnostic, an extractor or (faults.yaml) an injector "
                         f"(it names: {', '.join(named)})")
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
        elif role == "extractor":
            concerned.add(target)
            if chosen is None or target in chosen:
                query, budget = extractor_query(kb, world, target)
                found.append(Trial(role, target, where, kb.sensors[target].extractor_function,
                                   query, budget, Extraction))
        else:
            spec = next(f for f in faults if f.id == target)
            of_fault = ([s for s in kb.sensors if kb.sensors[s].type == spec.sensor_type]
                        if spec.sensor_type is not None else list(spec.sensors))
            concerned.update(of_fault)
            # a fault of a sensor type is injected into one sensor of it; of named sensors,
            # into all of them at once
            # (of a type: those with data in the world, as a campaign injects into the base
            # plan's; with none, all, each then saying it has no data)
            with_data = [s for s in of_fault if has_data(world, s) or s in world.selftest]
            groups = ([[s] for s in (with_data or of_fault)] if spec.sensor_type is not None
                      else [of_fault])
            for group in groups:
                picked = tuple(s for s in group if chosen is None or s in chosen)
                if picked:
                    found.append(_injector_trial(kb, world, spec, picked, where))
    strays = [s for s in chosen or () if s not in concerned]
    if strays or not found:
        raise InputError(f"sensor(s) {', '.join(strays or chosen or ())} not concerned by "
                         f"{reference!r}: the knowledge base calls it on "
                         f"{', '.join(s for s in kb.sensors if s in concerned)}")
    return found


def _injector_trial(kb: KnowledgeBase, world: World, spec: FaultSpec, sensors: tuple[str, ...],
                    where: str) -> Trial:
    from .injection import InjectedFault, injector_query

    fault = InjectedFault(spec, sensors, {k: representative(d) for k, d in spec.params.items()},
                          {})
    query = injector_query(kb, world, fault)
    where = f"{where}, on sensor{'s' if len(sensors) > 1 else ''} {', '.join(sensors)}"
    return Trial("injector", spec.id, where, spec.injector_function, query, spec.budget,
                 Injection, fault, world, kb)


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
        if trial.role == "injector":
            return _run_injector(trial, runner)
        started = time.perf_counter()
        result, timed_out = runner.run(trial.function, trial.query, trial.budget, trial.expected)
        elapsed = (time.perf_counter() - started) * 1000.0
        verdict = verdict_of(trial, result, timed_out or result is None)
    finally:
        if own:
            runner.close()
    return TrialResult(trial, result, timed_out or result is None, elapsed, verdict)


def verdict_of(trial: Trial, result: Any, timed_out: bool) -> Verdict:
    """What a run would make of ``result``, by the run's own rules (see the module docstring)."""
    if trial.role == "extractor":
        extracted = extracted_belief(trial.target, str(getattr(trial.function, "__name__", "")),
                                     result, timed_out, trial.budget)
        belief = extracted.belief.as_tuple()
        if extracted.error:
            return Verdict("ignorance", "a run gives total ignorance (0, 0, 1) for "
                           f"{trial.target}: {extracted.error}", belief)
        return Verdict("belief", f"a run fuses ({belief[0]:.2f}, {belief[1]:.2f}, "
                       f"{belief[2]:.2f}) for {trial.target}", belief)
    if timed_out:
        return Verdict("timeout", f"a run records a timeout: no answer within its budget of "
                       f"{trial.budget:.3f} s")
    assert isinstance(result, Finding)  # the boundary turns anything else into an error Finding
    asked = trial.query.sensors
    strays = [s for s in result.sensors if s not in asked]
    ignored = (f"; it names {', '.join(strays)}, which it was not asked about: ignored"
               if strays and result.outcome == "confirmed" else "")
    if trial.role == "challenge":
        outcome, reason, violators = challenge_outcome(trial.query, result)
        if outcome == "confirmed":
            return Verdict(outcome, f"a run confirms the change of {trial.target} on "
                           f"{', '.join(violators)}{ignored}")
    else:
        outcome, reason = result.outcome, result.reason
        if outcome == "confirmed":
            return Verdict(outcome, f"a run confirms a malfunction of {asked[0]}{ignored}")
    if outcome == "error":
        return Verdict(outcome, f"a run records an ERROR, which confirms nothing: {reason}")
    if outcome == "denied":
        return Verdict(outcome, "a run records denied: " + (
            f"{trial.target} holds" if trial.role == "challenge" else f"{asked[0]} works"))
    return Verdict(outcome, f"a run records {outcome}: it tells nothing of "
                   f"{', '.join(result.inconclusive or asked)}")


def _run_injector(trial: Trial, runner: Any) -> TrialResult:
    """An injector tried as a campaign runs it (:func:`sfxeh.running.injection.inject`: its
    budget, and its result checked against what it was asked), with what it did to the data."""
    from .injection import InjectionError, inject

    assert trial.world is not None and trial.fault is not None and trial.kb is not None
    started = time.perf_counter()
    try:
        after = inject(trial.kb, trial.world, trial.fault, runner)
    except InjectionError as exc:
        elapsed = (time.perf_counter() - started) * 1000.0
        return TrialResult(trial, None, exc.overran, elapsed,
                           Verdict("error", f"a campaign records an injection error: {exc}"))
    elapsed = (time.perf_counter() - started) * 1000.0
    lines = [line for sensor in trial.query.sensors
             for line in _changed(sensor, trial.world, after)]
    return TrialResult(trial, None, False, elapsed, Verdict(
        "injected", f"a campaign injects this into {', '.join(trial.query.sensors)}",
        summary=tuple(lines)))


def _changed(sensor: str, before: World, after: World) -> list[str]:
    """The injected data of one sensor beside the base world's, in words."""
    lines = []
    old, new = before.frames.get(sensor), after.frames.get(sensor)
    if new is not None:
        first = np.asarray(old[-1]) if old else None
        last = np.asarray(new[-1])
        lines.append(f"{sensor}: {len(new)} frame{'' if len(new) == 1 else 's'} (base "
                     f"{len(old) if old else 0}), {_shape(last)}; newest frame mean "
                     + (f"{float(first.mean()):.1f} -> " if first is not None else "")
                     + f"{float(last.mean()):.1f}, std "
                     + (f"{float(first.std()):.1f} -> " if first is not None else "")
                     + f"{float(last.std()):.1f}"
                     + (f", {float(np.mean(first != last)):.0%} of pixels changed"
                        if first is not None and first.shape == last.shape else ""))
    old_scans, new_scans = before.scans.get(sensor), after.scans.get(sensor)
    if new_scans is not None:
        scans = np.asarray(new_scans, dtype=float)
        words = f"{sensor}: scans {_shape(scans)}, newest scan mean {_mean(scans[-1])} m"
        if old_scans is not None and np.shape(old_scans) == scans.shape:
            base = np.asarray(old_scans, dtype=float)
            moved = ~((base == scans) | (np.isnan(base) & np.isnan(scans)))
            words = f"{sensor}: scans {_shape(scans)} unchanged" if not moved.any() else (f"{sensor}: scans {_shape(scans)}, newest scan mean {_mean(base[-1])} -> "
                     f"{_mean(scans[-1])} m, {int(moved.sum())} of {moved.size} readings "
                     f"changed (transducers {_indices(np.flatnonzero(moved.any(axis=0)))})")
        lines.append(words)
    old_values, new_values = before.values.get(sensor), after.values.get(sensor)
    if new_values is not None and new_values is not old_values:
        lines.append(f"{sensor}: readings {_readings(old_values)} -> {_readings(new_values)}")
    old_past, new_past = before.history.get(sensor), after.history.get(sensor)
    if new_past is not None and new_past is not old_past and new_past.values is not None:
        lines.append(f"{sensor}: earlier readings "
                     f"{_readings(old_past.values if old_past is not None else None)} -> "
                     f"{_readings(new_past.values)}")
    if sensor in after.selftest and after.selftest.get(sensor) != before.selftest.get(sensor):
        lines.append(f"{sensor}: self-test {before.selftest.get(sensor, 'none')} -> "
                     f"{after.selftest[sensor]}")
    if not lines:
        lines.append(f"{sensor}: unchanged")
    return lines


def _readings(values: object, shown: int = 8) -> str:
    """A scalar sensor's readings in words, oldest first: "[411.6, 412.3, nan]"."""
    if values is None:
        return "none"
    readings = np.asarray(values, dtype=float).reshape(-1)
    words = [f"{v:g}" for v in readings[-shown:]]
    return "[" + ("..., " if readings.size > shown else "") + ", ".join(words) + "]"


def _mean(values: np.ndarray) -> str:
    finite = values[np.isfinite(values)]
    return f"{float(finite.mean()):.2f}" if finite.size else "nan"


def _indices(indices: np.ndarray) -> str:
    shown = ", ".join(str(int(i)) for i in indices[:12])
    return (shown + (f", ... {len(indices)} in all" if len(indices) > 12 else "")) or "none"


def data_words(query: SensorQuery) -> list[str]:
    """What world data a query carries, one line per sensor: "bw_camera: 1 frame, 240x320
    gray uint8"."""
    lines = []
    for sensor, frames in query.frames.items():
        shapes = sorted({_shape(f) for f in frames})
        lines.append(f"{sensor}: {len(frames)} frame{'' if len(frames) == 1 else 's'}, "
                     f"{', '.join(shapes)}")
    for sensor, scans in query.scans.items():
        codes = query.validity.get(sensor)
        invalid = {k: n for k, n in counts(codes).items() if k != "valid"} if codes is not None \
            else {}
        words = ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in invalid.items())
        lines.append(f"{sensor}: scans {_shape(scans)}" + (f" ({words})" if words else ""))
    for sensor, readings in query.values.items():
        count = int(np.size(readings))
        lines.append(f"{sensor}: {count} reading{'' if count == 1 else 's'} "
                     f"{_readings(readings)}")
    for sensor, past in query.history.items():
        lines.append(f"{sensor}: history of {len(past)} earlier reading"
                     f"{'' if len(past) == 1 else 's'}"
                     + (f" {_readings(past.values)}" if past.values is not None else ""))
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
            "validity": {s: counts(a) for s, a in query.validity.items()
                         if isinstance(a, np.ndarray)},
            "values": {s: {"readings": int(np.size(a))} for s, a in query.values.items()},
            "history": {s: {"readings": len(h), "ages": list(h.ages)}
                        for s, h in query.history.items()},
            "selftest": dict(query.selftest), "uses": list(query.uses)}


__all__ = ["ROLES", "Trial", "TrialResult", "Verdict", "data_words", "query_for",
           "query_json", "representative", "run_trial", "trials", "verdict_of"]

"""Fault injection: a case drawn from a knowledge base's fault model, run in closed loop.

A case is drawn from ``(seed, index)`` alone (numpy's ``SeedSequence([seed, index])``, never a
stream shared between cases), so any case of a campaign can be run again, anywhere, in any
order: a base world (a healthy scenario of the knowledge base, drawn by weight), zero, one or
several simultaneous faults (the first by rate, a healthy control when it is ``cause: none``;
each further one with the fault model's ``extra`` chance, up to ``max_faults``, among the faults
that may combine with those drawn: faults touching a common sensor only when listed under
``together``, never those under ``exclusive``), and each fault's parameters.  The method plays
no part in the draw: ``paper`` and ``sfxeh`` on the same ``(seed, index)`` get the same case.

Then the closed loop: the faults' injectors transform the base world's data (in the order
drawn), the knowledge base's feature extractors compute the beliefs from the injected data (a
sensor without an extractor takes its belief from the fault model's per-fault distribution, or
the base scenario's entered belief), SFX fusion runs and, on a failure, the exception handler
classifies, recovers and resumes fusion.  Injectors are sensor-module functions: they run through
the same boundary as extractors (``sfxeh.sensing``: a time budget, whatever they raise or
return caught and checked), always on a thread of their own (their result holds image arrays,
which a worker process would have to copy back); one that raises, overruns or returns data of
the wrong shape makes the case an injection error with the reason, never a crash.

Budgets are wall-clock time, so a case's record depends on ``(seed, index)`` alone only while no
budget runs out: an extractor that overruns gives total ignorance, a test that overruns is a
``timeout`` and the handling deadline skips the tests left.  The record's ``overruns`` says
which budgets ran out in that case, from structured data (an injection error's ``overran``, an
extraction's ``timed_out``, a test record's ``timeout`` outcome or ``deadline`` code, the
classification's ``deadline_reached``, a recovery check's ``timeout`` outcome), never from the
words of a reason, so that a campaign can run such a case again (``sfxeh.running.campaign``).

This is a driver above the handler: the handler does not know it is being tested.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, Sequence

import numpy as np

from ..fusion.belief import Belief
from ..handling.engine import DEADLINE
from ..common.errors import InputError
from ..fusion.execution import execute
from ..io.extraction import extract_beliefs
from ..handling.handler import ExceptionHandler, with_method
from ..knowledge import METHODS, KnowledgeBase, load_knowledge
from .faults import MAX_FAULTS, load_faults
from ..knowledge.model import BaseWorld, Draw, FaultModel, FaultSpec
from ..handling.record import final_recovery
from ..handling.result import Result
from ..sensing import Injection, Runner, SensorQuery, new_runner
from .tally import OVERRUN_KINDS
from ..fusion.validity import validity_of
from ..fusion.world import World
from ..fusion.vocabulary import Outcome

#: The keys of a case record, in their order (README, "Fault injection").
RECORD_KEYS = ("index", "seed", "method", "base", "truth", "faults", "failed", "failure",
               "masked", "status", "causes", "causes_by_round", "findings", "recovery", "resumed",
               "correct_side", "tests", "overruns", "injection_ms", "extraction_ms",
               "handling_ms", "error")
#: The keys whose values depend on the machine and the moment, not on (seed, index).
TIMING_KEYS = ("injection_ms", "extraction_ms", "handling_ms")


@dataclass(frozen=True)
class InjectedFault:
    """One fault of a case: which, on which sensors, with which parameters."""

    spec: FaultSpec
    #: The sensors of the base plan whose data the injector transforms.
    sensors: tuple[str, ...]
    params: Mapping[str, Any]
    #: Drawn beliefs (support, against, dontknow) for its sensors without a feature extractor.
    beliefs: Mapping[str, tuple[float, float, float]]

    @property
    def cause(self) -> dict[str, Any]:
        """The ground-truth cause, in the words of the handler's classified causes."""
        spec = self.spec
        implicated = tuple(s for s in spec.implicates if s in self.sensors) or self.sensors
        return {"type": spec.cause, "sensors": list(implicated),
                "precondition": spec.precondition}

    def as_dict(self) -> dict[str, Any]:
        return {"id": self.spec.id, "cause": self.cause, "params": dict(self.params)}


@dataclass(frozen=True)
class Case:
    """A case drawn from (seed, index): its base world and its faults, in the order drawn."""

    seed: int
    index: int
    base: BaseWorld
    faults: tuple[InjectedFault, ...]


def generator(seed: int, index: int) -> np.random.Generator:
    """The random generator of one case: from ``(seed, index)`` alone."""
    for name, value in (("seed", seed), ("index", index)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise InputError(f"{name} must be an integer of at least 0, got {value!r}")
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))


def draw_case(kb: KnowledgeBase, model: FaultModel, seed: int, index: int) -> Case:
    """The case ``(seed, index)`` of ``model`` (see the module docstring for how it is drawn)."""
    rng = generator(seed, index)
    base = model.bases[_weighted(rng, [b.weight for b in model.bases])]
    plan = kb.strategy.plan(base.plan)
    chosen: list[InjectedFault] = []
    applicable = [f for f in model.faults if f.cause == "none" or _targets(kb, f, plan.sensors)]
    first = applicable[_weighted(rng, [f.rate for f in applicable])] if applicable else None
    if first is not None and first.cause != "none":
        chosen.append(_drawn(rng, kb, first, plan.sensors, ()))
        while len(chosen) < model.max_faults and rng.random() < model.extra:
            options = [(f, free) for f in applicable if f.cause != "none"
                       for free in [_free(kb, model, f, plan.sensors, chosen)] if free]
            weights = [f.rate for f, _ in options]
            if not options or sum(weights) <= 0:
                break
            fault, free = options[_weighted(rng, weights)]
            chosen.append(_drawn(rng, kb, fault, plan.sensors, free))
    return Case(int(seed), int(index), base, tuple(chosen))


def _weighted(rng: np.random.Generator, weights: Sequence[float]) -> int:
    """An index drawn with probability proportional to ``weights`` (all zero: uniformly)."""
    total = float(sum(weights))
    u = rng.random()
    if total <= 0:
        return min(int(u * len(weights)), len(weights) - 1)
    cumulative = np.cumsum(np.asarray(weights, dtype=np.float64)) / total
    return min(int(np.searchsorted(cumulative, u, side="right")), len(weights) - 1)


def _targets(kb: KnowledgeBase, fault: FaultSpec, plan_sensors: Sequence[str]
             ) -> tuple[str, ...]:
    """The base plan's sensors a fault may be injected into (a type: each sensor of it)."""
    if fault.sensor_type is not None:
        return tuple(s for s in plan_sensors if kb.sensors[s].type == fault.sensor_type)
    return tuple(s for s in fault.sensors if s in plan_sensors)


def _free(kb: KnowledgeBase, model: FaultModel, fault: FaultSpec, plan_sensors: Sequence[str],
          chosen: Sequence[InjectedFault]) -> tuple[str, ...]:
    """The sensors ``fault`` may still be injected into beside the faults ``chosen`` (empty:
    it may not combine with them)."""
    targets = _targets(kb, fault, plan_sensors)
    for other in chosen:
        pair = frozenset((fault.id, other.spec.id))
        if other.spec.id == fault.id or pair in model.exclusive:
            return ()
        if pair not in model.together:
            targets = tuple(s for s in targets if s not in other.sensors)
    if fault.sensor_type is None and set(targets) != set(_targets(kb, fault, plan_sensors)):
        return ()  # a fault of named sensors reaches all of them or none
    return targets


def _drawn(rng: np.random.Generator, kb: KnowledgeBase, fault: FaultSpec,
           plan_sensors: Sequence[str], free: Sequence[str]) -> InjectedFault:
    targets = tuple(free) or _targets(kb, fault, plan_sensors)
    if fault.sensor_type is not None:
        targets = (targets[int(rng.integers(len(targets)))],)
    params = {key: _value(rng, draw) for key, draw in fault.params.items()}
    beliefs: dict[str, tuple[float, float, float]] = {}
    for sensor in targets:
        if sensor in fault.beliefs:
            support, against = (float(_value(rng, d)) for d in fault.beliefs[sensor])
            against = min(against, 1.0 - support)
            beliefs[sensor] = (support, against, max(0.0, 1.0 - support - against))
    return InjectedFault(fault, targets, MappingProxyType(params), MappingProxyType(beliefs))


def _value(rng: np.random.Generator, draw: Draw) -> Any:
    if draw.draw == "uniform":
        low, high = draw.value
        return float(rng.uniform(low, high)) if high > low else float(low)
    if draw.draw == "integer":
        low, high = draw.value
        return int(rng.integers(low, high, endpoint=True))
    if draw.draw == "choice":
        return draw.value[int(rng.integers(len(draw.value)))]
    return draw.value


class InjectionError(Exception):
    """An injector raised, overran its budget (``overran``) or returned data that does not fit."""

    def __init__(self, message: str, overran: bool = False) -> None:
        super().__init__(message)
        self.overran = overran


def inject(kb: KnowledgeBase, world: World, fault: InjectedFault, runner: Runner) -> World:
    """``world`` with ``fault``'s injector applied to its sensors' data (InjectionError: why not)."""
    spec = fault.spec
    if spec.injector_function is None:
        return world
    query = injector_query(kb, world, fault)
    result, timed_out = runner.run(spec.injector_function, query, spec.budget, Injection)
    where = f"fault {spec.id!r}: injector {spec.injector}"
    if timed_out:
        raise InjectionError(f"{where} gave no answer within its budget of {spec.budget:g} s",
                             overran=True)
    if not isinstance(result, Injection):
        reason = getattr(result, "reason", "") or f"returned {type(result).__name__}"
        raise InjectionError(f"{where} failed: {reason}")
    problem = _misfit(kb, query, result)
    if problem:
        raise InjectionError(f"{where} returned {problem}")
    frames, scans, selftest = dict(world.frames), dict(world.scans), dict(world.selftest)
    validity, history = dict(world.validity), dict(world.history)
    frames.update(result.frames)
    scans.update(result.scans)
    selftest.update(result.selftest)
    history.update(result.history)
    for sensor, injected in result.scans.items():  # REP 117 against the sensor's limits
        validity[sensor] = validity_of(injected, kb.sensors[sensor].range)
    values = {**world.values, **result.values}
    return replace(world, frames=MappingProxyType(frames), scans=MappingProxyType(scans),
                   selftest=MappingProxyType(selftest), validity=MappingProxyType(validity),
                   history=MappingProxyType(history), values=MappingProxyType(values))


def injector_query(kb: KnowledgeBase, world: World, fault: InjectedFault) -> SensorQuery:
    """What a fault's injector is given: its sensors' data in ``world``, its parameters."""
    sensors = fault.sensors
    return SensorQuery(sensors=sensors, params=dict(fault.params), **world.data_of(sensors),
                       bits=kb.bits, types=kb.types)


def _misfit(kb: KnowledgeBase, query: SensorQuery, result: Injection) -> str:
    """What about an injector's (well-formed) result does not fit what it was asked ("": fits)."""
    for table in (result.frames, result.scans, result.selftest, result.history, result.values):
        for sensor in table:
            if sensor not in query.sensors:
                return (f"data for {sensor!r}, which it was not asked about (asked: "
                        f"{', '.join(query.sensors)})")
    for sensor, frames in result.frames.items():
        original = query.frames.get(sensor)
        if not original:
            return f"frames for {sensor!r}, which has no frames in the base world"
        shape = np.asarray(original[-1]).shape
        for i, frame in enumerate(frames):
            if frame.shape != shape:
                return (f"frames[{sensor!r}][{i}] of shape {frame.shape}, not the camera's "
                        f"{shape}")
    for sensor, scans in result.scans.items():
        original = query.scans.get(sensor)
        if original is None:
            return f"scans for {sensor!r}, which has no scans in the base world"
        if scans.shape[1] != np.asarray(original).shape[1]:
            return (f"scans[{sensor!r}] of {scans.shape[1]} transducers, not the sensor's "
                    f"{np.asarray(original).shape[1]}")
    for sensor in result.values:
        if sensor not in query.values:
            return f"values for {sensor!r}, which has no values in the base world"
    for sensor, past in result.history.items():
        before = query.history.get(sensor)
        if before is None:
            return f"a history for {sensor!r}, which has none in the base world"
        if len(past) != len(before) or (past.scans is None) != (before.scans is None) \
                or (past.values is None) != (before.values is None):
            given = ("scans" if before.scans is not None
                     else "values" if before.values is not None else "frames")
            return (f"history[{sensor!r}] of {len(past)} readings, not the {len(before)} "
                    f"{given} it was given")
        if past.scans is not None and before.scans is not None \
                and past.scans.shape != before.scans.shape:
            return f"history[{sensor!r}] scans of shape {past.scans.shape}, not {before.scans.shape}"
    for sensor in result.selftest:
        if not kb.sensors[sensor].selftest:
            return f"a self-test for {sensor!r}, which has none (sensors.yaml selftest: false)"
    return ""


class CaseRunner:
    """Runs cases of a knowledge base's fault model, many times, cheaply.

    Built from picklable arguments alone (``kb_dir``, ``faults``: a fault-model file or None for
    the knowledge base's faults.yaml, ``method``: ``paper`` or ``sfxeh``, ``max_faults``: None
    for the fault model's, or at most this many simultaneous faults), so a worker process or a
    Dask worker builds its own (pickling a runner sends the arguments, never its handler).  It loads the knowledge base and the fault model once, holds one
    :class:`~sfxeh.handling.handler.ExceptionHandler` (whose engine is reset for every exception it
    handles) and the base worlds' healthy beliefs, and :meth:`run` is then one case.

    Every field of a record depends on ``(seed, index)`` (and the method) alone except the
    timings (:data:`TIMING_KEYS`): ``injection_ms``, ``extraction_ms``, ``handling_ms`` -- as
    long as no time budget ran out.  ``overruns`` says which did (``{}``: none), one key per kind
    of :data:`OVERRUN_KINDS` that ran out: ``injector`` (the ids of the faults whose injector
    gave no answer in its budget: the case is then an injection error), ``extractor`` (the
    sensors whose feature extractor gave none, in the case or in its base world's healthy
    beliefs, which are then not kept), ``tests`` (the names of the challenges and diagnostics
    recorded as ``timeout``, in classification or in recovery's checks of a sensor before it
    joins the plan) and ``deadline`` (``true``: the handling deadline was reached with a test
    still to run, or cut a test's budget short).  A record with overruns is load-dependent:
    the same case on an idle machine may come out otherwise.
    """

    def __init__(self, kb_dir: str | Path, faults: str | Path | None = None,
                 method: str = "sfxeh", max_faults: int | None = None) -> None:
        if method not in METHODS:
            raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
        if max_faults is not None and (isinstance(max_faults, bool) or not isinstance(
                max_faults, int) or not 1 <= max_faults <= MAX_FAULTS):
            raise InputError(f"max_faults must be an integer in [1, {MAX_FAULTS}], got "
                             f"{max_faults!r}")
        self.kb_dir, self.faults, self.method = kb_dir, faults, method
        self.max_faults = max_faults
        loaded = load_knowledge(kb_dir)
        self.model = load_faults(loaded, faults)
        if max_faults is not None:  # the campaign's --max-faults over the fault model's
            self.model = replace(self.model, max_faults=max_faults)
        self.kb = with_method(loaded, method)
        self.handler = ExceptionHandler(self.kb)
        self._extracting = new_runner()
        self._injecting = Runner()
        self._healthy: dict[str, dict[str, Belief]] = {}  # by base path

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (CaseRunner, (self.kb_dir, self.faults, self.method, self.max_faults))

    def case(self, seed: int, index: int) -> Case:
        """The case ``(seed, index)``, drawn but not run."""
        return draw_case(self.kb, self.model, seed, index)

    def run(self, seed: int, index: int) -> dict[str, Any]:
        """Draw the case ``(seed, index)``, inject it, extract, fuse, handle: its record (a
        JSON-ready dict with the keys of :data:`RECORD_KEYS`, in that order)."""
        case = self.case(seed, index)
        record: dict[str, Any] = {key: None for key in RECORD_KEYS}
        record.update(index=case.index, seed=case.seed, method=self.method, base=case.base.name,
                      truth=case.base.truth, faults=[f.as_dict() for f in case.faults],
                      overruns={})
        started = time.perf_counter()
        world = case.base.world
        try:
            for fault in case.faults:
                try:
                    world = inject(self.kb, world, fault, self._injecting)
                except InjectionError as exc:
                    if exc.overran:
                        record["overruns"] = {"injector": [fault.spec.id]}
                    raise
        except InjectionError as exc:
            record["injection_ms"] = _ms(started)
            record["error"] = {"kind": "injection", "reason": str(exc)}
            return record
        record["injection_ms"] = _ms(started)
        started = time.perf_counter()
        late: list[str] = []  # the sensors whose extractor overran
        beliefs = self._beliefs(case, world, late)
        record["extraction_ms"] = _ms(started)
        plan = self.kb.strategy.plan(case.base.plan)
        result = self.handler.handle(plan, beliefs, world)
        record["handling_ms"] = result.elapsed_ms
        record.update(self._outcome(case, result, beliefs, late))
        record["overruns"] = _overruns(late, result)
        return record

    def _beliefs(self, case: Case, world: World, late: list[str]) -> dict[str, Belief]:
        beliefs = dict(case.base.entered)
        extracted = extract_beliefs(self.kb, world, [s for s in self.kb.sensors
                                                     if s not in case.base.entered],
                                    self._extracting)
        beliefs.update({s: e.belief for s, e in extracted.items()})
        late.extend(s for s, e in extracted.items() if e.timed_out and s not in late)
        for fault in case.faults:
            for sensor, masses in fault.beliefs.items():
                beliefs[sensor] = Belief.of(list(masses), sensor)
        return beliefs

    def healthy(self, base: BaseWorld, late: list[str] | None = None) -> dict[str, Belief]:
        """The base world's own beliefs, nothing injected (computed once per base; not kept
        when an extractor overran, whose sensors are added to ``late``)."""
        found = self._healthy.get(str(base.path))
        if found is None:
            overran: list[str] = []
            found = self._beliefs(Case(0, 0, base, ()), base.world, overran)
            if overran:
                if late is not None:
                    late.extend(s for s in overran if s not in late)
            else:
                self._healthy[str(base.path)] = found
        return found

    def _outcome(self, case: Case, result: Result, beliefs: Mapping[str, Belief],
                 late: list[str]) -> dict[str, Any]:
        failure = result.execution.failure
        failed = failure is not None
        causes_by_round = [[{"type": c.type, "sensors": list(c.sensors),
                             "precondition": c.precondition} for c in rnd.classification.causes]
                           for rnd in result.rounds]
        causes: list[dict[str, Any]] = []
        for listed in causes_by_round:
            causes.extend(c for c in listed if c not in causes)
        final = final_recovery(result) if result.rounds else None
        findings = _findings(result, causes)
        fused = result.fused
        resumed = _fused(fused) if result.rounds else None
        return {
            "failed": failed,
            "failure": list(dict.fromkeys(e.kind for e in failure.errors)) if failure else [],
            "masked": self._masked(case, result, beliefs, late),
            "status": result.status,
            "causes": causes,
            "causes_by_round": causes_by_round,
            "findings": findings,
            # scheme: the whole handling's (final_recovery's action); schemes: each round's
            "recovery": {"scheme": final["action"] if final else "none",
                         "schemes": final["schemes"] if final else [],
                         "sensors": final["removed"] if final else [],
                         "added": final["added"] if final else []},
            "resumed": resumed,
            "correct_side": _side(fused, case.base.truth),
            "tests": sum(t.outcome != "skipped" for rnd in result.rounds
                         for t in rnd.classification.tests),
        }

    def _masked(self, case: Case, result: Result, beliefs: Mapping[str, Belief],
                late: list[str]) -> list[str]:
        """The injected faults that did not make fusion fail: all of them when it did not fail;
        else each fault whose own effect on the evidence (its sensors' beliefs in this case, the
        other sensors' as in the healthy base world) fuses with the healthy base world's outcome
        (no failure, or the same kinds of failure)."""
        if result.execution.failure is None:
            return [f.spec.id for f in case.faults]
        plan = result.plan
        healthy = self.healthy(case.base, late)
        at_base = execute(plan, {s: healthy[s] for s in plan.sensors if s in healthy})
        base_kinds = _kinds(at_base)
        masked = []
        for fault in case.faults:
            alone = {s: (beliefs if s in fault.sensors else healthy)[s]
                     for s in plan.sensors if s in healthy and s in beliefs}
            if len(alone) == len(plan.sensors) and _kinds(execute(plan, alone)) == base_kinds:
                masked.append(fault.spec.id)
        return masked


def _overruns(late: Sequence[str], result: Result) -> dict[str, Any]:
    """The record's ``overruns`` (see :class:`CaseRunner`), from structure alone: the tests
    classification and recovery's checks ran whose outcome is ``timeout``, and whether the
    handling deadline was reached (a check that ended after it had its budget cut)."""
    tests: list[str] = []
    deadline = False
    for rnd in result.rounds:
        deadline = deadline or rnd.classification.deadline_reached
        for test in rnd.classification.tests:
            deadline = deadline or test.not_run == DEADLINE
            if test.outcome == Outcome.TIMEOUT and test.name not in tests:
                tests.append(test.name)
        for check in rnd.recovery.check_records:
            if check.ran and check.outcome == Outcome.TIMEOUT:
                deadline = deadline or check.after_deadline
                if check.test not in tests:
                    tests.append(check.test)
    found: dict[str, Any] = {}
    if late:
        found["extractor"] = sorted(late)
    if tests:
        found["tests"] = sorted(tests)
    if deadline:
        found["deadline"] = True
    return found


def _findings(result: Result, causes: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """What the tests found on sensors whose bodies were not suspects and that did not become a
    cause (over every round), in the words of causes: one sensor each."""
    named = {(c["type"], s, c.get("precondition")) for c in causes for s in c["sensors"]}
    out: list[dict[str, Any]] = []
    for rnd in result.rounds:
        for finding in rnd.classification.findings:
            entry = {"type": finding.type, "sensors": [finding.sensor],
                     "precondition": finding.precondition}
            if (finding.type, finding.sensor, finding.precondition) not in named \
                    and entry not in out:
                out.append(entry)
    return out


def _kinds(execution: Any) -> tuple[str, ...]:
    failure = execution.failure
    return tuple(sorted({e.kind for e in failure.errors})) if failure is not None else ()


def _fused(fused: Any) -> dict[str, float] | None:
    if fused is None:
        return None
    values = fused.as_dict()
    return {k: (round(float(v), 6) if v is not None and math.isfinite(float(v)) else None)
            for k, v in values.items()}


def _side(fused: Any, truth: str) -> bool | None:
    """Whether the fused belief ends on the percept's true side (support above against when
    it is present, against above support when absent); None when nothing was fused."""
    if fused is None:
        return None
    values = fused.as_dict()
    support, against = float(values["support"]), float(values["against"])
    return support > against if truth == "present" else against > support


def _ms(started: float) -> float:
    return round((time.perf_counter() - started) * 1000.0, 3)


__all__ = ["OVERRUN_KINDS", "RECORD_KEYS", "TIMING_KEYS", "Case", "CaseRunner", "InjectedFault",
           "InjectionError", "draw_case", "generator", "inject", "injector_query"]

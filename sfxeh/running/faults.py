"""``faults.yaml``: the fault model of fault-injection campaigns (optional).

What can be injected into a knowledge base's healthy worlds, each fault with the ground-truth
cause it stands for (an environmental change of a pre-condition, a malfunction of a sensor or of
a sensor type, or none: a healthy control), a rate, an injector (``module:function`` in the
sensor modules, returning a :class:`~sfxeh.sensing.Injection`) with the parameters to draw
for it, and the base worlds (healthy scenarios, with the percept's true value).  Every key is in
knowledge/README.md, "faults.yaml".

The file is not one of the six a knowledge base needs: the handler never reads it, and a
knowledge base loads whatever it holds.  ``sfxeh check`` validates it when it is there, and a
campaign loads it with :func:`load_faults` (or another file, ``--faults FILE``, with the same
function), so a mistake is reported with its ``file:line`` before any case runs.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .. import sensing
from ..common.errors import FaultModelError, InputError, PathError, Problem
from ..common.files import describe, is_regular_file
from ..common.resources import scenarios_root
from ..common.located import Located, LocatedList
from ..knowledge.base import _LoaderBase
from ..knowledge.model import (DRAWS, INJECTOR_BUDGET, FAULT_CAUSES, FAULTS_FILE, TRUTHS, BaseWorld, Draw,
                    FaultModel, FaultSpec, KnowledgeBase, _frozen, _kind)

#: The most simultaneous faults a fault model may allow in one case.
MAX_FAULTS = 16
#: How close the rates must come to 1.
RATE_TOLERANCE = 1e-6

_TOP_REQUIRED = ("faults", "bases")
_TOP_OPTIONAL = ("max_faults", "extra", "together", "exclusive")
_FAULT_KEYS = ("id", "cause", "rate")
_FAULT_OPTIONAL = ("precondition", "sensor", "sensor_type", "sensors", "implicates", "injector",
                   "params", "beliefs", "budget", "description")


def faults_path(kb: KnowledgeBase) -> Path:
    """Where a knowledge base keeps its fault model."""
    return kb.root / FAULTS_FILE


def load_faults(kb: KnowledgeBase, path: str | Path | None = None) -> FaultModel:
    """The fault model of ``kb`` (its faults.yaml, or ``path``); KnowledgeError listing every
    problem (each with ``file:line``, a :class:`~sfxeh.common.errors.FaultModelError`) when it has any
    error."""
    target = Path(path) if path is not None else faults_path(kb)
    model, problems = check_faults(kb, target)
    if model is None:
        raise FaultModelError(problems or [Problem(str(target), None, "no fault model")],
                              str(target))
    return model


def check_faults(kb: KnowledgeBase, path: str | Path | None = None
                 ) -> tuple[FaultModel | None, list[Problem]]:
    """Validate a fault model without raising: the model (None on any error) and every problem
    found, by line.  No sensor-module function is called (the injectors are resolved, their
    modules imported, as ``sfxeh check`` does for every reference)."""
    target = Path(path) if path is not None else faults_path(kb)
    return _FaultsLoader(kb, target).load()


class _FaultsLoader(_LoaderBase):
    """The loader of one fault model, with the knowledge base's checks of one value."""

    def __init__(self, kb: KnowledgeBase, path: Path) -> None:
        super().__init__(path.parent)
        self.kb = kb
        self.path = path
        self.file = path.name
        self.roots = sensing.sensor_roots(kb.root)

    def rel(self, file: str) -> str:
        return str(self.path)

    def load(self) -> tuple[FaultModel | None, list[Problem]]:
        file = self.file
        if not is_regular_file(self.path):
            self.error(file, None, f"fault model: this is {describe(self.path)}, not a file")
            return None, self.problems
        doc = self.read(file)
        if doc is None:
            return None, self.problems
        self.top(file, doc, _TOP_REQUIRED, _TOP_OPTIONAL)
        max_faults = self.integer(file, doc, "max_faults", file, 1, MAX_FAULTS, 1)
        extra = self.number(file, doc, "extra", file, 0.0, 1.0, 0.0)
        self.declared: set[str] = set()
        faults = self.load_faults_list(doc)
        ids = self.declared  # a fault reported as wrong is not reported again where it is named
        together = self.pairs(doc, "together", ids)
        exclusive = self.pairs(doc, "exclusive", ids)
        for pair in together & exclusive:
            self.error(file, doc.line_of("exclusive"), f"exclusive: {' and '.join(sorted(pair))} "
                       "are also listed under together")
        bases = self.load_bases(doc)
        planned = {s for b in bases for s in self.kb.strategy.plan(b.plan).sensors}
        for fault in faults:
            reach = set(fault.sensors) | {s for s, t in self.kb.types.items()
                                          if t == fault.sensor_type}
            if bases and fault.cause != "none" and not reach & planned:
                self.warn(file, fault.line, f"fault {fault.id!r} reaches no sensor of a base "
                          "world's plan, so it is never injected")
        if max_faults > 1 and faults and not any(f.cause != "none" for f in faults):
            self.warn(file, doc.line_of("max_faults"), f"max_faults is {max_faults}, but no "
                      "fault other than a healthy control is declared")
        self.problems.sort(key=lambda p: p.line or 0)
        if self.errors():
            return None, self.problems
        return FaultModel(self.path, tuple(faults), tuple(bases), max_faults,
                          extra if extra is not None else 0.0, together, exclusive), self.problems

    # -- faults ---------------------------------------------------------------------------------

    def load_faults_list(self, doc: Located) -> list[FaultSpec]:
        file = self.file
        out: list[FaultSpec] = []
        first: dict[str, int] = {}
        rates: list[float] = []
        complete = "faults" in doc and isinstance(doc["faults"], LocatedList)
        for index, entry in self.items(file, doc, "faults"):
            fid, where = self.declaration(file, entry, "id", "fault", index, first)
            if fid is not None:
                self.declared.add(fid)
            else:  # what it declares is unknown: references to faults are not checked
                self.incomplete.add("fault")
            ok = self.keys(file, entry, where, _FAULT_KEYS, _FAULT_OPTIONAL)
            rate = self.number(file, entry, "rate", where, 0.0, 1.0, None) if "rate" in entry \
                else None
            if rate is None:
                complete = False
            else:
                rates.append(rate)
            if fid is None or not ok:
                complete = complete and fid is not None
                continue
            fault = self.fault(entry, fid, where, rate)
            if fault is not None:
                out.append(fault)
        if not isinstance(doc.get("faults"), LocatedList):
            self.incomplete.add("fault")
        if "faults" in doc and isinstance(doc["faults"], LocatedList) and not doc["faults"]:
            self.error(file, doc.line_of("faults"), "faults is empty: declare at least one fault "
                       "(cause: none is a healthy control)")
        elif complete and rates and abs(sum(rates) - 1.0) > RATE_TOLERANCE:
            self.error(file, doc.line_of("faults"), f"the faults' rates sum to {sum(rates):.6g}, "
                       "not 1: each rate is the share of cases whose first fault is that one "
                       "(cause: none for healthy controls)")
        return out

    def fault(self, entry: Located, fid: str, where: str, rate: float | None) -> FaultSpec | None:
        file = self.file
        cause = entry.get("cause")
        if cause not in FAULT_CAUSES:
            self.error(file, entry.line_of("cause"), f"{where}: cause must be one of "
                       f"{', '.join(FAULT_CAUSES)}, got {_kind(cause)}")
            return None
        errors = self.errors()
        if cause == "none":
            for key in _FAULT_OPTIONAL:
                if key in entry and key != "description":
                    self.error(file, entry.line_of(key), f"{where}: {key} does not apply to a "
                               "healthy control (cause: none injects nothing)")
            return FaultSpec(fid, cause, rate or 0.0, line=entry.line) \
                if self.errors() == errors else None
        sensors, precondition, sensor_type = self.cause_target(entry, where, cause)
        implicates: tuple[str, ...] = ()
        if "implicates" in entry:
            listed = self.ids(file, entry, "implicates", where, "sensor ids") or []
            for sensor, line in listed:
                if sensor not in sensors:
                    self.error(file, line, f"{where}: implicates {sensor!r}, which is not one of "
                               f"the fault's sensors ({', '.join(sensors) or 'none'})")
            implicates = tuple(s for s, _ in listed)
            if cause == "sensor_malfunction":
                self.error(file, entry.line_of("implicates"), f"{where}: implicates applies to "
                           "an environmental change; a malfunction names its one sensor")
        function = None
        if "injector" in entry:
            function = self.function(file, entry, "injector", f"{where} injector",
                                     sensing.Injection)
        beliefs = self.beliefs(entry, where, sensors, sensor_type)
        without = [s for s in sensors if self.kb.sensors[s].extractor_function is None
                   and s not in beliefs]
        if "injector" not in entry:
            if not sensors and sensor_type is None or without or sensor_type is not None and \
                    not beliefs:
                self.error(file, entry.line, f"{where}: missing required key 'injector' (only a "
                           "fault whose every sensor has no feature extractor and gets its "
                           "belief from beliefs: may leave it out)")
        elif without:
            self.warn(file, entry.line_of("injector"), f"{where}: {', '.join(without)} "
                      f"{'has' if len(without) == 1 else 'have'} no feature extractor and no "
                      "belief under beliefs:, so the injected data does not change "
                      f"{'its' if len(without) == 1 else 'their'} belief")
        params = self.draws(entry, where, function)
        budget = self.budget(file, entry, where, INJECTOR_BUDGET) or INJECTOR_BUDGET
        if self.errors() != errors:
            return None
        return FaultSpec(fid, cause, rate or 0.0, sensors, precondition, sensor_type, implicates,
                         str(entry["injector"]) if "injector" in entry else None, function,
                         _frozen(params), _frozen(beliefs), budget, entry.line)

    def cause_target(self, entry: Located, where: str, cause: str
                     ) -> tuple[tuple[str, ...], str | None, str | None]:
        """The sensors, pre-condition and sensor type a fault's cause names."""
        file, kb = self.file, self.kb
        listed: tuple[str, ...] = ()
        found: list[tuple[str, int]] = []
        if "sensors" in entry:
            found = self.ids(file, entry, "sensors", where, "sensor ids") or []
            listed, _ = self.refs(file, found, "sensor", f"{where} sensors", kb.sensors)
            if not found:
                self.error(file, entry.line_of("sensors"), f"{where}: sensors is empty")
        if cause == "environmental_change":
            for key in ("sensor", "sensor_type"):
                if key in entry:
                    self.error(file, entry.line_of(key), f"{where}: {key} applies to a sensor "
                               "malfunction; an environmental change names its precondition "
                               "(and, optionally, the sensors: it reaches)")
            pid = entry.get("precondition")
            if pid is None:
                self.error(file, entry.line, f"{where}: an environmental change needs "
                           "precondition: (the pre-condition it violates)")
                return listed, None, None
            if not isinstance(pid, str) or pid not in kb.preconditions:
                self.error(file, entry.line_of("precondition"), f"pre-condition {pid!r} in "
                           f"{where} is not declared in preconditions.yaml (declared: "
                           f"{', '.join(kb.preconditions) or 'none'})")
                return listed, None, None
            dependent = kb.preconditions[pid].sensors
            lines = dict(found)
            for sensor in listed:
                if sensor not in dependent:
                    self.error(file, lines.get(sensor, entry.line_of("sensors")),
                               f"{where}: sensor {sensor!r} does not depend on pre-condition "
                               f"{pid!r} (its expected: names {', '.join(dependent)})")
            return listed or dependent, pid, None
        if "precondition" in entry:
            self.error(file, entry.line_of("precondition"), f"{where}: precondition applies to "
                       "an environmental change; a malfunction names its sensor or sensor_type")
        if "sensors" in entry:
            self.error(file, entry.line_of("sensors"), f"{where}: a malfunction is of one "
                       "sensor: give sensor: or sensor_type:, not sensors:")
        given = [k for k in ("sensor", "sensor_type") if k in entry]
        if len(given) != 1:
            self.error(file, entry.line, f"{where}: a sensor malfunction needs exactly one of "
                       "sensor: (a sensor id) or sensor_type: (one sensor of that type in the "
                       "base plan, drawn per case)")
            return (), None, None
        value = entry[given[0]]
        if given[0] == "sensor":
            if not isinstance(value, str) or value not in kb.sensors:
                self.error(file, entry.line_of("sensor"), f"sensor {value!r} in {where} is not "
                           "declared in sensors.yaml")
                return (), None, None
            return (value,), None, None
        if not isinstance(value, str) or value not in set(kb.types.values()):
            self.error(file, entry.line_of("sensor_type"), f"sensor type {value!r} in {where}: "
                       "no sensor in sensors.yaml has that type")
            return (), None, None
        return (), None, value

    # -- parameters and beliefs -------------------------------------------------------------------

    def draw(self, value: Any, where: str, line: int) -> Draw | None:
        """A constant, or ``{uniform|integer|choice: ...}``; None (reported) when wrong."""
        file = self.file
        if isinstance(value, Located):
            if len(value) != 1 or next(iter(value)) not in DRAWS:
                keys = ", ".join(map(repr, value)) or "nothing"
                self.error(file, line, f"{where}: a drawn value is one of {{uniform: [low, "
                           f"high]}}, {{integer: [low, high]}}, {{choice: [...]}}, got {keys}")
                return None
            kind = next(iter(value))
            bounds = value[kind]
            at = value.line_of(kind)
            if kind == "choice":
                if not isinstance(bounds, LocatedList) or not bounds:
                    self.error(file, at, f"{where}: choice must be a non-empty list of values, "
                               f"got {_kind(bounds)}")
                    return None
                if not self.finite(file, bounds, f"{where}.choice", at):
                    return None
                return Draw("choice", tuple(_plain_value(v) for v in bounds))
            numbers = isinstance(bounds, LocatedList) and len(bounds) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in bounds)
            if not numbers or kind == "integer" and not all(isinstance(v, int) for v in bounds):
                what = "integers" if kind == "integer" else "numbers"
                self.error(file, at, f"{where}: {kind} must be [low, high], two {what}, got "
                           f"{_kind(bounds)}")
                return None
            low, high = bounds
            if not all(math.isfinite(v) for v in (low, high)):
                self.error(file, at, f"{where}: {kind} bounds must be finite, got [{low}, {high}]")
                return None
            if low > high:
                self.error(file, at, f"{where}: {kind} [{low}, {high}]: low is above high")
                return None
            return Draw(kind, (low, high))
        if not self.finite(file, value, where, line):
            return None
        return Draw(None, _plain_value(value))

    def draws(self, entry: Located, where: str, function: Any) -> dict[str, Draw]:
        file = self.file
        if "params" not in entry:
            return {}
        table = self.mapping(file, entry["params"], f"{where}: params", entry.line_of("params"))
        if table is None:
            return {}
        schema = sensing.accepted(function)
        out: dict[str, Draw] = {}
        for key in table:
            line = table.line_of(key)
            if schema is not None and schema.params is not None and key not in schema.params:
                known = ", ".join(sorted(schema.params)) or "none"
                self.error(file, line, f"{where}: params key {key!r} is not read by "
                           f"{entry.get('injector')} (it reads: {known})")
                continue
            found = self.draw(table[key], f"{where}: params.{key}", line)
            if found is not None:
                out[str(key)] = found
        return out

    def beliefs(self, entry: Located, where: str, sensors: tuple[str, ...],
                sensor_type: str | None) -> dict[str, tuple[Draw, Draw]]:
        file, kb = self.file, self.kb
        if "beliefs" not in entry:
            return {}
        table = self.mapping(file, entry["beliefs"], f"{where}: beliefs", entry.line_of("beliefs"))
        if table is None:
            return {}
        out: dict[str, tuple[Draw, Draw]] = {}
        for sensor in table:
            line = table.line_of(sensor)
            label = f"{where}: beliefs.{sensor}"
            if sensor not in kb.sensors:
                self.not_declared(file, line, "sensor", str(sensor), f"{where} beliefs")
                continue
            if sensor not in sensors and kb.sensors[sensor].type != sensor_type:
                self.error(file, line, f"{label}: {sensor!r} is not a sensor of this fault")
                continue
            if kb.sensors[sensor].extractor_function is not None:
                self.error(file, line, f"{label}: {sensor!r} has a feature extractor "
                           f"({kb.sensors[sensor].extractor}), so its belief comes from the "
                           "injected data; beliefs: is for sensors without one")
                continue
            masses = self.mapping(file, table[sensor], label, line)
            if masses is None or not self.keys(file, masses, label, ["support", "against"], []):
                continue
            support = self.draw(masses["support"], f"{label}.support", masses.line_of("support"))
            against = self.draw(masses["against"], f"{label}.against", masses.line_of("against"))
            if support is None or against is None:
                continue
            bounds = [_range(d) for d in (support, against)]
            if any(b is None for b in bounds):
                self.error(file, line, f"{label}: support and against must be numbers or "
                           "uniform ranges")
                continue
            (s_low, s_high), (a_low, a_high) = bounds  # type: ignore[misc]
            if s_low < 0 or a_low < 0 or s_high + a_high > 1.0 + 1e-9:
                self.error(file, line, f"{label}: support in [{s_low:g}, {s_high:g}] and against "
                           f"in [{a_low:g}, {a_high:g}] must be masses of at least 0 whose "
                           "highest values sum to at most 1 (dontknow takes the rest)")
                continue
            out[str(sensor)] = (support, against)
        return out

    def pairs(self, doc: Located, key: str, ids: set[str]) -> frozenset[frozenset[str]]:
        """``together`` or ``exclusive``: a list of lists of fault ids, as unordered pairs."""
        file = self.file
        if key not in doc:
            return frozenset()
        groups = self.sequence(file, doc[key], key, doc.line_of(key))
        if groups is None:
            return frozenset()
        out: set[frozenset[str]] = set()
        for index, group in enumerate(groups):
            line = groups.line_of(index)
            if not isinstance(group, LocatedList) or len(group) < 2 or not all(
                    isinstance(g, str) for g in group):
                self.error(file, line, f"{key} item {index + 1} must be a list of two or more "
                           f"fault ids, got {_kind(group)}")
                continue
            for j, fid in enumerate(group):
                if fid not in ids and "fault" not in self.incomplete:
                    self.error(file, group.line_of(j), f"fault {fid!r} in {key} is not declared "
                               "under faults (or is itself wrong)")
            named = [g for g in group if g in ids]
            out.update(frozenset((a, b)) for i, a in enumerate(named) for b in named[i + 1:]
                       if a != b)
        return frozenset(out)

    # -- base worlds ------------------------------------------------------------------------------

    def load_bases(self, doc: Located) -> list[BaseWorld]:
        from ..io.scenario import load_scenario  # the scenario module loads knowledge bases

        file = self.file
        out: list[BaseWorld] = []
        items = self.items(file, doc, "bases")
        if "bases" in doc and isinstance(doc["bases"], LocatedList) and not doc["bases"]:
            self.error(file, doc.line_of("bases"), "bases is empty: give at least one healthy "
                       "scenario to inject faults into")
        seen: dict[str, int] = {}
        for index, entry in items:
            where = f"base {index + 1}"
            if not self.keys(file, entry, where, ["scenario", "truth"], ["weight"]):
                continue
            raw = entry["scenario"]
            line = entry.line_of("scenario")
            if not isinstance(raw, str) or not raw.strip():
                self.error(file, line, f"{where}: scenario must be a path, got {_kind(raw)}")
                continue
            where = f"base {raw!r}"
            truth = entry["truth"]
            if truth not in TRUTHS:
                self.error(file, entry.line_of("truth"), f"{where}: truth must be one of "
                           f"{', '.join(TRUTHS)} (is the percept there?), got {_kind(truth)}")
                continue
            weight = self.number(file, entry, "weight", where, 0.0, 1e9, 1.0, positive=True)
            path = self.scenario_path(raw)
            if path is None:
                self.error(file, line, f"{where}: no scenario file {raw!r} beside {self.path.name} "
                           f"nor among the shipped scenarios ({scenarios_root()})")
                continue
            if str(path) in seen:
                self.error(file, line, f"{where} is listed twice (first on line {seen[str(path)]})")
                continue
            seen[str(path)] = line
            try:
                scenario = load_scenario(path, extract=False)
            except (InputError, PathError) as exc:
                problems = getattr(exc, "problems", None) or [str(exc)]
                first = problems[0]
                text = f"{first.location()}: {first.message}" if isinstance(first, Problem) \
                    else str(first)
                self.error(file, line, f"{where} does not load as a scenario ({len(problems)} "
                           f"problem(s)), first: {text}")
                continue
            if weight is None:
                continue
            base = self.healthy(scenario, where, line, truth)
            if base is not None:
                out.append(BaseWorld(path.stem, path, truth, weight, base, scenario.world,
                                     _frozen(scenario.beliefs)))
        return out

    def scenario_path(self, raw: str) -> Path | None:
        """A base's scenario: relative to the fault model's folder, else a shipped scenario."""
        for candidate in (self.path.parent / raw, scenarios_root() / raw):
            if is_regular_file(candidate):
                return candidate.resolve()
        return None

    def healthy(self, scenario: Any, where: str, line: int, truth: str) -> str | None:
        """The base's plan id when the scenario is a healthy data world of this knowledge base."""
        file, kb = self.file, self.kb
        ok = True
        plan_id = scenario.plan.id
        if not kb.strategy.has_plan(plan_id):
            self.error(file, line, f"{where}: its plan {plan_id!r} is not in the sensing strategy "
                       f"of {kb.name}")
            return None
        unknown = sorted({s for table in (scenario.world.frames, scenario.world.scans,
                                          scenario.world.selftest, scenario.beliefs)
                          for s in table if s not in kb.sensors})
        if unknown:
            self.error(file, line, f"{where}: its world names sensor(s) {', '.join(unknown)}, "
                       f"not declared in {kb.name}'s sensors.yaml")
            return None
        plan = kb.strategy.plan(plan_id)
        for sensor in plan.sensors:
            spec = kb.sensors[sensor]
            if spec.extractor_function is not None and sensor in scenario.beliefs:
                self.error(file, line, f"{where} is not a data world: it enters {sensor}'s belief "
                           "by hand, so injected data would not change it (leave the belief out "
                           "and give the sensor's data)")
                ok = False
            elif spec.extractor_function is None and sensor not in scenario.beliefs:
                self.error(file, line, f"{where}: plan sensor {sensor} has no feature extractor "
                           "and the scenario enters no belief for it (its healthy belief)")
                ok = False
        failed = sorted(s for s, outcome in scenario.world.selftest.items() if outcome != "pass")
        violated = sorted(p for p, state in scenario.world.environment.items() if state != "ok")
        if failed or violated:
            what = "; ".join(x for x in (f"self-test fails for {', '.join(failed)}" if failed
                                         else "", f"pre-condition(s) {', '.join(violated)} "
                                         "violated" if violated else "") if x)
            self.error(file, line, f"{where} is not a healthy world: {what}")
            ok = False
        expect = scenario.expect or {}
        causes = [c.get("type") for c in expect.get("causes", ()) if isinstance(c, dict)] \
            if isinstance(expect.get("causes"), (list, tuple)) else []
        status = expect.get("status")
        faulty = [c for c in causes if c != "errant_expectation"]
        if faulty or status in ("recovered", "replanned"):
            self.error(file, line, f"{where} is not a healthy scenario: its expect: says "
                       f"{'causes ' + ', '.join(map(str, faulty)) if faulty else 'status ' + str(status)}")
            ok = False
        elif truth == "present" and (causes or status == "planner_alerted"):
            self.error(file, line, f"{where}: truth present, but its expect: says the planner is "
                       "alerted (an errant expectation: the percept is not there)")
            ok = False
        return plan_id if ok else None


def _plain_value(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain_value(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain_value(v) for v in value]
    return value


def _range(draw: Draw) -> tuple[float, float] | None:
    """The lowest and highest value of a numeric draw (None: not numeric)."""
    if draw.draw is None and isinstance(draw.value, (int, float)) and not isinstance(draw.value,
                                                                                     bool):
        return float(draw.value), float(draw.value)
    if draw.draw == "uniform":
        return float(draw.value[0]), float(draw.value[1])
    return None


__all__ = ["MAX_FAULTS", "check_faults", "faults_path", "load_faults"]

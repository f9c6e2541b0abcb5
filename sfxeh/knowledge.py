"""The declarative knowledge base: loaded and validated once, handed out as an immutable model.

A knowledge base is a folder ``knowledge/<domain>/`` of YAML files:

``sensors.yaml``        descriptions (features) and the robot's sensors
``preconditions.yaml``  environmental pre-conditions and the challenges that test them
``diagnostics.yaml``    a diagnostic per sensor type
``hypotheses.yaml``     candidate hypotheses per failure kind (the partial causal model), termination
``recovery.yaml``       the cache of recovery cases
``strategy.yaml``       the sensing strategy: thresholds, plans, activation conditions, initial plan

Validation collects every problem (each with ``file:line``) before deciding; a knowledge base with
any error raises :class:`~sfxeh.errors.KnowledgeError` and never reaches the engine.  Nothing
downstream re-checks or mutates the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Iterable, Mapping

from . import sensormodule
from .errors import KnowledgeError, Problem
from .plan import SensingPlan, Thresholds, _bodies, find_cycle
from .resources import builtin_knowledge
from .source import Located, LocatedList, line_of, load_yaml
from .strategy import PRECONDITION_STATES, Activation, SensingStrategy, StrategyEntry

FAILURE_KINDS = ("missing_data", "high_uncertainty", "high_conflict")
CAUSES = ("environmental_change", "sensor_malfunction", "errant_expectation")
SCHEMES = ("prune", "replace", "new_plan", "alert_planner")
TERMINATIONS = ("explain_suspects", "paper")
DATA_KINDS = ("image", "ranges", "none")
FILES = (
    "sensors.yaml",
    "preconditions.yaml",
    "diagnostics.yaml",
    "hypotheses.yaml",
    "recovery.yaml",
    "strategy.yaml",
)

#: Default time budget of one test, seconds (the knowledge base may set it per type or test).
DEFAULT_BUDGET = 0.5


def _frozen(mapping: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType(dict(mapping or {}))


def _plain(value: Any) -> Any:
    """Located containers to plain, immutable-ish Python values for the model."""
    if isinstance(value, dict):
        return MappingProxyType({str(k): _plain(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(_plain(v) for v in value)
    return value


@dataclass(frozen=True)
class Description:
    id: str
    label: str


@dataclass(frozen=True)
class SensorSpec:
    id: str
    type: str
    label: str
    observes: str
    data: str
    bit: int
    selftest: bool = False
    group: str | None = None
    backups: tuple[str, ...] = ()
    budget: float | None = None


@dataclass(frozen=True)
class Precondition:
    """An environmental pre-condition: the attribute, its expected value per dependent sensor."""

    id: str
    attribute: str
    expected: Mapping[str, Any]
    challenge: str
    function: sensormodule.SensorFunction
    uses: tuple[str, ...] = ()
    params: Mapping[str, Any] = field(default_factory=dict)
    budget: float = DEFAULT_BUDGET

    @property
    def sensors(self) -> tuple[str, ...]:
        return tuple(self.expected)


@dataclass(frozen=True)
class Diagnostic:
    type: str
    reference: str
    function: sensormodule.SensorFunction
    params: Mapping[str, Any] = field(default_factory=dict)
    budget: float = DEFAULT_BUDGET


@dataclass(frozen=True)
class RecoveryCase:
    """Cause → recovery scheme(s), matched most specific first."""

    cause: str
    schemes: tuple[str, ...]
    precondition: str | None = None
    sensor_type: str | None = None
    sensor: str | None = None
    where: str = ""

    @property
    def specificity(self) -> int:
        return sum(x is not None for x in (self.precondition, self.sensor_type, self.sensor)) + (
            self.sensor is not None
        )


@dataclass(frozen=True)
class KnowledgeBase:
    name: str
    root: Path
    descriptions: Mapping[str, Description]
    sensors: Mapping[str, SensorSpec]
    preconditions: Mapping[str, Precondition]
    diagnostics: Mapping[str, Diagnostic]
    hypotheses: Mapping[str, tuple[str, ...]]
    termination: str
    cases: tuple[RecoveryCase, ...]
    max_rounds: int
    strategy: SensingStrategy
    deadline: float
    warnings: tuple[Problem, ...] = ()

    def sensor(self, sensor_id: str) -> SensorSpec:
        return self.sensors[sensor_id]

    def diagnostic_for(self, sensor_id: str) -> Diagnostic | None:
        return self.diagnostics.get(self.sensors[sensor_id].type)

    def preconditions_of(self, sensor_id: str) -> tuple[Precondition, ...]:
        return tuple(p for p in self.preconditions.values() if sensor_id in p.expected)

    @property
    def bits(self) -> Mapping[str, int]:
        return MappingProxyType({s.id: s.bit for s in self.sensors.values()})

    @property
    def types(self) -> Mapping[str, str]:
        return MappingProxyType({s.id: s.type for s in self.sensors.values()})

    def budget_of_diagnostic(self, sensor_id: str) -> float:
        spec = self.sensors[sensor_id]
        diagnostic = self.diagnostics.get(spec.type)
        if spec.budget is not None:
            return spec.budget
        return diagnostic.budget if diagnostic else DEFAULT_BUDGET

    def label(self, sensor_id: str) -> str:
        return self.sensors[sensor_id].label

    def description_label(self, description: str) -> str:
        found = self.descriptions.get(description)
        return found.label if found else description


# --------------------------------------------------------------------------------------------
# Loading


def resolve_knowledge_path(name_or_path: str | Path, base: Path | None = None) -> Path:
    """A shipped knowledge base by name, or a folder (relative to ``base`` when given)."""
    text = str(name_or_path)
    candidate = Path(text)
    if base is not None and not candidate.is_absolute():
        relative = (base / candidate)
        if relative.is_dir():
            return relative
    if candidate.is_dir():
        return candidate
    shipped = builtin_knowledge(text) if "/" not in text and "\\" not in text else None
    if shipped is not None:
        return shipped
    return (base / candidate) if base is not None and not candidate.is_absolute() else candidate


_cache: dict[tuple[Path, tuple[float, ...]], KnowledgeBase] = {}


def load_knowledge(path: str | Path) -> KnowledgeBase:
    """Load and validate a knowledge base; raise KnowledgeError listing every problem."""
    root = Path(path).resolve()
    stamp = tuple((root / f).stat().st_mtime if (root / f).exists() else -1.0 for f in FILES)
    cached = _cache.get((root, stamp))
    if cached is not None:
        return cached
    kb, problems = check_knowledge(root)
    if kb is None:
        raise KnowledgeError(problems, str(path))
    _cache[(root, stamp)] = kb
    return kb


def check_knowledge(path: str | Path) -> tuple[KnowledgeBase | None, list[Problem]]:
    """Validate without raising: the model (None on any error) and every problem found."""
    return _Loader(Path(path)).load()


class _Loader:
    def __init__(self, root: Path) -> None:
        self.root = root
        self.problems: list[Problem] = []
        self.docs: dict[str, Any] = {}
        self.roots: tuple[Path, ...] = ()

    # -- problem helpers ---------------------------------------------------------------------

    def rel(self, file: str) -> str:
        return str(self.root / file)

    def error(self, file: str, line: int | None, message: str) -> None:
        self.problems.append(Problem(self.rel(file), line, message))

    def warn(self, file: str, line: int | None, message: str) -> None:
        self.problems.append(Problem(self.rel(file), line, message, "warning"))

    def mapping(self, file: str, value: Any, where: str, line: int | None) -> Located | None:
        if isinstance(value, Located):
            return value
        self.error(file, line, f"{where} must be a mapping, got {_kind(value)}")
        return None

    def sequence(self, file: str, value: Any, where: str, line: int | None) -> LocatedList | None:
        if isinstance(value, LocatedList):
            return value
        self.error(file, line, f"{where} must be a list, got {_kind(value)}")
        return None

    def keys(self, file: str, entry: Located, where: str, required: Iterable[str],
             optional: Iterable[str]) -> bool:
        required = tuple(required)
        allowed = set(required) | set(optional)
        ok = True
        for key in entry:
            if key not in allowed:
                self.error(file, entry.line_of(key),
                           f"{where}: unknown key {key!r} (allowed: {', '.join(sorted(allowed))})")
        for key in required:
            if key not in entry:
                self.error(file, entry.line, f"{where}: missing required key {key!r}")
                ok = False
        return ok

    def string(self, file: str, entry: Located, key: str, where: str,
               default: str | None = None) -> str | None:
        value = entry.get(key, default)
        if value is None:
            return None
        if not isinstance(value, str) or not value.strip():
            self.error(file, entry.line_of(key), f"{where}: {key} must be a non-empty string, "
                       f"got {_kind(value)}")
            return None
        return value

    def strings(self, file: str, entry: Located, key: str, where: str) -> tuple[str, ...]:
        value = entry.get(key, [])
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self.error(file, entry.line_of(key), f"{where}: {key} must be a list of ids, "
                       f"got {_kind(value)}")
            return ()
        return tuple(value)

    def number(self, file: str, entry: Located, key: str, where: str, low: float, high: float,
               default: float | None) -> float | None:
        value = entry.get(key, default)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.error(file, entry.line_of(key), f"{where}: {key} must be a number, got {_kind(value)}")
            return None
        if not (low <= value <= high):
            self.error(file, entry.line_of(key),
                       f"{where}: {key} is {value}, outside [{low:g}, {high:g}]")
            return None
        return float(value)

    def function(self, file: str, line: int | None, reference: Any, where: str
                 ) -> sensormodule.SensorFunction | None:
        try:
            return sensormodule.resolve(reference, self.roots)
        except sensormodule.UnresolvedReference as exc:
            self.error(file, line, f"{where}: {exc}")
            return None

    # -- the files -----------------------------------------------------------------------------

    def load(self) -> tuple[KnowledgeBase | None, list[Problem]]:
        if not self.root.is_dir():
            self.problems.append(Problem(str(self.root), None, "knowledge base folder not found"))
            return None, self.problems
        for name in sorted(p.name for p in self.root.glob("*.yaml")):
            if name not in FILES:
                self.warn(name, None, f"file is not part of a knowledge base (expected: {', '.join(FILES)})")
        for name in FILES:
            data, problems = load_yaml(self.root / name, self.rel(name))
            self.problems.extend(problems)
            if data is None and not problems:
                data = Located()
                data.key_lines = {}
            if data is not None and not isinstance(data, Located):
                self.error(name, None, f"top level must be a mapping, got {_kind(data)}")
                data = None
            self.docs[name] = data
        if any(p.severity == "error" and "YAML error" in p.message or p.message == "file not found"
               for p in self.problems):
            return None, self.problems
        self.roots = sensormodule.sensor_roots(self.root)

        descriptions = self.load_descriptions()
        sensors = self.load_sensors(descriptions)
        preconditions = self.load_preconditions(sensors)
        diagnostics = self.load_diagnostics(sensors)
        hypotheses, termination = self.load_hypotheses()
        cases, max_rounds, deadline = self.load_recovery(sensors, preconditions, hypotheses)
        strategy = self.load_strategy(descriptions, sensors, preconditions)
        undiagnosed: dict[str, list[str]] = {}
        for spec in sensors.values():
            if spec.type not in diagnostics:
                undiagnosed.setdefault(spec.type, []).append(spec.id)
        for stype, ids in undiagnosed.items():
            self.warn("diagnostics.yaml", None,
                      f"sensor type {stype!r} (sensors {', '.join(ids)}) has no diagnostic: a "
                      "malfunction of those sensors can never be confirmed")
        if any(p.severity == "error" for p in self.problems) or strategy is None:
            return None, self.problems
        kb = KnowledgeBase(
            name=self.root.name,
            root=self.root,
            descriptions=_frozen(descriptions),
            sensors=_frozen(sensors),
            preconditions=_frozen(preconditions),
            diagnostics=_frozen(diagnostics),
            hypotheses=_frozen(hypotheses),
            termination=termination,
            cases=tuple(cases),
            max_rounds=max_rounds,
            strategy=strategy,
            deadline=deadline,
            warnings=tuple(p for p in self.problems if p.severity == "warning"),
        )
        return kb, self.problems

    def doc(self, name: str) -> Located | None:
        return self.docs.get(name)

    def load_descriptions(self) -> dict[str, Description]:
        file = "sensors.yaml"
        doc = self.doc(file)
        out: dict[str, Description] = {}
        if doc is None:
            return out
        self.keys(file, doc, "sensors.yaml", ["descriptions", "sensors"], [])
        table = self.mapping(file, doc.get("descriptions", Located()), "descriptions",
                             doc.line_of("descriptions"))
        for key, value in (table or {}).items():
            line = table.line_of(key) if table else None
            if value is None:
                value = Located()
                value.key_lines = {}
                value.line = line or 0
            entry = self.mapping(file, value, f"description {key!r}", line)
            if entry is None:
                continue
            self.keys(file, entry, f"description {key!r}", [], ["label"])
            label = self.string(file, entry, "label", f"description {key!r}", key) or key
            out[key] = Description(key, label)
        return out

    def load_sensors(self, descriptions: Mapping[str, Description]) -> dict[str, SensorSpec]:
        file = "sensors.yaml"
        doc = self.doc(file)
        out: dict[str, SensorSpec] = {}
        if doc is None:
            return out
        items = self.sequence(file, doc.get("sensors", LocatedList()), "sensors",
                              doc.line_of("sensors"))
        pending_backups: list[tuple[str, tuple[str, ...], int]] = []
        groups: dict[str, tuple[str, str, str]] = {}
        for index, raw in enumerate(items or []):
            line = items.line_of(index)
            entry = self.mapping(file, raw, f"sensors[{index}]", line)
            if entry is None:
                continue
            sid = entry.get("id")
            where = f"sensor {sid!r}" if isinstance(sid, str) else f"sensors[{index}]"
            if not self.keys(file, entry, where, ["id", "type", "observes"],
                             ["label", "data", "selftest", "group", "backups", "budget"]):
                continue
            sid = self.string(file, entry, "id", where)
            stype = self.string(file, entry, "type", where)
            observes = self.string(file, entry, "observes", where)
            if sid is None or stype is None or observes is None:
                continue
            if sid in out:
                self.error(file, entry.line_of("id"), f"duplicate sensor id {sid!r}")
                continue
            if observes not in descriptions:
                self.error(file, entry.line_of("observes"),
                           f"sensor {sid!r} observes description {observes!r}, which is not "
                           "declared under descriptions")
            data = self.string(file, entry, "data", where, "none") or "none"
            if data not in DATA_KINDS:
                self.error(file, entry.line_of("data"),
                           f"{where}: data must be one of {', '.join(DATA_KINDS)}, got {data!r}")
            selftest = entry.get("selftest", False)
            if not isinstance(selftest, bool):
                self.error(file, entry.line_of("selftest"), f"{where}: selftest must be true or false")
                selftest = False
            group = self.string(file, entry, "group", where)
            if group is not None:
                seen = groups.get(group)
                if seen and (seen[0], seen[1]) != (stype, observes):
                    self.error(file, entry.line_of("group"),
                               f"sensor {sid!r} is in like-sensor group {group!r} with "
                               f"{seen[2]!r} but differs in type or description: like sensors "
                               "share both")
                groups.setdefault(group, (stype, observes, sid))
            backups = self.strings(file, entry, "backups", where)
            if backups:
                pending_backups.append((sid, backups, entry.line_of("backups")))
            budget = self.number(file, entry, "budget", where, 0.0, 3600.0, None)
            out[sid] = SensorSpec(
                id=sid, type=stype, label=self.string(file, entry, "label", where, sid) or sid,
                observes=observes, data=data, bit=1 << len(out), selftest=selftest, group=group,
                backups=backups, budget=budget,
            )
        for sid, backups, line in pending_backups:
            for backup in backups:
                if backup not in out:
                    self.error(file, line, f"sensor {sid!r} names backup {backup!r}, which is not "
                               "declared in sensors.yaml")
                elif backup == sid:
                    self.error(file, line, f"sensor {sid!r} names itself as its backup")
        if not out and items is not None:
            self.error(file, doc.line_of("sensors"), "no sensors declared")
        return out

    def sensor_refs(self, file: str, line: int | None, refs: Iterable[str], where: str,
                    sensors: Mapping[str, SensorSpec]) -> tuple[str, ...]:
        good = []
        for ref in refs:
            if ref not in sensors:
                self.error(file, line, f"sensor {ref!r} in {where} is not declared in sensors.yaml")
            else:
                good.append(ref)
        return tuple(good)

    def load_preconditions(self, sensors: Mapping[str, SensorSpec]) -> dict[str, Precondition]:
        file = "preconditions.yaml"
        doc = self.doc(file)
        out: dict[str, Precondition] = {}
        if doc is None:
            return out
        self.keys(file, doc, file, [], ["preconditions"])
        items = self.sequence(file, doc.get("preconditions", LocatedList()), "preconditions",
                              doc.line_of("preconditions"))
        for index, raw in enumerate(items or []):
            entry = self.mapping(file, raw, f"preconditions[{index}]", items.line_of(index))
            if entry is None:
                continue
            pid = entry.get("id")
            where = f"pre-condition {pid!r}" if isinstance(pid, str) else f"preconditions[{index}]"
            if not self.keys(file, entry, where, ["id", "expected", "challenge"],
                             ["attribute", "uses", "params", "budget"]):
                continue
            pid = self.string(file, entry, "id", where)
            if pid is None:
                continue
            if pid in out:
                self.error(file, entry.line_of("id"), f"duplicate pre-condition id {pid!r}")
                continue
            expected = self.mapping(file, entry["expected"], f"{where}: expected",
                                    entry.line_of("expected"))
            if expected is None:
                continue
            if not expected:
                self.error(file, entry.line_of("expected"),
                           f"{where}: expected names no sensor that depends on it")
            for sid in expected:
                if sid not in sensors:
                    self.error(file, expected.line_of(sid), f"sensor {sid!r} in {where} expected "
                               "is not declared in sensors.yaml")
            uses = self.sensor_refs(file, entry.line_of("uses"),
                                    self.strings(file, entry, "uses", where), f"{where} uses", sensors)
            params = entry.get("params", {})
            if not isinstance(params, dict):
                self.error(file, entry.line_of("params"), f"{where}: params must be a mapping")
                params = {}
            function = self.function(file, entry.line_of("challenge"), entry["challenge"],
                                     f"{where} challenge")
            budget = self.number(file, entry, "budget", where, 0.0, 3600.0, DEFAULT_BUDGET)
            out[pid] = Precondition(
                id=pid, attribute=self.string(file, entry, "attribute", where, pid) or pid,
                expected=_plain({k: v for k, v in expected.items() if k in sensors}),
                challenge=str(entry["challenge"]), function=function or _unresolved, uses=uses,
                params=_plain(params), budget=budget if budget is not None else DEFAULT_BUDGET,
            )
        return out

    def load_diagnostics(self, sensors: Mapping[str, SensorSpec]) -> dict[str, Diagnostic]:
        file = "diagnostics.yaml"
        doc = self.doc(file)
        out: dict[str, Diagnostic] = {}
        if doc is None:
            return out
        self.keys(file, doc, file, [], ["diagnostics"])
        types = {s.type for s in sensors.values()}
        items = self.sequence(file, doc.get("diagnostics", LocatedList()), "diagnostics",
                              doc.line_of("diagnostics"))
        for index, raw in enumerate(items or []):
            entry = self.mapping(file, raw, f"diagnostics[{index}]", items.line_of(index))
            if entry is None:
                continue
            stype = entry.get("type")
            where = f"diagnostic for type {stype!r}" if isinstance(stype, str) else f"diagnostics[{index}]"
            if not self.keys(file, entry, where, ["type", "function"], ["params", "budget"]):
                continue
            stype = self.string(file, entry, "type", where)
            if stype is None:
                continue
            if stype in out:
                self.error(file, entry.line_of("type"), f"duplicate diagnostic for sensor type {stype!r}")
                continue
            if stype not in types:
                self.error(file, entry.line_of("type"), f"{where}: no sensor in sensors.yaml has "
                           f"type {stype!r}")
            params = entry.get("params", {})
            if not isinstance(params, dict):
                self.error(file, entry.line_of("params"), f"{where}: params must be a mapping")
                params = {}
            budget = self.number(file, entry, "budget", where, 0.0, 3600.0, DEFAULT_BUDGET)
            function = self.function(file, entry.line_of("function"), entry["function"], where)
            out[stype] = Diagnostic(stype, str(entry["function"]), function or _unresolved,
                                    _plain(params),
                                    budget if budget is not None else DEFAULT_BUDGET)
        return out

    def load_hypotheses(self) -> tuple[dict[str, tuple[str, ...]], str]:
        file = "hypotheses.yaml"
        doc = self.doc(file)
        out: dict[str, tuple[str, ...]] = {}
        if doc is None:
            return out, TERMINATIONS[0]
        self.keys(file, doc, file, ["hypotheses"], ["termination"])
        termination = self.string(file, doc, "termination", file, TERMINATIONS[0]) or TERMINATIONS[0]
        if termination not in TERMINATIONS:
            self.error(file, doc.line_of("termination"),
                       f"termination must be one of {', '.join(TERMINATIONS)}, got {termination!r}")
        table = self.mapping(file, doc.get("hypotheses"), "hypotheses", doc.line_of("hypotheses"))
        for kind, causes in (table or {}).items():
            line = table.line_of(kind) if table else None
            if kind not in FAILURE_KINDS:
                self.error(file, line, f"hypotheses: unknown failure kind {kind!r} (known: "
                           f"{', '.join(FAILURE_KINDS)})")
                continue
            if isinstance(causes, str):
                causes = [causes]
            if not isinstance(causes, list):
                self.error(file, line, f"hypotheses for {kind}: must be a list of causes")
                continue
            good = []
            for cause in causes:
                if cause not in CAUSES[:2]:
                    self.error(file, line, f"hypotheses for {kind}: unknown cause {cause!r} "
                               "(candidates are environmental_change and sensor_malfunction; "
                               "errant_expectation is what is left when none is confirmed)")
                else:
                    good.append(cause)
            out[kind] = tuple(good)
        return out, termination

    def load_recovery(self, sensors: Mapping[str, SensorSpec],
                      preconditions: Mapping[str, Precondition],
                      hypotheses: Mapping[str, tuple[str, ...]]
                      ) -> tuple[list[RecoveryCase], int, float]:
        file = "recovery.yaml"
        doc = self.doc(file)
        cases: list[RecoveryCase] = []
        if doc is None:
            return cases, 3, 2.0
        self.keys(file, doc, file, ["cases"], ["max_rounds", "deadline"])
        rounds = doc.get("max_rounds", 3)
        if isinstance(rounds, bool) or not isinstance(rounds, int) or not 1 <= rounds <= 100:
            self.error(file, doc.line_of("max_rounds"), f"max_rounds must be an integer in [1, 100], "
                       f"got {rounds!r}")
            rounds = 3
        deadline = self.number(file, doc, "deadline", file, 0.0, 3600.0, 2.0) or 2.0
        producible = {c for causes in hypotheses.values() for c in causes} | {"errant_expectation"}
        types = {s.type for s in sensors.values()}
        items = self.sequence(file, doc.get("cases"), "cases", doc.line_of("cases"))
        for index, raw in enumerate(items or []):
            line = items.line_of(index)
            entry = self.mapping(file, raw, f"cases[{index}]", line)
            if entry is None:
                continue
            where = f"recovery case {index + 1}"
            if not self.keys(file, entry, where, ["cause"],
                             ["precondition", "sensor_type", "sensor", "scheme", "schemes"]):
                continue
            cause = entry["cause"]
            if cause not in CAUSES:
                self.error(file, entry.line_of("cause"), f"{where}: unknown cause {cause!r} "
                           f"(known: {', '.join(CAUSES)})")
                continue
            if cause not in producible:
                self.error(file, entry.line_of("cause"),
                           f"{where} is for cause {cause!r}, which no hypothesis in "
                           "hypotheses.yaml can produce")
            precondition = self.string(file, entry, "precondition", where)
            if precondition is not None:
                if cause != "environmental_change":
                    self.error(file, entry.line_of("precondition"),
                               f"{where}: precondition only applies to environmental_change")
                elif precondition not in preconditions:
                    self.error(file, entry.line_of("precondition"),
                               f"{where}: pre-condition {precondition!r} is not declared in "
                               "preconditions.yaml")
            sensor_type = self.string(file, entry, "sensor_type", where)
            if sensor_type is not None and sensor_type not in types:
                self.error(file, entry.line_of("sensor_type"),
                           f"{where}: no sensor has type {sensor_type!r}, so no hypothesis can "
                           "produce this case")
            sensor = self.string(file, entry, "sensor", where)
            if sensor is not None and sensor not in sensors:
                self.error(file, entry.line_of("sensor"),
                           f"sensor {sensor!r} in {where} is not declared in sensors.yaml")
            if "scheme" in entry and "schemes" in entry:
                self.error(file, entry.line, f"{where}: give scheme or schemes, not both")
            schemes = entry.get("schemes", entry.get("scheme"))
            key = "schemes" if "schemes" in entry else "scheme"
            if isinstance(schemes, str):
                schemes = [schemes]
            if not isinstance(schemes, list) or not schemes:
                self.error(file, entry.line_of(key) if key in entry else entry.line,
                           f"{where}: needs a scheme (one of {', '.join(SCHEMES)})")
                continue
            bad = [s for s in schemes if s not in SCHEMES]
            if bad:
                self.error(file, entry.line_of(key), f"{where}: unknown scheme(s) {bad} (known: "
                           f"{', '.join(SCHEMES)})")
                continue
            cases.append(RecoveryCase(cause, tuple(schemes), precondition, sensor_type, sensor,
                                      f"{self.rel(file)}:{line}"))
        if not any(c.cause == "errant_expectation" for c in cases):
            self.warn(file, doc.line_of("cases"), "no recovery case for errant_expectation: the "
                      "planner is alerted by default")
        return cases, rounds, deadline

    def load_strategy(self, descriptions: Mapping[str, Description],
                      sensors: Mapping[str, SensorSpec],
                      preconditions: Mapping[str, Precondition]) -> SensingStrategy | None:
        file = "strategy.yaml"
        doc = self.doc(file)
        if doc is None:
            return None
        if not self.keys(file, doc, file, ["percept", "plans"], ["label", "initial", "thresholds"]):
            return None
        percept = self.string(file, doc, "percept", file)
        if percept is None:
            return None
        base = self.thresholds(file, doc, Thresholds(), "strategy")
        items = self.sequence(file, doc.get("plans"), "plans", doc.line_of("plans"))
        entries: list[StrategyEntry] = []
        seen: set[str] = set()
        for index, raw in enumerate(items or []):
            entry = self.mapping(file, raw, f"plans[{index}]", items.line_of(index))
            if entry is None:
                continue
            pid = entry.get("id")
            where = f"plan {pid!r}" if isinstance(pid, str) else f"plans[{index}]"
            if not self.keys(file, entry, where, ["id", "graph"], ["activation", "thresholds"]):
                continue
            pid = self.string(file, entry, "id", where)
            if pid is None:
                continue
            if pid in seen:
                self.error(file, entry.line_of("id"), f"duplicate plan id {pid!r}")
                continue
            seen.add(pid)
            plan = self.plan(file, entry, pid, percept, descriptions, sensors, base)
            activation = self.activation(file, entry, pid, plan, sensors, preconditions)
            if plan is not None and activation is not None:
                entries.append(StrategyEntry(plan, activation))
        initial = self.string(file, doc, "initial", file) if "initial" in doc else None
        if initial is None and entries:
            initial = entries[0].plan.id
        elif initial is not None and initial not in seen:
            self.error(file, doc.line_of("initial"), f"initial plan {initial!r} is not one of the "
                       f"plans ({', '.join(sorted(seen)) or 'none'})")
        if not seen and items is not None:
            self.error(file, doc.line_of("plans"), "the sensing strategy has no plan")
        self.shadowed(file, items, entries)
        if not entries or initial is None:
            return None
        bits = tuple((s.id, s.bit) for s in sensors.values())
        return SensingStrategy(percept, tuple(entries), initial, bits)

    def thresholds(self, file: str, entry: Located, base: Thresholds, where: str) -> Thresholds:
        if "thresholds" not in entry:
            return base
        table = self.mapping(file, entry["thresholds"], f"{where} thresholds",
                             entry.line_of("thresholds"))
        if table is None:
            return base
        self.keys(file, table, f"{where} thresholds", [],
                  ["missing_data", "high_uncertainty", "high_conflict"])
        values = {}
        for key in ("missing_data", "high_uncertainty", "high_conflict"):
            number = self.number(file, table, key, f"{where} thresholds", 0.0, 1.0,
                                 getattr(base, key))
            values[key] = number if number is not None else getattr(base, key)
        if values["high_uncertainty"] > values["missing_data"]:
            self.error(file, table.line_of("high_uncertainty"),
                       f"{where} thresholds: high_uncertainty {values['high_uncertainty']} is above "
                       f"missing_data {values['missing_data']}")
        return Thresholds(**values)

    def plan(self, file: str, entry: Located, pid: str, percept: str,
             descriptions: Mapping[str, Description], sensors: Mapping[str, SensorSpec],
             base: Thresholds) -> SensingPlan | None:
        where = f"plan {pid!r}"
        graph_raw = self.mapping(file, entry["graph"], f"{where} graph", entry.line_of("graph"))
        if graph_raw is None:
            return None
        thresholds = self.thresholds(file, entry, base, where)
        graph: dict[str, tuple[str, ...]] = {}
        ok = True
        for node, children in graph_raw.items():
            line = graph_raw.line_of(node)
            if isinstance(children, str):
                children = [children]
            if not isinstance(children, list) or not all(isinstance(c, str) for c in children):
                self.error(file, line, f"{where} graph: children of {node!r} must be a list of ids")
                ok = False
                continue
            if node != percept and node not in descriptions:
                self.error(file, line, f"{where} graph: node {node!r} is neither the percept "
                           f"{percept!r} nor a declared description")
                ok = False
            if node in sensors:
                self.error(file, line, f"{where} graph: sensor {node!r} cannot have children")
                ok = False
            for child in children:
                if child not in graph_raw and child not in sensors and child != percept:
                    kind = "description" if child in descriptions else "sensor"
                    self.error(file, line, f"{kind} {child!r} in {where} graph is not declared in "
                               "sensors.yaml" if kind == "sensor" else
                               f"description {child!r} in {where} graph has no children")
                    ok = False
                if child in sensors and node in descriptions and sensors[child].observes != node:
                    self.error(file, line, f"{where} graph: sensor {child!r} observes "
                               f"{sensors[child].observes!r}, not {node!r}")
                    ok = False
            graph[node] = tuple(children)
        if percept not in graph:
            self.error(file, entry.line_of("graph"), f"{where} graph has no root node for the "
                       f"percept {percept!r}")
            return None
        cycle = find_cycle(percept, graph)
        if cycle:
            self.error(file, entry.line_of("graph"), f"{where} is not a DAG: cycle "
                       + " -> ".join(cycle))
            return None
        if not ok:
            return None
        bodies = _bodies(percept, graph)
        for body in bodies:
            kinds = {sensors[s].type for s in body.sensors}
            if len(kinds) > 1:
                self.error(file, graph_raw.line_of(body.description),
                           f"{where}: body of evidence {body.description!r} mixes sensor types "
                           f"{sorted(kinds)}; like sensors must share one type")
                ok = False
        if not bodies:
            self.error(file, entry.line_of("graph"), f"{where} has no body of evidence")
            return None
        used = [s for b in bodies for s in b.sensors]
        twice = sorted({s for s in used if used.count(s) > 1})
        if twice:
            self.error(file, entry.line_of("graph"), f"{where}: sensor(s) {twice} observe more "
                       "than one body of evidence")
            ok = False
        return SensingPlan(pid, percept, tuple(graph.items()), thresholds) if ok else None

    def activation(self, file: str, entry: Located, pid: str, plan: SensingPlan | None,
                   sensors: Mapping[str, SensorSpec],
                   preconditions: Mapping[str, Precondition]) -> Activation | None:
        where = f"plan {pid!r} activation"
        raw = entry.get("activation")
        if raw is None:
            if plan is None:
                return None
            return Activation(sum(sensors[s].bit for s in plan.sensors))
        table = self.mapping(file, raw, where, entry.line_of("activation"))
        if table is None:
            return None
        self.keys(file, table, where, [], ["sensors", "environment"])
        needed = self.sensor_refs(file, table.line_of("sensors"),
                                  self.strings(file, table, "sensors", where), where, sensors)
        if "sensors" not in table and plan is not None:
            needed = plan.sensors
        if plan is not None:
            missing = [s for s in plan.sensors if s not in needed]
            if missing:
                self.warn(file, table.line_of("sensors"), f"{where} does not require sensor(s) "
                          f"{missing} that the plan uses")
        env: list[tuple[str, str]] = []
        if "environment" in table:
            envmap = self.mapping(file, table["environment"], f"{where} environment",
                                  table.line_of("environment"))
            for key, state in (envmap or {}).items():
                line = envmap.line_of(key) if envmap else None
                if key not in preconditions:
                    self.error(file, line, f"pre-condition {key!r} in {where} is not declared in "
                               "preconditions.yaml")
                elif state not in PRECONDITION_STATES:
                    self.error(file, line, f"{where}: {key} must be one of "
                               f"{', '.join(PRECONDITION_STATES)}, got {state!r}")
                else:
                    env.append((key, state))
        return Activation(sum(sensors[s].bit for s in needed if s in sensors), tuple(env))

    def shadowed(self, file: str, items: LocatedList | None, entries: list[StrategyEntry]) -> None:
        """Warn about plans that an earlier plan with weaker conditions always wins over."""
        for j, later in enumerate(entries):
            for earlier in entries[:j]:
                a, b = earlier.activation, later.activation
                if (a.sensor_mask & ~b.sensor_mask) == 0 and set(a.environment) <= set(b.environment):
                    self.warn(file, None, f"plan {later.plan.id!r} can never be selected: plan "
                              f"{earlier.plan.id!r} comes first and its activation conditions "
                              "hold whenever these do")
                    break


def _unresolved(query: sensormodule.SensorQuery) -> sensormodule.Finding:
    """Stands in for a reference that did not resolve; such a knowledge base is never returned."""
    return sensormodule.Finding("error", reason="unresolved function reference")


def _kind(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return f"{type(value).__name__} {value!r}"


__all__ = [
    "CAUSES",
    "DEFAULT_BUDGET",
    "Description",
    "Diagnostic",
    "FAILURE_KINDS",
    "KnowledgeBase",
    "Precondition",
    "RecoveryCase",
    "SCHEMES",
    "SensorSpec",
    "check_knowledge",
    "load_knowledge",
    "resolve_knowledge_path",
]

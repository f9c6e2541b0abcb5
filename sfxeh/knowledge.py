"""The declarative knowledge base: loaded and validated once, handed out as an immutable model.

A knowledge base is a folder ``knowledge/<domain>/`` of YAML files:

``sensors.yaml``        descriptions (features) and the robot's sensors
``preconditions.yaml``  environmental pre-conditions and the challenges that test them
``diagnostics.yaml``    a diagnostic per sensor type
``hypotheses.yaml``     candidate hypotheses per failure kind (the partial causal model), the
                        termination rule and the method (the paper's SFX-EH, or sfxeh's)
``recovery.yaml``       the cache of recovery cases
``strategy.yaml``       the sensing strategy: percept, thresholds, plans, activation conditions,
                        initial plan; over time, the perceptual process's ``rate`` and ``history``

Over time (``sfxeh.process``) sensors.yaml's ``stale_after`` and recovery.yaml's ``restore`` and
``proven_after`` apply too; a single handling ignores them.

Validation collects every problem (each with ``file:line``) before deciding; a knowledge base with
any error raises :class:`~sfxeh.errors.KnowledgeError` and never reaches the engine.  Nothing
downstream re-checks or mutates the model.

One mistake gives one message: a declaration that is itself reported as wrong (a sensor without a
type, a pre-condition whose ``expected`` is not a mapping) is not reported again everywhere it is
referenced, and a file that cannot be read at all (missing, not YAML, an unknown top-level key that
may hide declarations) is not the subject of "is not declared" errors from the other files.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import os
from functools import cached_property
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterable, Mapping

from . import sensormodule
from .errors import KnowledgeError, PathError, Problem
from .files import describe, is_directory, read_input
from .plan import SensingPlan, Thresholds, _bodies, find_cycle
from .resources import builtin_knowledge
from .source import MAX_BYTES, Located, LocatedList, load_yaml, plain
from .strategy import PRECONDITION_STATES, Activation, SensingStrategy, StrategyEntry

FAILURE_KINDS = ("missing_data", "high_uncertainty", "high_conflict")
CAUSES = ("environmental_change", "sensor_malfunction", "errant_expectation")
SCHEMES = ("prune", "replace", "new_plan", "alert_planner")
TERMINATIONS = ("explain_suspects", "paper")
#: The exception-handling method: sfxeh's (the paper's method with the extensions that remove the
#: limits it names) or the paper's SFX-EH exactly: stop testing at the first confirmed
#: environmental change, one recovery scheme per case applied as written (no prediction, no
#: choice among schemes), no learning.
METHODS = ("sfxeh", "paper")
#: How recovery picks among a case's schemes: by the certainty the repaired plan is predicted to
#: leave (sfxeh), or the first applicable one without prediction (the paper's one-to-one mapping).
CHOICES = ("certainty", "first")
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
#: A perceptual process's defaults (``sfxeh.process``): cycles per second (strategy.yaml
#: ``rate``), frames and scans kept per sensor (``history``), seconds after which a sensor's
#: newest data is stale (sensors.yaml ``stale_after``), the restore policy (recovery.yaml
#: ``restore``) and the cycles a repaired plan must fuse without failure to count as a success
#: in the case library (``proven_after``).
DEFAULT_RATE = 10.0
DEFAULT_HISTORY = 6
DEFAULT_STALE_AFTER = 1.0
DEFAULT_RESTORE_INTERVAL = 1.0
DEFAULT_RESTORE_PASSES = 3
DEFAULT_PROVEN_AFTER = 10

#: What each file declares for the others to refer to (see ``_Loader.undeclared``).
_DECLARES = {
    "sensors.yaml": ("sensor", "sensor type", "description"),
    "preconditions.yaml": ("pre-condition",),
    "diagnostics.yaml": ("diagnostic",),
    "hypotheses.yaml": ("hypothesis",),
    "recovery.yaml": (),
    "strategy.yaml": (),
}
_DECLARED_IN = {kind: file for file, kinds in _DECLARES.items() for kind in kinds}


def _frozen(mapping: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType(dict(mapping or {}))


def _plain(value: Any) -> Any:
    """Located containers to plain immutable values (mappings read-only, lists as tuples)."""
    return plain(value, frozen=True)


def _empty() -> Mapping[str, Any]:
    return MappingProxyType({})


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
    #: The feature extractor that computes this sensor's belief from its data (``module:function``)
    extractor: str | None = None
    extractor_function: Any = None
    extractor_params: Mapping[str, Any] = field(default_factory=_empty)
    #: Seconds after which this sensor's newest data is stale (None: its type's, or the default)
    stale_after: float | None = None


@dataclass(frozen=True)
class Precondition:
    """An environmental pre-condition: the attribute, its expected value per dependent sensor."""

    id: str
    attribute: str
    expected: Mapping[str, Any]
    challenge: str
    function: sensormodule.SensorFunction
    uses: tuple[str, ...] = ()
    params: Mapping[str, Any] = field(default_factory=_empty)
    budget: float = DEFAULT_BUDGET

    @property
    def sensors(self) -> tuple[str, ...]:
        return tuple(self.expected)


@dataclass(frozen=True)
class Diagnostic:
    type: str
    reference: str
    function: sensormodule.SensorFunction
    params: Mapping[str, Any] = field(default_factory=_empty)
    budget: float = DEFAULT_BUDGET


@dataclass(frozen=True)
class SchemeCondition:
    """When a recovery scheme may be used: sensors available, pre-condition states."""

    available: tuple[str, ...] = ()
    environment: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class RecoveryCase:
    """Cause → recovery scheme(s), matched most specific first."""

    cause: str
    schemes: tuple[str, ...]
    precondition: str | None = None
    sensor_type: str | None = None
    sensor: str | None = None
    where: str = ""
    #: One per scheme, in the same order (no condition: always).
    conditions: tuple[SchemeCondition, ...] = ()

    def condition(self, index: int) -> SchemeCondition:
        return self.conditions[index] if index < len(self.conditions) else SchemeCondition()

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
    #: How the percept is called in accounts (strategy.yaml ``label``; the percept id by default).
    percept_label: str = ""
    #: How recovery picks among schemes (recovery.yaml ``choose``).
    choose: str = "certainty"
    warnings: tuple[Problem, ...] = ()
    #: ``sfxeh`` or ``paper`` (hypotheses.yaml ``method``); under ``paper`` the termination and
    #: choice settings above do not apply (see ``stops_at`` and ``choice``).
    method: str = "sfxeh"
    #: The perceptual process (``sfxeh.process``): cycles per second (strategy.yaml ``rate``)
    #: and frames/scans kept per sensor for the tests (``history``).
    rate: float = DEFAULT_RATE
    history: int = DEFAULT_HISTORY
    #: sensors.yaml ``stale_after``: seconds per sensor type, and ``default``.
    stale_after: Mapping[str, float] = field(default_factory=_empty)
    #: recovery.yaml ``restore``: a removed sensor is re-tested every ``interval`` seconds and
    #: restored after ``passes`` consecutive passes.
    restore_interval: float = DEFAULT_RESTORE_INTERVAL
    restore_passes: int = DEFAULT_RESTORE_PASSES
    #: recovery.yaml ``proven_after``: cycles a repaired plan must fuse without failure.
    proven_after: int = DEFAULT_PROVEN_AFTER

    def __post_init__(self) -> None:
        if not self.percept_label:
            object.__setattr__(self, "percept_label", self.strategy.percept)

    @property
    def paper(self) -> bool:
        """The paper's method exactly: none of sfxeh's extensions."""
        return self.method == "paper"

    @property
    def stops_at(self) -> str:
        """The termination rule in force: the paper's method always stops at the first confirmed
        environmental change; sfxeh's follows ``termination``."""
        return "paper" if self.paper else self.termination

    @property
    def choice(self) -> str:
        """How recovery picks a scheme: the paper applies each case as written (``as_written``);
        sfxeh's follows ``choose``."""
        return "as_written" if self.paper else self.choose

    def sensor(self, sensor_id: str) -> SensorSpec:
        return self.sensors[sensor_id]

    def diagnostic_for(self, sensor_id: str) -> Diagnostic | None:
        return self.diagnostics.get(self.sensors[sensor_id].type)

    def preconditions_of(self, sensor_id: str) -> tuple[Precondition, ...]:
        return tuple(p for p in self.preconditions.values() if sensor_id in p.expected)

    @cached_property
    def bits(self) -> Mapping[str, int]:
        return MappingProxyType({s.id: s.bit for s in self.sensors.values()})

    @cached_property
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

    def stale_after_of(self, sensor_id: str) -> float:
        """Seconds after which the sensor's newest data is stale: its own ``stale_after``, else
        its type's, else the knowledge base's ``default``, else DEFAULT_STALE_AFTER."""
        spec = self.sensors[sensor_id]
        if spec.stale_after is not None:
            return spec.stale_after
        return self.stale_after.get(spec.type, self.stale_after.get("default",
                                                                    DEFAULT_STALE_AFTER))

    def description_label(self, description: str) -> str:
        found = self.descriptions.get(description)
        return found.label if found else description


# --------------------------------------------------------------------------------------------
# Loading


def resolve_knowledge_path(name_or_path: str | Path, base: Path | None = None) -> Path:
    """A shipped knowledge base by name, or a folder (relative to ``base`` when given)."""
    text = str(name_or_path)
    candidate = Path(text)
    # os.path.isdir, not Path.is_dir: a name too long for the file system is "not a folder"
    # there, where Path.is_dir raises OSError.
    if base is not None and not candidate.is_absolute():
        relative = (base / candidate)
        if os.path.isdir(relative):
            return relative
    if os.path.isdir(candidate):
        return candidate
    try:
        shipped = builtin_knowledge(text) if "/" not in text and "\\" not in text else None
    except (OSError, ValueError):
        shipped = None
    if shipped is not None:
        return shipped
    return (base / candidate) if base is not None and not candidate.is_absolute() else candidate


def knowledge_folder_problem(name: str, path: Path) -> str | None:
    """Why ``path`` (resolved from ``name``) is no knowledge base folder, or None if it is one."""
    if is_directory(path):
        return None
    what = describe(path)
    if what == "not found":
        return (f"knowledge base {name!r} not found (neither shipped with sfxeh nor a folder at "
                f"{path})")
    return f"knowledge base {name!r}: {path} is {what}, not a folder"


_cache: dict[tuple[Path, str], KnowledgeBase] = {}


def _fingerprint(root: Path) -> str:
    """What the model depends on: the six files' contents and the sensor modules' timestamps."""
    digest = hashlib.sha256()
    for name in FILES:
        try:  # bounded, regular files only: the loader reports what else the path is
            digest.update(read_input(root / name, MAX_BYTES))
        except PathError as exc:
            digest.update(b"\0" + exc.problem.encode())
        digest.update(b"\0" + name.encode())
    roots, problem = _sensor_roots(root)
    digest.update(f"\0{problem}".encode())
    try:
        for folder in roots:
            for module in sorted(folder.glob("*.py")):
                stat = module.stat()
                digest.update(f"{module}:{stat.st_mtime_ns}:{stat.st_size}".encode())
    except OSError as exc:  # a module name too long, a module that vanished meanwhile...
        digest.update(f"\0{exc}".encode())
    return digest.hexdigest()


def _sensor_roots(root: Path) -> tuple[tuple[Path, ...], str | None]:
    """The sensor-module roots, and what is wrong with the base's ``sensors`` if it is there
    but no folder (a link loop, a broken link, a file): then only the shipped root."""
    local = root / "sensors"
    if os.path.lexists(local) and not is_directory(local):
        shipped = sensormodule.builtin_sensor_root()
        roots = (shipped.resolve(),) if is_directory(shipped) else ()
        return roots, f"this is {describe(local)}, not a folder of sensor modules"
    return sensormodule.sensor_roots(root), None


def load_knowledge(path: str | Path) -> KnowledgeBase:
    """Load and validate a knowledge base; raise KnowledgeError listing every problem."""
    root = Path(path).resolve()
    key = (root, _fingerprint(root) if os.path.isdir(root) else "")
    cached = _cache.get(key)
    if cached is not None:
        return cached
    kb, problems = check_knowledge(root)
    if kb is None:
        raise KnowledgeError(problems, str(path))
    _cache[key] = kb
    return kb


def check_knowledge(path: str | Path) -> tuple[KnowledgeBase | None, list[Problem]]:
    """Validate without raising: the model (None on any error) and every problem found.

    Problems come file by file (in the order of ``FILES``, then any other file), by line.
    """
    return _Loader(Path(path)).load()


class _Loader:
    def __init__(self, root: Path) -> None:
        self.root = root
        self.problems: list[Problem] = []
        self.docs: dict[str, Located | None] = {}
        self.roots: tuple[Path, ...] = ()
        #: Kinds of declaration ("sensor", "pre-condition", ...) that are not all known: references
        #: to them are not checked, since the declaration may be what is broken.
        self.incomplete: set[str] = set()
        #: Ids whose declaration was reported as wrong; references to them are not reported again.
        self.rejected: dict[str, set[str]] = {kind: set() for kind in _DECLARED_IN}
        #: The line of each sensor's ``type``, for the warning about types without a diagnostic.
        self.type_lines: dict[str, int] = {}
        #: Per pre-condition: how to name it, and the line of each sensor its ``uses`` lists.
        self.use_lines: dict[str, tuple[str, dict[str, int]]] = {}

    # -- problem helpers ---------------------------------------------------------------------

    def rel(self, file: str) -> str:
        return str(self.root / file)

    def error(self, file: str, line: int | None, message: str) -> None:
        self.problems.append(Problem(self.rel(file), line or None, message))

    def warn(self, file: str, line: int | None, message: str) -> None:
        self.problems.append(Problem(self.rel(file), line or None, message, "warning"))

    def errors(self) -> int:
        return sum(p.severity == "error" for p in self.problems)

    def undeclared(self, kind: str, ident: str, known: Mapping[str, Any] | set[str]) -> bool:
        """Whether a reference to ``ident`` must be reported as not declared."""
        return (ident not in known and kind not in self.incomplete
                and ident not in self.rejected[kind])

    def not_declared(self, file: str, line: int | None, kind: str, ident: str, where: str) -> None:
        self.error(file, line,
                   f"{kind} {ident!r} in {where} is not declared in {_DECLARED_IN[kind]}")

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
        """Report unknown and missing keys; False when a required key is missing.

        An unknown key close to a missing one is reported once, as a likely misspelling.
        """
        required = tuple(required)
        allowed = (*required, *optional)
        absent = [k for k in allowed if k not in entry]
        unknown = [k for k in entry if k not in allowed]
        missing = [k for k in required if k not in entry]
        explained: set[str] = set()
        for key in unknown:
            guess = difflib.get_close_matches(key, absent, n=1, cutoff=0.75)
            if not guess and len(unknown) == 1 and len(missing) == 1:
                guess = missing  # one key too many, one missing: most likely the same key
            if guess:
                explained.add(guess[0])
                self.error(file, entry.line_of(key),
                           f"{where}: unknown key {key!r} (did you mean {guess[0]!r}?)")
            else:
                self.error(file, entry.line_of(key),
                           f"{where}: unknown key {key!r} (allowed: {', '.join(sorted(allowed))})")
        ok = True
        for key in required:
            if key not in entry:
                ok = False
                if key not in explained:
                    self.error(file, entry.line, f"{where}: missing required key {key!r}")
        return ok

    def top(self, file: str, doc: Located, required: Iterable[str],
            optional: Iterable[str]) -> bool:
        """Check a file's top-level keys; an unknown one may hide declarations of the file."""
        required, optional = tuple(required), tuple(optional)
        ok = self.keys(file, doc, file, required, optional)
        if any(key not in (*required, *optional) for key in doc):
            self.incomplete.update(_DECLARES[file])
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

    def ids(self, file: str, entry: Located, key: str, where: str, what: str,
            subject: str | None = None) -> list[tuple[str, int]] | None:
        """A list of ids with the line of each; None (reported) when it is not one."""
        subject = subject or f"{where}: {key}"
        value = entry.get(key)
        if not isinstance(value, LocatedList):
            self.error(file, entry.line_of(key), f"{subject} must be a list of {what}, got "
                       f"{_kind(value)}")
            return None
        out = []
        for index, item in enumerate(value):
            if not isinstance(item, str) or not item.strip():
                self.error(file, value.line_of(index), f"{subject} must be a list of {what}, "
                           f"got {_kind(item)} in it")
                return None
            out.append((item, value.line_of(index)))
        return out

    def refs(self, file: str, items: Iterable[tuple[str, int]], kind: str, where: str,
             known: Mapping[str, Any]) -> tuple[tuple[str, ...], bool]:
        """The declared ones among referenced ids, and whether all of them were declared."""
        good, complete = [], True
        for ident, line in items:
            if ident in known:
                good.append(ident)
                continue
            complete = False
            if self.undeclared(kind, ident, known):
                self.not_declared(file, line, kind, ident, where)
        return tuple(good), complete

    def number(self, file: str, entry: Located, key: str, where: str, low: float, high: float,
               default: float | None, positive: bool = False) -> float | None:
        value = entry.get(key, default)
        if value is None:
            return None
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or isinstance(value, float) and not math.isfinite(value)):  # ints: any size
            self.error(file, entry.line_of(key),
                       f"{where}: {key} must be a number, got {_kind(value)}")
            return None
        if positive and value <= 0:
            self.error(file, entry.line_of(key), f"{where}: {key} must be above 0, got {value}")
            return None
        if not (low <= value <= high):
            self.error(file, entry.line_of(key),
                       f"{where}: {key} is {value}, outside [{low:g}, {high:g}]")
            return None
        return float(value)

    def budget(self, file: str, entry: Located, where: str, default: float | None) -> float | None:
        found = self.number(file, entry, "budget", where, 0.0, 3600.0, default, positive=True)
        return default if found is None else found

    def params(self, file: str, entry: Located, where: str) -> Mapping[str, Any]:
        if "params" not in entry:
            return _empty()
        table = self.mapping(file, entry["params"], f"{where}: params", entry.line_of("params"))
        if table is None or not self.finite(file, table, f"{where}: params"):
            return _empty()
        return _plain(table)

    def finite(self, file: str, value: Any, where: str, line: int | None = None,
               seen: set[int] | None = None) -> bool:
        """Report every non-finite number (``.nan``, ``.inf``) in a value handed to sensor
        modules: no test can compare with it, and it has no JSON form for the output.

        Shared YAML aliases are visited once, so a nest of aliases costs no more than its text.
        """
        if isinstance(value, float):
            if math.isfinite(value):
                return True
            written = ".nan" if math.isnan(value) else ("-.inf" if value < 0 else ".inf")
            self.error(file, line, f"{where} is {written}, not a finite number")
            return False
        if not isinstance(value, (dict, list)):
            return True
        seen = set() if seen is None else seen
        if id(value) in seen:
            return True
        seen.add(id(value))
        items = value.items() if isinstance(value, dict) else enumerate(value)
        ok = True
        for key, inner in items:
            inner_line = value.line_of(key) if isinstance(value, (Located, LocatedList)) else line
            label = f"{where}.{key}" if isinstance(value, dict) else f"{where}[{key}]"
            ok = self.finite(file, inner, label, inner_line, seen) and ok
        return ok

    def function(self, file: str, entry: Located, key: str, where: str,
                 expected: type = sensormodule.Finding) -> sensormodule.SensorFunction:
        try:
            return sensormodule.resolve(entry[key], self.roots, expected)
        except sensormodule.UnresolvedReference as exc:
            self.error(file, entry.line_of(key), f"{where}: {exc}")
            return _unresolved
        except OSError as exc:  # a module name too long for the file system
            self.error(file, entry.line_of(key), f"{where}: function reference "
                       f"{entry[key]!r}: cannot look for its module: {exc.strerror or exc}")
            return _unresolved

    def extractor(self, file: str, entry: Located, where: str
                  ) -> tuple[str | None, Any, Mapping[str, Any]]:
        """A sensor's ``extractor: {function: module:function, params: {...}}``."""
        if "extractor" not in entry:
            return None, None, _empty()
        table = self.mapping(file, entry["extractor"], f"{where}: extractor",
                             entry.line_of("extractor"))
        if table is None or not self.keys(file, table, f"{where}: extractor", ["function"],
                                          ["params"]):
            return None, None, _empty()
        function = self.function(file, table, "function", f"{where} extractor",
                                 sensormodule.Extraction)
        return str(table["function"]), function, self.params(file, table, f"{where} extractor")

    def items(self, file: str, doc: Located, key: str) -> list[tuple[int, Located]]:
        """The entries of a top-level list (each a mapping), with their index."""
        if key not in doc:
            return []
        items = self.sequence(file, doc[key], key, doc.line_of(key))
        if items is None:
            self.incomplete.update(_DECLARES[file])
            return []
        out = []
        for index, raw in enumerate(items):
            entry = self.mapping(file, raw, f"{key} item {index + 1}", items.line_of(index))
            if entry is None:
                self.incomplete.update(_DECLARES[file])
            else:
                out.append((index, entry))
        return out

    def declaration(self, file: str, entry: Located, key: str, kind: str, index: int,
                    first: dict[str, int], noun: str | None = None) -> tuple[str | None, str]:
        """The id an entry declares (None: unusable, already reported) and how to name it.

        An entry whose id cannot be read leaves its ``kind`` incomplete: what it declares is
        unknown.  ``noun`` names the entry in messages (``kind`` by default).
        """
        noun = noun or kind
        raw = entry.get(key)
        where = f"{noun} {raw!r}" if isinstance(raw, str) else f"{kind} {index + 1}"
        ident = self.string(file, entry, key, where) if key in entry else None
        if ident is None:
            self.incomplete.add(kind)
            return None, where
        if ident in first:
            self.error(file, entry.line_of(key), f"{noun} {ident!r} is declared twice (first on "
                       f"line {first[ident]})")
            return None, where
        first[ident] = entry.line_of(key)
        return ident, where

    # -- the files -----------------------------------------------------------------------------

    def load(self) -> tuple[KnowledgeBase | None, list[Problem]]:
        if not is_directory(self.root):
            what = describe(self.root)
            self.problems.append(Problem(str(self.root), None, "knowledge base folder not found"
                                         if what == "not found" else
                                         f"is {what}, not a knowledge base folder"))
            return None, self.problems
        for name in sorted(p.name for p in self.root.glob("*.yaml")):
            if name not in FILES:
                self.warn(name, None, f"file is not part of a knowledge base (expected: "
                          f"{', '.join(FILES)})")
        for name in FILES:
            self.docs[name] = self.read(name)
        self.roots, problem = _sensor_roots(self.root)
        if problem is not None:
            self.error("sensors", None, problem)

        descriptions = self.load_descriptions()
        sensors = self.load_sensors(descriptions)
        preconditions = self.load_preconditions(sensors)
        diagnostics = self.load_diagnostics(sensors)
        hypotheses, termination, method = self.load_hypotheses()
        cases, max_rounds, deadline = self.load_recovery(sensors, preconditions, hypotheses)
        stale_after = self.load_staleness(sensors)
        interval, passes, proven_after = self.load_restore()
        rate, history = self.load_process()
        choose = self.load_choice()
        recovery_doc = self.doc("recovery.yaml")
        if method == "paper" and recovery_doc is not None and "choose" in recovery_doc:
            self.warn("recovery.yaml", recovery_doc.line_of("choose"),
                      f"choose {choose} does not apply under method paper (hypotheses.yaml), "
                      "which applies each case's first scheme as written")
        strategy, percept_label = self.load_strategy(descriptions, sensors, preconditions)
        self.undiagnosed(sensors, diagnostics)
        self.unchecked_uses(sensors, preconditions, diagnostics)
        order = {name: index for index, name in enumerate(FILES)}
        self.problems.sort(key=lambda p: (order.get(Path(p.file).name, len(FILES)), p.file,
                                          p.line or 0))
        if self.errors() or strategy is None:
            if not self.errors():  # pragma: no cover - every path to None reports why
                self.error("strategy.yaml", None, "the sensing strategy could not be built")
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
            percept_label=percept_label,
            choose=choose,
            warnings=tuple(p for p in self.problems if p.severity == "warning"),
            method=method,
            rate=rate,
            history=history,
            stale_after=_frozen(stale_after),
            restore_interval=interval,
            restore_passes=passes,
            proven_after=proven_after,
        )
        return kb, self.problems

    def read(self, name: str) -> Located | None:
        """One file's top-level mapping; None (reported) when the file cannot be used at all."""
        data, problems = load_yaml(self.root / name, self.rel(name))
        self.problems.extend(problems)
        if data is None and not problems:  # an empty file: all its keys are missing
            data = Located()
            data.key_lines = {}
            data.line = 1
        if data is not None and not isinstance(data, Located):
            self.error(name, getattr(data, "line", 1) or 1,
                       f"top level must be a mapping, got {_kind(data)}")
            data = None
        if data is None:
            self.incomplete.update(_DECLARES[name])
        return data

    def doc(self, name: str) -> Located | None:
        return self.docs.get(name)

    def load_descriptions(self) -> dict[str, Description]:
        file = "sensors.yaml"
        doc = self.doc(file)
        out: dict[str, Description] = {}
        if doc is None:
            return out
        self.top(file, doc, ["descriptions", "sensors"], ["stale_after"])
        if "descriptions" not in doc:
            self.incomplete.add("description")
            return out
        table = self.mapping(file, doc["descriptions"], "descriptions", doc.line_of("descriptions"))
        if table is None:
            self.incomplete.add("description")
            return out
        for key, value in table.items():
            where = f"description {key!r}"
            if value is None:
                out[key] = Description(key, key)
                continue
            entry = self.mapping(file, value, where, table.line_of(key))
            if entry is None:
                self.rejected["description"].add(key)
                continue
            self.keys(file, entry, where, [], ["label"])
            out[key] = Description(key, self.string(file, entry, "label", where, key) or key)
        return out

    def load_sensors(self, descriptions: Mapping[str, Description]) -> dict[str, SensorSpec]:
        file = "sensors.yaml"
        doc = self.doc(file)
        out: dict[str, SensorSpec] = {}
        if doc is None:
            return out
        if "sensors" not in doc:
            self.incomplete.update(("sensor", "sensor type"))
            return out
        entries = self.items(file, doc, "sensors")
        first: dict[str, int] = {}
        pending_backups: list[tuple[str, list[tuple[str, int]]]] = []
        groups: dict[str, tuple[str, str, str]] = {}
        for index, entry in entries:
            sid, where = self.declaration(file, entry, "id", "sensor", index, first)
            ok = self.keys(file, entry, where, ["id", "type", "observes"],
                           ["label", "data", "selftest", "group", "backups", "budget",
                            "extractor", "stale_after"])
            stype = self.string(file, entry, "type", where) if "type" in entry else None
            if stype is None:
                self.incomplete.add("sensor type")
            observes = self.string(file, entry, "observes", where) if "observes" in entry else None
            if sid is None:
                continue
            if not ok or stype is None or observes is None:
                self.rejected["sensor"].add(sid)
                continue
            if self.undeclared("description", observes, descriptions):
                self.error(file, entry.line_of("observes"),
                           f"sensor {sid!r} observes description {observes!r}, which is not "
                           "declared under descriptions")
            data = self.string(file, entry, "data", where, "none") or "none"
            if data not in DATA_KINDS:
                self.error(file, entry.line_of("data"),
                           f"{where}: data must be one of {', '.join(DATA_KINDS)}, got {data!r}")
            selftest = entry.get("selftest", False)
            if not isinstance(selftest, bool):
                self.error(file, entry.line_of("selftest"),
                           f"{where}: selftest must be true or false, got {_kind(selftest)}")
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
            backups: tuple[str, ...] = ()
            if "backups" in entry:
                listed = self.ids(file, entry, "backups", where, "sensor ids")
                if listed:
                    pending_backups.append((sid, listed))
                    backups = tuple(b for b, _ in listed)
            self.type_lines[sid] = entry.line_of("type")
            extractor, extractor_function, extractor_params = self.extractor(file, entry, where)
            out[sid] = SensorSpec(
                id=sid, type=stype, label=self.string(file, entry, "label", where, sid) or sid,
                observes=observes, data=data, bit=1 << len(out), selftest=selftest, group=group,
                backups=backups, budget=self.budget(file, entry, where, None),
                extractor=extractor, extractor_function=extractor_function,
                extractor_params=extractor_params,
                stale_after=self.number(file, entry, "stale_after", where, 0.0, 86400.0, None,
                                        positive=True),
            )
        for sid, listed in pending_backups:
            for backup, line in listed:
                if backup == sid:
                    self.error(file, line, f"sensor {sid!r} names itself as its backup")
                elif self.undeclared("sensor", backup, out):
                    self.not_declared(file, line, "sensor", backup, f"sensor {sid!r} backups")
        if not out and not first and "sensor" not in self.incomplete:
            self.error(file, doc.line_of("sensors"), "no sensors declared")
        return out

    def load_preconditions(self, sensors: Mapping[str, SensorSpec]) -> dict[str, Precondition]:
        file = "preconditions.yaml"
        doc = self.doc(file)
        out: dict[str, Precondition] = {}
        if doc is None:
            return out
        self.top(file, doc, [], ["preconditions"])
        first: dict[str, int] = {}
        for index, entry in self.items(file, doc, "preconditions"):
            pid, where = self.declaration(file, entry, "id", "pre-condition", index, first)
            ok = self.keys(file, entry, where, ["id", "expected", "challenge"],
                           ["attribute", "uses", "params", "budget"])
            if pid is None:
                continue
            expected = None
            if "expected" in entry:
                expected = self.mapping(file, entry["expected"], f"{where}: expected",
                                        entry.line_of("expected"))
            if not ok or expected is None or not self.finite(file, expected, f"{where}: expected"):
                self.rejected["pre-condition"].add(pid)
                continue
            if not expected:
                self.error(file, entry.line_of("expected"),
                           f"{where}: expected names no sensor that depends on it")
            dependent, _ = self.refs(file, ((s, expected.line_of(s)) for s in expected), "sensor",
                                     f"{where} expected", sensors)
            uses: tuple[str, ...] = ()
            if "uses" in entry:
                listed = self.ids(file, entry, "uses", where, "sensor ids")
                uses, _ = self.refs(file, listed or (), "sensor", f"{where} uses", sensors)
                self.use_lines[pid] = (where, dict(listed or ()))
            out[pid] = Precondition(
                id=pid, attribute=self.string(file, entry, "attribute", where, pid) or pid,
                expected=_plain({s: expected[s] for s in dependent}),
                challenge=str(entry["challenge"]),
                function=self.function(file, entry, "challenge", f"{where} challenge"),
                uses=uses, params=self.params(file, entry, where),
                budget=self.budget(file, entry, where, DEFAULT_BUDGET) or DEFAULT_BUDGET,
            )
        return out

    def load_diagnostics(self, sensors: Mapping[str, SensorSpec]) -> dict[str, Diagnostic]:
        file = "diagnostics.yaml"
        doc = self.doc(file)
        out: dict[str, Diagnostic] = {}
        if doc is None:
            return out
        self.top(file, doc, [], ["diagnostics"])
        types = {s.type for s in sensors.values()}
        first: dict[str, int] = {}
        for index, entry in self.items(file, doc, "diagnostics"):
            stype, where = self.declaration(file, entry, "type", "diagnostic", index, first,
                                            "diagnostic for sensor type")
            where = where.replace("diagnostic for sensor type", "diagnostic for type")
            ok = self.keys(file, entry, where, ["type", "function"], ["params", "budget"])
            if stype is None:
                continue
            if not ok:
                self.rejected["diagnostic"].add(stype)
                continue
            if self.undeclared("sensor type", stype, types):
                self.error(file, entry.line_of("type"), f"{where}: no sensor in sensors.yaml has "
                           f"type {stype!r}")
                self.incomplete.add("diagnostic")  # a misspelt type: which one it meant is unknown
            out[stype] = Diagnostic(
                stype, str(entry["function"]), self.function(file, entry, "function", where),
                self.params(file, entry, where),
                self.budget(file, entry, where, DEFAULT_BUDGET) or DEFAULT_BUDGET,
            )
        return out

    def undiagnosed(self, sensors: Mapping[str, SensorSpec],
                    diagnostics: Mapping[str, Diagnostic]) -> None:
        """Warn about sensor types no diagnostic examines (at the first such sensor's type)."""
        if "diagnostic" in self.incomplete:
            return
        found: dict[str, list[str]] = {}
        for spec in sensors.values():
            if spec.type not in diagnostics and spec.type not in self.rejected["diagnostic"]:
                found.setdefault(spec.type, []).append(spec.id)
        for stype, ids in found.items():
            self.warn("sensors.yaml", self.type_lines.get(ids[0]),
                      f"sensor type {stype!r} ({'sensor' if len(ids) == 1 else 'sensors'} "
                      f"{', '.join(ids)}) has no diagnostic in "
                      "diagnostics.yaml: a malfunction of it can never be confirmed")

    def unchecked_uses(self, sensors: Mapping[str, SensorSpec],
                       preconditions: Mapping[str, Precondition],
                       diagnostics: Mapping[str, Diagnostic]) -> None:
        """A challenge may rely on a sensor it uses actively only when that sensor can be checked
        first (a diagnostic for its type, or an on-board self-test): an error at the ``uses``
        entry otherwise, since a broken corroborator would confirm or deny a change unseen."""
        if "diagnostic" in self.incomplete:
            return
        for pre in preconditions.values():
            where, lines = self.use_lines.get(pre.id, (f"pre-condition {pre.id!r}", {}))
            for user in pre.uses:
                spec = sensors[user]
                if (spec.selftest or spec.type in diagnostics
                        or spec.type in self.rejected["diagnostic"]):
                    continue
                self.error("preconditions.yaml", lines.get(user),
                           f"{where} uses sensor {user!r} actively, but {user!r} cannot be "
                           f"checked: no diagnostic for its type {spec.type!r} in "
                           f"diagnostics.yaml and no on-board self-test; add a diagnostic for "
                           f"type {spec.type!r} to diagnostics.yaml or 'selftest: true' to "
                           f"sensor {user!r} in sensors.yaml")

    def load_hypotheses(self) -> tuple[dict[str, tuple[str, ...]], str, str]:
        file = "hypotheses.yaml"
        doc = self.doc(file)
        out: dict[str, tuple[str, ...]] = {}
        if doc is None:
            return out, TERMINATIONS[0], METHODS[0]
        self.top(file, doc, ["hypotheses"], ["termination", "method"])
        termination = (self.string(file, doc, "termination", file, TERMINATIONS[0])
                       or TERMINATIONS[0])
        if termination not in TERMINATIONS:
            self.error(file, doc.line_of("termination"),
                       f"termination must be one of {', '.join(TERMINATIONS)}, got {termination!r}")
            termination = TERMINATIONS[0]
        method = self.string(file, doc, "method", file, METHODS[0]) or METHODS[0]
        if method not in METHODS:
            self.error(file, doc.line_of("method"),
                       f"method must be one of {', '.join(METHODS)}, got {method!r}")
            method = METHODS[0]
        if method == "paper" and termination != "paper" and "termination" in doc:
            self.warn(file, doc.line_of("termination"),
                      f"termination {termination} does not apply under method paper, which stops "
                      "at the first confirmed environmental change")
        if "hypotheses" not in doc:
            self.incomplete.add("hypothesis")
            return out, termination, method
        table = self.mapping(file, doc["hypotheses"], "hypotheses", doc.line_of("hypotheses"))
        if table is None:
            self.incomplete.add("hypothesis")
            return out, termination, method
        for kind in table:
            line = table.line_of(kind)
            if kind not in FAILURE_KINDS:
                self.error(file, line, f"hypotheses: unknown failure kind {kind!r} (known: "
                           f"{', '.join(FAILURE_KINDS)})")
                self.incomplete.add("hypothesis")
                continue
            listed = self.ids(file, table, kind, "hypotheses", "causes",
                              f"hypotheses for {kind}")
            if listed is None:
                self.incomplete.add("hypothesis")
                continue
            good: list[str] = []
            for cause, cause_line in listed:
                if cause not in CAUSES[:2]:
                    self.error(file, cause_line, f"hypotheses for {kind}: unknown cause {cause!r} "
                               "(candidates are environmental_change and sensor_malfunction; "
                               "errant_expectation is what is left when none is confirmed)")
                elif cause in good:
                    self.error(file, cause_line, f"hypotheses for {kind}: {cause} is listed twice")
                else:
                    good.append(cause)
            out[kind] = tuple(good)
        return out, termination, method

    def load_recovery(self, sensors: Mapping[str, SensorSpec],
                      preconditions: Mapping[str, Precondition],
                      hypotheses: Mapping[str, tuple[str, ...]]
                      ) -> tuple[list[RecoveryCase], int, float]:
        file = "recovery.yaml"
        doc = self.doc(file)
        cases: list[RecoveryCase] = []
        if doc is None:
            return cases, 3, 2.0
        self.top(file, doc, ["cases"], ["max_rounds", "deadline", "choose", "restore",
                                        "proven_after"])
        rounds = doc.get("max_rounds", 3)
        if isinstance(rounds, bool) or not isinstance(rounds, int) or not 1 <= rounds <= 100:
            self.error(file, doc.line_of("max_rounds"), f"max_rounds must be an integer in "
                       f"[1, 100], got {_kind(rounds)}")
            rounds = 3
        deadline = self.number(file, doc, "deadline", file, 0.0, 3600.0, 2.0, positive=True) or 2.0
        producible = {c for causes in hypotheses.values() for c in causes} | {"errant_expectation"}
        types = {s.type for s in sensors.values()}
        seen: dict[tuple[Any, ...], int] = {}
        before = self.errors()
        for index, entry in self.items(file, doc, "cases"):
            line = entry.line
            where = f"recovery case {index + 1}"
            if not self.keys(file, entry, where, ["cause"],
                             ["precondition", "sensor_type", "sensor", "scheme", "schemes"]):
                continue
            cause = entry["cause"]
            if cause not in CAUSES:
                self.error(file, entry.line_of("cause"), f"{where}: unknown cause {cause!r} "
                           f"(known: {', '.join(CAUSES)})")
                continue
            if cause not in producible and "hypothesis" not in self.incomplete:
                self.error(file, entry.line_of("cause"),
                           f"{where} is for cause {cause!r}, which no hypothesis in "
                           "hypotheses.yaml can produce")
            precondition = self.string(file, entry, "precondition", where)
            if precondition is not None:
                if cause != "environmental_change":
                    self.error(file, entry.line_of("precondition"),
                               f"{where}: a pre-condition only applies to cause "
                               "environmental_change")
                elif self.undeclared("pre-condition", precondition, preconditions):
                    self.not_declared(file, entry.line_of("precondition"), "pre-condition",
                                      precondition, where)
            sensor_type = self.string(file, entry, "sensor_type", where)
            if sensor_type is not None and self.undeclared("sensor type", sensor_type, types):
                self.error(file, entry.line_of("sensor_type"),
                           f"sensor type {sensor_type!r} in {where} is not declared: no sensor in "
                           "sensors.yaml has that type")
            sensor = self.string(file, entry, "sensor", where)
            if sensor is not None:
                if self.undeclared("sensor", sensor, sensors):
                    self.not_declared(file, entry.line_of("sensor"), "sensor", sensor, where)
                elif (sensor in sensors and sensor_type is not None
                      and sensors[sensor].type != sensor_type):
                    self.error(file, entry.line_of("sensor"),
                               f"{where} can never match: sensor {sensor!r} has type "
                               f"{sensors[sensor].type!r}, not {sensor_type!r}")
            parsed = self.schemes(file, entry, where, sensors, preconditions)
            if parsed is None:
                continue
            schemes, conditions = parsed
            key = (cause, precondition, sensor_type, sensor)
            if key in seen:
                self.warn(file, line, f"{where} matches the same causes as recovery case "
                          f"{seen[key] + 1}: only one of them is ever chosen")
            seen.setdefault(key, index)
            cases.append(RecoveryCase(cause, schemes, precondition, sensor_type, sensor,
                                      f"{self.rel(file)}:{line}", conditions))
        if (self.errors() == before and "cases" in doc
                and not any(c.cause == "errant_expectation" for c in cases)):
            self.warn(file, doc.line_of("cases"), "no recovery case for errant_expectation: the "
                      "planner is alerted by default")
        return cases, rounds, deadline

    def integer(self, file: str, entry: Located, key: str, where: str, low: int, high: int,
                default: int) -> int:
        value = entry.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            self.error(file, entry.line_of(key), f"{where}: {key} must be an integer in "
                       f"[{low}, {high}], got {_kind(value)}")
            return default
        return value

    def load_staleness(self, sensors: Mapping[str, SensorSpec]) -> dict[str, float]:
        """sensors.yaml ``stale_after: {default: seconds, <sensor type>: seconds}``."""
        file = "sensors.yaml"
        doc = self.doc(file)
        if doc is None or "stale_after" not in doc:
            return {}
        table = self.mapping(file, doc["stale_after"], "stale_after", doc.line_of("stale_after"))
        if table is None:
            return {}
        types = {s.type for s in sensors.values()}
        out: dict[str, float] = {}
        for key in table:
            if key != "default" and self.undeclared("sensor type", key, types):
                self.error(file, table.line_of(key), f"stale_after: {key!r} is neither default "
                           "nor a sensor type of sensors.yaml")
                continue
            seconds = self.number(file, table, key, "stale_after", 0.0, 86400.0, None,
                                  positive=True)
            if seconds is not None:
                out[str(key)] = seconds
        return out

    def load_restore(self) -> tuple[float, int, int]:
        """recovery.yaml ``restore: {interval: seconds, passes: n}`` and ``proven_after``."""
        file = "recovery.yaml"
        doc = self.doc(file)
        interval, passes = DEFAULT_RESTORE_INTERVAL, DEFAULT_RESTORE_PASSES
        if doc is None:
            return interval, passes, DEFAULT_PROVEN_AFTER
        proven = self.integer(file, doc, "proven_after", file, 1, 100000, DEFAULT_PROVEN_AFTER)
        if "restore" not in doc:
            return interval, passes, proven
        table = self.mapping(file, doc["restore"], "restore", doc.line_of("restore"))
        if table is None or not self.keys(file, table, "restore", [], ["interval", "passes"]):
            return interval, passes, proven
        found = self.number(file, table, "interval", "restore", 0.0, 86400.0, interval,
                            positive=True)
        interval = interval if found is None else found
        passes = self.integer(file, table, "passes", "restore", 1, 1000, passes)
        return interval, passes, proven

    def load_process(self) -> tuple[float, int]:
        """strategy.yaml ``rate`` (cycles per second) and ``history`` (frames/scans kept)."""
        file = "strategy.yaml"
        doc = self.doc(file)
        if doc is None:
            return DEFAULT_RATE, DEFAULT_HISTORY
        rate = self.number(file, doc, "rate", file, 0.0, 1000.0, DEFAULT_RATE, positive=True)
        history = self.integer(file, doc, "history", file, 1, 1000, DEFAULT_HISTORY)
        return rate or DEFAULT_RATE, history

    def load_choice(self) -> str:
        doc = self.doc("recovery.yaml")
        if doc is None or "choose" not in doc:
            return CHOICES[0]
        choice = doc["choose"]
        if choice not in CHOICES:
            self.error("recovery.yaml", doc.line_of("choose"),
                       f"choose must be one of {', '.join(CHOICES)}, got {_kind(choice)}")
            return CHOICES[0]
        return str(choice)

    def schemes(self, file: str, entry: Located, where: str, sensors: Mapping[str, SensorSpec],
                preconditions: Mapping[str, Precondition]
                ) -> tuple[tuple[str, ...], tuple[SchemeCondition, ...]] | None:
        """A case's ``scheme`` (one) or ``schemes`` (a list; an item may carry ``when``)."""
        if "scheme" in entry and "schemes" in entry:
            self.error(file, entry.line_of("schemes"), f"{where}: give scheme or schemes, not both")
            return None
        listed: list[tuple[str, int, SchemeCondition]] = []
        if "schemes" in entry:
            value = entry["schemes"]
            if not isinstance(value, LocatedList):
                self.error(file, entry.line_of("schemes"), f"{where}: schemes must be a list of "
                           f"schemes, got {_kind(value)}")
                return None
            if not value:
                self.error(file, entry.line_of("schemes"), f"{where}: schemes is empty (give one "
                           f"of {', '.join(SCHEMES)})")
                return None
            for index, item in enumerate(value):
                line = value.line_of(index)
                if isinstance(item, str) and item.strip():
                    listed.append((item, line, SchemeCondition()))
                elif isinstance(item, Located):
                    parsed = self.conditional_scheme(file, item, where, sensors, preconditions)
                    if parsed is None:
                        return None
                    listed.append((parsed[0], line, parsed[1]))
                else:
                    self.error(file, line, f"{where}: schemes must be a list of schemes, got "
                               f"{_kind(item)} in it")
                    return None
        elif "scheme" in entry:
            one = self.string(file, entry, "scheme", where)
            if one is None:
                return None
            listed = [(one, entry.line_of("scheme"), SchemeCondition())]
        else:
            self.error(file, entry.line, f"{where}: needs a scheme (one of {', '.join(SCHEMES)})")
            return None
        bad = [(s, line) for s, line, _ in listed if s not in SCHEMES]
        for scheme, line in bad:
            self.error(file, line, f"{where}: unknown scheme {scheme!r} (known: "
                       f"{', '.join(SCHEMES)})")
        if bad:
            return None
        return tuple(s for s, _, _ in listed), tuple(c for _, _, c in listed)

    def conditional_scheme(self, file: str, item: Located, where: str,
                           sensors: Mapping[str, SensorSpec],
                           preconditions: Mapping[str, Precondition]
                           ) -> tuple[str, SchemeCondition] | None:
        """``{scheme: replace, when: {available: [ids], environment: {pre-condition: state}}}``."""
        if not self.keys(file, item, where, ["scheme"], ["when"]):
            return None
        name = self.string(file, item, "scheme", where)
        if name is None:
            return None
        if "when" not in item:
            return name, SchemeCondition()
        when = self.mapping(file, item["when"], f"{where}: when", item.line_of("when"))
        if when is None or not self.keys(file, when, f"{where}: when", [],
                                         ["available", "environment"]):
            return None
        available: tuple[str, ...] = ()
        if "available" in when:
            listed = self.ids(file, when, "available", where, "sensor ids")
            if listed is None:
                return None
            for sensor, line in listed:
                if self.undeclared("sensor", sensor, sensors):
                    self.not_declared(file, line, "sensor", sensor, f"{where} when")
            available = tuple(s for s, _ in listed)
        environment: list[tuple[str, str]] = []
        if "environment" in when:
            table = self.mapping(file, when["environment"], f"{where}: when environment",
                                 when.line_of("environment"))
            for key, state in (table or {}).items():
                line = table.line_of(key) if table is not None else None
                if self.undeclared("pre-condition", key, preconditions):
                    self.not_declared(file, line, "pre-condition", key, f"{where} when")
                elif state not in PRECONDITION_STATES:
                    self.error(file, line, f"{where}: when {key} must be one of "
                               f"{', '.join(PRECONDITION_STATES)}, got {_kind(state)}")
                else:
                    environment.append((key, str(state)))
        return name, SchemeCondition(available, tuple(environment))

    def load_strategy(self, descriptions: Mapping[str, Description],
                      sensors: Mapping[str, SensorSpec],
                      preconditions: Mapping[str, Precondition]
                      ) -> tuple[SensingStrategy | None, str]:
        file = "strategy.yaml"
        doc = self.doc(file)
        if doc is None:
            return None, ""
        if not self.top(file, doc, ["percept", "plans"], ["label", "initial", "thresholds", "rate",
                                                          "history"]):
            return None, ""
        percept = self.string(file, doc, "percept", file)
        if percept is None:
            return None, ""
        label = self.string(file, doc, "label", file, percept) or percept
        for kind, table in (("description", descriptions), ("sensor", sensors)):
            if percept in table:
                self.error(file, doc.line_of("percept"), f"percept {percept!r} is also declared as "
                           f"a {kind} in sensors.yaml")
                return None, label
        base = self.thresholds(file, doc, Thresholds(), "strategy")
        entries: list[StrategyEntry] = []
        lines: dict[str, int] = {}
        for index, entry in self.items(file, doc, "plans"):
            pid, where = self.declaration(file, entry, "id", "plan", index, lines)
            ok = self.keys(file, entry, where, ["id", "graph"], ["activation", "thresholds"])
            if pid is None or not ok:
                continue
            plan = self.plan(file, entry, pid, percept, descriptions, sensors, base)
            activation = self.activation(file, entry, pid, plan, sensors, preconditions)
            if plan is not None and activation is not None:
                entries.append(StrategyEntry(plan, activation))
        initial = self.string(file, doc, "initial", file) if "initial" in doc else None
        if initial is None and entries and "initial" not in doc:
            initial = entries[0].plan.id
        elif initial is not None and initial not in lines and lines:
            self.error(file, doc.line_of("initial"), f"initial plan {initial!r} is not one of the "
                       f"plans ({', '.join(lines) or 'none'})")
        if not lines and "plans" in doc and isinstance(doc["plans"], LocatedList):
            self.error(file, doc.line_of("plans"), "the sensing strategy has no plan")
        self.shadowed(file, entries, lines, initial)
        if not entries or initial is None or initial not in {e.plan.id for e in entries}:
            return None, label
        bits = tuple((s.id, s.bit) for s in sensors.values())
        return SensingStrategy(percept, tuple(entries), initial, bits), label

    def thresholds(self, file: str, entry: Located, base: Thresholds, where: str) -> Thresholds:
        if "thresholds" not in entry:
            return base
        table = self.mapping(file, entry["thresholds"], f"{where} thresholds",
                             entry.line_of("thresholds"))
        if table is None:
            return base
        where = f"{where} thresholds"
        names = ("missing_data", "high_uncertainty", "high_conflict")
        self.keys(file, table, where, [], names)
        values, valid = {}, True
        for key in names:
            number = self.number(file, table, key, where, 0.0, 1.0, getattr(base, key))
            valid = valid and number is not None
            values[key] = number if number is not None else getattr(base, key)
        if (valid and values["high_uncertainty"] > values["missing_data"]
                and ("high_uncertainty" in table or "missing_data" in table)):
            key = "high_uncertainty" if "high_uncertainty" in table else "missing_data"
            line = table.line_of(key)
            self.error(file, line, f"{where}: high_uncertainty {values['high_uncertainty']:g} is "
                       f"above missing_data {values['missing_data']:g}")
        return Thresholds(**values)

    def plan(self, file: str, entry: Located, pid: str, percept: str,
             descriptions: Mapping[str, Description], sensors: Mapping[str, SensorSpec],
             base: Thresholds) -> SensingPlan | None:
        where = f"plan {pid!r}"
        thresholds = self.thresholds(file, entry, base, where)
        graph_raw = self.mapping(file, entry["graph"], f"{where} graph", entry.line_of("graph"))
        if graph_raw is None:
            return None
        graph: dict[str, tuple[str, ...]] = {}
        broken: set[str] = set()  # nodes whose children are not a list (reported)
        ok = True
        # Structure first: each node and the list of its children.
        for node in graph_raw:
            listed = self.ids(file, graph_raw, node, where, "ids",
                              f"{where} graph: children of {node!r}")
            if listed is None:
                ok = False
                broken.add(node)
            else:
                graph[node] = tuple(child for child, _ in listed)
        typo = False  # an undeclared node: its parent's "has no children" is the same mistake
        for node in graph:
            line = graph_raw.line_of(node)
            if node in sensors or node in self.rejected["sensor"]:
                self.error(file, line, f"{where} graph: sensor {node!r} cannot have children")
                ok = False
            elif node != percept and self.undeclared("description", node, descriptions):
                self.error(file, line, f"{where} graph: node {node!r} is neither the percept "
                           f"{percept!r} nor a declared description")
                ok, typo = False, True
            elif node != percept and node not in descriptions:
                ok = False
        if percept not in graph and ok:
            self.error(file, entry.line_of("graph"), f"{where} graph has no root node for the "
                       f"percept {percept!r}")
            return None
        cycle = find_cycle(percept, graph)
        if cycle:
            self.error(file, graph_raw.line_of(cycle[-2]), f"{where} is not a DAG: cycle "
                       + " -> ".join(cycle))
            return None
        unresolved = False  # a child that is not declared: its node may look unreachable
        for node, children in graph.items():
            line = graph_raw.line_of(node)
            for child in children:
                if child in broken:
                    continue
                if child in graph or child in sensors or child == percept:
                    if (child in sensors and node in descriptions
                            and sensors[child].observes in descriptions
                            and sensors[child].observes != node):
                        self.error(file, line, f"{where} graph: sensor {child!r} observes "
                                   f"{sensors[child].observes!r}, not {node!r}")
                        ok = False
                    continue
                ok, unresolved = False, True
                if child in descriptions:
                    if not typo:
                        self.error(file, line, f"description {child!r} in {where} graph has no "
                                   "children")
                elif node == percept:
                    if self.undeclared("description", child, descriptions):
                        self.not_declared(file, line, "description", child, f"{where} graph")
                elif self.undeclared("sensor", child, sensors):
                    self.not_declared(file, line, "sensor", child, f"{where} graph")
        if percept not in graph:
            return None
        reachable = _reachable(percept, graph)
        for node in graph:
            if node not in reachable and not unresolved and not typo:
                self.error(file, graph_raw.line_of(node), f"{where} graph: node {node!r} is not "
                           f"reachable from the percept {percept!r}")
                ok = False
        if not ok:
            return None
        bodies = _bodies(percept, graph)
        if not bodies:
            self.error(file, entry.line_of("graph"), f"{where} has no body of evidence")
            return None
        for body in bodies:
            kinds = {sensors[s].type for s in body.sensors}
            if len(kinds) > 1:
                self.error(file, graph_raw.line_of(body.description),
                           f"{where}: body of evidence {body.description!r} mixes sensor types "
                           f"{', '.join(sorted(kinds))}; like sensors must share one type")
                ok = False
        used = [s for b in bodies for s in b.sensors]
        twice = sorted({s for s in used if used.count(s) > 1})
        if twice:
            self.error(file, entry.line_of("graph"), f"{where}: sensor(s) {', '.join(twice)} "
                       "observe more than one body of evidence")
            ok = False
        return SensingPlan(pid, percept, tuple(graph.items()), thresholds) if ok else None

    def activation(self, file: str, entry: Located, pid: str, plan: SensingPlan | None,
                   sensors: Mapping[str, SensorSpec],
                   preconditions: Mapping[str, Precondition]) -> Activation | None:
        where = f"plan {pid!r} activation"
        before = self.errors()
        if "activation" not in entry:
            if plan is None:
                return None
            return Activation(sum(sensors[s].bit for s in plan.sensors))
        table = self.mapping(file, entry["activation"], where, entry.line_of("activation"))
        if table is None:
            return None
        self.keys(file, table, where, [], ["sensors", "environment"])
        needed: tuple[str, ...] = plan.sensors if plan is not None else ()
        if "sensors" in table:
            listed = self.ids(file, table, "sensors", where, "sensor ids")
            if listed is not None:
                needed, complete = self.refs(file, listed, "sensor", where, sensors)
                missing = [s for s in plan.sensors if s not in needed] if plan else []
                if missing and complete:
                    self.warn(file, table.line_of("sensors"), f"{where} does not require "
                              f"sensor(s) {', '.join(missing)} that the plan uses")
        env: list[tuple[str, str]] = []
        if "environment" in table:
            envmap = self.mapping(file, table["environment"], f"{where} environment",
                                  table.line_of("environment"))
            for key, state in (envmap or {}).items():
                line = envmap.line_of(key) if envmap is not None else None
                if key not in preconditions:
                    if self.undeclared("pre-condition", key, preconditions):
                        self.not_declared(file, line, "pre-condition", key, where)
                elif state not in PRECONDITION_STATES:
                    self.error(file, line, f"{where}: {key} must be one of "
                               f"{', '.join(PRECONDITION_STATES)}, got {state!r}")
                else:
                    env.append((key, state))
        if self.errors() > before:  # not what the author meant: keep it out of the comparisons
            return None
        return Activation(sum(sensors[s].bit for s in needed if s in sensors), tuple(env))

    def shadowed(self, file: str, entries: list[StrategyEntry], lines: Mapping[str, int],
                 initial: str | None) -> None:
        """Warn about plans that earlier plans with weaker conditions always win over.

        Re-selection excludes the plan being replaced, so a plan behind exactly one such plan is
        still chosen when that one fails; behind two or more it never is.  The initial plan is
        chosen directly and is not concerned.
        """
        for j, later in enumerate(entries):
            if later.plan.id == initial:
                continue
            b = later.activation
            winners = [e.plan.id for e in entries[:j]
                       if (e.activation.sensor_mask & ~b.sensor_mask) == 0
                       and set(e.activation.environment) <= set(b.environment)]
            line = lines.get(later.plan.id)
            if len(winners) == 1:
                self.warn(file, line, f"plan {later.plan.id!r} is only selected to replace plan "
                          f"{winners[0]!r}: plan {winners[0]!r} comes first and its activation "
                          "conditions hold whenever these do")
            elif winners:
                names = ", ".join(repr(w) for w in winners)
                self.warn(file, line, f"plan {later.plan.id!r} can never be selected: plans "
                          f"{names} come first and the activation conditions of each hold "
                          "whenever these do")


def _reachable(root: str, graph: Mapping[str, Iterable[str]]) -> set[str]:
    seen: set[str] = set()
    stack = [root]
    while stack:
        node = stack.pop()
        if node in seen:
            continue
        seen.add(node)
        stack.extend(graph.get(node, ()))
    return seen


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
    "SchemeCondition",
    "SCHEMES",
    "SensorSpec",
    "TERMINATIONS",
    "check_knowledge",
    "knowledge_folder_problem",
    "load_knowledge",
    "resolve_knowledge_path",
]

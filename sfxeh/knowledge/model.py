"""The immutable model a knowledge base is loaded into, and the words of its files."""

from __future__ import annotations

import re

from functools import cached_property
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterable, Mapping

from .. import sensing
from ..common.errors import Problem
from ..common.located import plain
from ..fusion.strategy import SensingStrategy
from ..fusion.validity import RangeLimits
from ..fusion.vocabulary import (CauseType, Choice, DataKind, FailureKind, Method, Scheme,
                                 Termination)


# The words the files may use, from the shared vocabulary (the first of each is the default), as
# plain strings: they go into data that YAML and JSON writers (and experta facts) take as is.
FAILURE_KINDS = tuple(word.value for word in FailureKind)


CAUSES = tuple(word.value for word in CauseType)


SCHEMES = tuple(word.value for word in Scheme)


TERMINATIONS = tuple(word.value for word in Termination)


METHODS = tuple(word.value for word in Method)


CHOICES = tuple(word.value for word in Choice)


DATA_KINDS = tuple(word.value for word in DataKind)


FILES = (
    "sensors.yaml",
    "preconditions.yaml",
    "diagnostics.yaml",
    "hypotheses.yaml",
    "recovery.yaml",
    "strategy.yaml",
)


DEFAULT_BUDGET = 0.5
#: A perceptual process's defaults (``sfxeh.running.process``): cycles per second (strategy.yaml
#: ``rate``), frames and scans kept per sensor (``history``), seconds after which a sensor's
#: newest data is stale (sensors.yaml ``stale_after``), the restore policy (recovery.yaml
#: ``restore``) and the cycles a repaired plan must fuse without failure to count as a success
#: in the case library (``proven_after``).
DEFAULT_RATE = 10.0
#: The most cycles per second a perceptual process runs (strategy.yaml, a scenario, --rate).
MAX_RATE = 1000.0
DEFAULT_HISTORY = 6
DEFAULT_STALE_AFTER = 1.0
DEFAULT_RESTORE_INTERVAL = 1.0
DEFAULT_RESTORE_PASSES = 3
DEFAULT_PROVEN_AFTER = 10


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


#: A ROS topic name (REP 144: slash-separated tokens of letters, digits and underscores).
TOPIC_NAME = re.compile(r"^/?[A-Za-z_~][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")


@dataclass(frozen=True)
class Topic:
    """Where a sensor's data is in a robot log (sensors.yaml ``topic:``).

    ``names`` is one topic, or several ``sensor_msgs/msg/Range`` topics forming one ring in the
    declared order (transducer 0 first).  ``transform`` (``module:function`` in the sensor
    modules, with ``params``) turns a topic's reading into the sensor's data, for example a laser
    scan into a sonar ring.  ``selftest`` names a ``diagnostic_msgs/msg/DiagnosticArray`` topic
    whose status called ``status`` (the sensor id by default) is the on-board self-test.
    ``scale`` turns a 16-bit image (``mono16``, ``16UC1`` depth) into the 8 bits the camera
    modules read: value x scale, rounded and clipped to 0..255 (None: 255/65535, as
    ``rosbags-image`` converts).
    """

    names: tuple[str, ...]
    transform: str | None = None
    transform_function: Any = None
    params: Mapping[str, Any] = field(default_factory=_empty)
    selftest: str | None = None
    status: str | None = None
    scale: float | None = None


@dataclass(frozen=True)
class SensorDisplay:
    """The names a sensor goes by in the transcript of the paper's simulator (``--style paper``),
    from sensors.yaml ``display:``; each one not given is derived from the sensor's label.

    ``type``: "Body of evidence 0: Sensor type is ..." (Figure 5b); ``node``: "Desc/sensor node:
    0 ..." (Figure 6a); ``sensor``: "Sensor: ..." of an SFX execution (Figure 6b); ``diagnostic``:
    its diagnostic's name in the test list ("... diagnostic", Figure 5b); ``violation``: the
    sensor in "*****VIOLATION: ... MINIMUM ... THRESHOLD*****".
    """

    type: str | None = None
    node: str | None = None
    sensor: str | None = None
    diagnostic: str | None = None
    violation: str | None = None


@dataclass(frozen=True)
class PreconditionDisplay:
    """The name an environmental pre-condition goes by in the transcript of the paper's simulator
    (preconditions.yaml ``display:``; by default its id in words): its challenge is "Check
    <name>", "This is a <name> challenge function", its bitmask "returnval for <name> is: 0x2",
    its change "<Name> change confirmed" and "<Name> change recovery", its bound "... MINIMUM
    <NAME> THRESHOLD" (Figures 5b and 6a)."""

    name: str | None = None


SENSOR_DISPLAY_KEYS = ("type", "node", "sensor", "diagnostic", "violation")
PRECONDITION_DISPLAY_KEYS = ("name",)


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
    #: Where its data is in a robot log (``sfxeh replay``), if the knowledge base says.
    topic: Topic | None = None
    #: A range sensor's [min, max] in metres (sensors.yaml ``range:``): readings of its world
    #: files and injected faults outside them are invalid (a robot log's message brings its own).
    range: RangeLimits | None = None
    #: How many earlier readings a perceptual process keeps for it (sensors.yaml ``history:``;
    #: 0, the default: none), for its tests in ``SensorQuery.history``.
    history: int = 0
    #: Its names in the paper-style transcript (sensors.yaml ``display:``)
    display: SensorDisplay = SensorDisplay()


@dataclass(frozen=True)
class Precondition:
    """An environmental pre-condition: the attribute, its expected value per dependent sensor."""

    id: str
    attribute: str
    expected: Mapping[str, Any]
    challenge: str
    function: sensing.SensorFunction
    uses: tuple[str, ...] = ()
    params: Mapping[str, Any] = field(default_factory=_empty)
    budget: float = DEFAULT_BUDGET
    #: Its name in the paper-style transcript (preconditions.yaml ``display:``)
    display: PreconditionDisplay = PreconditionDisplay()

    @property
    def sensors(self) -> tuple[str, ...]:
        return tuple(self.expected)


@dataclass(frozen=True)
class Diagnostic:
    type: str
    reference: str
    function: sensing.SensorFunction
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
    #: The perceptual process (``sfxeh.running.process``): cycles per second (strategy.yaml ``rate``)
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


def _unresolved(query: sensing.SensorQuery) -> sensing.Finding:
    """Stands in for a reference that did not resolve; such a knowledge base is never returned."""
    return sensing.Finding("error", reason="unresolved function reference")


def _kind(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return f"{type(value).__name__} {value!r}"


# -- faults.yaml: the fault model of fault-injection campaigns (``sfxeh.running.injection``) ----------

#: The optional file of a knowledge base that holds its fault model.
FAULTS_FILE = "faults.yaml"
#: The ground-truth cause a fault stands for: the two causes SFX-EH tests, or none (a healthy
#: control).
FAULT_CAUSES = ("environmental_change", "sensor_malfunction", "none")
#: The percept's true value in a base world.
TRUTHS = ("present", "absent")
#: An injector's default time budget, seconds: ten times a test's, since a campaign is not
#: real time and a case whose injector overran on a loaded machine would differ from its rerun.
INJECTOR_BUDGET = 5.0
#: How a parameter's value is drawn: ``{uniform: [low, high]}`` (a real number),
#: ``{integer: [low, high]}`` (both ends included), ``{choice: [a, b, ...]}``.
DRAWS = ("uniform", "integer", "choice")


@dataclass(frozen=True)
class Draw:
    """A parameter of an injector or a belief mass: a constant (``draw`` None, ``value``), or
    drawn ``uniform`` / ``integer`` between ``value[0]`` and ``value[1]``, or a ``choice`` among
    ``value``."""

    draw: str | None
    value: Any


@dataclass(frozen=True)
class FaultSpec:
    """One fault that can be injected: the cause it stands for, its rate, its injector."""

    id: str
    cause: str                                  # one of FAULT_CAUSES
    rate: float
    #: The sensors whose world data the injector transforms (for a ``sensor_type`` malfunction:
    #: empty, one sensor of that type in the base plan is drawn per case).
    sensors: tuple[str, ...] = ()
    precondition: str | None = None
    sensor_type: str | None = None
    #: The sensors the ground-truth cause names (an environmental change: those whose
    #: pre-condition the change violates); empty: ``sensors``.
    implicates: tuple[str, ...] = ()
    injector: str | None = None
    injector_function: Any = None
    params: Mapping[str, Draw] = field(default_factory=_empty)
    #: Per sensor without a feature extractor: (support, against) draws, dontknow the rest.
    beliefs: Mapping[str, tuple[Draw, Draw]] = field(default_factory=_empty)
    budget: float = INJECTOR_BUDGET
    line: int = 0


@dataclass(frozen=True)
class BaseWorld:
    """A healthy scenario of the knowledge base on which faults are injected."""

    name: str
    path: Path
    truth: str                                  # one of TRUTHS
    weight: float
    plan: str
    #: The scenario's world (frames, scans, self-tests) and the beliefs it enters by hand.
    world: Any
    entered: Mapping[str, Any] = field(default_factory=_empty)


@dataclass(frozen=True)
class FaultModel:
    """A knowledge base's fault model (faults.yaml, or a file given with ``--faults``)."""

    path: Path
    faults: tuple[FaultSpec, ...]
    bases: tuple[BaseWorld, ...]
    max_faults: int = 1
    #: The chance of each further fault after the first, up to ``max_faults``.
    extra: float = 0.0
    #: Pairs of fault ids that may be injected together although they touch a common sensor.
    together: frozenset[frozenset[str]] = frozenset()
    #: Pairs of fault ids that are never injected together.
    exclusive: frozenset[frozenset[str]] = frozenset()

    def fault(self, fault_id: str) -> FaultSpec:
        return next(f for f in self.faults if f.id == fault_id)


# -- variants of a knowledge base (a scenario, a command-line option or a sweep asks for one) --


def with_termination(kb: KnowledgeBase, termination: str) -> KnowledgeBase:
    """The same knowledge base with another termination rule (a scenario may ask for the paper's)."""
    return kb if kb.termination == termination else replace(kb, termination=termination)


def with_choice(kb: KnowledgeBase, choose: str) -> KnowledgeBase:
    """The same knowledge base with another way of choosing recovery schemes."""
    return kb if kb.choose == choose else replace(kb, choose=choose)


def with_method(kb: KnowledgeBase, method: str) -> KnowledgeBase:
    """The same knowledge base handled by another method (``paper`` or ``sfxeh``)."""
    return kb if kb.method == method else replace(kb, method=method)

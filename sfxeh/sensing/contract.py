"""The sensor-module contract: what a sensor-module function is given and what it returns.

A knowledge base names a sensor-module function as ``module:function`` (``camera:intensity_challenge``).
A function takes one :class:`SensorQuery` (plain data: image arrays, range scans, scalar
readings, self-test outcomes, its parameters from the knowledge base) and returns a :class:`Finding` (challenges and
diagnostics), an :class:`Extraction` (feature extractors) or an :class:`Injection` (fault
injectors).  Sensor modules know nothing of experta, plans or the CLI.  A function declares the
knowledge-base keys it reads with :func:`accepts`, so that ``sfxeh check`` can check them, and a
function not written yet is marked :func:`not_written_yet`.

The data in a query is what the sensors sent (docs/reference/sensor-data.md): frames as the
camera sent them, ranges as the driver sent them with each reading's REP 117 validity beside
them (:class:`~sfxeh.fusion.validity.Validity`), and, for a sensor that declares one, its
history of earlier readings (:class:`~sfxeh.fusion.history.History`).  Both are importable from
here, as everything a sensor module needs is.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..fusion.history import History
from ..fusion.validity import RangeLimits, Validity, validity_of
from ..fusion.vocabulary import FINDINGS as VOCABULARY_FINDINGS


_log = logging.getLogger(__name__)

#: What a test can conclude.  For a diagnostic "confirmed" means the malfunction is confirmed; for
#: an environmental pre-condition challenge it means the environment changed (the pre-condition is
#: violated for ``Finding.sensors``).
FINDINGS = VOCABULARY_FINDINGS  # the outcomes a function may return (fusion.vocabulary)



@dataclass(frozen=True)
class SensorQuery:
    """What a sensor-module function is given (every field: docs/reference/sensor-data.md for
    the data, knowledge/README.md "What a function is given" for the rest; the handler's own
    query for a function: :func:`sfxeh.running.trial.query_for`).

    ``frames``, ``scans``, ``validity``, ``values`` and ``history`` hold the data of the sensors in
    ``sensors`` and ``uses`` only, every array read-only:

    - ``frames[camera]``: its frames oldest to newest, the current one last, as the camera sent
      them: ``uint8`` or ``uint16``, H x W gray or H x W x 3 BGR.
    - ``scans[sensor]``: an ``(n_scans, n_transducers)`` float64 array of metres, newest scan
      last, every reading as the driver sent it (NaN, ``+inf``, ``-inf`` and values outside the
      sensor's limits are kept, not clamped).
    - ``validity[sensor]``: beside every ``scans`` entry, a ``uint8`` array of its shape, one
      :class:`~sfxeh.fusion.validity.Validity` code per reading (REP 117): ``VALID`` 0,
      ``ERRONEOUS`` 1 (NaN), ``NO_RETURN`` 2 (``+inf``), ``TOO_CLOSE`` 3 (``-inf``),
      ``BELOW_MIN`` 4 and ``ABOVE_MAX`` 5 (outside the limits of the message, or of the sensor's
      ``range:`` in sensors.yaml).  Treat erroneous and out-of-limits readings as missing, not as
      far away.  A query built without it (an older caller) has the codes worked out from the
      values, NaN and the infinities only.
    - ``values[sensor]``: for a scalar sensor (sensors.yaml ``data: scalar``: a weight plate,
      a thermometer, one number per reading), a read-only 1-D float64 array of its readings,
      oldest to newest, the current one last, in the unit its driver sends (the knowledge
      base's to state).  A reading that is not finite (NaN, ``+inf``, ``-inf``) is invalid, as
      REP 117 has it for ranges: the driver had no reading; treat it as missing, never as a
      number.
    - ``history[sensor]``: for a sensor that declares ``history: N`` in sensors.yaml, a
      :class:`~sfxeh.fusion.history.History` of up to ``N`` earlier readings, oldest first
      (``ages`` in seconds before this cycle, and ``frames``, ``scans`` with their
      ``validity``, or ``values``); absent while it has none.  The current reading is never
      part of it.
    """

    #: The sensors the test is about (a diagnostic: one sensor; a challenge: every sensor of the
    #: plan in force that depends on the pre-condition).
    sensors: tuple[str, ...]
    #: Parameters from the knowledge base (for a challenge, ``expected`` per sensor).
    params: Mapping[str, Any] = field(default_factory=dict)
    #: Per camera: frames oldest to newest, the current frame last (read-only uint8 or uint16
    #: arrays, H x W gray or H x W x 3 BGR, as sent).
    frames: Mapping[str, Sequence[np.ndarray]] = field(default_factory=dict)
    #: Per range sensor: a read-only (n_scans, n_transducers) float64 array in metres, newest
    #: scan last, the readings as sent (NaN and infinities included).
    scans: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: On-board self-test outcomes ("pass" / "fail") where a sensor has one.
    selftest: Mapping[str, str] = field(default_factory=dict)
    #: Each sensor's bit in the robot's availability bitmask.
    bits: Mapping[str, int] = field(default_factory=dict)
    #: Each sensor's type.
    types: Mapping[str, str] = field(default_factory=dict)
    #: Sensors the test uses actively to corroborate (a challenge's ``uses``).
    uses: tuple[str, ...] = ()
    #: Per range sensor in ``scans``: the Validity codes (uint8) of its readings, same shape.
    validity: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: Per sensor that keeps a history and has one: its earlier readings.
    history: Mapping[str, History] = field(default_factory=dict)
    #: Per scalar sensor: a read-only 1-D float64 array of its readings, the current one last
    #: (a reading that is not finite is invalid).
    values: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        missing = [s for s, a in self.scans.items()
                   if isinstance(a, np.ndarray) and s not in self.validity]
        if missing:
            codes = dict(self.validity)
            for sensor in missing:
                try:
                    codes[sensor] = validity_of(self.scans[sensor])
                except (TypeError, ValueError):  # not numbers: the module says so itself
                    continue
            object.__setattr__(self, "validity", MappingProxyType(codes))


@dataclass(frozen=True)
class Finding:
    """A test's conclusion."""

    outcome: str
    #: Sensors the conclusion concerns: those violating the pre-condition, or those malfunctioning.
    sensors: tuple[str, ...] = ()
    #: Sensors whose data could not support any conclusion (a blank frame says nothing of the light).
    inconclusive: tuple[str, ...] = ()
    #: Measured values, for the trace (numbers, strings, small lists).
    evidence: Mapping[str, Any] = field(default_factory=dict)
    reason: str = ""

    def __post_init__(self) -> None:
        if self.outcome not in FINDINGS:
            raise ValueError(f"finding outcome {self.outcome!r} is not one of {FINDINGS}")


@dataclass(frozen=True)
class Extraction:
    """What a feature extractor computes from raw sensor data: a body of evidence's belief.

    ``belief`` is (support, against, dontknow); ``feature`` holds the measured feature values and
    ``mapping`` says, in words, how the feature became the belief (both go into the trace).
    """

    belief: tuple[float, float, float]
    feature: Mapping[str, Any] = field(default_factory=dict)
    mapping: str = ""


@dataclass(frozen=True)
class Injection:
    """What a fault injector returns: the world data of the sensors it concerns, transformed.

    ``frames`` per camera (a sequence of uint8 or uint16 arrays, oldest first, as
    ``SensorQuery.frames``), ``scans`` per range sensor (an (n_scans, n_transducers) array of
    metres; NaN, ``+inf`` and ``-inf`` as a driver reports failures, their validity then worked
    out against the sensor's ``range:``), ``values`` per scalar sensor (a 1-D array of readings,
    oldest first, as ``SensorQuery.values``; NaN for a reading the sensor did not give),
    ``selftest`` per sensor (``"pass"`` or ``"fail"``) and
    ``history`` per sensor that keeps one (a :class:`~sfxeh.fusion.history.History` of as many
    earlier readings as the query's, for a fault that shows over time); a sensor left out keeps
    its data as it was.  The boundary checks the form (:func:`checked`); the fault campaign
    checks that each sensor is one the injector was asked about and that its data keeps its
    shape (``sfxeh.running.injection``).
    """

    frames: Mapping[str, Sequence[np.ndarray]] = field(default_factory=dict)
    scans: Mapping[str, np.ndarray] = field(default_factory=dict)
    selftest: Mapping[str, str] = field(default_factory=dict)
    history: Mapping[str, History] = field(default_factory=dict)
    values: Mapping[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Reading:
    """What a topic transform makes of a robot log's reading (sensors.yaml ``topic:
    {transform: module:function}``): the sensor's ranges in metres, one per transducer.

    A transform returns the values themselves (a 1-D array or a list of numbers, or one
    (1, n) row), with REP 117's meanings (NaN erroneous, ``+inf`` no return, ``-inf`` too
    close); the boundary checks them into a read-only float64 array here, and their validity is
    worked out against the sensor's ``range:`` in sensors.yaml.
    """

    ranges: np.ndarray


def ramp_belief(
    value: float, low: float, high: float, max_support: float, max_against: float, confidence: float
) -> tuple[tuple[float, float, float], str]:
    """The feature -> belief mapping shared by the sensor modules' extractors: a piecewise-linear ramp.

    With ``mid = (low + high) / 2``: a feature at or above ``high`` gives support ``max_support``;
    at or below ``low`` against ``max_against``; between ``mid`` and ``high`` support rises linearly
    from 0, between ``low`` and ``mid`` against falls linearly to 0, so a feature near ``mid`` (the
    data cannot tell) is all dontknow.  Then the data-quality ``confidence`` in [0, 1] scales
    support and against, and the mass it takes goes to dontknow: poor data never invents support
    or against.  Returns ((support, against, dontknow), the same in words with the numbers).
    """
    mid = (low + high) / 2
    if value >= mid:
        support, against = max_support * min(1.0, (value - mid) / (high - mid)), 0.0
    else:
        support, against = 0.0, max_against * min(1.0, (mid - value) / (mid - low))
    support, against = round(support * confidence, 4), round(against * confidence, 4)
    belief = (support, against, round(1.0 - support - against, 4))
    words = (
        f"ramp: against {max_against:g} at <= {low:g}, support {max_support:g} at >= {high:g}, "
        f"all dontknow at {mid:g}; confidence {confidence:.2f} -> "
        f"({belief[0]:.2f}, {belief[1]:.2f}, {belief[2]:.2f})"
    )
    return belief, words


def unit_ramp(value: float, zero: float, one: float) -> float:
    """0 at or below ``zero``, 1 at or above ``one``, linear between."""
    if one <= zero:
        return 1.0 if value >= one else 0.0
    return min(1.0, max(0.0, (value - zero) / (one - zero)))


SensorFunction = Callable[[SensorQuery], Finding]
ExtractorFunction = Callable[[SensorQuery], Extraction]


# -- what a function reads from the knowledge base: declared, so that ``sfxeh check`` can check it --

_KINDS: dict[Any, str] = {float: "a number", int: "an integer", bool: "true or false",
                          str: "a string", list: "a list", dict: "a mapping", None: "null"}


@dataclass(frozen=True)
class Key:
    """One key a sensor-module function reads: the kinds of value it takes, and whether the
    knowledge base must give it (a key with a default in the function is optional)."""

    kinds: tuple[Any, ...]
    required: bool = False

    def fits(self, value: object) -> bool:
        for kind in self.kinds:
            if kind is None and value is None:
                return True
            if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
                return True
            if kind is int and isinstance(value, int) and not isinstance(value, bool):
                return True
            if kind in (bool, str, list, dict) and isinstance(value, kind):
                return True
        return False

    def described(self) -> str:
        return " or ".join(_KINDS[kind] for kind in self.kinds)


def _key(spec: object, where: str) -> Key:
    if isinstance(spec, Key):
        return spec
    kinds = spec if isinstance(spec, tuple) else (spec,)
    kinds = tuple(None if kind is type(None) else kind for kind in kinds)
    unknown = [kind for kind in kinds if kind not in _KINDS]
    if not kinds or unknown:
        raise TypeError(f"accepts: {where} must be one of float, int, bool, str, list, dict, "
                        f"None (or a tuple of them, or required(...)), got {spec!r}")
    return Key(kinds)


def required(*kinds: Any) -> Key:
    """A key the knowledge base must give: ``expected={"min": required(float)}``."""
    return replace(_key(kinds if len(kinds) != 1 else kinds[0], "required(...)"), required=True)


@dataclass(frozen=True)
class Accepts:
    """The keys a function reads: of ``params`` (its ``query.params``, beside a challenge's
    ``expected``), and of each sensor's entry under a pre-condition's ``expected`` (a mapping of
    keys, or one Key for the whole value).  None: not declared, not checked."""

    params: Mapping[str, Key] | None = None
    expected: Mapping[str, Key] | Key | None = None


def _schema(table: object, where: str) -> Mapping[str, Key] | None:
    if table is None:
        return None
    if not isinstance(table, Mapping) or not all(isinstance(k, str) for k in table):
        raise TypeError(f"accepts: {where} must map key names to kinds, got {table!r}")
    return MappingProxyType({k: _key(v, f"{where}[{k!r}]") for k, v in table.items()})


def accepts(params: Mapping[str, Any] | None = None,
            expected: Mapping[str, Any] | Any = None) -> Callable[[Callable[..., Any]], Any]:
    """Declare the keys a challenge, diagnostic or extractor reads, for ``sfxeh check``::

        @accepts(params={"min_std": float}, expected={"min": required(float)})
        def intensity_challenge(query): ...

    A kind is ``float`` (any number), ``int``, ``bool``, ``str``, ``list``, ``dict`` or ``None``,
    or a tuple of them; ``required(...)`` marks a key the knowledge base must give.  ``check``
    then reports, at their lines, keys the function does not read (with a did-you-mean), required
    keys left out and values of another kind.  The function itself is returned unchanged.
    """
    expected_schema: Mapping[str, Key] | Key | None
    if expected is None or isinstance(expected, Mapping):
        expected_schema = _schema(expected, "expected")
    else:
        expected_schema = _key(expected, "expected")
    schema = Accepts(_schema(params, "params"), expected_schema)

    def mark(function: Callable[..., Any]) -> Any:
        function.__sfxeh_accepts__ = schema  # type: ignore[attr-defined]
        return function

    return mark


def accepted(function: object) -> Accepts | None:
    """What ``function`` declared with :func:`accepts`, or None."""
    schema = getattr(function, "__sfxeh_accepts__", None)
    return schema if isinstance(schema, Accepts) else None




# -- stubs: functions not written yet ------------------------------------------------------------


class NotWrittenYet(Exception):
    """A stub (``@not_written_yet``, as ``sfxeh new`` writes them) was called."""


_STUB = "__sfxeh_not_written_yet__"


def not_written_yet(function: Callable[[SensorQuery], Any]) -> Callable[[SensorQuery], Any]:
    """Mark a sensor-module function as a stub: calling it raises :class:`NotWrittenYet` (an
    ``error`` outcome, saying where to write it: its file relative to the working folder when
    within it) and ``sfxeh check`` warns where the knowledge
    base names it.  Write the function's body, then remove the decorator."""
    code = getattr(function, "__code__", None)
    where = f"{code.co_filename}:{code.co_firstlineno}" if code is not None else "its module"
    name = getattr(function, "__name__", "?")

    @functools.wraps(function)
    def stub(query: SensorQuery) -> Any:
        raise NotWrittenYet(f"{name} is not written yet: write it in {_relative(where)} and "
                            "remove @not_written_yet")

    setattr(stub, _STUB, where)
    return stub


def _relative(where: str, root: Path | None = None) -> str:
    """``file:line`` with the file relative to ``root`` (default: the working folder) when it
    lies within it, else as it is."""
    file, colon, line = where.rpartition(":")
    try:
        base = Path(root) if root is not None else Path.cwd()
        return f"{Path(file).resolve().relative_to(base.resolve())}{colon}{line}"
    except (OSError, ValueError):
        return where  # a shipped module outside it (or no working folder): its full path


def stub_note(function: object, root: Path | None = None) -> str | None:
    """What ``sfxeh check`` says of a function marked ``@not_written_yet``; None for others.
    The stub's file is named relative to ``root`` (a knowledge base's folder) when within it."""
    where = getattr(function, _STUB, None)
    if not isinstance(where, str):
        return None
    if root is not None:
        where = _relative(where, root)
    return (f"is not written yet (@not_written_yet at {where}): write it and remove the "
            "decorator; until then it ends in an error")

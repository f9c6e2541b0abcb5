"""The one narrow interface between the handler and the Python sensor modules in ``sensors/``.

A knowledge base names a sensor-module function as ``module:function`` (``camera:intensity_challenge``).
The module is a file ``module.py`` found in a sensor-module root: the knowledge base's own
``sensors/`` folder (``<knowledge base>/sensors/``, next to its YAML files) first, then the
project's ``sensors/``.  Nothing else resolves: no dotted paths,
no packages, so a knowledge base cannot make us import ``os`` or ``builtins``.

A function takes one :class:`SensorQuery` (plain data: image arrays, range scans, self-test
outcomes, its parameters from the knowledge base) and returns a :class:`Finding`.  Sensor modules
know nothing of experta, plans or the CLI.
"""

from __future__ import annotations

import importlib.util
import inspect
import queue
import re
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

#: What a test can conclude.  For a diagnostic "confirmed" means the malfunction is confirmed; for
#: an environmental pre-condition challenge it means the environment changed (the pre-condition is
#: violated for ``Finding.sensors``).
FINDINGS = ("confirmed", "denied", "inconclusive", "error")

_REFERENCE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*):([A-Za-z_][A-Za-z0-9_]*)$")


@dataclass(frozen=True)
class SensorQuery:
    """What a sensor-module function is given."""

    #: The sensors the test is about (a diagnostic: one sensor; a challenge: every sensor of the
    #: plan in force that depends on the pre-condition).
    sensors: tuple[str, ...]
    #: Parameters from the knowledge base (for a challenge, ``expected`` per sensor).
    params: Mapping[str, Any] = field(default_factory=dict)
    #: Per camera: frames oldest to newest, the current frame last (uint8 arrays, gray or BGR).
    frames: Mapping[str, Sequence[np.ndarray]] = field(default_factory=dict)
    #: Per range sensor: an (n_scans, n_transducers) float array in metres, newest scan last.
    scans: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: On-board self-test outcomes ("pass" / "fail") where a sensor has one.
    selftest: Mapping[str, str] = field(default_factory=dict)
    #: Each sensor's bit in the robot's availability bitmask.
    bits: Mapping[str, int] = field(default_factory=dict)
    #: Each sensor's type.
    types: Mapping[str, str] = field(default_factory=dict)
    #: Sensors the test uses actively to corroborate (a challenge's ``uses``).
    uses: tuple[str, ...] = ()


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


class UnresolvedReference(Exception):
    """A function reference does not resolve; the knowledge loader turns it into a Problem."""


_modules: dict[Path, tuple[int, ModuleType]] = {}
_lock = threading.Lock()


def builtin_sensor_root() -> Path:
    from .resources import builtin_root

    return builtin_root() / "sensors"


def sensor_roots(knowledge_dir: Path) -> tuple[Path, ...]:
    """The sensor-module roots for a knowledge base: its own ``sensors/`` then the project's."""
    roots = []
    local = (knowledge_dir / "sensors").resolve()
    if local.is_dir():
        roots.append(local)
    builtin = builtin_sensor_root().resolve()
    if builtin not in roots and builtin.is_dir():
        roots.append(builtin)
    return tuple(roots)


def _load_module(path: Path) -> ModuleType:
    """Import a sensor module from its file; re-imported when the file changes on disk."""
    stamp = path.stat().st_mtime_ns
    with _lock:
        cached = _modules.get(path)
        if cached is not None and cached[0] == stamp:
            return cached[1]
        name = f"sfxeh_sensors_{abs(hash(str(path.parent))):x}_{path.stem}"
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise UnresolvedReference(f"cannot load sensor module {path}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # dataclasses in the module need it registered while it runs
        try:
            spec.loader.exec_module(module)
        except (Exception, SystemExit) as exc:  # a module calling sys.exit() must not stop us
            sys.modules.pop(name, None)
            raise UnresolvedReference(
                f"sensor module {path} failed to import: {type(exc).__name__}: {exc}"
            ) from exc
        _modules[path] = (stamp, module)
        return module


def resolve(reference: object, roots: Sequence[Path], expected: type | None = None
            ) -> SensorFunction:
    """The function a ``module:function`` reference names, checked for the one-argument signature
    and, when ``expected`` is given and the function annotates its return type with one of the
    two result classes (``Finding``, ``Extraction``), for returning the right one: an extractor
    named where a diagnostic belongs would otherwise only show as an error at run time."""
    if not isinstance(reference, str):
        raise UnresolvedReference(f"function reference must be a string 'module:function', got {reference!r}")
    match = _REFERENCE.match(reference)
    if not match:
        raise UnresolvedReference(
            f"function reference {reference!r} is not 'module:function' naming a module in a "
            "sensor-module root (dotted paths and packages are not allowed)"
        )
    module_name, function_name = match.groups()
    if function_name.startswith("_"):
        raise UnresolvedReference(
            f"function reference {reference!r} names a private helper; only public functions "
            "of a sensor module can be referenced")
    for root in roots:
        path = root / f"{module_name}.py"
        if path.is_file():
            break
    else:
        where = ", ".join(str(r) for r in roots) or "(no sensor-module root)"
        raise UnresolvedReference(
            f"function reference {reference!r}: no sensor module {module_name}.py in {where}"
        )
    module = _load_module(path.resolve())
    function = getattr(module, function_name, None)
    if function is None or not inspect.isfunction(function) or function.__module__ != module.__name__:
        raise UnresolvedReference(
            f"function reference {reference!r}: {path} defines no function {function_name!r}"
        )
    try:
        signature = inspect.signature(function)
        signature.bind(object())
    except TypeError:
        raise UnresolvedReference(
            f"function reference {reference!r}: {function_name}{inspect.signature(function)} must "
            "take exactly one argument (a SensorQuery)"
        ) from None
    if expected is not None:
        declared = _declared_result(function)
        if declared is not None and declared != expected.__name__:
            role = "a feature extractor" if expected is Extraction else "a test"
            raise UnresolvedReference(
                f"function reference {reference!r}: {function_name} is declared to return "
                f"{declared}, but {role} must return a{'n' if expected.__name__[0] in 'AEIOU' else ''} "
                f"{expected.__name__}")
    return function


def _declared_result(function: Callable[..., Any]) -> str | None:
    """``"Finding"`` or ``"Extraction"`` if that is the function's return annotation, else None
    (the annotation is read as written, not evaluated: a module may postpone annotations)."""
    annotation = getattr(function, "__annotations__", {}).get("return")
    name = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", None)
    if not isinstance(name, str):
        return None
    name = name.rsplit(".", 1)[-1].strip()
    return name if name in ("Finding", "Extraction") else None


def call(function: Callable[[SensorQuery], Any], query: SensorQuery,
         expected: type = Finding) -> Any:
    """Run a sensor-module function; anything it does wrong becomes an ``error`` finding.

    ``expected`` is what the function must return (a Finding for tests, an Extraction for
    feature extractors).
    """
    try:
        result = function(query)
    except (Exception, SystemExit) as exc:  # a sensor module must never crash the handler
        return Finding("error", reason=f"{type(exc).__name__}: {exc}")
    if not isinstance(result, expected):
        return Finding("error", reason=f"returned {type(result).__name__}, not "
                                       f"a{'n' if expected.__name__[0] in 'AEIOU' else ''} "
                                       f"{expected.__name__}")
    return result


__all__ = ["FINDINGS", "Extraction", "ExtractorFunction", "Finding", "SensorFunction", "ramp_belief", "unit_ramp", "SensorQuery", "call", "resolve", "sensor_roots"]


class Runner:
    """Runs sensor-module functions off the handler's thread so a budget can be enforced.

    A daemon thread takes jobs from a queue.  A function that overruns is abandoned (Python threads
    cannot be killed) together with its thread, and a fresh thread takes the next tests, so one
    hung test can neither starve the others nor hang the handler.  Daemon threads are not joined
    at interpreter exit (``concurrent.futures`` workers are), so a hung test cannot hang the
    process's exit either.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._inbox: queue.SimpleQueue[Any] = self._start()

    @staticmethod
    def _start() -> "queue.SimpleQueue[Any]":
        inbox: queue.SimpleQueue[Any] = queue.SimpleQueue()

        def loop() -> None:
            while True:
                job = inbox.get()
                if job is None:
                    return
                function, query, expected, reply = job
                reply.put(call(function, query, expected))

        threading.Thread(target=loop, name="sfxeh-test", daemon=True).start()
        return inbox

    def close(self) -> None:
        """Let the runner's thread end once it is idle."""
        with self._lock:
            self._inbox.put(None)

    def run(self, function: Callable[[SensorQuery], Any], query: SensorQuery,
            budget: float | None, expected: type = Finding) -> tuple[Any, bool]:
        """Run a test within ``budget`` seconds: (finding, timed_out); no budget runs it inline."""
        if budget is None:
            return call(function, query, expected), False
        reply: queue.SimpleQueue[Any] = queue.SimpleQueue()
        with self._lock:
            inbox = self._inbox
        inbox.put((function, query, expected, reply))
        try:
            return reply.get(timeout=max(budget, 0.0)), False
        except queue.Empty:
            with self._lock:
                if self._inbox is inbox:
                    inbox.put(None)  # the stuck thread exits if it ever returns
                    self._inbox = self._start()
            return None, True


__all__ += ["Runner"]

"""The one narrow interface between the handler and the Python sensor modules in ``sensors/``.

A knowledge base names a sensor-module function as ``module:function`` (``camera:intensity_challenge``).
The module is a file ``module.py`` found in a sensor-module root: the knowledge base's own
``sensors/`` folder (``<knowledge base>/sensors/``, next to its YAML files) first, then the
project's ``sensors/``.  Nothing else resolves: no dotted paths,
no packages, so a knowledge base cannot make us import ``os`` or ``builtins``.

A function takes one :class:`SensorQuery` (plain data: image arrays, range scans, self-test
outcomes, its parameters from the knowledge base) and returns a :class:`Finding`.  Sensor modules
know nothing of experta, plans or the CLI.

Sensor modules are other people's code, so this boundary holds them to it: the data they get is
read-only (the world's arrays, see ``sfxeh.fusion.world``; the knowledge base's parameters); what they
return is :func:`checked` (a malformed result is an ``error`` outcome naming the field, numpy
scalars become plain numbers); whatever they raise, ``BaseException`` included, is an ``error``
outcome; their prints go to stderr and a working directory they change is set back; and budgets
are enforced from outside the call.  Where the call runs is the one setting :func:`isolation`
(``thread``: :class:`Runner`, the default, chosen by measurement; ``process``:
:class:`sfxeh.sensing.worker.ProcessRunner`); :func:`new_runner` makes the runner it says.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import inspect
import logging
import math
import os
import queue
import re
import sys
import threading
import time
from collections import abc
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType, ModuleType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..common.errors import InputError

_log = logging.getLogger(__name__)

#: What a test can conclude.  For a diagnostic "confirmed" means the malfunction is confirmed; for
#: an environmental pre-condition challenge it means the environment changed (the pre-condition is
#: violated for ``Finding.sensors``).
FINDINGS = ("confirmed", "denied", "inconclusive", "error")

_REFERENCE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*):([A-Za-z_][A-Za-z0-9_]*)$")


@dataclass(frozen=True)
class SensorQuery:
    """What a sensor-module function is given (every field: knowledge/README.md, "What a
    function is given"; the handler's own query for a function: :func:`sfxeh.running.trial.query_for`)."""

    #: The sensors the test is about (a diagnostic: one sensor; a challenge: every sensor of the
    #: plan in force that depends on the pre-condition).
    sensors: tuple[str, ...]
    #: Parameters from the knowledge base (for a challenge, ``expected`` per sensor).
    params: Mapping[str, Any] = field(default_factory=dict)
    #: Per camera: frames oldest to newest, the current frame last (read-only uint8 arrays,
    #: H x W gray or H x W x 3 BGR); only the sensors in ``sensors`` and ``uses`` with frames.
    frames: Mapping[str, Sequence[np.ndarray]] = field(default_factory=dict)
    #: Per range sensor: a read-only (n_scans, n_transducers) float64 array in metres, newest
    #: scan last; only the sensors in ``sensors`` and ``uses`` with scans.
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


@dataclass(frozen=True)
class Injection:
    """What a fault injector returns: the world data of the sensors it concerns, transformed.

    ``frames`` per camera (a sequence of uint8 arrays, oldest first, as ``SensorQuery.frames``),
    ``scans`` per range sensor (an (n_scans, n_transducers) array of metres) and ``selftest``
    per sensor (``"pass"`` or ``"fail"``); a sensor left out keeps its data as it was.  The
    boundary checks the form (:func:`checked`); the fault campaign checks that each sensor is one
    the injector was asked about and that its data keeps its shape (``sfxeh.running.injection``).
    """

    frames: Mapping[str, Sequence[np.ndarray]] = field(default_factory=dict)
    scans: Mapping[str, np.ndarray] = field(default_factory=dict)
    selftest: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Reading:
    """What a topic transform makes of a robot log's reading (sensors.yaml ``topic:
    {transform: module:function}``): the sensor's ranges in metres, one per transducer.

    A transform returns the values themselves (a 1-D array or a list of numbers, or one
    (1, n) row); the boundary checks them into a read-only float64 array here.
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



class UnresolvedReference(Exception):
    """A function reference does not resolve; the knowledge loader turns it into a Problem."""


_modules: dict[Path, ModuleType] = {}
#: Per package of sensor modules: the stamp of its folders when its modules were imported, and
#: its hash (what a worker-process request carries, :func:`module_stamp`).
_stamps: dict[str, Any] = {}
_stamp_hashes: dict[str, int] = {}
_lock = threading.RLock()  # re-entrant: a module's import of a shipped sibling loads that one

#: Every sensor module is imported as ``<package>.<stem>``, the package standing for its folder.
_PREFIX = "sfxeh_sensors_"


def builtin_sensor_root() -> Path:
    from ..common.resources import builtin_root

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


# -- sensor modules as packages of their folder: ``from . import helper`` -----------------------


def _package_name(folder: Path) -> str:
    digest = hashlib.sha256(str(folder).encode("utf-8", "surrogateescape")).hexdigest()[:16]
    return f"{_PREFIX}{digest}"


def _package_folders(folder: Path) -> tuple[Path, ...]:
    """Where ``from . import NAME`` in a module of ``folder`` looks: the folder itself, then the
    project's ``sensors/`` (the order references resolve in; a local module shadows a shipped
    one).  A module of the project's ``sensors/`` sees only its own folder."""
    builtin = builtin_sensor_root().resolve()
    return (folder,) if folder == builtin or not builtin.is_dir() else (folder, builtin)


def _package(folder: Path) -> ModuleType:
    """The package standing for a folder of sensor modules (registered in ``sys.modules``).

    Its ``__path__`` is empty, so Python's own path finder finds nothing in it: only
    :class:`_SiblingFinder` answers for its submodules, and only with a ``NAME.py`` of its
    folders, never a subfolder, an extension module or anything on ``sys.path``."""
    name = _package_name(folder)
    package = sys.modules.get(name)
    if package is None or getattr(package, "_sfxeh_folders", None) is None:
        package = ModuleType(name, f"the sensor modules of {folder}")
        package.__path__ = []  # a package, searched by nobody but _SiblingFinder
        package.__package__ = name
        package._sfxeh_folders = _package_folders(folder)  # type: ignore[attr-defined]
        sys.modules[name] = package
    return package


def _stamp(folders: Sequence[Path]) -> tuple[tuple[str, int, int], ...]:
    """The ``*.py`` files of the folders with their times and sizes: a module is imported again
    when it or any sibling it may have imported changed on disk."""
    entries = []
    for folder in folders:
        try:
            with os.scandir(folder) as found:
                for entry in found:
                    if entry.name.endswith(".py"):
                        info = entry.stat()
                        entries.append((entry.path, info.st_mtime_ns, info.st_size))
        except OSError:
            entries.append((str(folder), -1, -1))
    return tuple(sorted(entries))


class _AliasLoader(importlib.abc.Loader):
    """Gives a shipped sibling imported from a knowledge base's module as that shipped module
    itself, not a second copy of it."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        return _load_module(self.path)

    def exec_module(self, module: ModuleType) -> None:
        """Already run by :func:`_load_module`."""


class _SiblingFinder(importlib.abc.MetaPathFinder):
    """Finds ``<package>.NAME`` for the packages of :func:`_package`: ``NAME.py`` in its folders."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if not fullname.startswith(_PREFIX) or "." not in fullname:
            return None
        package_name, _, stem = fullname.partition(".")
        package = sys.modules.get(package_name)
        folders = getattr(package, "_sfxeh_folders", None)
        if folders is None:
            return None
        if "." in stem or not stem.isidentifier():
            raise ImportError(f"sensor modules import only sibling modules (from . import "
                              f"NAME), not {stem!r}", name=fullname)
        for folder in folders:
            candidate = folder / f"{stem}.py"
            if candidate.is_file():
                if folder != folders[0]:  # a shipped module: the one the project's package holds
                    return importlib.util.spec_from_loader(fullname, _AliasLoader(candidate))
                return importlib.util.spec_from_file_location(fullname, candidate)
        raise ImportError(f"no sensor module {stem}.py in {', '.join(map(str, folders))} (a "
                          "sensor module imports only its siblings there: from . import NAME)",
                          name=fullname)


_finder = _SiblingFinder()
if not any(isinstance(f, _SiblingFinder) for f in sys.meta_path):
    sys.meta_path.insert(0, _finder)


def _load_module(path: Path) -> ModuleType:
    """Import a sensor module from its file as ``<package of its folder>.<stem>``, so that it can
    import its siblings (``from . import helper``); imported again when it or a sibling changes
    on disk (each file is then run again, helpers included)."""
    path = Path(path)
    folder = path.parent
    with _lock:
        package = _package(folder)
        prefix = package.__name__ + "."
        stamp = _stamp(package._sfxeh_folders)  # type: ignore[attr-defined]
        if _stamps.get(package.__name__) != stamp:  # a module of it changed: all run again
            for name in [n for n in sys.modules if n.startswith(prefix)]:
                del sys.modules[name]
            for known in [p for p in _modules if p.parent == folder]:
                del _modules[known]
            _stamps[package.__name__] = stamp
            _stamp_hashes[package.__name__] = hash(stamp)
        cached = _modules.get(path)
        if cached is not None:
            return cached
        name = prefix + path.stem
        try:
            module = importlib.import_module(name)
        except (Exception, SystemExit) as exc:  # a module calling sys.exit() must not stop us
            sys.modules.pop(name, None)
            raise UnresolvedReference(
                f"sensor module {path} failed to import: {type(exc).__name__}: {exc}"
            ) from exc
        _modules[path] = module
        return module


_NO_STAMP = hash(None)


def module_stamp(module: ModuleType) -> Any:
    """The stamp of the folders a sensor module was imported from (it changes when the module or
    a sibling changes on disk); a worker process keys what it has loaded by it."""
    # short: it travels with every request; hashed once per import, not per request
    return _stamp_hashes.get(module.__package__ or "", _NO_STAMP)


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
            role = {"Extraction": "a feature extractor", "Injection": "a fault injector"}.get(
                expected.__name__, "a test")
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
    return name if name in ("Finding", "Extraction", "Injection") else None



# -- stubs: functions not written yet ------------------------------------------------------------


class NotWrittenYet(Exception):
    """A stub (``@not_written_yet``, as ``sfxeh new`` writes them) was called."""


_STUB = "__sfxeh_not_written_yet__"


def not_written_yet(function: Callable[[SensorQuery], Any]) -> Callable[[SensorQuery], Any]:
    """Mark a sensor-module function as a stub: calling it raises :class:`NotWrittenYet` (an
    ``error`` outcome, saying where to write it) and ``sfxeh check`` warns where the knowledge
    base names it.  Write the function's body, then remove the decorator."""
    code = getattr(function, "__code__", None)
    where = f"{code.co_filename}:{code.co_firstlineno}" if code is not None else "its module"
    name = getattr(function, "__name__", "?")

    @functools.wraps(function)
    def stub(query: SensorQuery) -> Any:
        raise NotWrittenYet(f"{name} is not written yet: write it in {where} and remove "
                            "@not_written_yet")

    setattr(stub, _STUB, where)
    return stub


def stub_note(function: object) -> str | None:
    """What ``sfxeh check`` says of a function marked ``@not_written_yet``; None for others."""
    where = getattr(function, _STUB, None)
    if not isinstance(where, str):
        return None
    return (f"is not written yet (@not_written_yet at {where}): write it and remove the "
            "decorator; until then it ends in an error")


# -- what a function returns, checked at the boundary ----------------------------------------------

#: Bounds on what a finding or an extraction may carry into the trace: values in all (numbers,
#: strings, lists and mappings counted one each), nesting depth, characters per string.
MAX_VALUES = 2000
MAX_DEPTH = 16
MAX_TEXT = 10_000
#: ... and characters in all the strings of one result's evidence (or features).
MAX_TOTAL_TEXT = 100_000


class InvalidResult(Exception):
    """What a sensor-module function returned is not a well-formed Finding or Extraction."""


def _an(name: str) -> str:
    return f"a{'n' if name[0] in 'AEIOU' else ''} {name}"


def _text(value: object, where: str) -> str:
    if not isinstance(value, str):
        raise InvalidResult(f"{where} is {type(value).__name__}, not a string")
    value = "" + value  # a str subclass becomes a plain str
    if len(value) > MAX_TEXT:
        raise InvalidResult(f"{where} has {len(value)} characters (at most {MAX_TEXT})")
    return value


def _names(value: object, where: str) -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, (tuple, list)):
        raise InvalidResult(f"{where} is {type(value).__name__}, not a tuple of sensor names")
    if len(value) > MAX_VALUES:
        raise InvalidResult(f"{where} has {len(value)} entries (at most {MAX_VALUES})")
    return tuple(_text(v, f"{where}[{i}]") for i, v in enumerate(value))


def _number(value: object, where: str) -> float:
    """A finite real number as a plain float (numpy scalars included)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                      np.floating)):
        raise InvalidResult(f"{where} is {type(value).__name__}, not a number")
    number = float(value)
    if not math.isfinite(number):
        raise InvalidResult(f"{where} is {number}, not a finite number")
    return number


def _at(path: tuple[Any, ...]) -> str:
    """``evidence['mean'][0]`` for the path ("evidence", "mean", 0), made only for a message."""
    return str(path[0]) + "".join(f"[{k!r:.80}]" for k in path[1:])


class _Plain:
    """Converts a value to JSON-shaped plain data, counting what it has converted.

    The common shapes (dicts, lists, plain numbers and strings) are recognised by their exact
    type first; the path to a value is put into words only when something is wrong with it.
    """

    def __init__(self) -> None:
        self.count = 0
        self.chars = 0

    def value(self, value: object, path: tuple[Any, ...], depth: int) -> Any:
        self.count += 1
        if self.count > MAX_VALUES:
            raise InvalidResult(f"{_at(path)}: more than {MAX_VALUES} values in all")
        kind = type(value)
        if kind is float:
            if not math.isfinite(value):  # type: ignore[arg-type]
                raise InvalidResult(f"{_at(path)} is {value}, not a finite number")
            return value
        if value is None or kind is int or kind is bool:
            return value
        if kind is str:
            self.chars += len(value)  # type: ignore[arg-type]
            if len(value) > MAX_TEXT or self.chars > MAX_TOTAL_TEXT:  # type: ignore[arg-type]
                raise InvalidResult(f"{_at(path)} has {len(value)} characters "  # type: ignore[arg-type]
                                    f"(at most {MAX_TEXT}, {MAX_TOTAL_TEXT} in all)")
            return value
        if kind is dict or kind is list or kind is tuple or isinstance(value, (abc.Mapping, list,
                                                                                tuple)):
            if depth >= MAX_DEPTH:
                raise InvalidResult(f"{_at(path)} is nested deeper than {MAX_DEPTH} levels (or "
                                    "refers to itself)")
            if kind is not list and kind is not tuple and not isinstance(value, (list, tuple)):
                return self.mapping(value, path, depth + 1)
            if len(value) > MAX_VALUES:  # type: ignore[arg-type]
                raise InvalidResult(f"{_at(path)} has {len(value)} entries "  # type: ignore[arg-type]
                                    f"(at most {MAX_VALUES})")
            return [self.value(v, path + (i,), depth + 1)
                    for i, v in enumerate(value)]  # type: ignore[arg-type]
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        if isinstance(value, (float, np.floating)):
            return _number(value, _at(path))
        if isinstance(value, (int, np.integer)):
            return int(value)
        if isinstance(value, str):
            return self.value("" + value, path, depth)
        if isinstance(value, np.ndarray):
            raise InvalidResult(f"{_at(path)} is a numpy array; give a number or a list "
                                "(array.tolist())")
        raise InvalidResult(f"{_at(path)} is {kind.__name__}; allowed are numbers, strings, "
                            "booleans, None, lists and mappings with string keys")

    def mapping(self, value: object, path: tuple[Any, ...], depth: int = 0) -> dict[str, Any]:
        if type(value) is not dict and not isinstance(value, abc.Mapping):
            raise InvalidResult(f"{_at(path)} is {type(value).__name__}, not a mapping")
        if len(value) > MAX_VALUES:
            raise InvalidResult(f"{_at(path)} has {len(value)} entries (at most {MAX_VALUES})")
        out = {}
        for key, item in value.items():
            if type(key) is not str:
                if not isinstance(key, str):
                    raise InvalidResult(f"{_at(path)} has the key {key!r:.80}, not a string")
                key = "" + key
            out[key] = self.value(item, path + (key,), depth)
        return out


#: Ranges a topic transform may return (a laser scan has some thousand beams at most).
MAX_RANGES = 100_000


def _reading(result: object) -> Reading:
    """A transform's ranges as a :class:`Reading`: finite numbers of at least 0, one row."""
    value = result.ranges if isinstance(result, Reading) else result
    if isinstance(value, (str, bytes, abc.Mapping)) or not isinstance(value, (np.ndarray, list,
                                                                              tuple)):
        raise InvalidResult(f"returned {type(value).__name__}, not ranges (an array or a list "
                            "of numbers)")
    try:
        ranges = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidResult(f"returned ranges that are not numbers: {exc}") from None
    if ranges.ndim == 2 and ranges.shape[0] == 1:
        ranges = ranges[0]
    if ranges.ndim != 1 or ranges.size == 0 or ranges.size > MAX_RANGES:
        raise InvalidResult(f"returned ranges of shape {ranges.shape}, not one range per "
                            f"transducer (a non-empty (n,) array, n at most {MAX_RANGES})")
    bad = np.flatnonzero(~np.isfinite(ranges) | (ranges < 0))
    if bad.size:
        raise InvalidResult(f"ranges[{bad[0]}] is {ranges[bad[0]]}, not a finite range of at "
                            f"least 0 m ({bad.size} such value(s))")
    ranges.flags.writeable = False
    return Reading(ranges)


def checked(result: object, expected: type = Finding) -> Any:
    """``result`` as a fresh, well-formed ``expected`` (Finding, Extraction or Reading) of plain
    values.

    numpy scalars become plain numbers and tuples in evidence and features become lists (the
    trace is JSON-shaped); anything else out of shape raises :class:`InvalidResult` saying which
    field is wrong and how.
    """
    if expected is Reading:
        return _reading(result)
    if not isinstance(result, expected):
        raise InvalidResult(f"returned {type(result).__name__}, not {_an(expected.__name__)}")
    if expected is Injection:
        return _checked_injection(result)
    return _from_fields(expected, lambda name: getattr(result, name))


#: The most frames an injector may return for one camera (a campaign keeps them in memory).
MAX_INJECTED_FRAMES = 64


def _checked_injection(result: Injection) -> Injection:
    """An :class:`Injection` of fresh read-only arrays: frames non-empty sequences of 2-D or
    H x W x 3 uint8 arrays, scans 2-D finite non-negative numbers, self-tests pass or fail."""
    out: dict[str, dict[str, Any]] = {"frames": {}, "scans": {}, "selftest": {}}
    for name in out:
        table = getattr(result, name)
        if not isinstance(table, Mapping):
            raise InvalidResult(f"{name} is {type(table).__name__}, not a mapping of sensor ids")
        for sensor, value in table.items():
            if not isinstance(sensor, str):
                raise InvalidResult(f"{name} has the key {sensor!r:.80}, not a sensor id")
            where = f"{name}[{sensor!r}]"
            if name == "frames":
                out[name][sensor] = _injected_frames(value, where)
            elif name == "scans":
                out[name][sensor] = _injected_scans(value, where)
            elif value not in ("pass", "fail") or not isinstance(value, str):
                raise InvalidResult(f"{where} is {value!r:.80}, not 'pass' or 'fail'")
            else:
                out[name][sensor] = "" + value
    return Injection(MappingProxyType(out["frames"]), MappingProxyType(out["scans"]),
                     MappingProxyType(out["selftest"]))


def _frozen_copy(array: np.ndarray) -> np.ndarray:
    copy = np.array(array, copy=True, order="C")
    copy.flags.writeable = False
    return copy


def _injected_frames(value: object, where: str) -> tuple[np.ndarray, ...]:
    if isinstance(value, np.ndarray) or not isinstance(value, (list, tuple)) or not value:
        raise InvalidResult(f"{where} is {type(value).__name__}, not a non-empty list of frames "
                            "(one array is refused: a colour frame and a stack of gray ones look "
                            "alike)")
    if len(value) > MAX_INJECTED_FRAMES:
        raise InvalidResult(f"{where} has {len(value)} frames (at most {MAX_INJECTED_FRAMES})")
    frames = []
    for index, frame in enumerate(value):
        if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8:
            kind = frame.dtype if isinstance(frame, np.ndarray) else type(frame).__name__
            raise InvalidResult(f"{where}[{index}] is {kind}, not a uint8 image array")
        if not (frame.ndim == 2 or frame.ndim == 3 and frame.shape[2] == 3) or frame.size == 0:
            raise InvalidResult(f"{where}[{index}] has shape {frame.shape}, not H x W (gray) or "
                                "H x W x 3 (BGR)")
        frames.append(_frozen_copy(frame))
    return tuple(frames)


def _injected_scans(value: object, where: str) -> np.ndarray:
    if not isinstance(value, np.ndarray) or value.ndim != 2 or value.size == 0 \
            or value.dtype.kind not in "iuf":
        shape = getattr(value, "shape", None)
        raise InvalidResult(f"{where} is {type(value).__name__} of shape {shape}, not a 2-D "
                            "array of ranges (n_scans, n_transducers)")
    scans = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(scans)) or np.any(scans < 0):
        raise InvalidResult(f"{where} holds ranges that are negative or not finite")
    return _frozen_copy(scans)


def _from_fields(expected: type, get: Callable[[str], Any]) -> Any:
    if expected is Reading:
        return _reading(get("ranges"))
    if expected is Extraction:
        belief = get("belief")
        if isinstance(belief, (str, Mapping)) or not isinstance(belief, (tuple, list)) \
                or len(belief) != 3:
            raise InvalidResult(f"belief is {type(belief).__name__} {belief!r:.80}, not "
                                "(support, against, dontknow)")
        masses = tuple(_number(v, f"belief[{i}]") for i, v in enumerate(belief))
        return Extraction((masses[0], masses[1], masses[2]),
                          _Plain().mapping(get("feature"), ("feature",)),
                          _text(get("mapping"), "mapping"))
    outcome = get("outcome")
    if not isinstance(outcome, str) or outcome not in FINDINGS:
        raise InvalidResult(f"outcome {outcome!r:.80} is not one of {', '.join(FINDINGS)}")
    return Finding("" + outcome, _names(get("sensors"), "sensors"),
                   _names(get("inconclusive"), "inconclusive"),
                   _Plain().mapping(get("evidence"), ("evidence",)), _text(get("reason"), "reason"))


def _fields(result: Any) -> dict[str, Any]:
    """A checked result as plain data (what a worker process sends back)."""
    if isinstance(result, Extraction):
        return {"kind": "Extraction", "belief": list(result.belief),
                "feature": result.feature, "mapping": result.mapping}
    if isinstance(result, Reading):
        return {"kind": "Reading", "ranges": result.ranges.tolist()}
    return {"kind": "Finding", "outcome": result.outcome, "sensors": list(result.sensors),
            "inconclusive": list(result.inconclusive), "evidence": result.evidence,
            "reason": result.reason}


def from_fields(data: object, expected: type = Finding) -> Any:
    """The ``expected`` result :func:`_fields` describes, checked again (the data comes from
    another process); an ``error`` Finding stands for either kind."""
    kind = data.get("kind") if isinstance(data, dict) else None
    if kind not in ("Finding", expected.__name__):
        raise InvalidResult(f"a worker process sent {kind or type(data).__name__}, not "
                            f"{_an(expected.__name__)}")
    assert isinstance(data, dict)
    return _from_fields(Finding if kind == "Finding" else expected, data.get)


#: The results a sensor-module function may be held to, by name (a worker process is told one).
RESULTS: Mapping[str, type] = MappingProxyType(
    {"Finding": Finding, "Extraction": Extraction, "Reading": Reading})


def describe(exc: BaseException) -> str:
    """``Type: message`` of an exception a sensor module raised, bounded, never raising itself."""
    try:
        text = str(exc)
    except Exception:  # a hostile __str__
        text = "(its message cannot be shown)"
    if len(text) > 500:
        text = text[:500] + f"... ({len(text)} characters)"
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


# -- calling a function --------------------------------------------------------------------------

_local = threading.local()


class _ModuleStdout:
    """Stands in for ``sys.stdout``: what a sensor-module call prints on its test thread goes to
    stderr, everything else to the stream it replaced, so ``sfxeh run --json`` stays JSON."""

    def __init__(self, wrapped: Any) -> None:
        self.wrapped = wrapped

    def _target(self) -> Any:
        if getattr(_local, "module_call", False):
            return sys.stderr if not isinstance(sys.stderr, _ModuleStdout) else self.wrapped
        return self.wrapped

    def write(self, text: str) -> int:
        return self._target().write(text)

    def flush(self) -> None:
        self._target().flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._target(), name)


def guard_stdout() -> None:
    """Put :class:`_ModuleStdout` in front of ``sys.stdout`` unless it already is."""
    current = sys.stdout
    if current is not None and not isinstance(current, _ModuleStdout):
        sys.stdout = _ModuleStdout(current)  # type: ignore[assignment]


def call(function: Callable[[SensorQuery], Any], query: SensorQuery,
         expected: type = Finding, interrupts: bool = False) -> Any:
    """Run a sensor-module function; anything it does wrong becomes an ``error`` finding.

    ``expected`` is what the function must return (a Finding for tests, an Extraction for
    feature extractors); what it returns is :func:`checked`.  ``interrupts``: the call runs on a
    thread or in a process of its own, where a ``KeyboardInterrupt`` or any other
    ``BaseException`` can only be the function's own doing (Python delivers the user's Ctrl-C to
    the main thread), so it is an ``error`` outcome too; on the caller's own thread it passes.
    """
    caught: tuple[type[BaseException], ...] = (
        (BaseException,) if interrupts else (Exception, SystemExit))
    try:
        result = function(query)
    except caught as exc:  # a sensor module must never crash the handler
        return Finding("error", reason=describe(exc))
    try:
        return checked(result, expected)
    except InvalidResult as exc:
        return Finding("error", reason=str(exc))
    except Exception as exc:  # a hostile attribute or __eq__ on what it returned
        return Finding("error", reason=f"its result cannot be read: {describe(exc)}")


#: One sensor-module call for :meth:`Runner.run_many`: (function, query, budget, expected).
Call = tuple[Callable[[SensorQuery], Any], SensorQuery, "float | None", type]


class _Batch:
    """Calls handed to a runner's thread in one hand-off, and how far it got with them.

    The thread appends ``(result, ended)`` to ``done`` after each call (``ended``: its monotonic
    clock), sets ``reply`` when it has finished them all, and runs no further call once the
    caller has set ``abandoned`` (it gave up on a call that overran)."""

    __slots__ = ("calls", "done", "reply", "abandoned", "lock")

    def __init__(self, calls: list[tuple[Callable[[SensorQuery], Any], SensorQuery, type]]
                 ) -> None:
        self.calls = calls
        self.done: list[tuple[Any, float]] = []
        self.reply: queue.SimpleQueue[None] = queue.SimpleQueue()
        self.abandoned = False
        self.lock = threading.Lock()  # the thread's "done, next" against the caller's "give up"


class Runner:
    """Runs sensor-module functions off the handler's thread so a budget can be enforced
    (``isolation: thread``).

    A daemon thread takes jobs from a queue.  A function that overruns is abandoned (Python threads
    cannot be killed) together with its thread, and a fresh thread takes the next tests, so one
    hung test can neither starve the others nor hang the handler.  Daemon threads are not joined
    at interpreter exit (``concurrent.futures`` workers are), so a hung test cannot hang the
    process's exit either.  What the call prints goes to stderr; a working directory it changes
    is set back after the call.  What this cannot stop (an abandoned test still spinning, a C
    call holding the GIL, ``os._exit``) is what :class:`sfxeh.sensing.worker.ProcessRunner` is for.

    Each hand-off to the thread costs two thread wake-ups (tens of microseconds, milliseconds on
    a loaded core: benchmarks/README.md, "Replay throughput"), so :meth:`run_many` hands several
    calls over at once (a cycle's feature extractors), each still held to its own budget.
    """

    isolation = "thread"

    def warm(self) -> None:
        """Nothing to start ahead: the thread starts with the first call (the process runner
        starts its worker here)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._inbox: queue.SimpleQueue[Any] = self._start()

    @staticmethod
    def _start() -> "queue.SimpleQueue[Any]":
        inbox: queue.SimpleQueue[Any] = queue.SimpleQueue()

        def loop() -> None:
            _local.module_call = True
            while True:
                job = inbox.get()
                if job is None:
                    return
                if type(job) is _Batch:
                    _run_batch(job)
                    del job
                    continue
                function, query, expected, reply = job
                reply.put(call(function, query, expected, interrupts=True))
                del job, function, query, reply

        threading.Thread(target=loop, name="sfxeh-test", daemon=True).start()
        return inbox

    def close(self) -> None:
        """Let the runner's thread end once it is idle."""
        with self._lock:
            self._inbox.put(None)

    def _abandon(self, inbox: "queue.SimpleQueue[Any]") -> None:
        """Leave ``inbox``'s thread to its overrunning call; a fresh thread takes the next."""
        with self._lock:
            if self._inbox is inbox:
                inbox.put(None)  # the stuck thread exits if it ever returns
                self._inbox = self._start()

    def run(self, function: Callable[[SensorQuery], Any], query: SensorQuery,
            budget: float | None, expected: type = Finding) -> tuple[Any, bool]:
        """Run a test within ``budget`` seconds: (finding, timed_out); no budget runs it inline."""
        cwd = _cwd()
        guard_stdout()
        try:
            if budget is None:
                return call(function, query, expected), False
            reply: queue.SimpleQueue[Any] = queue.SimpleQueue()
            with self._lock:
                inbox = self._inbox
            inbox.put((function, query, expected, reply))
            try:
                return reply.get(timeout=max(budget, 0.0)), False
            except queue.Empty:
                self._abandon(inbox)
                return None, True
        finally:
            _restore_cwd(cwd, function)

    def run_many(self, calls: Sequence[Call]) -> list[tuple[Any, bool]]:
        """Run several calls, in order, as :meth:`run` would one by one ((result, timed_out)
        each), in one hand-off to the thread.

        Each call is held to its own budget, counted from the end of the call before it (the
        first from the hand-off): one that has not ended when the caller's wait for it runs out
        is abandoned with its thread, which runs none of the calls after it, and a fresh thread
        takes those (as :meth:`run` times out a call whose answer has not come when its wait
        runs out).  The working directory is set back after each call, before the next one
        starts."""
        out: list[tuple[Any, bool]] = []
        rest = list(calls)
        while rest:
            if rest[0][2] is None:  # no budget: inline, as run() does
                function, query, _, expected = rest.pop(0)
                out.append(self.run(function, query, None, expected))
                continue
            size = next((i for i, c in enumerate(rest) if c[2] is None), len(rest))
            if size == 1:
                function, query, budget, expected = rest.pop(0)
                out.append(self.run(function, query, budget, expected))
                continue
            batch, rest = rest[:size], rest[size:]
            finished = self._hand_over(batch)
            out += finished
            rest = batch[len(finished):] + rest  # after an overrun: the calls it left
        return out

    def _hand_over(self, batch: Sequence[Call]) -> list[tuple[Any, bool]]:
        """Hand ``batch`` (calls with budgets) to the thread: the outcomes of its calls up to and
        including the first one that overran (the ones after it did not run)."""
        budgets = [max(float(c[2]), 0.0) for c in batch]  # type: ignore[arg-type]
        job = _Batch([(function, query, expected) for function, query, _, expected in batch])
        cwd = _cwd()
        guard_stdout()
        with self._lock:
            inbox = self._inbox
        sent = time.monotonic()
        inbox.put(job)
        overran = None
        try:
            while True:
                ended = len(job.done)
                if ended == len(budgets):
                    break  # all done; the reply is on its way
                began = job.done[ended - 1][1] if ended else sent
                try:
                    job.reply.get(timeout=max(began + budgets[ended] - time.monotonic(), 0.0))
                    break
                except queue.Empty:
                    with job.lock:
                        if len(job.done) == ended:
                            job.abandoned = True
                    if not job.abandoned:
                        continue  # that call ended meanwhile; the next one has its own budget
                    overran = ended
                    self._abandon(inbox)
                    break
        except BaseException:  # the user's Ctrl-C while waiting: the thread starts no more
            with job.lock:
                job.abandoned = True
            raise
        finally:
            last = batch[min(len(job.done), len(batch) - 1)][0]
            _restore_cwd(cwd, last)
        out: list[tuple[Any, bool]] = [(result, False) for result, _ in job.done[:overran]]
        if overran is not None:
            out.append((None, True))
        return out


def _run_batch(job: _Batch) -> None:
    """A runner thread's side of :meth:`Runner.run_many`."""
    for function, query, expected in job.calls:
        cwd = _cwd()
        result = call(function, query, expected, interrupts=True)
        with job.lock:
            if job.abandoned:  # the caller gave up on this call, and the directory is its to set
                return  # back: the calls after it run elsewhere
            _restore_cwd(cwd, function)
            job.done.append((result, time.monotonic()))
    job.reply.put(None)


def _cwd() -> str | None:
    try:
        return os.getcwd()
    except OSError:
        return None


def _restore_cwd(cwd: str | None, function: Callable[..., Any]) -> None:
    """Set the working directory back if a sensor-module call changed it."""
    if cwd is None or _cwd() == cwd:
        return
    try:
        os.chdir(cwd)
    except OSError as exc:
        _log.warning("sensor-module function %s changed the working directory and %s cannot be "
                     "restored: %s", _name_of(function), cwd, exc)
        return
    _log.warning("sensor-module function %s changed the working directory; restored %s",
                 _name_of(function), cwd)


def _name_of(function: Callable[..., Any]) -> str:
    module = getattr(function, "__module__", "?") or "?"
    module = module.rsplit(".", 1)[-1] if module.startswith(_PREFIX) else module
    return f"{module}:{getattr(function, '__name__', '?')}"


# -- isolation: where sensor-module calls run ------------------------------------------------------

#: The ways to run sensor-module calls: on a thread of the handler's process, or in a worker process.
ISOLATIONS = ("thread", "process")
#: The environment variable that chooses among them (the CLI's ``--isolation`` sets the same).
ISOLATION_VARIABLE = "SFXEH_ISOLATION"
#: Chosen from measurement (benchmarks/bench_isolation.py, README "Isolation of sensor modules").
DEFAULT_ISOLATION = "thread"

_isolation: str | None = None


def set_isolation(isolation: str | None) -> None:
    """Choose how handlers built from now on run sensor-module calls (None: from the environment)."""
    global _isolation
    if isolation is not None and isolation not in ISOLATIONS:
        raise InputError(f"isolation {isolation!r} is not one of {', '.join(ISOLATIONS)}")
    _isolation = isolation


def isolation() -> str:
    """The isolation in force: :func:`set_isolation`'s, else ``$SFXEH_ISOLATION``'s, else the default."""
    if _isolation is not None:
        return _isolation
    chosen = os.environ.get(ISOLATION_VARIABLE, "").strip() or DEFAULT_ISOLATION
    if chosen not in ISOLATIONS:
        raise InputError(f"environment variable {ISOLATION_VARIABLE}={chosen!r} is not one of "
                         f"{', '.join(ISOLATIONS)}")
    return chosen


def new_runner(isolation_: str | None = None) -> Any:
    """A runner for sensor-module calls: a :class:`Runner` (thread) or a
    :class:`sfxeh.sensing.worker.ProcessRunner`, as ``isolation_`` or :func:`isolation` says."""
    chosen = isolation_ or isolation()
    if chosen == "process":
        from .worker import ProcessRunner

        return ProcessRunner()
    if chosen != "thread":
        raise InputError(f"isolation {chosen!r} is not one of {', '.join(ISOLATIONS)}")
    return Runner()


__all__ = ["Accepts", "DEFAULT_ISOLATION", "FINDINGS", "ISOLATIONS", "ISOLATION_VARIABLE",
           "Extraction", "ExtractorFunction", "Finding", "Injection", "InvalidResult", "Key",
           "NotWrittenYet", "RESULTS", "Reading", "Runner", "SensorFunction", "SensorQuery",
           "accepted", "accepts", "call", "checked",
           "isolation", "new_runner", "not_written_yet", "ramp_belief", "required", "resolve",
           "sensor_roots", "set_isolation", "stub_note", "unit_ramp"]

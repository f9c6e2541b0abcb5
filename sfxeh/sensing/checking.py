"""What a sensor-module function returns, checked at the boundary.

A malformed result is an ``error`` outcome naming the field; numpy scalars become plain numbers;
sizes are bounded; injected frames and scans are copied read-only.
"""

from __future__ import annotations

import math
from collections import abc
from types import MappingProxyType
from typing import Any, Callable, Mapping

import numpy as np

from .contract import FINDINGS, Extraction, Finding, History, Injection, Reading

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
    """A transform's ranges as a :class:`Reading`: one row of numbers, each a range of at least
    0 m or one of REP 117's NaN (erroneous), ``+inf`` (no return) and ``-inf`` (too close)."""
    value = result.ranges if isinstance(result, Reading) else result
    if isinstance(value, (str, bytes, abc.Mapping)) or not isinstance(value, (np.ndarray, list,
                                                                              tuple)):
        raise InvalidResult(f"returned {type(value).__name__}, not ranges (an array or a list "
                            "of numbers)")
    if isinstance(value, np.ndarray) and value.dtype.kind not in "iuf" or not isinstance(
            value, np.ndarray) and any(isinstance(v, (str, bytes)) for v in value):
        raise InvalidResult("returned ranges that are not numbers")
    try:
        ranges = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidResult(f"returned ranges that are not numbers: {exc}") from None
    if ranges.ndim == 2 and ranges.shape[0] == 1:
        ranges = ranges[0]
    if ranges.ndim != 1 or ranges.size == 0 or ranges.size > MAX_RANGES:
        raise InvalidResult(f"returned ranges of shape {ranges.shape}, not one range per "
                            f"transducer (a non-empty (n,) array, n at most {MAX_RANGES})")
    bad = np.flatnonzero(np.isfinite(ranges) & (ranges < 0))
    if bad.size:
        raise InvalidResult(f"ranges[{bad[0]}] is {ranges[bad[0]]}, not a range (a number of "
                            f"at least 0 m, NaN or an infinity; {bad.size} such value(s))")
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
    H x W x 3 uint8 or uint16 arrays, scans 2-D numbers (ranges of at least 0 m, NaN or
    infinities), values 1-D numbers (NaN and the infinities an invalid reading), self-tests
    pass or fail, histories :class:`History` records."""
    out: dict[str, dict[str, Any]] = {"frames": {}, "scans": {}, "selftest": {}, "history": {},
                                      "values": {}}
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
            elif name == "values":
                out[name][sensor] = _injected_values(value, where)
            elif name == "history":
                if not isinstance(value, History):
                    raise InvalidResult(f"{where} is {type(value).__name__}, not a History")
                out[name][sensor] = value
            elif value not in ("pass", "fail") or not isinstance(value, str):
                raise InvalidResult(f"{where} is {value!r:.80}, not 'pass' or 'fail'")
            else:
                out[name][sensor] = "" + value
    return Injection(MappingProxyType(out["frames"]), MappingProxyType(out["scans"]),
                     MappingProxyType(out["selftest"]), MappingProxyType(out["history"]),
                     MappingProxyType(out["values"]))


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
        if not isinstance(frame, np.ndarray) or frame.dtype not in (np.uint8, np.uint16):
            kind = frame.dtype if isinstance(frame, np.ndarray) else type(frame).__name__
            raise InvalidResult(f"{where}[{index}] is {kind}, not a uint8 or uint16 image array")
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
    if np.any(np.isfinite(scans) & (scans < 0)):
        raise InvalidResult(f"{where} holds negative ranges (a driver's failures are NaN, +inf "
                            "or -inf)")
    return _frozen_copy(scans)


def _injected_values(value: object, where: str) -> np.ndarray:
    if isinstance(value, (str, bytes)) or not isinstance(value, (np.ndarray, list, tuple)):
        raise InvalidResult(f"{where} is {type(value).__name__}, not a 1-D array of readings")
    try:
        values = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidResult(f"{where} holds readings that are not numbers") from None
    if values.ndim != 1 or values.size == 0:
        raise InvalidResult(f"{where} has shape {values.shape}, not a 1-D array of readings "
                            "(oldest first)")
    return _frozen_copy(values)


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


def fields_of(result: Any) -> dict[str, Any]:
    """A checked result as plain data (what a worker process sends back)."""
    if isinstance(result, Extraction):
        return {"kind": "Extraction", "belief": list(result.belief),
                "feature": result.feature, "mapping": result.mapping}
    if isinstance(result, Reading):  # strict JSON: NaN and the infinities as their names
        return {"kind": "Reading", "ranges": [v if math.isfinite(v) else str(v)
                                              for v in result.ranges.tolist()]}
    return {"kind": "Finding", "outcome": result.outcome, "sensors": list(result.sensors),
            "inconclusive": list(result.inconclusive), "evidence": result.evidence,
            "reason": result.reason}


def from_fields(data: object, expected: type = Finding) -> Any:
    """The ``expected`` result :func:`fields_of` describes, checked again (the data comes from
    another process); an ``error`` Finding stands for either kind."""
    kind = data.get("kind") if isinstance(data, dict) else None
    if kind not in ("Finding", expected.__name__):
        raise InvalidResult(f"a worker process sent {kind or type(data).__name__}, not "
                            f"{_an(expected.__name__)}")
    assert isinstance(data, dict)
    if kind == "Reading" and isinstance(data.get("ranges"), list):
        sent = data["ranges"]
        named = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}
        data = {**data, "ranges": [named.get(v, v) if isinstance(v, str) else v for v in sent]}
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

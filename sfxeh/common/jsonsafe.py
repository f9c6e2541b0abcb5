"""JSON safety: data of bounded size, and non-finite numbers made null with a note.

Sensor modules return anything (numpy arrays and scalars, sets, whole frames, cycles); what
reaches a JSON output passes through :func:`bounded` and :func:`finite` first.
"""

from __future__ import annotations

import math
from typing import Any, Mapping


#: What evidence and features may put into the output: the first MAX_ITEMS items of a list or
#: entries of a mapping, the first MAX_TEXT characters of a string, MAX_DEPTH levels of nesting
#: and MAX_VALUES values in all.  Whatever is cut is replaced by a marker string beginning with
#: TRUNCATED that says how much was left out.
MAX_ITEMS = 100
MAX_TEXT = 1000
MAX_DEPTH = 8
MAX_VALUES = 2000
TRUNCATED = "...[truncated]"


def bounded(value: Any) -> Any:
    """Evidence or features as JSON-ready data of bounded size (sensor modules return anything:
    numpy arrays and scalars, sets, whole frames, cycles).  Non-finite numbers stay as they are:
    :func:`finite` turns them into nulls with a note."""
    return _Bounder().convert(value, 0)


class _Bounder:
    def __init__(self) -> None:
        self.left = MAX_VALUES
        self.open: set[int] = set()  # containers being converted: a cycle comes back to one

    def convert(self, value: Any, depth: int) -> Any:
        self.left -= 1
        if self.left < 0:
            return f"{TRUNCATED} more than {MAX_VALUES} values"
        if isinstance(value, (bool, int)) or value is None:
            return value
        if isinstance(value, float):
            return round(value, 6) if math.isfinite(value) else value
        if isinstance(value, str):
            if len(value) <= MAX_TEXT:
                return value
            return value[:MAX_TEXT] + f"{TRUNCATED} {len(value):,} characters in all"
        try:
            import numpy as np

            if isinstance(value, np.generic):
                return self.convert(value.item(), depth)
            if isinstance(value, np.ndarray):
                if value.size <= MAX_ITEMS:
                    return self.convert(value.tolist(), depth)
                return [self.convert(v, depth + 1) for v in value.ravel()[:MAX_ITEMS].tolist()] + [
                    f"{TRUNCATED} array of shape {list(value.shape)}, {value.size:,} values in all"]
        except ImportError:  # pragma: no cover
            pass
        if not isinstance(value, (Mapping, list, tuple, set, frozenset)):
            try:
                text = repr(value)
            except Exception:  # an object whose repr fails still gets a line in the output
                text = f"<{type(value).__name__}>"
            return self.convert(text, depth)
        if id(value) in self.open:
            return f"{TRUNCATED} a reference back to a containing {type(value).__name__}"
        if depth >= MAX_DEPTH:
            return f"{TRUNCATED} nested deeper than {MAX_DEPTH} levels"
        self.open.add(id(value))
        try:
            return self.container(value, depth)
        finally:
            self.open.discard(id(value))

    def container(self, value: Any, depth: int) -> Any:
        if isinstance(value, Mapping):
            out: dict[str, Any] = {}
            for index, (key, inner) in enumerate(value.items()):
                if index == MAX_ITEMS:
                    out[TRUNCATED] = f"{len(value):,} entries in all"
                    break
                name = self.convert(key if isinstance(key, str) else str(key), depth + 1)
                out[name] = self.convert(inner, depth + 1)
            return out
        items = sorted(value, key=repr) if isinstance(value, (set, frozenset)) else value
        listed = [self.convert(v, depth + 1) for _, v in zip(range(MAX_ITEMS), items)]
        if len(value) > MAX_ITEMS:
            listed.append(f"{TRUNCATED} {len(value):,} items in all")
        return listed


def finite(data: Any) -> tuple[Any, list[str]]:
    """``data`` with every non-finite number (NaN, infinities) replaced by null, and a note for
    each saying where: JSON has no such numbers (``json.dumps`` would write ``NaN``, which
    strict parsers refuse).  Numbers come from sensor modules' evidence and features and from
    knowledge-base values; the handler's own (a total conflict's weight) are null already."""
    notes: list[str] = []

    def walk(value: Any, path: str) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            notes.append(f"{path or '$'}: {value!r} has no JSON form; given as null")
            return None
        if isinstance(value, dict):
            return {key: walk(inner, f"{path}.{key}" if path else str(key))
                    for key, inner in value.items()}
        if isinstance(value, (list, tuple)):
            return [walk(inner, f"{path}[{index}]") for index, inner in enumerate(value)]
        return value

    return walk(data, ""), notes


__all__ = ["MAX_DEPTH", "MAX_ITEMS", "MAX_TEXT", "MAX_VALUES", "TRUNCATED", "bounded", "finite"]

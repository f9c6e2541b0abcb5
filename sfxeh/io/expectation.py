"""``expect:``: what a scenario's JSON result must hold, and how a difference is shown.

The shapes below say which keys of the result ``expect:`` may name and how each is compared; a
list is compared ``exact`` (the default), as a ``set`` or ``unordered``, or by ``contains``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping


from ..common.errors import (Problem, Problems)
from ..common.located import Located, LocatedList, plain

# -- expect: what the JSON result must hold ----------------------------------------------------------


#: How a list of the result is compared with the list ``expect:`` gives: ``exact`` (the default:
#: the same number of items, item by item in order), ``set`` or its synonym ``unordered`` (the same
#: number of items, in any order), ``contains`` (each listed item is in the result, in any order;
#: the result may hold others).  In the last two each listed item needs an item of its own.
COMPARISONS = ("exact", "set", "unordered", "contains")


@dataclass(frozen=True)
class Shape:
    """What the JSON result holds at one place, as far as checking ``expect:`` needs to know:
    ``list`` (of ``item``), ``map`` (with known ``fields``; others are ``any``), ``keyed`` (keys
    are ids, such as sensors, each value an ``item``), ``scalar``, or ``any`` (not described)."""

    kind: str
    item: "Shape | None" = None
    fields: Mapping[str, "Shape"] = field(default_factory=dict)

    def at(self, key: str) -> "Shape":
        if self.kind == "map":
            return self.fields.get(key, ANY)
        if self.kind == "keyed" and self.item is not None:
            return self.item
        return ANY

    def items(self) -> "Shape":
        return self.item if self.kind == "list" and self.item is not None else ANY

    @property
    def what(self) -> str:
        return {"map": "a mapping", "keyed": "a mapping", "scalar": "a single value"}.get(
            self.kind, "a list")


ANY = Shape("any")
_ONE = Shape("scalar")
_IDS = Shape("list", _ONE)


def _map(**fields: Shape) -> Shape:
    return Shape("map", fields=MappingProxyType(fields))


def _list(item: Shape) -> Shape:
    return Shape("list", item)


_FAILURE = _map(step=_ONE, errors=_list(_map(kind=_ONE, sensors=_IDS)), conflict=_ONE)
_TEST = _map(name=_ONE, kind=_ONE, sensors=_IDS, outcome=_ONE, implicated=_IDS,
             inconclusive=_IDS, reason=_ONE, why=_ONE, round=_ONE, elapsed_ms=_ONE, found=_IDS)
_CAUSE = _map(type=_ONE, sensors=_IDS, precondition=_ONE, scheme=_ONE, case=_ONE)
_FINDING = _map(test=_ONE, type=_ONE, sensor=_ONE, precondition=_ONE, reason=_ONE)
_RECOVERY = _map(action=_ONE, removed=_IDS, added=_IDS, plan=_ONE, reason=_ONE, steps=_IDS)
_FUSED = _map(support=_ONE, against=_ONE, dontknow=_ONE, conflict=_ONE)
_ROUND = _map(round=_ONE, plan=_ONE, failure=_FAILURE, suspects=_IDS,
              suspect_rounds=_list(_IDS), tests=_list(_TEST), confirmed=_IDS,
              findings=_list(_FINDING), widened=_IDS, reused=_IDS, causes=_list(_CAUSE),
              deadline_reached=_ONE, recovery=_RECOVERY, fused=_FUSED)
#: The JSON result of ``sfxeh run --json`` (README, "JSON output"), where ``expect:`` looks.
RESULT = _map(
    scenario=_ONE, name=_ONE, method=_ONE, percept=_ONE, status=_ONE, plan=_ONE,
    failure=_FAILURE, suspects=_IDS, tests=_list(_TEST), causes=_list(_CAUSE),
    findings=_list(_FINDING), recovery=_RECOVERY, fused=_FUSED, rounds=_list(_ROUND),
    trace=_ROUND, elapsed_ms=_ONE, notes=_IDS,
    beliefs=Shape("keyed", _map(belief=_list(_ONE), source=_ONE, extractor=_ONE)),
)


def _comparison(value: Any, shape: Shape) -> tuple[str, Any] | None:
    """``(word, items)`` when ``value`` is a comparison (a mapping whose one key is a comparison
    word) where the result may hold a list; ``None`` otherwise."""
    if shape.kind not in ("list", "any") or not isinstance(value, dict) or len(value) != 1:
        return None
    word, items = next(iter(value.items()))
    return (str(word), items) if word in COMPARISONS else None


def check_expect(expect: Any, label: str) -> list[Problem]:
    """Every mistake in an ``expect:`` block that no run could satisfy, at its line: an unknown
    comparison word, a comparison of something that is not a list (in the block or in the
    result), a single value or a mapping where the result holds a list."""
    out = Problems(label)
    stack: list[tuple[Any, Shape, str, int | None]] = [(expect, RESULT, "", None)]
    while stack:
        value, shape, where, line = stack.pop()
        if isinstance(value, dict):
            keys = list(value)
            first = value.line_of(keys[0]) if isinstance(value, Located) and keys else line
            form = _comparison(value, shape)
            if form is None and shape.kind == "list":
                if len(keys) == 1:
                    problem = (f"unknown comparison {str(keys[0])!r} (allowed: "
                               f"{', '.join(COMPARISONS)})")
                else:
                    problem = ("the result holds a list here: give a list, or one comparison "
                               f"of lists ({', '.join(COMPARISONS)}), got a mapping"
                               + (f" with keys {', '.join(repr(str(k)) for k in keys)}"
                                  if keys else ""))
                out.add(first, f"{_expect_at(where)}: {problem}")
                continue
            if form is None and len(keys) == 1 and keys[0] in COMPARISONS \
                    and shape.kind in ("scalar", "map"):
                whose = f"{where} is {shape.what} in the result" if where else \
                    f"the result is {shape.what}"
                out.add(first, f"{_expect_at(where, keys[0])}: {keys[0]} compares lists, but "
                        f"{whose}, not a list")
                continue
            if form is None:
                for key in reversed(keys):
                    key_line = value.line_of(key) if isinstance(value, Located) else line
                    path = f"{where}.{key}" if where else str(key)
                    stack.append((value[key], shape.at(str(key)), path, key_line))
                continue
            word, items = form
            if not isinstance(items, list):
                out.add(first, f"{_expect_at(where, word)}: {word} compares lists: give a list "
                        f"of items, got {_short(plain(items))}")
                continue
            where, line = f"{where}.{word}", first
        elif isinstance(value, list):
            items = value
        elif shape.kind == "list":
            out.add(line, f"{_expect_at(where)}: the result holds a list here: give a list, or "
                    f"a comparison such as {{contains: [...]}}, got {_short(value)}")
            continue
        else:
            continue
        inner = shape.items()
        for index in reversed(range(len(items))):
            item_line = items.line_of(index) if isinstance(items, LocatedList) else line
            stack.append((items[index], inner, f"{where}[{index}]", item_line))
    return out.items


def _expect_at(where: str, word: str = "") -> str:
    return ".".join(part for part in ("expect", where, word) if part)


def compare(expected: Any, actual: Any, where: str = "") -> list[str]:
    """Differences between an ``expect:`` block and the JSON result: mappings give a subset of
    the keys, lists compare as :data:`COMPARISONS` says, numbers within 0.01."""
    return _compare(expected, actual, where, RESULT if not where else ANY)


def _compare(expected: Any, actual: Any, where: str, shape: Shape) -> list[str]:
    label = where or "result"
    form = _comparison(expected, shape)
    if form is not None and isinstance(form[1], list):
        word, items = form
        if word == "exact":
            return _compare(items, actual, where, shape)
        return _unordered(word, items, actual, label, shape.items())
    if isinstance(expected, dict):
        if not isinstance(actual, dict):
            return [f"{label}: expected a mapping {_short(expected)}, got {_short(actual)}"]
        diffs: list[str] = []
        for key, value in expected.items():
            if key not in actual:
                diffs.append(f"{label}.{key}: expected {_short(value)}, key absent")
            else:
                diffs.extend(_compare(value, actual[key], f"{where}.{key}" if where else key,
                                      shape.at(key)))
        return diffs
    if isinstance(expected, list):
        if not isinstance(actual, list):
            return [f"{label}: expected {_short(expected)}, got {_short(actual)}"]
        if len(expected) != len(actual):
            return [f"{label}: expected {len(expected)} item(s) {_short(expected)}, got "
                    f"{len(actual)}: {_short(actual)}"]
        diffs = []
        for index, (e, a) in enumerate(zip(expected, actual)):
            diffs.extend(_compare(e, a, f"{label}[{index}]", shape.items()))
        return diffs
    if isinstance(expected, (int, float)) and not isinstance(expected, bool) \
            and isinstance(actual, (int, float)) and not isinstance(actual, bool):
        try:
            close = abs(float(expected) - float(actual)) <= 0.01
        except OverflowError:  # an integer too large for a float
            close = expected == actual
        return [] if close else [f"{label}: expected {expected}, got {actual}"]
    if expected != actual:
        return [f"{label}: expected {_short(expected)}, got {_short(actual)}"]
    return []


def _unordered(word: str, expected: list[Any], actual: Any, label: str, item: Shape
               ) -> list[str]:
    """``set`` / ``unordered`` / ``contains``: each listed item matched to its own item of the
    result (a maximum matching, so an item given loosely never takes the one another needs)."""
    label = f"{label} ({word})"
    if not isinstance(actual, list):
        return [f"{label}: expected a list {_short(expected)}, got {_short(actual)}"]
    if word != "contains" and len(expected) != len(actual):
        return [f"{label}: expected {len(expected)} item(s) in any order {_short(expected)}, got "
                f"{len(actual)}: {_short(actual)}"]
    fits = [[j for j, a in enumerate(actual) if not _compare(e, a, label, item)]
            for e in expected]
    pairs = matching(fits, len(actual))
    diffs = []
    for index, e in enumerate(expected):
        if pairs[index] >= 0:
            continue
        if fits[index]:
            diffs.append(f"{label}: {_short(e)} matches only items of the result that other "
                         f"listed items need (each listed item needs its own): {_short(actual)}")
        else:
            diffs.append(f"{label}: no item of the result matches {_short(e)}; got "
                         f"{_short(actual)}")
    return diffs


def matching(fits: list[list[int]], size: int) -> list[int]:
    """A maximum matching of the listed items to items of the result: for each listed item, the
    index of its own item of the result (among ``fits``, those it matches), or -1.

    Augmenting paths found breadth-first, without recursion, so a long list cannot exhaust the
    stack."""
    owner = [-1] * size          # item of the result -> listed item matched to it
    match = [-1] * len(fits)     # listed item -> item of the result
    for start in range(len(fits)):
        parent: dict[int, int] = {}
        queue, free = [start], -1
        while queue and free < 0:
            following = []
            for listed in queue:
                for candidate in fits[listed]:
                    if candidate in parent:
                        continue
                    parent[candidate] = listed
                    if owner[candidate] < 0:
                        free = candidate
                        break
                    following.append(owner[candidate])
                if free >= 0:
                    break
            queue = following
        while free >= 0:
            listed = parent[free]
            previous = match[listed]
            match[listed], owner[free] = free, listed
            free = previous
    return match


#: The parts of the result the side-by-side table shows: (key, keys whose value reads alone,
#: keys shown as key=value).
TABLE = (("status", (), ()), ("tests", ("name", "outcome"), ()),
         ("causes", ("type", "precondition", "sensors"), ()),
         ("recovery", ("action",), ("removed", "added", "plan")),
         ("fused", (), ("support", "against", "dontknow")))
#: Characters of one cell of the expected column, at most (twice as many in the actual one).
CELL = 56


def side_by_side(expected: Mapping[str, Any], actual: Mapping[str, Any]) -> list[str]:
    """The status, tests (with outcomes), causes, recovery and fused belief that ``expect:``
    gives beside those of the result, a row per item, ``!`` before each row that differs.

    Items compared in any order (``set``, ``contains``) stand beside the item of the result
    they are matched to; an item of the result beside nothing is one no listed item matches
    (a difference, except under ``contains``)."""
    rows: list[tuple[bool, str, str, str]] = []
    for key, bare, labeled in TABLE:
        shape = RESULT.at(key)
        given, value = key in expected, actual.get(key)
        want = expected.get(key)
        form = _comparison(want, shape)
        title = f"{key} ({form[0]})" if form is not None and form[0] != "exact" else key
        if form is not None:
            want = form[1]
        if shape.kind != "list" or not isinstance(value, list) or \
                (given and not isinstance(want, list)):
            cell = _cell(want, bare, labeled, None) if given else "(not in expect:)"
            rows.append((given and bool(_compare(expected[key], value, key, shape)), title,
                         cell, _cell(value, bare, labeled, _keys(want))))
            continue
        start, word = len(rows), form[0] if form else "exact"
        for e, a in _paired(word, want if given else None, value, shape.items()):
            rows.append((given and _row_differs(word, e, a, shape.items()), "",
                         "" if e is None else _cell(e, bare, labeled, None),
                         "" if a is None else _cell(a, bare, labeled, _keys(e))))
        if not given:
            rows[start:start] = [(False, title, "(not in expect:)", "")]
        elif len(rows) == start:
            rows.append((False, title, "[]", "[]"))
        else:
            rows[start] = (rows[start][0], title) + rows[start][2:]
    width = max([len("expected (expect:)")] + [len(r[2]) for r in rows])
    title_width = max(len(r[1]) for r in rows)
    lines = [f"  {'':{title_width}}  {'expected (expect:)':{width}}  actual (result)"]
    for differs, title, want_text, got_text in rows:
        lines.append(f"{'!' if differs else ' '} {title:{title_width}}  {want_text:{width}}  "
                     f"{got_text}".rstrip())
    return lines


def _row_differs(word: str, listed: Any, result: Any, item: Shape) -> bool:
    if result is None:  # a listed item that no item of the result matches
        return True
    if listed is None:  # an item of the result that no listed item stands for
        return word != "contains"
    return bool(_compare(listed, result, "", item))


def _paired(word: str, expected: list[Any] | None, actual: list[Any], item: Shape
            ) -> list[tuple[Any, Any]]:
    """(listed item or None, item of the result or None), in the order of the result."""
    if expected is None:
        return [(None, a) for a in actual]
    if word == "exact":
        return [(expected[i] if i < len(expected) else None,
                 actual[i] if i < len(actual) else None)
                for i in range(max(len(expected), len(actual)))]
    fits = [[j for j, a in enumerate(actual) if not _compare(e, a, "", item)] for e in expected]
    match = matching(fits, len(actual))
    partner = {j: i for i, j in enumerate(match) if j >= 0}
    pairs = [(expected[partner[j]] if j in partner else None, a) for j, a in enumerate(actual)]
    return pairs + [(e, None) for i, e in enumerate(expected) if match[i] < 0]


def _keys(expected: Any) -> tuple[str, ...]:
    return tuple(str(k) for k in expected) if isinstance(expected, dict) else ()


def _cell(value: Any, bare: tuple[str, ...], labeled: tuple[str, ...],
          more: tuple[str, ...] | None) -> str:
    """One item as a cell: the values of its ``bare`` keys, then ``key=value`` for its
    ``labeled`` keys and for ``more`` keys (those the listed item beside it gives); ``more`` None
    (a listed item): for all its other keys."""
    if isinstance(value, dict) and (bare or labeled):
        shown = bare + labeled
        others = [k for k in (value if more is None else more) if k not in shown]
        parts = [_text(value[k]) for k in bare if value.get(k) is not None]
        parts += [f"{k}={_text(value[k])}" for k in labeled + tuple(others) if k in value]
        text = " ".join(parts)
    else:
        text = _text(value)
    limit = CELL if more is None else 2 * CELL
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _text(value: Any) -> str:
    form = _comparison(value, ANY)
    if form is not None:
        return f"{form[0]} {_text(form[1])}"
    if isinstance(value, list):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_text(v)}" for k, v in value.items()) + "}"
    if value is None:
        return "null"
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        digits = f"{value:.3f}".rstrip("0")
        return digits + "0" if digits.endswith(".") else digits
    return str(value)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) < 200 else text[:197] + "..."


__all__ = ["ANY", "CELL", "COMPARISONS", "RESULT", "Shape", "TABLE", "check_expect", "compare", "matching", "side_by_side"]

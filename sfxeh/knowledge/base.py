"""The knowledge-base loader's shared machinery: reading a file, reporting a problem at its
line, and the checks of one value every file uses (strings, ids, numbers, parameters,
function references)."""

from __future__ import annotations

import difflib
import math
from pathlib import Path
from typing import Any, Iterable, Mapping

from .. import sensing
from ..common.errors import PathError, Problem
from ..common.located import Located, LocatedList, parse_yaml, read_yaml
from .model import _DECLARED_IN, _DECLARES, _empty, _kind, _plain, _unresolved



class _LoaderBase:
    """State of one load (the problems found so far, what each file declares) and the checks of one value."""

    def __init__(self, root: Path, contents: Mapping[str, bytes | PathError] | None = None
                 ) -> None:
        self.root = root
        #: The files' bytes (or why one cannot be read) when the caller has read them already.
        self.contents: Mapping[str, bytes | PathError] = contents or {}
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
        #: The entries the model was built from, for the lints that run on the whole model
        #: (by sensor id, pre-condition id, diagnosed type).
        self.entries: dict[str, dict[str, Located]] = {
            "sensor": {}, "pre-condition": {}, "diagnostic": {}}
        #: ``params`` tables reported as wrong (by identity): not checked again against schemas.
        self.rejected_tables: set[int] = set()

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
            self.incomplete.update(_DECLARES.get(file, ()))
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

    def integer(self, file: str, entry: Located, key: str, where: str, low: int, high: int,
                default: int) -> int:
        value = entry.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            self.error(file, entry.line_of(key), f"{where}: {key} must be an integer in "
                       f"[{low}, {high}], got {_kind(value)}")
            return default
        return value

    def budget(self, file: str, entry: Located, where: str, default: float | None) -> float | None:
        found = self.number(file, entry, "budget", where, 0.0, 3600.0, default, positive=True)
        return default if found is None else found

    def params(self, file: str, entry: Located, where: str) -> Mapping[str, Any]:
        if "params" not in entry:
            return _empty()
        table = self.mapping(file, entry["params"], f"{where}: params", entry.line_of("params"))
        if table is None or not self.finite(file, table, f"{where}: params"):
            if table is not None:
                self.rejected_tables.add(id(table))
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
                 expected: type | None = sensing.Finding) -> sensing.SensorFunction:
        try:
            function = sensing.resolve(entry[key], self.roots, expected)
            stub = sensing.stub_note(function)  # a skeleton's stub (sfxeh new)
            if stub is not None:
                self.warn(file, entry.line_of(key), f"{where}: {entry[key]} {stub}")
            return function
        except sensing.UnresolvedReference as exc:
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
                                 sensing.Extraction)
        return str(table["function"]), function, self.params(file, table, f"{where} extractor")

    def items(self, file: str, doc: Located, key: str) -> list[tuple[int, Located]]:
        """The entries of a top-level list (each a mapping), with their index."""
        if key not in doc:
            return []
        items = self.sequence(file, doc[key], key, doc.line_of(key))
        if items is None:
            self.incomplete.update(_DECLARES.get(file, ()))
            return []
        out = []
        for index, raw in enumerate(items):
            entry = self.mapping(file, raw, f"{key} item {index + 1}", items.line_of(index))
            if entry is None:
                self.incomplete.update(_DECLARES.get(file, ()))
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

    def read(self, name: str) -> Located | None:
        """One file's top-level mapping; None (reported) when the file cannot be used at all."""
        content = self.contents.get(name)
        data, problems = parse_yaml(content if content is not None else
                                    read_yaml(self.root / name), self.rel(name))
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
            self.incomplete.update(_DECLARES.get(name, ()))
        return data

    def doc(self, name: str) -> Located | None:
        return self.docs.get(name)

"""The keys a sensor-module function reads, found in its source when it declares none.

A function declares the keys it reads with :func:`sfxeh.sensing.accepts`; ``sfxeh
check`` then holds a knowledge base's ``params`` and ``expected`` to them.  For a function that
declares nothing, :func:`source_keys` reads its source (:mod:`ast`, nothing is run): the
constant keys it subscripts or ``.get``\\ s on ``query.params`` (a challenge: also on each sensor's
entry of ``query.params["expected"]``), through local names, conditional expressions and helper
functions of the same module it passes them to.  A key subscripted and never ``.get`` or tested
with ``in`` is required.  Where the source reads keys in a way that cannot be followed (a key
that is not a constant, a loop over every key, the mapping handed to a function of another
module), that part is not known and the reasons say where.
"""

from __future__ import annotations

import ast
import inspect
import os
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, Callable, Mapping

from ..fusion.vocabulary import DataKind
from ..sensing import Accepts, Key

#: Every kind a key may take: a key found in source is checked for its name, never its kind.
ANY_KIND: tuple[Any, ...] = (float, int, bool, str, list, dict, None)
#: Functions a tracked mapping may be passed to without reading keys of it.
HARMLESS = frozenset({"isinstance", "len", "bool", "id", "type", "repr", "str"})
#: Functions that take a sensor's entry of expected as one value.
SCALAR = frozenset({"float", "int", "str", "bool", "abs", "round"})
#: How deep helpers are followed.
MAX_DEPTH = 4


class Held(Enum):
    """What a name or an expression of the function holds."""

    QUERY = "the query"
    PARAMS = "query.params"
    EXPECTED = 'query.params["expected"]'
    ENTRY = "a sensor's entry of expected"


@dataclass
class _Reads:
    """Keys found so far: per mapping, key -> required; and the reasons some are unknown."""

    params: dict[str, bool] = field(default_factory=dict)
    entry: dict[str, bool] = field(default_factory=dict)
    guarded: dict[Held, set[str]] = field(default_factory=lambda: {Held.PARAMS: set(),
                                                                   Held.ENTRY: set()})
    lost: dict[Held, list[str]] = field(default_factory=lambda: {Held.PARAMS: [],
                                                                 Held.ENTRY: []})

    #: Whether a sensor's entry of expected is used as one value (compared, converted).
    whole: bool = False

    def read(self, held: Held, key: str, required: bool) -> None:
        table = self.params if held is Held.PARAMS else self.entry
        table[key] = table.get(key, False) or required

    def unknown(self, held: Held, why: str) -> None:
        targets = (Held.PARAMS, Held.ENTRY) if held in (Held.QUERY, Held.EXPECTED) else (held,)
        for target in targets:
            if why not in self.lost[target]:
                self.lost[target].append(why)


@dataclass(frozen=True)
class SourceKeys:
    """What :func:`source_keys` found: a schema as :func:`~sfxeh.sensing.accepts`
    would declare it (None where it could not be read), and why each None part is unknown."""

    accepts: Accepts
    #: Where the source reads ``params`` in a way that cannot be followed ("line 12: ...").
    params_unknown: tuple[str, ...] = ()
    expected_unknown: tuple[str, ...] = ()


def source_keys(function: Callable[..., Any], challenge: bool = False) -> SourceKeys | str:
    """The keys ``function`` reads, from its source; a string saying why the source cannot be
    read at all (a builtin, a function made at run time, a file gone)."""
    found = _definition(function)
    if isinstance(found, str):
        return found
    node, helpers, file = found
    reads = _Reads()
    _Walk(reads, helpers, challenge, file).function(
        node, {node.args.args[0].arg: Held.QUERY}, {}, 0, set())
    params = {k: Key(ANY_KIND, required and k not in reads.guarded[Held.PARAMS])
              for k, required in reads.params.items() if not (challenge and k == "expected")}
    entry = {k: Key(ANY_KIND, required and k not in reads.guarded[Held.ENTRY])
             for k, required in reads.entry.items()}
    lost_params, lost_entry = reads.lost[Held.PARAMS], reads.lost[Held.ENTRY]
    if reads.whole and entry:
        lost_entry.append("a sensor's entry of expected is read both as one value and by key")
    expected: Mapping[str, Key] | Key | None = (
        None if lost_entry or not challenge else Key(ANY_KIND) if reads.whole else entry)
    return SourceKeys(Accepts(None if lost_params else params, expected),
                      tuple(lost_params), tuple(lost_entry) if challenge else ())


def _definition(function: Callable[..., Any]) -> tuple[Any, dict[str, Any], str] | str:
    """``function``'s definition in its module's source, the module's functions by name and
    the module file's name; a string saying why the source cannot be read."""
    target = inspect.unwrap(function)
    code = getattr(target, "__code__", None)
    try:
        module, file = _module_tree(target)
    except (OSError, TypeError) as exc:
        return f"its source cannot be read ({exc})"
    except SyntaxError as exc:  # pragma: no cover - the module was imported, so it parses
        return f"its source does not parse ({exc.msg})"
    name = getattr(target, "__name__", "")
    node = next((n for n in ast.walk(module)
                 if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.name == name
                 and code is not None
                 and min([n.lineno, *(d.lineno for d in n.decorator_list)]) == code.co_firstlineno),
                None)
    if node is None or not node.args.args:
        return "its definition is not found in its module's source"
    helpers = {n.name: n for n in module.body
               if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}
    return node, helpers, file


#: The fields of a query that hold sensor data, per sensors.yaml ``data``.
DATA_FIELDS = {DataKind.IMAGE.value: "frames", DataKind.RANGES.value: "scans",
               DataKind.SCALAR.value: "values"}


def data_fields(function: Callable[..., Any]) -> frozenset[str] | None:
    """The data fields of its query (``frames``, ``scans``, ``values``: :data:`DATA_FIELDS`)
    that ``function``'s source reads as ``query.<field>``, directly or in a helper of its
    module it hands the query to; None when the source cannot be read."""
    found = _definition(function)
    if isinstance(found, str):
        return None
    node, helpers, _ = found
    fields: set[str] = set()
    wanted = set(DATA_FIELDS.values())
    seen: set[tuple[str, str]] = set()

    def visit(definition: Any, query: str, depth: int) -> None:
        for item in ast.walk(definition):
            if isinstance(item, ast.Attribute) and isinstance(item.value, ast.Name) \
                    and item.value.id == query and item.attr in wanted:
                fields.add(item.attr)
            elif isinstance(item, ast.Call) and isinstance(item.func, ast.Name) \
                    and item.func.id in helpers and depth < MAX_DEPTH:
                helper = helpers[item.func.id]
                for index, arg in enumerate(item.args):
                    if isinstance(arg, ast.Name) and arg.id == query \
                            and index < len(helper.args.args):
                        key = (helper.name, helper.args.args[index].arg)
                        if key not in seen:
                            seen.add(key)
                            visit(helper, key[1], depth + 1)

    visit(node, node.args.args[0].arg, 0)
    return frozenset(fields)


#: Parsed modules by file, size and modification time: a module is parsed once per check
#: however many of its functions a knowledge base names.
_TREES: dict[tuple[str, int, int], ast.Module] = {}


def _module_tree(target: Any) -> tuple[ast.Module, str]:
    """The parsed source of ``target``'s module, and the module file's name."""
    path = inspect.getsourcefile(target)
    if path is None:
        raise OSError("no source file")
    info = os.stat(path)
    key = (path, info.st_size, info.st_mtime_ns)
    tree = _TREES.get(key)
    if tree is None:
        with open(path, "rb") as handle:
            tree = ast.parse(handle.read(), path)
        if len(_TREES) > 256:
            _TREES.clear()
        _TREES[key] = tree
    return tree, Path(path).name


class _Walk:
    """One pass over a function (and the helpers it hands what it holds to)."""

    def __init__(self, reads: _Reads, helpers: dict[str, Any], challenge: bool, file: str
                 ) -> None:
        self.reads = reads
        self.helpers = helpers
        self.challenge = challenge
        self.file = file

    def function(self, node: Any, names: dict[str, Held], constants: dict[str, str],
                 depth: int, seen: set[tuple[Any, ...]]) -> None:
        """Walk ``node`` with ``names`` holding what the function was given and ``constants``
        the parameters a caller passed a constant string to (a helper's key argument)."""
        self.names = dict(names)
        self.constants = constants
        self.depth = depth
        self.seen = seen
        body = ast.Module(body=node.body, type_ignores=[])
        self.parents: dict[int, ast.AST] = {}
        for parent in ast.walk(body):
            for child in ast.iter_child_nodes(parent):
                self.parents[id(child)] = parent
        changed = True
        while changed:  # names bound to what the function holds, in any order of statements
            changed = False
            for inner in ast.walk(body):
                for name, held in self.bindings(inner):
                    if self.names.get(name) is not held:
                        self.names[name] = held
                        changed = True
        for inner in ast.walk(body):
            held = self.held(inner)
            if held is not None and not (isinstance(inner, ast.Name)
                                         and not isinstance(inner.ctx, ast.Load)):
                self.use(inner, held)

    def line(self, node: ast.AST) -> str:
        return f"{self.file}:{getattr(node, 'lineno', 0)}"

    def constant(self, node: ast.AST) -> str | None:
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            return node.value
        if isinstance(node, ast.Name) and node.id in self.constants \
                and node.id not in self.names:
            return self.constants[node.id]
        return None

    def bindings(self, node: ast.AST) -> list[tuple[str, Held]]:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 \
                and isinstance(node.targets[0], ast.Name):
            held = self.held(node.value)
            return [(node.targets[0].id, held)] if held is not None else []
        if isinstance(node, (ast.AnnAssign, ast.NamedExpr)) and isinstance(node.target, ast.Name) \
                and node.value is not None:
            held = self.held(node.value)
            return [(node.target.id, held)] if held is not None else []
        if isinstance(node, (ast.For, ast.comprehension)):
            # for sensor, entry in expected.items() / for entry in expected.values()
            source = node.iter
            if isinstance(source, ast.Call) and isinstance(source.func, ast.Attribute) \
                    and self.held(source.func.value) is Held.EXPECTED:
                if source.func.attr == "values" and isinstance(node.target, ast.Name):
                    return [(node.target.id, Held.ENTRY)]
                if source.func.attr == "items" and isinstance(node.target, ast.Tuple) \
                        and len(node.target.elts) == 2 and isinstance(node.target.elts[1], ast.Name):
                    return [(node.target.elts[1].id, Held.ENTRY)]
        return []

    def held(self, node: ast.AST) -> Held | None:
        """What ``node`` evaluates to, if it is something the function was given."""
        if isinstance(node, ast.Name):
            return self.names.get(node.id)
        if isinstance(node, ast.Attribute) and node.attr == "params" \
                and self.held(node.value) is Held.QUERY:
            return Held.PARAMS
        if isinstance(node, ast.IfExp):
            return self.held(node.body) or self.held(node.orelse)
        if isinstance(node, ast.BoolOp):
            return next((h for h in map(self.held, node.values) if h is not None), None)
        key, inner = self.key_of(node)
        if inner is Held.PARAMS and key == "expected" and self.challenge:
            return Held.EXPECTED
        if inner is Held.EXPECTED and isinstance(node, (ast.Subscript, ast.Call)):
            return Held.ENTRY
        return None

    def key_of(self, node: ast.AST) -> tuple[str | None, Held | None]:
        """(key, what it is read from) for ``X[key]`` and ``X.get(key, ...)``."""
        if isinstance(node, ast.Subscript):
            return self.constant(node.slice), self.held(node.value)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and node.func.attr == "get" and node.args:
            return self.constant(node.args[0]), self.held(node.func.value)
        return None, None

    def use(self, node: ast.AST, held: Held) -> None:
        """Record what the function does with ``node`` (which holds ``held``) where it is used."""
        parent = self.parents.get(id(node))
        where = self.line(node)
        if parent is None:
            return
        if isinstance(parent, ast.Subscript) and parent.value is node:
            self.key(parent, held, required=True, where=where)
        elif isinstance(parent, ast.Attribute) and parent.value is node:
            if held is Held.QUERY:
                return  # query.params is followed on its own; other fields hold no keys
            if held is Held.EXPECTED and parent.attr in ("get", "items", "values", "keys"):
                return  # by sensor: the entries it gives are followed (bindings, held)
            call = self.parents.get(id(parent))
            if parent.attr == "get" and isinstance(call, ast.Call) and call.func is parent:
                self.key(call, held, required=False, where=where)
            else:
                self.lost(held, f"{where}: reads {held.value}.{parent.attr}")
        elif isinstance(parent, ast.Compare) and node in parent.comparators \
                and isinstance(parent.left, ast.Constant) and isinstance(parent.left.value, str) \
                and all(isinstance(op, (ast.In, ast.NotIn)) for op in parent.ops):
            if held in (Held.PARAMS, Held.ENTRY):
                self.reads.guarded[held].add(parent.left.value)
        elif isinstance(parent, ast.Call) and (node in parent.args or any(
                k.value is node for k in parent.keywords)):
            self.call(parent, node, held, where)
        elif isinstance(parent, (ast.Assign, ast.AnnAssign, ast.NamedExpr, ast.IfExp,
                                 ast.BoolOp)):
            return  # an alias, followed through the name or the expression it makes
        elif isinstance(parent, (ast.Compare, ast.UnaryOp, ast.BinOp)) or (
                isinstance(parent, ast.If) and parent.test is node):
            if held is Held.ENTRY and not isinstance(parent, ast.If):
                self.reads.whole = True  # compared or computed with: one value
            return  # tested for truth or compared: no key read
        elif isinstance(parent, ast.Call) and parent.func is node:
            self.lost(held, f"{where}: calls {held.value}")
        else:
            self.lost(held, f"{where}: uses {held.value} as a whole "
                      f"({type(parent).__name__.lower()})")

    def key(self, read: ast.AST, held: Held, required: bool, where: str) -> None:
        key, _ = self.key_of(read)
        if held is Held.QUERY:
            return
        if held is Held.EXPECTED:
            return  # a sensor id: the entry it gives is followed (held() is ENTRY)
        if key is None:
            self.lost(held, f"{where}: reads {held.value}[...] with a key that is not a "
                      "constant string")
            return
        if held is Held.PARAMS and key == "expected" and self.challenge:
            return
        self.reads.read(held, key, required and isinstance(read, ast.Subscript))

    def call(self, call: ast.Call, node: ast.AST, held: Held, where: str) -> None:
        name = call.func.id if isinstance(call.func, ast.Name) else None
        if held is Held.ENTRY and name in SCALAR:
            self.reads.whole = True
            return
        if name in HARMLESS:
            return
        helper = self.helpers.get(name or "")
        if helper is None or self.depth >= MAX_DEPTH:
            callee = ast.unparse(call.func)
            self.lost(held, f"{where}: passes {held.value} to {callee}(), which check cannot "
                      "follow")
            return
        parameter = _parameter(helper, call, node)
        if parameter is None:
            self.lost(held, f"{where}: passes {held.value} to {name}() in a way check cannot "
                      "follow")
            return
        constants = {}
        for name_, value in _arguments(helper, call):
            text = self.constant(value)
            if text is not None:
                constants[name_] = text
        mark = (helper.name, parameter, held, tuple(sorted(constants.items())))
        if mark in self.seen:
            return
        _Walk(self.reads, self.helpers, self.challenge, self.file).function(
            helper, {parameter: held}, constants, self.depth + 1, self.seen | {mark})

    def lost(self, held: Held, why: str) -> None:
        self.reads.unknown(held, why)


def _arguments(helper: Any, call: ast.Call) -> list[tuple[str, ast.AST]]:
    """(parameter name, argument) for each argument of ``call`` that names one of ``helper``'s."""
    positional = [a.arg for a in (*helper.args.posonlyargs, *helper.args.args)]
    pairs = [(positional[i], a) for i, a in enumerate(call.args)
             if i < len(positional) and not isinstance(a, ast.Starred)]
    return pairs + [(k.arg, k.value) for k in call.keywords if k.arg is not None]


def _parameter(helper: Any, call: ast.Call, node: ast.AST) -> str | None:
    """The name of the parameter of ``helper`` that ``node`` is passed to in ``call``."""
    return next((name for name, argument in _arguments(helper, call) if argument is node), None)


__all__ = ["ANY_KIND", "Held", "SourceKeys", "source_keys"]

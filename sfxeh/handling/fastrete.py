"""A faster Rete network and engine for sfxeh's own engine classes, over experta's.

:class:`TypedReteMatcher` and :class:`FastEngineMixin` are what sfxeh's engine
(:mod:`sfxeh.handling.engine`) is built from; each speed-up below is measured in
benchmarks/README.md and changes no result (tests/unit/handling/test_fastrete.py compares them
with plain experta).  experta itself is reached through :mod:`.adapter`.
"""

from __future__ import annotations

import logging
from functools import partial as _partial
from collections.abc import Mapping as _Mapping
from types import MethodType as _MethodType
from typing import Any

# -- performance shims -------------------------------------------------------------------------
# Measured in benchmarks/README.md ("How the handling got here"): none changes a result (the
# benchmark's agreement check, the hash-seed check and tests/unit/test_compat.py's comparisons
# with plain experta pass with them).

from .adapter import PLAIN_VALUES as _PLAIN, Fact, L, W
from .adapter import (  # experta's internals, through the one module that imports experta
    watchers as _watchers,
    ExpertaFact as _Fact,
    ReteMatcher as _ReteMatcher,
    FactCapture as _FactCapture,
    FeatureCheck as _FeatureCheck,
    TypeCheck as _TypeCheck,
    OneInputNode as _OneInputNode,
    TwoInputNode as _TwoInputNode,
    ChildNode as _ChildNode,
    NoMemory as _NoMemory,
    BusNode as _BusNode,
    ConflictSetNode as _ConflictSetNode,
    FeatureTesterNode as _FeatureTesterNode,
    NotNode as _NotNode,
    OrdinaryMatchNode as _OrdinaryMatchNode,
    WhereNode as _WhereNode,
    SameContextCheck as _SameContextCheck,
    WhereCheck as _WhereCheck,
    Token as _Token,
    TokenInfo as _TokenInfo,
    Activation as _Activation,
    Agenda as _Agenda,
    InitialFact as _InitialFact,
    FactList as _FactList,
)

_VALID = _Token.TagType.VALID
_INVALID = _Token.TagType.INVALID


def _feature_path(check: Any) -> Any:
    """The keys ``FeatureCheck.__call__`` looks ``check.what`` up by in a fact, or None if
    experta's own call should decide (a numeric part ``int`` refuses: experta raises then)."""
    what = check.what
    if not isinstance(what, str):
        return (what,)
    if what.startswith("__") or what.endswith("__"):
        return ()  # the check sees the whole fact
    path = []
    for part in what.split("__"):
        if part.isnumeric():
            try:
                part = int(part)
            except ValueError:
                return None
        path.append(part)
    return tuple(path)


#: The code of experta's ``wildcard_match`` and ``equal_literal`` (each check gets its own
#: closure of the one function, so the code object tells them).
_WILDCARD_CODE = _FeatureCheck("_sfxeh_probe", W("_sfxeh_probe")).check.__code__
_LITERAL_CODE = _FeatureCheck("_sfxeh_probe", L("_sfxeh_probe")).check.__code__


def _feature_activation(node: Any) -> Any:
    """``FeatureTesterNode`` activation that copies the token only when it writes to it.

    experta copies every token on entry to every node, but only this node type ever writes to one
    (it adds the bindings its check captured); the other nodes read it, and keep ``to_info()``
    snapshots, never the token.  So a token that passes a plain test (``True``) goes on as it came,
    and one that binds goes on as a new token with the bound context and the same ``data`` set
    (no node ever writes to a token's facts: the joins build new sets).
    The node's check is inlined for the two kinds the alpha network is made of, less its log
    line: a ``FactCapture`` binds the fact (``{bind: fact}``), a ``FeatureCheck`` looks its key
    path up in the fact (a failed lookup is a failed test) and applies its check function, path
    and function as experta's ``__call__`` finds them.  Any other check is called.
    """
    check = node.matcher
    kind, path = type(check), None
    if kind is _FeatureCheck:
        path = _feature_path(check)
    bind = check.bind if kind is _FactCapture else None
    capture = kind is _FactCapture and type(bind) is str
    test, expected = getattr(check, "check", None), getattr(check, "expected", None)
    # experta's ``wildcard_match`` (W) and ``equal_literal`` (L), the two checks most alpha nodes
    # make, are inlined too: the same test and the same one binding ``{__bind__: value}``.
    code = getattr(test, "__code__", None) if path is not None else None
    wildcard, literal = code is _WILDCARD_CODE, code is _LITERAL_CODE
    value_bind = expected.__bind__ if wildcard or literal else None
    if value_bind is not None and type(value_bind) is not str:
        wildcard = literal = False  # not a plain name: experta's check decides
    literal_value = expected.value if literal else None
    # The fan-out to the children, when _Layout has planned one for this node (``_fanout``).
    fanout: list[Any] = [None]

    def activate(token: Any) -> Any:
        try:
            (fact,) = token.data
        except ValueError:
            return node._activate(token.copy())  # experta's own error for a malformed network
        name = None  # the one binding of a capture, a W or an L: {name: value}
        if capture:
            name, value = bind, fact
        else:
            if path is None:
                match = check(fact)
            else:
                value = fact
                try:
                    for key in path:
                        value = value[key]
                except (IndexError, KeyError, TypeError):
                    return None
                if wildcard or literal:
                    match = not literal or literal_value == value
                    name = value_bind
                else:
                    match = test(value, expected)
            if not match:
                return None
            if match is not True and (type(match) is dict or isinstance(match, _Mapping)):
                context = token.context
                for key, value in match.items():
                    if type(key) is not str and isinstance(key, tuple):  # a negated binding
                        if key[1] in context and context[key[1]] == value:
                            return False
                    else:
                        if (context[key] if key in context else value) != value:
                            return False
                        if (False, key) in context and context[(False, key)] == value:
                            return False
                if type(match) is dict:  # token.copy(), then its context updated with match
                    token = _new(_Token, (token.tag, token.data, {**context, **match}))
                else:
                    token = _copy(token)
                    token.context.update(match)
        if name is not None:  # the loop above, for the one binding
            context = token.context
            if (context[name] if name in context else value) != value:
                return False
            if (False, name) in context and context[(False, name)] == value:
                return False
            token = _new(_Token, (token.tag, token.data, {**context, name: value}))
        plan = fanout[0]
        if plan is None:
            for child in node.children:
                child.callback(token)
        else:
            plan(token, fact)
        return None

    activate._sfxeh_fanout = fanout  # type: ignore[attr-defined]
    if literal and path and type(literal_value) in _INDEXED:
        # What _fanout's index needs to know: this node passes only facts whose value at
        # ``path`` equals ``literal_value``.
        activate._sfxeh_literal = (path, literal_value)  # type: ignore[attr-defined]
    return activate


#: Value types whose equality agrees with their hash and answers a bool: a literal of one of
#: these is equal to a value of one of these only if a dict finds the one by the other.
_INDEXED = frozenset({str, int, float, bool, bytes, type(None)})

_ABSENT = object()  # a key path that does not resolve, or a value no literal child tests for


class _NotGroup:
    """NOT nodes that are all the children of one alpha node, none downstream of another: each
    gets every token that node passes, so their right memories always hold the same tokens in
    the same order.  While the quiet wiring is in place (``share``) they hold one list, which a
    token is filed in once for all of them; only the nodes with something in their left memory
    (``lefted``, kept by ``_not_left``) then count it.  experta's own wiring gets each node its
    own copy back (``unshare``)."""

    def __init__(self, nodes: list[Any], filled: list[Any]) -> None:
        self.nodes = tuple(nodes)
        self.filled = filled  # the layout's memories to wipe at the next reset
        self.shared: list[Any] | None = None
        self.entry: tuple[dict[str, Any], tuple[tuple[str, type], ...]] | None = None
        #: position -> node, for the nodes whose left memory holds something
        self.lefted: dict[int, Any] = {}

    def share(self) -> None:
        memories = [n.__dict__.get("right_memory") for n in self.nodes]
        first = memories[0]
        if type(first) is not list or any(type(m) is not list or m != first
                                          for m in memories[1:]):
            self.unshare()
            return
        for position, node in enumerate(self.nodes):
            node.__dict__["right_memory"] = first
            node.__dict__["_sfxeh_lefted"] = (self.lefted, position)
        self.shared = first
        self.entry = ({"right_memory": first}, (("right_memory", list),))
        self.lefted.clear()
        self.lefted.update((p, n) for p, n in enumerate(self.nodes) if n.left_memory)

    def unshare(self) -> None:
        if self.shared is not None:
            for node in self.nodes:
                node.__dict__["right_memory"] = list(self.shared)
        for node in self.nodes:
            node.__dict__.pop("_sfxeh_lefted", None)
        self.shared = self.entry = None


def _downstream(node: Any, seen: set[int]) -> None:
    """Add to ``seen`` the ids of the nodes reachable from ``node``'s children."""
    stack = [node]
    while stack:
        for child in stack.pop().children:
            if id(child.node) not in seen:
                seen.add(id(child.node))
                stack.append(child.node)


def _group_of(children: list[Any], filled: list[Any]) -> _NotGroup | None:
    """The ``_NotGroup`` of ``children`` if they are all quiet NOT-node right inputs of
    distinct nodes (at least two), none reachable from another; None otherwise."""
    nodes = [getattr(c.callback, "__self__", None) for c in children]
    if (len(nodes) < 2 or any(getattr(c.callback, "__func__", None) is not _not_right
                              for c in children) or len({id(n) for n in nodes}) < len(nodes)):
        return None
    members = {id(n) for n in nodes}
    for node in nodes:
        seen: set[int] = set()
        _downstream(node, seen)
        if seen & members:
            return None
    return _NotGroup(nodes, filled)


def _fanout(children: list[Any], filled: list[Any] | None = None,
            groups: dict[tuple[int, ...], _NotGroup] | None = None) -> Any:
    """A fan-out from an alpha node to its (quiet) ``children`` that costs nothing for a child
    that cannot take the token, or None where there is nothing to save.

    * Alpha index: the children that test one key path for a literal (experta's ``L``, or a
      plain value in a pattern) are looked up by the fact's value at that path, so a fact
      reaches only those whose literal it has, not every sibling (a recovery case per sensor
      puts one literal test per case under the cause type's).  A child that would have failed
      is not called (its test, and nothing else, is skipped); the others are called in their
      order among all children.  A value of another type than ``_INDEXED`` (whose equality a
      dict lookup might not answer alike) reaches every child, as before.
    * Right unlinking: a NOT node with nothing in its left memory only files the token in its
      right memory (``_not_right`` with no left token to count for); that is done here, without
      the call (a ``Chosen`` fact goes to the NOT node of every recovery case).  Where the
      children are a ``_NotGroup`` (as those NOT nodes are), the token is filed once in their
      shared right memory, and counted only by the nodes with a left memory.

    ``filled`` is the layout's list of memories to wipe at the next reset, ``groups`` its NOT
    groups by their nodes (a node reached from two parents has one group; a NOT node is in one
    group at most).
    """
    if filled is not None and groups is not None:
        key = tuple(id(getattr(c.callback, "__self__", None)) for c in children)
        group = groups.get(key)
        if group is None:
            group = _group_of(children, filled)
            taken = {id(n) for g in groups.values() for n in g.nodes}
            if group is not None and not taken.intersection(key):
                groups[key] = group
            else:
                group = None
        if group is not None:
            return _group_fan(group, _fanout(children))
    literal: dict[tuple[Any, ...], list[int]] = {}
    for position, child in enumerate(children):
        test = getattr(child.callback, "_sfxeh_literal", None)
        if test is not None:
            literal.setdefault(test[0], []).append(position)
    indexed = {path: positions for path, positions in literal.items() if len(positions) > 1}
    unlinkable = [getattr(c.callback, "__func__", None) is _not_right for c in children]
    if not indexed and sum(unlinkable) < 2:
        return None
    tested = {position for positions in indexed.values() for position in positions}
    tables: list[tuple[tuple[Any, ...], dict[Any, set[int]]]] = []
    for path, positions in indexed.items():
        table: dict[Any, set[int]] = {}
        for position in positions:
            table.setdefault(children[position].callback._sfxeh_literal[1], set()).add(position)
        tables.append((path, table))
    entries = tuple((c.callback, c.callback.__self__ if unlinkable[i] else None)
                    for i, c in enumerate(children))
    memo: dict[tuple[Any, ...], tuple[Any, ...]] = {}

    def select(key: tuple[Any, ...]) -> tuple[Any, ...]:
        passing = set(range(len(children))) - tested
        for (_, table), value in zip(tables, key):
            if value is not _ABSENT:
                passing |= table[value]
        chosen = memo[key] = tuple(entries[i] for i in sorted(passing))
        return chosen

    def fan(token: Any, fact: Any) -> None:
        selected = entries
        if tables:
            key = []
            for path, table in tables:
                value = fact
                try:
                    for part in path:
                        value = value[part]
                except (IndexError, KeyError, TypeError):
                    value = _ABSENT
                else:
                    if type(value) not in _INDEXED:
                        key = None
                        break
                    if value not in table:
                        value = _ABSENT
                key.append(value)
            if key is not None:
                key_ = tuple(key)
                found = memo.get(key_)
                selected = select(key_) if found is None else found
        info = None
        for callback, not_node in selected:
            if not_node is None or not_node.left_memory:
                callback(token)
                continue
            if info is None:  # _not_right's TokenInfo, the same for each NOT node
                info = _new(_TokenInfo, (frozenset(token.data), frozenset(token.context.items())))
            if token.tag == _VALID:
                memory = not_node.right_memory
                if not memory:
                    _note_filled(not_node)
                memory.append(info)
            else:
                not_node.right_memory.remove(info)

    return fan


def _group_fan(group: _NotGroup, per_node: Any) -> Any:
    """The fan-out to a ``_NotGroup``: ``_not_right`` of each node in turn, with the token filed
    once in their shared right memory (``per_node`` while they do not share one)."""
    nodes, lefted = group.nodes, group.lefted

    def fan(token: Any, fact: Any) -> None:
        shared = group.shared
        if shared is None:
            per_node(token, fact)
            return
        context = token.context
        info = _new(_TokenInfo, (frozenset(token.data), frozenset(context.items())))
        if token.tag == _VALID:
            if not shared:
                group.filled.append(group.entry)
            shared.append(info)
            inc = 1
        else:
            shared.remove(info)
            inc = -1
        if lefted:
            for position in sorted(lefted):
                _not_right_count(nodes[position], context, inc)

    return fan


# The quiet activations of the beta network and the conflict sets.  Each does what experta's
# activation of that node does, in the same order, on the same memories (same types, same
# contents, so experta's own code can take over when a watcher turns on), without what only a
# watcher would see: ``MATCH.info``/``MATCH.debug`` per pair tested (two calls each even when
# disabled), ``SameContextCheck.__call__`` per pair (inlined below: the same tests in the same
# order, the same error), ``token.to_info()`` (the same ``TokenInfo`` is built directly),
# ``dict()`` of a stored context that is only iterated (a dict built from the frozenset of a
# context's items iterates the same pairs in the same order), and the constructors' checks.

_new = tuple.__new__


def _negated_before_capture(key: Any) -> RuntimeError:
    return RuntimeError('Negated value "%s" present before capture.' % key[1])


def _same_context(pairs: Any, table: Any) -> bool:
    """``SameContextCheck()(dict(pairs), table)``: the same tests in the same order.  (The
    joins, where most pairs are tested, have it inlined.)"""
    for key, value in pairs:
        if key[0] is False:
            raise _negated_before_capture(key)
        if key in table and value != table[key]:
            return False
        if (False, key) in table and value == table[(False, key)]:
            return False
    return True


def _join_activation(node: Any, is_left: bool) -> Any:
    """``OrdinaryMatchNode._activate_left`` / ``_activate_right`` (experta's ``__activation``).

    A stored context is a frozenset of items: experta makes a dict of it for each pair tested;
    here it is iterated as it is (that dict would iterate the same pairs in the same order), and
    made a dict only when it is the side looked up in (the right one, on a left activation)."""
    side, other_side = ("left_memory", "right_memory") if is_left else ("right_memory", "left_memory")

    def activate(token: Any) -> None:
        context = token.context
        info = _new(_TokenInfo, (frozenset(token.data), frozenset(context.items())))
        if token.tag == _VALID:
            memory = node.__dict__[side]
            if not memory:
                state = node.__dict__  # _note_filled, inlined
                if "_sfxeh_note" in state:
                    state["_sfxeh_note"]()
            memory.append(info)
        else:
            try:
                node.__dict__[side].remove(info)
            except ValueError:
                pass
        items = context.items()
        for other_data, other_context in node.__dict__[other_side]:
            # SameContextCheck()(left context, right context), inlined
            if is_left:
                pairs, table = items, dict(other_context)
            else:
                pairs, table = other_context, context
            for key, value in pairs:
                if key[0] is False:
                    raise _negated_before_capture(key)
                if key in table and value != table[key]:
                    break
                if (False, key) in table and value == table[(False, key)]:
                    break
            else:
                new_context = {}
                for key, value in items:
                    if type(key) is str or isinstance(key, str):
                        new_context[key] = value
                for key, value in other_context:
                    if type(key) is str or not isinstance(key, tuple):  # negations: not needed
                        new_context[key] = value
                new_token = _new(_Token, (token.tag, set(token.data | other_data), new_context))
                for child in node.children:
                    child.callback(new_token)

    return activate


def _note_filled(node: Any) -> None:
    """Tell the matcher's layout that ``node`` has a memory to wipe at the next reset."""
    note = node.__dict__.get("_sfxeh_note")
    if note is not None:
        note()


def _left_changed(node: Any) -> None:
    """Keep the register of a group's NOT nodes with a left memory (``_NotGroup.lefted``)."""
    lefted = node.__dict__.get("_sfxeh_lefted")
    if lefted is not None:
        register, position = lefted
        if node.left_memory:
            register[position] = node
        else:
            register.pop(position, None)


def _not_left(node: Any, token: Any) -> None:
    """``NotNode._activate_left``."""
    right_memory = node.right_memory
    valid = token.tag == _VALID
    left_memory = node.left_memory
    state = node.__dict__
    if valid and not left_memory and "_sfxeh_note" in state:  # _note_filled, inlined
        state["_sfxeh_note"]()
    lefted = "_sfxeh_lefted" in state  # is _left_changed to run?
    if not right_memory:
        info = _new(_TokenInfo, (frozenset(token.data), frozenset(token.context.items())))
        if valid:
            left_memory[info] = 0
        else:
            del left_memory[info]
        if lefted:
            _left_changed(node)
        for child in node.children:
            child.callback(token)
        return
    items = token.context.items()
    count = 0
    for _, right_context in right_memory:
        if _same_context(items, dict(right_context)):
            count += 1
            if not valid:
                break
    if count == 0:
        for child in node.children:
            child.callback(token)
    info = _new(_TokenInfo, (frozenset(token.data), frozenset(token.context.items())))
    if valid:
        left_memory[info] = count
    else:
        del left_memory[info]
    if lefted:
        _left_changed(node)


def _not_right(node: Any, token: Any) -> None:
    """``NotNode._activate_right``."""
    context = token.context
    info = _new(_TokenInfo, (frozenset(token.data), frozenset(context.items())))
    if token.tag == _VALID:
        memory = node.right_memory
        if not memory:
            state = node.__dict__  # _note_filled, inlined
            if "_sfxeh_note" in state:
                state["_sfxeh_note"]()
        memory.append(info)
        inc = 1
    else:
        inc = -1
        node.right_memory.remove(info)
    _not_right_count(node, context, inc)


def _not_right_count(node: Any, context: Any, inc: int) -> None:
    """The rest of ``NotNode._activate_right``, once the token is filed: the left tokens it
    matches counted, and those it blocks or frees passed on."""
    left_memory = node.left_memory
    for left in left_memory:
        if _same_context(left.context, context):
            left_memory[left] += inc
            new_count = left_memory[left]
            if (new_count == 0 and inc == -1) or (new_count == 1 and inc == 1):
                # left.to_valid_token() / left.to_invalid_token()
                tag = _VALID if inc == -1 else _INVALID
                new_token = _new(_Token, (tag, set(left.data), dict(left.context)))
                for child in node.children:
                    child.callback(new_token)


def _where_activate(node: Any, token: Any) -> None:
    """``WhereNode._activate`` with ``WhereCheck.__call__`` inlined, less its log line."""
    check = node.matcher
    context = token.context
    parameters = {}
    for name in check.parameters:
        parameters[name] = context.get(name)
    if check.test(**parameters):
        for child in node.children:
            child.callback(token)


class _HashedActivation(_Activation):
    """experta's ``Activation`` with its hash taken once, from what it already holds.

    experta hashes ``(rule, frozenset(facts), frozenset(context.items()))`` on every set
    operation: new frozensets each time (a Python ``Fact.__hash__`` per fact) and a Python
    ``Rule.__hash__`` that hashes every pattern.  Equal activations have equal facts and
    contexts, so a hash of those two is consistent with ``__eq__``; the rule can be left out
    (activations of different rules that collide are told apart by ``__eq__``), and the facts
    and context do not change once an activation is built.
    """

    _hash: int

    def __hash__(self) -> int:
        return self._hash


def _conflict_activate(node: Any, token: Any) -> None:
    """``ConflictSetNode._activate``.  The ``Activation`` (the same one experta builds, from the
    same frozensets) is made only when it goes into a set; a set is searched for it only when it
    is not empty (an ``Activation``'s hash is about ten Python calls)."""
    info = _new(_TokenInfo, (frozenset(token.data), frozenset(token.context.items())))
    memory = node.memory
    if token.tag == _VALID:
        if info in memory:
            return
        memory.add(info)
    else:
        memory.remove(info)  # experta catches ValueError here, which a set never raises
    context = {}
    for key, value in info.context:
        if type(key) is str or isinstance(key, str):
            context[key] = value
    activation = _HashedActivation(node.rule, info.data, context)
    # The frozensets the memory test above has hashed already (a frozenset keeps its hash);
    # the context's own when no negated binding was left out of the activation's.
    activation._hash = hash((info.data, info.context if len(context) == len(info.context)
                             else frozenset(context.items())))
    if token.tag == _VALID:
        removed = node.removed
        if removed and activation in removed:
            removed.remove(activation)
        else:
            node.added.add(activation)
    else:
        added = node.added
        if added and activation in added:
            added.remove(activation)
        else:
            node.removed.add(activation)
    mark = node.__dict__.get("_sfxeh_mark")
    if mark is not None:  # TypedReteMatcher.changes is to look at this node (_Layout.dirty)
        mark()


#: Node types whose activation only reads the token it is given (so it needs no copy of it).
_READ_ONLY_ONE_INPUT = (_ConflictSetNode, _WhereNode)
_READ_ONLY_TWO_INPUT = (_OrdinaryMatchNode, _NotNode)


def _quiet_callback(node: Any, callback: Any) -> Any:
    """The callback to wire ``node`` with while the Rete watchers are silent."""
    if getattr(callback, "__self__", None) is not node:
        return callback
    function, kind = getattr(callback, "__func__", None), type(node)
    matcher = type(getattr(node, "matcher", None))
    if function is _OneInputNode.activate:
        if kind is _FeatureTesterNode:
            return _feature_activation(node)
        if kind is _ConflictSetNode:
            return _MethodType(_conflict_activate, node)
        if kind is _WhereNode and matcher is _WhereCheck:
            return _MethodType(_where_activate, node)
        if kind in _READ_ONLY_ONE_INPUT:
            return node._activate
    elif kind in _READ_ONLY_TWO_INPUT and function in (_TwoInputNode.activate_left,
                                                        _TwoInputNode.activate_right):
        is_left = function is _TwoInputNode.activate_left
        if matcher is _SameContextCheck:
            if kind is _OrdinaryMatchNode:
                return _join_activation(node, is_left=is_left)
            return _MethodType(_not_left if is_left else _not_right, node)
        return node._activate_left if is_left else node._activate_right
    return callback


#: The ``_reset`` functions ``TypedReteMatcher.reset`` does in place, with the memories each
#: wipes: a join's (two lists), a NOT node's (a dict and a list) and a conflict set's (a set).
_WIPES: dict[Any, tuple[tuple[str, type], ...]] = {
    _OrdinaryMatchNode._reset: (("left_memory", list), ("right_memory", list)),
    _NotNode._reset: (("left_memory", dict), ("right_memory", list)),
    _ConflictSetNode._reset: (("memory", set),)}


class _Layout:
    """What ``TypedReteMatcher`` derives once from a built network."""

    def __init__(self, root: Any) -> None:
        nodes: dict[int, Any] = {}

        def visit(node: Any) -> None:  # experta's depth-first order, each node once
            if id(node) not in nodes:
                nodes[id(node)] = node
                for child in node.children:
                    visit(child.node)

        visit(root)
        ordered = list(nodes.values())
        # How each node with a memory is wiped: experta's ``_reset`` of the three node types
        # with one, done in place (a Python call per node fewer: 33 on the paper's network),
        # and any other node's own ``_reset``.
        self.wipes: tuple[tuple[dict[str, Any], tuple[tuple[str, type], ...]], ...] = tuple(
            (n.__dict__, _WIPES[type(n)._reset]) for n in ordered if type(n)._reset in _WIPES)
        self.memories = tuple(n._reset for n in ordered
                              if type(n)._reset not in _WIPES
                              and type(n)._reset is not _NoMemory._reset)
        self.conflict_sets = tuple(n for n in ordered if isinstance(n, _ConflictSetNode))
        self.plain_sets = all(type(n).get_activations is _ConflictSetNode.get_activations
                              for n in self.conflict_sets)
        # The conflict sets the quiet wiring has given something since the last ``changes()``,
        # by position: each quiet activation of a conflict set notes its node's, so that
        # ``changes()`` looks at those, in the network's order, rather than at every conflict
        # set after every change (19 nodes, two attribute reads each, about 1.5 us a call).
        self.dirty: list[int] = []
        # experta's wiring (the lists themselves, so a rebuild extends them) and the quiet one.
        self.loud = {n: n.children for n in ordered if n is not root}
        self.quiet = {n: [_ChildNode(c.node, _quiet_callback(c.node, c.callback)) for c in kids]
                      for n, kids in self.loud.items()}
        # The root's table: per fact class, the callbacks experta's root would reach through that
        # class's type test (which always passes for it), in experta's order.
        types = {self._typed(c) for c in root.children} - {None}
        self.routes: dict[Any, tuple[Any, ...]] = {}
        for fact_type in types | {None}:
            route: list[Any] = []
            for child in root.children:
                typed = self._typed(child)
                if typed is None:
                    route.append(_quiet_callback(child.node, child.callback))
                elif typed is fact_type:
                    route.extend(c.callback for c in self.quiet[child.node])
            self.routes[fact_type] = tuple(route)
        self.untyped = self.routes.pop(None)
        # What the next reset is to wipe: everything (``full``: the first reset, and any after
        # experta's own wiring ran), or the memories the quiet wiring noted as filled (each
        # entry one of ``wipes``; a conflict set's noted through ``dirty``, a NOT group's shared
        # right memory as its ``_NotGroup.entry``), so that a reset costs nothing for a rule
        # whose memories stayed empty.
        self.full = True
        self.filled: list[tuple[dict[str, Any], tuple[tuple[str, type], ...]]] = []
        self.touched: list[int] = []  # positions of conflict sets given something since then
        by_node = {id(memory): (memory, names) for memory, names in self.wipes}
        self.set_wipes = tuple(by_node[id(n.__dict__)] for n in self.conflict_sets
                               if id(n.__dict__) in by_node)
        if len(self.set_wipes) != len(self.conflict_sets):  # pragma: no cover - a set subclass
            self.set_wipes = ()
        # Each quiet alpha activation's fan-out to its children (``_fanout``), where it saves.
        self.groups: dict[tuple[int, ...], _NotGroup] = {}
        # Only the activations this layout made: one of a network already on the quiet wiring
        # (a layout a test makes while it runs) leaves the matcher's own alone.
        made = {id(q.callback) for n, kids in self.loud.items()
                for c, q in zip(kids, self.quiet[n]) if q.callback is not c.callback}
        for kids in self.quiet.values():
            for child in kids:
                cell = getattr(child.callback, "_sfxeh_fanout", None)
                if cell is not None and id(child.callback) in made:
                    cell[0] = _fanout(self.quiet[child.node], self.filled, self.groups)

    def adopt(self) -> None:
        """Make the conflict sets note themselves in this layout's ``dirty``, and the other nodes
        with a memory their filling in its ``filled`` (the matcher whose layout this is calls
        it; another layout of the same network only reads it)."""
        for position, csn in enumerate(self.conflict_sets):
            csn.__dict__["_sfxeh_mark"] = _partial(self.dirty.append, position)
        sets = {id(csn.__dict__) for csn in self.conflict_sets}
        for entry in self.wipes:
            if id(entry[0]) not in sets:
                entry[0]["_sfxeh_note"] = _partial(self.filled.append, entry)

    def share(self, quiet: bool) -> None:
        """The NOT groups' shared right memories in place for the quiet wiring, or each node's
        own for experta's."""
        for group in self.groups.values():
            if quiet:
                group.share()
            else:
                group.unshare()

    @staticmethod
    def _typed(child: Any) -> Any:
        """The class a root child's type test passes, if the child is a plain type test."""
        node = child.node
        if (type(node) is _FeatureTesterNode and isinstance(node.matcher, _TypeCheck)
                and getattr(child.callback, "__self__", None) is node
                and child.callback.__func__ is _OneInputNode.activate):
            return node.matcher.fact_type
        return None


#: The loggers experta's Rete nodes and checks log to (MATCHER debug, MATCH info and debug):
#: while neither would log, the network can run on the quiet wiring.
_MATCH, _MATCHER = _watchers.MATCH, _watchers.MATCHER


class TypedReteMatcher(_ReteMatcher):
    """experta's Rete matcher with typed root routing, a flat reset, and copy-free wiring.

    * ``reset``: experta's recursive reset visits a node once per parent (375 visits for the 200
      nodes of the paper's network) and logs each; we reset each node with a memory once.
    * ``changes``: experta collects the activations of every conflict-set node after every
      change; we skip the (many) nodes with nothing to report, and keep the list of those nodes
      per matcher (experta's ``lru_cache(maxsize=1)`` is shared by all matchers, so two engines
      used in turn rebuild it on every call, and it keeps the last matcher alive).
    * While no Rete watcher would log, the network runs on a second wiring of the same nodes:
      callbacks go straight to the node's activation, without experta's per-node token copy and
      watcher test (see ``_feature_activation``), and the root sends a fact straight to the children
      of its class's type test.  When a watcher is on, experta's own wiring and root are used.
      On the quiet wiring each node's activation is experta's without what only a watcher would
      see (the alpha checks, ``_join_activation``, ``_not_left``/``_not_right``,
      ``_where_activate``, ``_conflict_activate``): the same tokens, memories and activations,
      in the same order (tests/unit/test_compat.py compares them node by node and after every
      change), at 5760 -> 3311 Python calls per handling of the paper's conflict case
      (3560 -> 2192 missing, 3877 -> 2351 uncertain; with ``Fact.update`` and the depth key).

    Measured on the paper's network (200 nodes, 28 conflict-set nodes): a reset 120 -> 10 us,
    a ``changes()`` with nothing to propagate 6.5 -> 1.2 us (about 22 calls per handling); the
    three together take the median handling from 3.67 / 3.39 / 4.89 ms to 3.16 / 2.70 / 4.27 ms
    (missing / uncertain / conflict, 6 alternating runs of 400 handlings each).

    What a rule costs when no fact reaches it (benchmarks/bench_rules.py, 30 bodies, 23 to 324
    rules: 13.4 / 13.0 / 21.5 us per rule before, CLIPS 0.8 / 2.0 / 1.8):

    * the alpha index (``_fanout``): a fact reaches only the sibling literal tests it passes;
    * right unlinking and NOT groups (``_NotGroup``): a token for the NOT nodes of every
      recovery case is filed once, and counted only by the nodes with a left memory;
    * the reset wipes the memories the quiet wiring noted as filled (``_Layout.filled``),
      in place, not every node's with three new containers per rule.
    """

    _layout: _Layout | None = None  # set by _layout_of, dropped with the network it describes
    _quiet = False  # is the quiet wiring in place?

    def build_network(self) -> None:
        self._wire(quiet=False)  # experta extends its own wiring
        super().build_network()
        self.__dict__.pop("_layout", None)  # whatever was derived from the old network is stale

    def _layout_of(self) -> _Layout:
        layout = self.__dict__.get("_layout")
        if layout is None:
            layout = self.__dict__["_layout"] = _Layout(self.root_node)
            layout.adopt()
        return layout

    def _wire(self, quiet: bool) -> None:
        if self.__dict__.get("_quiet", False) is quiet:
            return
        layout = self.__dict__.get("_layout")
        if layout is not None:
            if not quiet:
                layout.share(False)
                layout.full = True  # experta's code fills memories without noting them
            for node, children in (layout.quiet if quiet else layout.loud).items():
                node.children = children
            if quiet:
                layout.share(True)
        self.__dict__["_quiet"] = quiet and layout is not None

    def _get_conflict_set_nodes(self) -> tuple[Any, ...]:  # type: ignore[override]
        return self._layout_of().conflict_sets

    def reset(self) -> None:
        if _watchers.MATCHER.isEnabledFor(logging.DEBUG):
            self._wire(quiet=False)  # each NOT node its own right memory, for experta's reset
            return super().reset()
        layout = self._layout_of()
        # An empty memory is left as it is and a filled one emptied in place (the same empty
        # list, dict or set experta's ``_reset`` would put there): a new container per memory
        # was three per rule and reset, each one the garbage collector then tracks and visits.
        # Only the memories noted as filled since the last reset are looked at, unless
        # experta's wiring ran since (a Rete watcher was on) or this is the first reset.
        full = layout.full or not layout.set_wipes
        touched = layout.touched
        touched += layout.dirty  # conflict sets filled since the last changes()
        if not full:
            set_wipes, filled = layout.set_wipes, layout.filled
            for position in touched:
                filled.append(set_wipes[position])
        for memory, names in (layout.wipes if full else layout.filled):
            for name, kind in names:
                held = memory[name] if name in memory else None
                if type(held) is kind:
                    if held:
                        held.clear()
                else:
                    memory[name] = kind()
        layout.filled.clear()
        touched.clear()
        if full:
            layout.full = False
            if self._quiet:
                layout.share(True)  # a memory replaced above is shared again
        for group in layout.groups.values():
            group.lefted.clear()
        for reset_memory in layout.memories:
            reset_memory()
        return None

    def changes(self, adding: Any = None, deleting: Any = None) -> tuple[list[Any], list[Any]]:
        layout = self._layout
        if layout is None:
            layout = self._layout_of()
        if _MATCH.isEnabledFor(logging.INFO) or _MATCHER.isEnabledFor(logging.DEBUG):
            self._wire(quiet=False)
            root = self.root_node
            for fact in deleting or ():
                _BusNode.remove(root, fact)
            for fact in adding or ():
                _BusNode.add(root, fact)
        else:
            if not self._quiet:
                self._wire(quiet=True)
            routes, untyped = layout.routes, layout.untyped
            for fact in deleting or ():
                # Token.invalid(fact), as Token.__new__ builds it for a fact
                token = _new(_Token, (_INVALID, {fact}, {})) if isinstance(fact, _Fact) \
                    else _Token.invalid(fact)
                for callback in routes.get(type(fact), untyped):
                    callback(token)
            for fact in adding or ():
                token = _new(_Token, (_VALID, {fact}, {})) if isinstance(fact, _Fact) \
                    else _Token.valid(fact)
                for callback in routes.get(type(fact), untyped):
                    callback(token)
        added: list[Any] = []
        removed: list[Any] = []
        dirty = layout.dirty
        if self._quiet and layout.plain_sets:  # only quiet activations were made
            if dirty:
                conflict_sets = layout.conflict_sets
                positions = dirty if len(dirty) == 1 else sorted(set(dirty))
                layout.touched += positions  # for the next reset
                for position in positions:
                    csn = conflict_sets[position]  # ConflictSetNode.get_activations, in place
                    if csn.added or csn.removed:
                        added += csn.added
                        removed += csn.removed
                        csn.added = set()
                        csn.removed = set()
                dirty.clear()
            return added, removed
        for csn in layout.conflict_sets:
            if csn.added or csn.removed:
                c_added, c_removed = csn.get_activations()
                added.extend(c_added)
                removed.extend(c_removed)
        layout.touched += dirty
        dirty.clear()
        return added, removed

    def print_network(self) -> str:  # pragma: no cover - experta's graphviz dump
        self._wire(quiet=False)  # it names each edge by its callback
        return super().print_network()


def _copy(token: Any) -> Any:
    """``token.copy()`` without experta's type checks (``Token.__new__`` asserts isinstance over
    every fact of every token it builds), for the tokens of sfxeh's own network only: experta's
    ``Token`` class is left as it is for everyone else."""
    return _new(type(token), (token.tag, token.data.copy(), token.context.copy()))


def _plain_fact(fact: Any) -> bool:
    """Is ``fact`` one of ours with only plain values and ordinary keys, or experta's empty
    ``InitialFact`` (which ``reset`` declares)?

    Such a fact cannot hold a conditional element (a pattern's ``W``/``L``/``P``) or a nested
    accessor key, the two things experta's ``declare`` looks for before declaring.
    """
    if not isinstance(fact, Fact):
        return type(fact) is _InitialFact and not fact
    for key, value in fact.items():
        if type(value) not in _PLAIN or type(key) is not str or "__" in key:
            return False
    return True


_FACTID = _Fact.__dict__["__factid__"]


def _fact_id(fact: Any) -> frozenset[Any]:
    """``FactList._get_fact_id``: the class and the items but the special (``__x__``) ones."""
    return frozenset([fact.__class__, *[
        (k, v) for k, v in fact.items()
        if not ((type(k) is str or isinstance(k, str)) and k[:2] == "__"
                and k[-2:] == "__")]])


class FastEngineMixin:
    """``reset()`` without ``inspect.signature`` of every deffacts each time; ``run()`` without
    formatting every firing's facts for a log line nobody reads; ``declare()`` and ``retract()``
    of plain facts without experta's generic checks per fact (the watchers' behaviour is kept
    when enabled)."""

    def declare(self, *facts: Any) -> Any:
        """experta's ``declare`` and ``FactList.declare``, in one pass, for facts ``_plain_fact``
        accepts while the FACTS watcher is silent: the same validation, duplicate rule, fact ids
        and agenda update, at about a third of the Python calls (a handling declares 25 to 700
        facts).  Anything else goes to experta unchanged."""
        if not self.facts:  # type: ignore[attr-defined]
            _watchers.ENGINE.warning("Declaring fact before reset()")
        return self._declare(facts)

    def _declare(self, facts: tuple[Any, ...]) -> Any:
        """experta's private ``__declare`` (``declare`` less its warning), fast for plain facts."""
        if _watchers.FACTS.isEnabledFor(logging.INFO):
            return self._KnowledgeEngine__declare(*facts)  # type: ignore[attr-defined]
        for fact in facts:
            if not _plain_fact(fact):
                return self._KnowledgeEngine__declare(*facts)  # type: ignore[attr-defined]
        factlist = self.facts  # type: ignore[attr-defined]
        counter = factlist.reference_counter
        last = None
        for fact in facts:
            fact.validate()
            fact_id = frozenset([fact.__class__, *fact.items()])
            if fact_id not in counter:
                counter[fact_id] = 1  # Counter's += 1 on a new key, without its __missing__
            elif factlist.duplication:
                counter[fact_id] += 1
            else:
                last = None
                continue
            index = factlist.last_index
            if type(fact).__factid__ is _FACTID:
                dict.__setitem__(fact, "__factid__", index)  # the property's setter
            else:
                fact.__factid__ = index
            factlist[index] = fact
            factlist.last_index = index + 1
            factlist.added.append(fact)
            last = fact
        if not self.running:  # type: ignore[attr-defined]
            added, removed = self.get_activations()  # type: ignore[attr-defined]
            self.strategy.update_agenda(self.agenda, added, removed)  # type: ignore[attr-defined]
        return last

    def retract(self, idx_or_declared_fact: Any) -> None:
        """experta's ``retract`` and ``FactList.retract`` in one pass, while the FACTS watcher is
        silent: the same lookup, error, reference count and agenda update.  Anything else
        (another fact list, an index given as a fact-id mapping) goes to experta unchanged, which
        hands it to the fact list's own ``retract``."""
        factlist = self.facts  # type: ignore[attr-defined]
        if (_watchers.FACTS.isEnabledFor(logging.INFO) or type(factlist) is not _FactList
                or not isinstance(idx_or_declared_fact, (int, _Fact))):
            return super().retract(idx_or_declared_fact)  # type: ignore[misc]
        idx = (idx_or_declared_fact if isinstance(idx_or_declared_fact, int)
               else idx_or_declared_fact.__factid__)
        if idx not in factlist:
            raise IndexError("Fact not found.")
        fact = factlist[idx]
        fact_id = _fact_id(fact)
        counter = factlist.reference_counter
        counter[fact_id] -= 1
        if counter[fact_id] == 0:
            counter.pop(fact_id)
        factlist.removed.append(fact)
        del factlist[idx]
        if not self.running:  # type: ignore[attr-defined]
            added, removed = self.get_activations()  # type: ignore[attr-defined]
            self.strategy.update_agenda(self.agenda, added, removed)  # type: ignore[attr-defined]
        return None

    def reset(self, **kwargs: Any) -> None:
        """experta's ``reset``.  Without keyword arguments every deffacts is called without any
        (experta passes each only the arguments its signature names), so no signature is read."""
        if kwargs:
            return super().reset(**kwargs)  # type: ignore[misc]
        self.agenda = _Agenda()
        self.facts = _FactList()
        self.matcher.reset()  # type: ignore[attr-defined]
        self._declare(tuple(fact for deffact in self.get_deffacts() for fact in deffact()))
        self.running = False
        return None

    def get_deffacts(self) -> Any:
        cached = self.__dict__.get("_deffacts_cache")
        if cached is None:
            cached = self.__dict__["_deffacts_cache"] = super().get_deffacts()  # type: ignore[misc]
        return cached

    def run(self, steps: float = float("inf")) -> None:
        if _watchers.worth("AGENDA", "DEBUG") or _watchers.RULES.isEnabledFor(logging.INFO):
            return super().run(steps)  # type: ignore[misc]
        # experta's Strategy.update_agenda only adds ACTIVATIONS log lines to _update_agenda, and
        # Rule.__call__ on a network rule (never bound: _wrapped_self is None) only keeps the
        # bindings its function takes; both are done here directly, once per firing.
        strategy = self.strategy  # type: ignore[attr-defined]
        update = (strategy.update_agenda if _watchers.worth("ACTIVATIONS", "INFO")
                  else strategy._update_agenda)
        matcher = self.matcher  # type: ignore[attr-defined]
        self.running = True
        while steps > 0 and self.running:
            facts, agenda = self.facts, self.agenda  # type: ignore[attr-defined]
            if type(facts) is _FactList:  # FactList.changes: the lists, and new ones in place
                added, removed = matcher.changes(facts.added, facts.removed)
                facts.added, facts.removed = [], []
            else:
                added, removed = matcher.changes(*facts.changes)
            update(agenda, added, removed)
            if type(agenda) is _Agenda:  # Agenda.get_next
                activations = agenda.activations
                activation = activations.pop() if activations else None
            else:
                activation = agenda.get_next()
            if activation is None:
                break
            steps -= 1
            rule = activation.rule
            wanted = rule._wrapped_args
            # not k.startswith("__"), without a call per binding
            if wanted:
                kwargs = {k: v for k, v in activation.context.items()
                          if k in wanted and k[:2] != "__"}
            else:
                kwargs = {k: v for k, v in activation.context.items() if k[:2] != "__"}
            if rule._wrapped_self is None and rule._wrapped is not None:
                rule._wrapped(self, **kwargs)
            else:
                rule(self, **kwargs)
        self.running = False

__all__ = ["FastEngineMixin", "TypedReteMatcher"]

"""sfxeh.handling.adapter and sfxeh.handling.fastrete: importing experta 1.9.4 on Python >= 3.10, without touching the root logger."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from importlib import metadata
from typing import Any
from pathlib import Path

import pytest

import sfxeh.handling.adapter as adapter
import sfxeh.handling.fastrete as fastrete

ROOT = Path(__file__).resolve().parents[3]
FROZENDICT = metadata.version("frozendict")
OLD_FROZENDICT = FROZENDICT == "1.2"


def fresh_python(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a new interpreter that can import sfxeh from this checkout."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120
    )


def fresh_json(code: str):
    done = fresh_python(code)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_imports_on_this_python():
    assert sys.version_info >= (3, 10)
    assert adapter.EXPERTA_VERSION == metadata.version("experta") == "1.9.4"
    for name in adapter.__all__:
        assert getattr(adapter, name) is not None, name
    assert issubclass(adapter.PlainDepthStrategy, adapter.DepthStrategy)


def test_import_leaves_root_logger_alone():
    handlers = fresh_json(
        "import json, logging, sfxeh.handling.adapter, sfxeh.handling.fastrete\n"
        "print(json.dumps([repr(h) for h in logging.getLogger().handlers]))"
    )
    assert handlers == []


def test_import_keeps_the_applications_own_handlers():
    result = fresh_json(
        "import json, logging\n"
        "logging.basicConfig()\n"
        "mine = list(logging.getLogger().handlers)\n"
        "import sfxeh.handling.adapter, sfxeh.handling.fastrete\n"
        "print(json.dumps([len(mine), logging.getLogger().handlers == mine]))"
    )
    assert result == [1, True]


def test_plain_experta_import_adds_a_root_handler():
    """Without our module, importing experta configures the root logger: the guard is needed."""
    done = fresh_python(
        "import json, logging, experta\n"
        "print(json.dumps(len(logging.getLogger().handlers)))"
    )
    if done.returncode != 0:
        pytest.skip(f"experta does not import without the shim: {done.stderr.strip().splitlines()[-1]}")
    assert json.loads(done.stdout.strip().splitlines()[-1]) >= 1


def test_experta_with_only_the_collections_alias_adds_a_root_handler():
    """The same with the aliasing done by hand: the handler comes from experta, not the alias."""
    count = fresh_json(
        "import collections, collections.abc, json, logging\n"
        "for n in ('Mapping', 'MutableMapping', 'Sequence', 'Iterable', 'Hashable', 'Callable'):\n"
        "    setattr(collections, n, getattr(collections.abc, n))\n"
        "import experta\n"
        "print(json.dumps(len(logging.getLogger().handlers)))"
    )
    assert count >= 1


@pytest.mark.skipif(sys.version_info < (3, 10), reason="collections.Mapping exists before 3.10")
@pytest.mark.skipif(not OLD_FROZENDICT, reason=f"frozendict {FROZENDICT} imports on its own")
def test_experta_without_the_shim_fails_on_new_python():
    done = fresh_python("import experta")
    assert done.returncode != 0
    assert "AttributeError" in done.stderr
    assert "collections" in done.stderr and "Mapping" in done.stderr


def test_shim_does_not_replace_existing_collections_names():
    import collections
    import collections.abc

    for name in ("Mapping", "MutableMapping", "Sequence", "Iterable", "Hashable", "Callable"):
        assert getattr(collections, name) is getattr(collections.abc, name)
    assert collections.OrderedDict is not None


def _tiny_engine(strategy_class):
    from sfxeh.handling.adapter import Fact, KnowledgeEngine, Rule

    class Tiny(KnowledgeEngine):
        __strategy__ = strategy_class

        def __init__(self):
            super().__init__()
            self.fired: list[str] = []

        @Rule(Fact(kind="a"), salience=5)
        def high(self):
            self.fired.append("high")

        @Rule(Fact(kind="a"), Fact(kind="b"))
        def pair(self):
            self.fired.append("pair")

        @Rule(Fact(kind="b"), salience=-1)
        def low(self):
            self.fired.append("low")

    engine = Tiny()
    engine.reset()
    engine.declare(Fact(kind="a"), Fact(kind="b"), Fact(kind="a", n=2))
    return engine


def test_plain_depth_strategy_key_matches_experta():
    engine = _tiny_engine(adapter.PlainDepthStrategy)
    activations = list(engine.agenda.activations)
    assert len(activations) == 5  # high ×2, pair ×2, low ×1
    plain, original = adapter.PlainDepthStrategy(), adapter.DepthStrategy()
    keys = [plain.get_key(a) for a in activations]
    assert keys == [original.get_key(a) for a in activations]
    assert {k[0] for k in keys} == {5, 0, -1}
    assert all(k[1] == sorted(k[1], reverse=True) for k in keys)


def test_plain_depth_strategy_fires_in_experta_order():
    plain = _tiny_engine(adapter.PlainDepthStrategy)
    original = _tiny_engine(adapter.DepthStrategy)
    plain.run()
    original.run()
    assert plain.fired == original.fired
    assert plain.fired[:2] == ["high", "high"] and plain.fired[-1] == "low"


def test_only_compat_imports_experta():
    importers = []
    for path in sorted((ROOT / "sfxeh").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            elif (isinstance(node, ast.Call) and node.args
                  and isinstance(node.args[0], ast.Constant)
                  and getattr(node.func, "attr", getattr(node.func, "id", "")) in
                  ("import_module", "__import__")):
                names = [str(node.args[0].value)]
            else:
                continue
            if any(n == "experta" or n.startswith("experta.") for n in names):
                importers.append(path.relative_to(ROOT).as_posix())
    assert importers and set(importers) == {"sfxeh/handling/adapter.py"}


# -- the Rete shims (TypedReteMatcher, FastEngineMixin) against plain experta -------------------


def _rich_engine(shimmed: bool):
    """An engine exercising joins, bindings, NOT, TEST, EXISTS, negated constraints and modify,
    with our matcher and mixin (``shimmed``) or with plain experta's."""
    from experta import EXISTS as _EXISTS
    from experta.matchers import ReteMatcher

    from sfxeh.handling.adapter import AS, FORALL, NOT, TEST, Fact, Field, KnowledgeEngine, L, Rule, W

    class Item(Fact):
        name = Field(str, mandatory=True)
        size = Field(int, mandatory=True)

    class Tag(Fact):
        name = Field(str, mandatory=True)
        tag = Field(str, mandatory=True)

    class Step(Fact):
        n = Field(int, mandatory=True)

    bases = (fastrete.FastEngineMixin, KnowledgeEngine) if shimmed else (KnowledgeEngine,)

    class Rules(*bases):
        __strategy__ = adapter.PlainDepthStrategy
        __matcher__ = fastrete.TypedReteMatcher if shimmed else ReteMatcher

        def __init__(self):
            super().__init__()
            self.fired: list = []

        def _log(self, rule, **values):
            self.fired.append((rule, tuple(sorted(values.items()))))

        @Rule(AS.step << Step(n=W("n")), TEST(lambda n: n < 3), salience=-5)
        def advance(self, step, n):
            self._log("advance", n=n)
            self.modify(step, n=n + 1)

        @Rule(Item(name=W("x"), size=W("s")), Tag(name=W("x"), tag=W("t")), Step(n=W("n")))
        def tagged(self, x, s, t, n):
            self._log("tagged", x=x, s=s, t=t, n=n)

        @Rule(Item(name=W("x")), NOT(Tag(name=W("x"))), salience=2)
        def untagged(self, x):
            self._log("untagged", x=x)

        @Rule(Item(name=W("x"), size=~L(1)), TEST(lambda x: x != "c"), salience=1)
        def not_one(self, x):
            self._log("not_one", x=x)

        @Rule(_EXISTS(Tag(tag="red")), salience=3)
        def some_red(self):
            self._log("some_red")

        # Two patterns binding the same slot to different names: their alpha nodes are siblings
        # under Item's type test, so a node writing to the token it shares with its sibling
        # would leak one binding into the other's join (each would then fire only for "b").
        @Rule(Item(name=W("x")), Tag(name=W("y"), tag="blue"), salience=-1)
        def cross_x(self, x, y):
            self._log("cross_x", x=x, y=y)

        @Rule(Item(name=W("y")), Tag(name=W("x"), tag="blue"), salience=-2)
        def cross_y(self, x, y):
            self._log("cross_y", x=x, y=y)

        @Rule(AS.tag << Tag(tag="blue"), Step(n=2), salience=4)
        def drop_blue(self, tag):
            self._log("drop_blue", name=tag["name"])
            self.retract(tag)

        @Rule(FORALL(Item(name=W("x")), Tag(name=W("x"))), salience=6)
        def all_tagged(self):
            self._log("all_tagged")

        # A NOT between two joins, on a binding, then a TEST over bindings of both sides.
        @Rule(Item(name=W("x"), size=W("s")), NOT(Tag(name=W("x"), tag="red")), Step(n=W("n")),
              TEST(lambda s, n: s > n), salience=-3)
        def unred(self, x, s, n):
            self._log("unred", x=x, s=s, n=n)

        # A negated binding on the right of a join: every tag of another item.
        @Rule(Item(name=W("x")), Tag(name=~W("x"), tag=W("t")), salience=-4)
        def other_tag(self, x, t):
            self._log("other_tag", x=x, t=t)

    return Rules()


def _facts_of(engine):
    """The fact classes the rules of ``engine`` use, by name."""
    found = {}
    for rule in engine.get_rules():
        stack = list(rule)
        while stack:
            ce = stack.pop()
            if isinstance(ce, adapter.Fact):
                found[type(ce).__name__] = type(ce)
            elif isinstance(ce, tuple):
                stack.extend(ce)
    return found


def _play(engine, rounds: int = 2):
    """Reset and run ``engine`` ``rounds`` times; the rules fired and the facts left, per round.

    Round 1 also tags "c" (so FORALL holds until the blue tag is retracted); round 2 accepts
    duplicate facts (two equal Items and Tags with their own ids)."""
    kinds = _facts_of(engine)
    Item, Tag, Step = kinds["Item"], kinds["Tag"], kinds["Step"]
    out = []
    for r in range(rounds):
        engine.fired = []
        engine.reset()
        engine.facts.duplication = r == 2
        engine.declare(Item(name="a", size=1), Item(name="b", size=2), Item(name="c", size=3))
        engine.declare(Tag(name="a", tag="red"), Tag(name="b", tag="blue"), Step(n=r))
        engine.declare(Item(name="a", size=1), Tag(name="b", tag="blue"))  # refused but round 2
        if r == 1:
            engine.declare(Tag(name="c", tag="green"))
        engine.run()
        left = sorted((type(f).__name__, f["__factid__"], repr(f)) for f in engine.facts.values())
        out.append((engine.fired, left))
    return out


def _all_nodes(root):
    seen, stack = {}, [root]
    while stack:
        node = stack.pop()
        if id(node) not in seen:
            seen[id(node)] = node
            stack.extend(child.node for child in node.children)
    return list(seen.values())


def _memories(node):
    return [getattr(node, name) for name in ("left_memory", "right_memory", "memory")
            if hasattr(node, name)]


def test_shimmed_engine_fires_like_plain_experta():
    shimmed, plain = _play(_rich_engine(True), 3), _play(_rich_engine(False), 3)
    assert shimmed == plain
    fired = [rule for rnd in shimmed for rule, _ in rnd[0]]
    # The program is not vacuous: every rule fires somewhere, modify and retract included.
    assert {"advance", "tagged", "untagged", "not_one", "some_red", "drop_blue", "all_tagged",
            "unred", "other_tag"} <= set(fired)
    assert fired.count("cross_x") == fired.count("cross_y") >= 3
    assert len(shimmed[2][1]) > len(shimmed[0][1])  # round 2 kept the duplicates


def _by_rule(activations, matcher):
    """``activations`` in conflict-set order, each node's sorted by facts and context."""
    order = {id(node.rule): i for i, node in enumerate(fastrete._Layout(matcher.root_node).conflict_sets)}
    return sorted(activations, key=lambda a: (order[id(a[0])], a[1], repr(a[2])))


def _recording(engine):
    """Make ``engine``'s matcher log, after every ``changes()``, the activations it returned
    and the memory of every node (in the network's order).

    The activations are logged in conflict-set order, and within one conflict set sorted: a
    node's activations come out of a set, in an order set by their hashes, which the quiet
    wiring's activations do not share with experta's (experta's own order moves with the hash
    seed and with function addresses; the agenda orders them by key, which the fired lists
    compared by the callers show)."""
    matcher, log = engine.matcher, []
    nodes = list(fastrete._Layout(matcher.root_node).loud)
    original = matcher.changes

    def changes(adding=None, deleting=None):
        added, removed = original(adding, deleting)
        activations = [_by_rule([(a.rule, sorted(f["__factid__"] for f in a.facts),
                                  list(a.context.items())) for a in acts], matcher)
                       for acts in (added, removed)]
        log.append((activations, [_node_state(n) for n in nodes]))
        return added, removed

    matcher.changes = changes
    return log


def _same_when_loud(engine: Any, log: list[Any], quiet: Any, play: Any, more_than: int) -> None:
    """``play()`` again with the MATCHER watcher at DEBUG (experta's own wiring runs): the same
    result as the quiet run's ``quiet``, and the same memories logged step by step (``log``
    holds the quiet run's, at least ``more_than`` of them; the loud run's replace them)."""
    import logging

    from experta import watchers

    quiet_log, log[:] = list(log), []
    level = watchers.MATCHER.level
    watchers.MATCHER.setLevel(logging.DEBUG)
    try:
        loud = play()
        assert not engine.matcher._quiet  # experta's own wiring ran
    finally:
        watchers.MATCHER.setLevel(level)
    assert quiet == loud
    assert len(quiet_log) == len(log) > more_than
    for step, (mine, theirs) in enumerate(zip(quiet_log, log)):
        assert mine == theirs, step


def test_quiet_wiring_keeps_experta_memories_and_activations():
    """The same engine run on the quiet wiring and on experta's own (a Rete watcher on): after
    every change, the same activations in the same order and the same memories in every node."""
    engine = _rich_engine(True)
    log = _recording(engine)
    quiet = _play(engine, 3)
    assert engine.matcher._quiet  # the quiet wiring ran
    _same_when_loud(engine, log, quiet, lambda: _play(engine, 3), more_than=50)
    kinds = {type(n).__name__ for n in fastrete._Layout(engine.matcher.root_node).loud}
    assert {"OrdinaryMatchNode", "NotNode", "WhereNode", "ConflictSetNode"} <= kinds
    assert any(state for _, states in log for state in states)


def test_fast_reset_leaves_every_node_memory_empty():
    engine = _rich_engine(True)
    _play(engine, 1)
    nodes = _all_nodes(engine.matcher.root_node)
    assert any(any(m) for n in nodes for m in _memories(n))  # the run left something to wipe
    engine.matcher.reset()
    assert all(not m for n in nodes for m in _memories(n))
    # ... the same state experta's own recursive reset leaves.
    plain = _rich_engine(False)
    _play(plain, 1)
    plain.matcher.reset()
    assert all(not m for n in _all_nodes(plain.matcher.root_node) for m in _memories(n))


def test_matcher_layout_follows_a_rebuilt_network():
    from experta.matchers.rete import ReteMatcher

    engine = _rich_engine(True)
    _play(engine, 1)
    matcher = engine.matcher
    before = matcher._get_conflict_set_nodes()
    matcher.build_network()  # experta wires every rule a second time
    after = matcher._get_conflict_set_nodes()
    assert len(after) == 2 * len(before) and set(before) <= set(after)
    # Same nodes in the same order as experta's own (uncached) traversal.
    assert after == ReteMatcher._get_conflict_set_nodes.__wrapped__(matcher)
    _play(engine, 1)
    matcher.reset()
    assert all(not m for n in _all_nodes(matcher.root_node) for m in _memories(n))


def test_each_matcher_keeps_its_own_conflict_set_nodes():
    one, two = _rich_engine(True), _rich_engine(True)
    nodes_one = set(_all_nodes(one.matcher.root_node))
    nodes_two = set(_all_nodes(two.matcher.root_node))
    for _ in range(2):
        assert set(one.matcher._get_conflict_set_nodes()) <= nodes_one
        assert set(two.matcher._get_conflict_set_nodes()) <= nodes_two


def _watched_records(engine, caplog):
    import logging

    from experta import watchers

    levels = {name: getattr(watchers, name).level for name in watchers.ALL}
    try:
        watchers.watch(level=logging.DEBUG)
        caplog.clear()
        with caplog.at_level(logging.DEBUG):
            result = _play(engine, 1)
        records = [(r.name, r.levelname) for r in caplog.records if r.name.startswith("experta")]
    finally:
        for name, level in levels.items():
            getattr(watchers, name).setLevel(level)
    return result, records


def test_watchers_log_as_plain_experta_when_enabled(caplog):
    from collections import Counter

    shimmed_engine = _rich_engine(True)
    quiet_before = _play(shimmed_engine, 1)
    shimmed, shimmed_records = _watched_records(shimmed_engine, caplog)
    plain, plain_records = _watched_records(_rich_engine(False), caplog)
    assert shimmed == plain == quiet_before
    counts = Counter(shimmed_records)
    assert counts == Counter(plain_records)
    for logger in ("RULES", "FACTS", "MATCH", "MATCHER", "ACTIVATIONS", "AGENDA"):
        assert any(name == f"experta.watchers.{logger}" for name, _ in counts), logger
    # Back to silent watchers, the same engine returns to the quiet wiring and still agrees.
    assert _play(shimmed_engine, 1) == quiet_before


_FIELD_VALUES = ["s", "", 0, 7, -1, True, False, 1.5, float("nan"), None, (), ("a", 1), ["a"], {"k": 1},
                 {1, 2}, frozenset({1}), b"x"]


@pytest.mark.parametrize("schema", [str, int, bool, float, tuple, list, dict, object])
def test_fast_field_gives_experta_field_verdicts(schema: type) -> None:
    """The isinstance shortcut of sfxeh.handling.adapter.Field must accept and refuse what experta does."""
    import experta

    from sfxeh.handling.adapter import Fact, Field

    class Ours(Fact):
        value = Field(schema, mandatory=True)

    class Theirs(experta.Fact):
        value = experta.Field(schema, mandatory=True)

    for value in _FIELD_VALUES:
        verdicts = []
        for cls in (Ours, Theirs):
            fact = cls(value=value)
            try:
                fact.validate()
            except ValueError as exc:
                verdicts.append(str(exc).replace(cls.__name__, "Fact"))
            else:
                verdicts.append("accepted")
        assert verdicts[0] == verdicts[1], (schema, value, verdicts)
        assert type(Ours(value=value)["value"]) is type(Theirs(value=value)["value"]), value
        assert Ours(value=value)["value"] == Theirs(value=value)["value"] or value != value


def test_fast_validate_walks_fields_as_experta_does() -> None:
    """Several fields, a missing mandatory one, a default, an experta ``Field`` among ours and a
    subclass adding a field: the first error experta reports, or none, for each fact."""
    import experta

    from sfxeh.handling.adapter import Fact, Field

    def kinds(base, field):
        class Reading(base):
            sensor = field(str, mandatory=True)
            value = field(float, default=0.0)
            tags = experta.Field(tuple, default=())
            count = field(int, mandatory=True)

        class Extended(Reading):
            note = field(str, mandatory=True)

        return Reading, Extended

    ours, theirs = kinds(Fact, Field), kinds(experta.Fact, experta.Field)
    cases = [dict(sensor="a", count=1), dict(sensor="a"), dict(count=1), dict(sensor=1, count=1),
             dict(sensor="a", count=True), dict(sensor="a", count=1, value=1),
             dict(sensor="a", count=1, tags=("x",)), dict(sensor="a", count=1, tags="x"),
             dict(sensor="a", count=1, note="n"), dict(sensor="a", count=1, note=2), {}]

    def verdict(cls, values):
        try:
            cls(**values).validate()
        except ValueError as exc:
            return str(exc)
        return "accepted"

    for values in cases:
        for mine, plain in zip(ours, theirs):
            assert verdict(mine, values) == verdict(plain, values), (mine.__name__, values)
    assert verdict(ours[0], cases[0]) == "accepted"
    assert "Mandatory field 'note'" in verdict(ours[1], cases[0])  # its own field list


def test_fast_retract_and_reset_keep_experta_fact_list_and_agenda() -> None:
    """FastEngineMixin.retract (by fact and by index, duplicates counted) and reset against
    experta's: the same facts, reference counts, activations, errors and deffacts."""
    from experta import DefFacts

    from sfxeh.handling.adapter import Fact, Field, KnowledgeEngine, MATCH, Rule

    from sfxeh.handling.fastrete import FastEngineMixin

    class Item(Fact):
        name = Field(str, mandatory=True)

    def build(fast: bool):
        bases = (FastEngineMixin, KnowledgeEngine) if fast else (KnowledgeEngine,)

        class Engine(*bases):  # type: ignore[misc]
            @DefFacts()
            def start(self):
                yield Item(name="seed")
                yield Fact(list_value=[1, 2])  # not plain: experta's own declare

            @Rule(Item(name=MATCH.n))
            def seen(self, n):
                pass

        engine = Engine()
        states = []
        for duplication in (False, True):
            engine.reset()
            engine.facts.duplication = duplication
            a = engine.declare(Item(name="a"))
            engine.declare(Item(name="a"), Item(name="b"))
            states.append(("declared", _fact_state(engine)))
            engine.retract(a)
            states.append(("by fact", _fact_state(engine)))
            engine.retract(max(engine.facts))
            states.append(("by index", _fact_state(engine)))
            try:
                engine.retract(999)
            except IndexError as exc:
                states.append(("error", str(exc)))
        return states

    assert build(True) == build(False)


def _fact_state(engine):
    return ([(i, type(f).__name__, dict(f)) for i, f in engine.facts.items()],
            sorted((sorted(map(repr, k)), v) for k, v in engine.facts.reference_counter.items()),
            [(a.rule._wrapped.__name__, sorted(f["__factid__"] for f in a.facts))
             for a in engine.agenda.activations], engine.facts.last_index)


def test_fast_declare_keeps_experta_fact_list_and_agenda() -> None:
    """FastEngineMixin.declare must leave the same facts, ids, duplicates and activations."""
    from sfxeh.handling.adapter import Fact, Field, KnowledgeEngine, MATCH, Rule
    from sfxeh.handling.fastrete import FastEngineMixin

    class Item(Fact):
        name = Field(str, mandatory=True)
        size = Field(int, default=0)

    def build(fast: bool):
        bases = (FastEngineMixin, KnowledgeEngine) if fast else (KnowledgeEngine,)

        class Engine(*bases):  # type: ignore[misc]
            @Rule(Item(name=MATCH.n), Item(name=MATCH.n, size=2))
            def pair(self, n):
                self.declare(Item(name=n + "!"))

        engine = Engine()
        engine.reset()
        returned = [engine.declare(Item(name="a")), engine.declare(Item(name="a")),
                    engine.declare(Item(name="a", size=2), Item(name="b")),
                    engine.declare(Item(name="b"), Item(name="a")),          # both duplicates
                    engine.declare(Fact(tags=["x"])), engine.declare(Fact(tags=["x"]))]
        engine.run()
        return engine, returned

    fast, fast_returned = build(True)
    slow, slow_returned = build(False)
    assert [None if r is None else dict(r) for r in fast_returned] == \
        [None if r is None else dict(r) for r in slow_returned]
    assert fast_returned[1] is None and fast_returned[3] is None  # duplicates refused
    assert [(i, type(f).__name__, dict(f)) for i, f in fast.facts.items()] == \
        [(i, type(f).__name__, dict(f)) for i, f in slow.facts.items()]
    assert fast.facts.last_index == slow.facts.last_index
    assert dict(fast.facts.reference_counter) == dict(slow.facts.reference_counter)
    assert any(dict(f).get("name") == "a!" for f in fast.facts.values())


def test_fast_declare_still_refuses_invalid_facts() -> None:
    from sfxeh.handling.adapter import Fact, Field, KnowledgeEngine
    from sfxeh.handling.fastrete import FastEngineMixin

    class Item(Fact):
        name = Field(str, mandatory=True)

    class Engine(FastEngineMixin, KnowledgeEngine):
        pass

    engine = Engine()
    engine.reset()
    with pytest.raises(ValueError, match="Invalid value on field 'name'"):
        engine.declare(Item(name=3))
    with pytest.raises(ValueError, match="Mandatory field 'name'"):
        engine.declare(Item())
    assert len(engine.facts) == 1  # the InitialFact only: nothing half-declared


# -- the quiet activations, node by node, against experta's own ------------------------------


class _Sink:
    """A child node recording every token it receives (tag, facts, context items in order)."""

    def __init__(self):
        self.got = []

    def callback(self, token):
        assert type(token) is _rete_token().Token and type(token.data) is set
        self.got.append((token.tag, frozenset(token.data), list(token.context.items())))


def _rete_token():
    from experta.matchers.rete import token

    return token


def _node_state(node):
    state = []
    for name in ("left_memory", "right_memory", "memory", "added", "removed"):
        if hasattr(node, name):
            memory = getattr(node, name)
            items = list(memory.items()) if isinstance(memory, dict) else list(memory)
            if type(memory) is set:  # iterated in hash order, which activations do not share
                items = sorted(items, key=repr)
            state.append((name, type(memory), items))
    return state


def _outcome(call, *args):
    try:
        call(*args)
    except Exception as exc:  # noqa: BLE001 - the same error is part of the behaviour
        return (type(exc), str(exc))
    return None


def _differential(make_node, ports, steps):
    """Run ``steps`` (port, token) through a node with experta's activation and through a twin
    with the quiet one; after every step both must have emitted, kept and raised the same."""
    theirs, ours = make_node(), make_node()
    sink_theirs, sink_ours = _Sink(), _Sink()
    theirs.add_child(sink_theirs, sink_theirs.callback)
    ours.add_child(sink_ours, sink_ours.callback)
    quiet = {port: fastrete._quiet_callback(ours, getattr(ours, port)) for port in ports}
    for port in ports:  # a quiet activation of ours, not experta's method
        assert getattr(quiet[port], "__func__", quiet[port]) is not getattr(type(ours), port)
    for port, token in steps:
        expected = _outcome(getattr(theirs, port), token)
        got = _outcome(quiet[port], token.copy())
        assert got == expected, (port, token)
        assert sink_ours.got == sink_theirs.got, (port, token)
        assert _node_state(ours) == _node_state(theirs), (port, token)
    return sink_theirs.got


def _facts(n):
    from experta import Fact as PlainFact

    class Thing(PlainFact):
        pass

    facts = []
    for i in range(n):
        fact = Thing(a=i % 3, b=[i, "x"], i=i)
        dict.__setitem__(fact, "__factid__", i + 1)
        facts.append(fact)
    return facts


def _contexts(facts, negated: bool):
    contexts = []
    for i, fact in enumerate(facts):
        context = {"x": i % 3, f"__p{i % 2}__": fact}
        if i % 4 == 1:
            context["y"] = i % 2
        if negated and i % 3 == 2:
            context[(False, "y")] = 1
        contexts.append(context)
    return contexts


def _join_steps(seed: int, n: int = 60, left_negated: bool = False):
    """Valid and invalid tokens (including invalid ones never sent valid) on both ports."""
    import random

    Token = _rete_token().Token
    rnd = random.Random(seed)
    facts = _facts(8)
    lefts = [Token.valid(f, c) for f, c in zip(facts, _contexts(facts, left_negated))]
    rights = [Token.valid(f, c) for f, c in zip(facts[::-1], _contexts(facts, True))]
    sent = {"activate_left": [], "activate_right": []}
    steps = []
    for _ in range(n):
        port = rnd.choice(("activate_left", "activate_right"))
        pool = lefts if port == "activate_left" else rights
        if sent[port] and rnd.random() < 0.4:
            token = sent[port].pop(rnd.randrange(len(sent[port])))
            steps.append((port, Token.invalid(token.data, dict(token.context))))
        elif rnd.random() < 0.05:
            token = rnd.choice(pool)
            steps.append((port, Token.invalid(token.data, dict(token.context))))
        else:
            token = rnd.choice(pool)
            sent[port].append(token)
            steps.append((port, token))
    return steps


@pytest.mark.parametrize("seed", range(6))
def test_quiet_join_node_is_experta_join(seed):
    from experta.matchers.rete.check import SameContextCheck
    from experta.matchers.rete.nodes import OrdinaryMatchNode

    got = _differential(lambda: OrdinaryMatchNode(SameContextCheck()),
                           ("activate_left", "activate_right"), _join_steps(seed))
    assert got  # the sequence joins something


@pytest.mark.parametrize("seed", range(6))
def test_quiet_not_node_is_experta_not_node(seed):
    from experta.matchers.rete.check import SameContextCheck
    from experta.matchers.rete.nodes import NotNode

    got = _differential(lambda: NotNode(SameContextCheck()),
                           ("activate_left", "activate_right"), _join_steps(seed))
    Token = _rete_token().Token
    assert {tag for tag, _, _ in got} == {Token.TagType.VALID, Token.TagType.INVALID}


@pytest.mark.parametrize("kind", ["OrdinaryMatchNode", "NotNode"])
def test_quiet_two_input_nodes_raise_experta_error_for_a_negation_before_capture(kind):
    from experta.matchers.rete import nodes
    from experta.matchers.rete.check import SameContextCheck

    steps = _join_steps(1, 40, left_negated=True)
    _differential(lambda: getattr(nodes, kind)(SameContextCheck()),
                  ("activate_left", "activate_right"), steps)
    theirs = getattr(nodes, kind)(SameContextCheck())
    assert any(_outcome(getattr(theirs, port), token) is not None for port, token in steps)


def test_quiet_conflict_set_node_is_experta_conflict_set_node():
    import random

    from experta.matchers.rete.nodes import ConflictSetNode

    from sfxeh.handling.adapter import Fact, Rule

    Token = _rete_token().Token
    rule = Rule(Fact(a=1), salience=3)
    facts = _facts(6)
    tokens = [Token.valid(set(facts[i:i + 2]), c) for i, c in enumerate(_contexts(facts, True))]
    rnd = random.Random(7)
    steps = []
    for _ in range(80):
        token = rnd.choice(tokens)
        valid = rnd.random() < 0.55
        steps.append(("activate", token if valid else Token.invalid(token.data, dict(token.context))))
        if rnd.random() < 0.2:
            steps.append(("get_activations", None))
    theirs, ours = ConflictSetNode(rule), ConflictSetNode(rule)
    quiet = fastrete._quiet_callback(ours, ours.activate)
    assert quiet.__func__ is fastrete._conflict_activate
    changes = 0
    for port, token in steps:
        if port == "get_activations":
            mine, experta = ours.get_activations(), theirs.get_activations()
            # Sorted: a set's order follows the hashes, which ours take from less (see below).
            as_list = lambda acts: sorted(
                (sorted(f["i"] for f in a.facts), repr(list(a.context.items())), a.key)
                for a in acts)
            assert [as_list(s) for s in mine] == [as_list(s) for s in experta]
            for ours_set, their_set in zip(mine, experta):  # the same activations, pairwise
                assert all(any(a == b for b in their_set) for a in ours_set)
            changes += sum(map(len, experta))
            continue
        assert _outcome(quiet, token.copy()) == _outcome(theirs.activate, token)
        assert _node_state(ours) == _node_state(theirs)
    assert changes


def test_hashed_activation_hashes_alike_when_equal():
    """Equal activations must hash alike: two tokens that differ only in a negated binding (left
    out of an activation's context) give equal activations, which a set must see as one."""
    from experta.matchers.rete.nodes import ConflictSetNode

    from sfxeh.handling.adapter import Fact, Rule

    Token = _rete_token().Token
    facts = _facts(2)
    node = ConflictSetNode(Rule(Fact(a=1)))
    quiet = fastrete._quiet_callback(node, node.activate)
    quiet(Token.valid(set(facts), {"x": 1}))
    quiet(Token.valid(set(facts), {"x": 1, (False, "y"): 2}))
    quiet(Token.valid({facts[0]}, {"x": 1}))
    added, _ = node.get_activations()
    assert len(added) == 2  # the two tokens over both facts give one activation
    one = next(a for a in added if len(a.facts) == 2)
    quiet(Token.invalid(set(facts), {"x": 1, (False, "y"): 2}))
    _, removed = node.get_activations()
    (gone,) = removed
    assert gone == one and hash(gone) == hash(one) and gone in added
    other = next(a for a in added if len(a.facts) == 1)
    assert other != one and other not in removed


def test_quiet_where_node_is_experta_where_node():
    from experta.matchers.rete.check import WhereCheck
    from experta.matchers.rete.nodes import WhereNode

    Token = _rete_token().Token
    facts = _facts(6)
    tests = [lambda x, y: x is not None and (y or 0) < x, lambda x: x]
    for test in tests:
        steps = [("activate", Token(tag, f, c)) for f, c in zip(facts, _contexts(facts, True))
                 for tag in Token.TagType]
        got = _differential(lambda: WhereNode(WhereCheck(test)), ("activate",), steps)
        assert 0 < len(got) < len(steps)


def test_quiet_feature_tester_is_experta_feature_tester():
    from experta.matchers.rete.check import FactCapture, FeatureCheck, TypeCheck
    from experta.matchers.rete.nodes import FeatureTesterNode

    from sfxeh.handling.adapter import L, P, W

    Token = _rete_token().Token
    facts = _facts(6)
    checks = [FactCapture("x"), FactCapture("__p0__"), FeatureCheck("a", W("x")),
              FeatureCheck("a", ~W("y")), FeatureCheck("a", L(1)), FeatureCheck("a", ~L(1)),
              FeatureCheck("b__0", P(lambda v: v > 2)), FeatureCheck("b__1", W("y")),
              FeatureCheck("b__5", L(1)), FeatureCheck("missing", W("x")),
              FeatureCheck("a", L(0) | W("z")), FeatureCheck("a", W("x") & P(lambda v: v)),
              FeatureCheck("a", W()), FeatureCheck("a", L(1, "x")), FeatureCheck("a", L(2, "z")),
              FeatureCheck("b__1", L("x")), FeatureCheck("i", W("y")), FeatureCheck("b", W("x")),
              TypeCheck(type(facts[0]))]
    contexts = _contexts(facts, True) + [{}, {"y": 0}, {"x": 0, (False, "x"): 1}]
    passed = 0
    for check in checks:
        steps = [("activate", Token(tag, facts[i % len(facts)], dict(c)))
                 for i, c in enumerate(contexts) for tag in Token.TagType]
        steps.append(("activate", Token.valid(set(facts[:2]))))  # two facts: experta's error
        got = _differential(lambda: FeatureTesterNode(check), ("activate",), steps)
        passed += bool(got)
    assert passed >= len(checks) - 2  # "missing" and "b__5" never pass
    inlined = [c for c in checks if isinstance(c, FeatureCheck)
               and c.check.__code__ in (fastrete._WILDCARD_CODE, fastrete._LITERAL_CODE)]
    assert len(inlined) >= 9  # the inlined W and L paths are among those compared


def test_fast_fact_update_stores_and_refuses_like_experta():
    """adapter.Fact.update (every Fact(...) goes through it) against experta's Fact."""
    import experta

    from sfxeh.handling.adapter import Fact

    class Ours(Fact):
        pass

    class Theirs(experta.Fact):
        pass

    cases = [((1, "a"), {"x": 2.5, "y": None, "z": ("t", 1)}), ((), {"l": [1, {"k": {2}}]}),
             ((), {"a": 1, "__factid__": 4, "b": 2}), ((), {"__factid__": None, "b": [1]}),
             ((), {"a": 1, "__factid__": 4, "b": [2]}),
             ((), {"x": 2.5, "y": None, "z": ("t", 1), "s": "v", "b": True}),  # all plain
             ((), {"x": 1, "m": {"k": [1]}})]  # one value to freeze among plain ones
    refused = []
    for args, kwargs in cases:
        built = []
        for cls in (Ours, Theirs):
            try:
                fact = cls(*args, **kwargs)
            except RuntimeError as exc:
                built.append(("refused", str(exc)))
            else:
                built.append(("built", list(fact.items()), [type(v) for v in fact.values()]))
        assert built[0] == built[1], (args, kwargs)
        refused.append(built[0][0] == "refused")
    assert refused == [False, False, True, False, True, False, False]  # "b" after a fact id

    class OwnStore(Fact):  # a subclass's own __setitem__ still sees every value
        def __setitem__(self, key, value):
            super().__setitem__(key, value.upper() if isinstance(value, str) else value)

    assert dict(OwnStore(a="x", n=1)) == {"a": "X", "n": 1}
    # The default of a field not given is looked up as experta does, on the fast path too.
    from sfxeh.handling.adapter import Field

    class WithDefault(Fact):
        name = Field(str, mandatory=True)
        size = Field(int, default=7)

    assert WithDefault(name="a")["size"] == 7 and "size" not in dict(WithDefault(name="a"))
    # A declared fact refuses any update; a modify (copy, then update) is a new fact.
    for cls in (Ours, Theirs):
        fact = cls(a=1)
        dict.__setitem__(fact, "__factid__", 1)
        with pytest.raises(RuntimeError, match="can't be modified"):
            fact.update({"a": 2})


def test_plain_depth_strategy_keeps_the_agenda_experta_keeps() -> None:
    """Random additions and removals, many with equal keys: the same agenda, in the same order."""
    import random

    from experta.activation import Activation
    from experta.agenda import Agenda

    from sfxeh.handling.adapter import Fact, Rule

    rng = random.Random(7)
    rules = [Rule(Fact(kind=k), salience=s) for k, s in (("a", 0), ("b", 0), ("c", 5), ("d", -1))]
    facts = []
    for index in range(12):
        fact = Fact(n=index)
        fact.__factid__ = index
        facts.append(fact)
    ours, theirs = Agenda(), Agenda()
    plain, original = adapter.PlainDepthStrategy(), adapter.DepthStrategy()
    live: list[tuple[int, tuple[int, ...]]] = []
    for _ in range(400):
        if live and rng.random() < 0.4:
            rule_index, fact_ids = live.pop(rng.randrange(len(live)))
            added, removed = [], [(rule_index, fact_ids)]
        else:
            choice = (rng.randrange(len(rules)), tuple(sorted(rng.sample(range(12), rng.randint(1, 3)))))
            live.append(choice)
            added, removed = [choice], []

        def make(spec):
            rule_index, fact_ids = spec
            return Activation(rules[rule_index], [facts[i] for i in fact_ids], {})

        plain.update_agenda(ours, [make(a) for a in added], [make(r) for r in removed])
        original.update_agenda(theirs, [make(a) for a in added], [make(r) for r in removed])
        assert [(id(a.rule), a.key) for a in ours.activations] == \
            [(id(a.rule), a.key) for a in theirs.activations]


def test_regression_importing_sfxeh_leaves_experta_token_checks_alone() -> None:
    """The faster network built its tokens by replacing ``Token.__new__`` for the whole process:
    every experta user lost experta's type checks (``Token(None, Fact())`` no longer raised)."""
    result = fresh_json(
        "import json\n"
        "import sfxeh.handling.engine\n"
        "from experta import Fact\n"
        "from experta.matchers.rete.token import Token\n"
        "try:\n"
        "    Token(None, Fact())\n"
        "    raised = False\n"
        "except TypeError:\n"
        "    raised = True\n"
        "token = Token.valid(Fact(a=1))\n"
        "print(json.dumps([raised, type(token.copy()) is Token]))"
    )
    assert result == [True, True]


def test_regression_retract_of_a_fact_id_mapping_goes_to_the_fact_list() -> None:
    """experta's documented ``retract`` hands anything to the fact list's own ``retract``; sfxeh's
    fast path read ``__factid__`` off a mapping (AttributeError)."""
    from unittest.mock import MagicMock

    from sfxeh.handling.adapter import Fact, KnowledgeEngine
    from sfxeh.handling.fastrete import FastEngineMixin, TypedReteMatcher

    class Engine(FastEngineMixin, KnowledgeEngine):
        __matcher__ = TypedReteMatcher

    engine = Engine()
    engine.facts = MagicMock()
    engine.retract({"__factid__": (0,)})
    assert engine.facts.retract.called
    real = Engine()
    real.reset()
    fact = real.declare(Fact(x=1))
    real.retract(fact)  # the fast path, for a fact of its own list
    assert all(f != fact for f in real.facts.values())
    with pytest.raises(IndexError):
        real.retract(fact)


# -- the alpha index, right unlinking and the in-place reset ----------------------------------


class _Anything(str):
    """A value whose equality a dict lookup does not answer: equal to everything (experta's
    literal test ``literal == value`` is then true for every literal, through the reflection)."""

    def __eq__(self, other: object) -> bool:
        return True

    __hash__ = str.__hash__


#: Literals the rules of ``_literal_engine`` test for: equal across types (1, True, 1.0), a NaN
#: (never equal, even to itself), -0.0 and 0.0, strings, bytes, None and a big int.
_LITERALS = (1, True, 1.0, 0, False, -0.0, "a", "b", "", None, b"a", 2 ** 70, float("nan"), "1")
#: Values declared: the literals, values no literal tests for, and values of other types (a
#: tuple, the equal-to-everything string) that must reach every literal test.
_VALUES = _LITERALS + (2, "c", 0.5, (1,), _Anything("z"))


def _literal_engine(shimmed: bool):
    """An engine with many sibling literal tests on two slots of one fact class and one NOT
    node per rule over one shared right input (as sfxeh's recovery cases have), with our
    matcher and mixin (``shimmed``) or with plain experta's."""
    from experta.matchers import ReteMatcher

    from sfxeh.handling.adapter import NOT, Fact, KnowledgeEngine, Rule, W

    class Item(Fact):
        pass

    class Mark(Fact):
        pass

    bases = (fastrete.FastEngineMixin, KnowledgeEngine) if shimmed else (KnowledgeEngine,)
    namespace: dict = {"__strategy__": adapter.PlainDepthStrategy,
                       "__matcher__": fastrete.TypedReteMatcher if shimmed else ReteMatcher,
                       "Item": Item, "Mark": Mark}

    def logger(name: str):
        def fire(self, **values):
            self.fired.append((name, tuple(sorted((k, repr(v)) for k, v in values.items()))))
        return fire

    # Every rule its own salience: activations of two rules on the same facts at one salience
    # come out in an order plain experta does not keep from one engine to the next.
    for i, literal in enumerate(_LITERALS):
        namespace[f"v{i}"] = Rule(Item(v=literal, w=W("w")), salience=i)(logger(f"v{i}"))
        namespace[f"u{i}"] = Rule(Item(u=literal), salience=20 + i)(logger(f"u{i}"))
        namespace[f"uv{i}"] = Rule(Item(u=literal, v=_LITERALS[-1 - i]), salience=40 + i)(
            logger(f"uv{i}"))
        namespace[f"unmarked{i}"] = Rule(Item(v=literal, w=W("k")), NOT(Mark(k=W("k"))),
                                         salience=100 + i)(logger(f"unmarked{i}"))
    namespace["any_item"] = Rule(Item(v=W("x")), salience=-1)(logger("any_item"))

    def __init__(self):
        KnowledgeEngine.__init__(self)
        self.fired = []

    namespace["__init__"] = __init__
    return type("LiteralRules", bases, namespace)()


def _literal_play(engine, ops) -> list:
    """Reset ``engine`` and apply ``ops``: ("item", v, u, w) / ("mark", w) declare (an index out
    of ``_VALUES`` leaves the slot out), ("retract", n) retracts the n-th fact left, ("run",)
    runs; then a last run.  What fired and the facts left, after each run."""
    Item, Mark = type(engine).Item, type(engine).Mark
    engine.fired = []
    engine.reset()
    out = []
    for op in ops:
        if op[0] == "item":
            slots = {k: _VALUES[i] for k, i in zip("vuw", op[1:]) if i < len(_VALUES)}
            engine.declare(Item(**slots))
        elif op[0] == "mark":
            engine.declare(Mark(k=_VALUES[op[1] % len(_VALUES)]))
        elif op[0] == "retract":
            facts = sorted(engine.facts.values(), key=lambda f: f["__factid__"])
            if facts:
                engine.retract(facts[op[1] % len(facts)])
        else:
            engine.run()
            out.append(list(engine.fired))
    engine.run()
    out.append(list(engine.fired))
    out.append(sorted(repr(f) for f in engine.facts.values()))
    return out


def _literal_ops(seed: int, n: int = 40) -> list:
    import random

    rng = random.Random(seed)
    ops: list = []
    for _ in range(n):
        roll = rng.random()
        if roll < 0.5:
            ops.append(("item", *(rng.randrange(len(_VALUES) + 2) for _ in range(3))))
        elif roll < 0.7:
            ops.append(("mark", rng.randrange(len(_VALUES))))
        elif roll < 0.85:
            ops.append(("retract", rng.randrange(50)))
        else:
            ops.append(("run",))
    return ops


def test_literal_engine_builds_the_networks_the_alpha_index_and_unlinking_are_for():
    engine = _literal_engine(True)
    engine.reset()
    layout = engine.matcher._layout_of()
    planned = [child.callback._sfxeh_fanout[0] for kids in layout.quiet.values() for child in kids
               if getattr(child.callback, "_sfxeh_fanout", [None])[0] is not None]
    assert len(planned) >= 2  # the literal siblings of v and u, the NOT nodes under Mark's k
    nots = [n for n in layout.loud if type(n).__name__ == "NotNode"]
    assert len(nots) >= len(_LITERALS) - 3  # L(1), L(True) and L(1.0) may share a node


def test_alpha_index_and_right_unlinking_fire_like_plain_experta():
    """Sibling literal tests reached through the alpha index, and NOT nodes with an empty left
    memory filed without their call: the same firings, in the same order, as plain experta."""
    for seed in range(12):
        ops = _literal_ops(seed)
        assert _literal_play(_literal_engine(True), ops) == \
            _literal_play(_literal_engine(False), ops), seed


def test_alpha_index_and_right_unlinking_keep_experta_memories_and_activations():
    """The literal engine on the quiet wiring and on experta's own (a Rete watcher on): after
    every change, the same activations and the same memory in every node (the NOT nodes' right
    memories filed without ``_not_right`` among them)."""
    engine = _literal_engine(True)
    log = _recording(engine)
    ops = _literal_ops(7, 80)
    quiet = _literal_play(engine, ops)
    assert engine.matcher._quiet
    _same_when_loud(engine, log, quiet, lambda: _literal_play(engine, ops), more_than=40)
    assert any(name == "right_memory" and items
               for _, states in log for state in states for name, _, items in state)


def test_alpha_index_passes_values_a_dict_cannot_answer_to_every_literal_test():
    """A value of a type outside ``_INDEXED`` (here one equal to everything) reaches every
    sibling literal test, as experta's would; a NaN literal passes no value, not even itself."""
    nan = next(i for i, v in enumerate(_LITERALS) if v != v)
    ops = [("item", len(_VALUES) - 1, len(_VALUES), 0), ("item", nan, len(_VALUES), 1), ("run",)]
    shimmed = _literal_play(_literal_engine(True), ops)
    assert shimmed == _literal_play(_literal_engine(False), ops)
    fired = [name for name, _ in shimmed[0]]
    assert {f"v{i}" for i in range(len(_LITERALS))} <= set(fired)  # the equal-to-everything one
    assert fired.count(f"v{nan}") == 1  # ... and not the NaN item, for the NaN literal


try:
    from hypothesis import given, settings, strategies as st
except ImportError:  # pragma: no cover - hypothesis is a test extra
    given = None

if given is not None:
    _op = st.one_of(
        st.tuples(st.just("item"), *[st.integers(0, len(_VALUES) + 1)] * 3),
        st.tuples(st.just("mark"), st.integers(0, len(_VALUES) - 1)),
        st.tuples(st.just("retract"), st.integers(0, 40)),
        st.tuples(st.just("run")))

    @settings(max_examples=60, deadline=None)
    @given(st.lists(_op, max_size=30))
    def test_alpha_index_and_right_unlinking_fire_like_plain_experta_for_any_ops(ops):
        assert _literal_play(_literal_engine(True), ops) == \
            _literal_play(_literal_engine(False), ops)


def _memory_kinds(node):
    kinds = {"OrdinaryMatchNode": (("left_memory", list), ("right_memory", list)),
             "NotNode": (("left_memory", dict), ("right_memory", list)),
             "ConflictSetNode": (("memory", set),)}
    return kinds.get(type(node).__name__, ())


def test_regression_fast_reset_empties_memories_in_place_with_experta_types():
    """The reset empties the memories the quiet wiring filled, in place, and leaves the others
    as they are: every memory empty and of the type experta's ``_reset`` makes, after a quiet
    run and after one on experta's own wiring (a Rete watcher on) alike."""
    import logging

    from experta import watchers

    engine = _literal_engine(True)
    _literal_play(engine, _literal_ops(3))
    nodes = list(engine.matcher._layout_of().loud)
    held = {(id(n), name): getattr(n, name) for n in nodes for name, _ in _memory_kinds(n)}
    filled = [key for key, memory in held.items() if memory]
    assert len(filled) > 10
    engine.matcher.reset()
    for n in nodes:
        for name, kind in _memory_kinds(n):
            memory = getattr(n, name)
            assert type(memory) is kind and not memory
            assert memory is held[(id(n), name)]
    level = watchers.MATCHER.level
    watchers.MATCHER.setLevel(logging.DEBUG)
    try:
        _literal_play(engine, _literal_ops(4))  # experta's wiring, memories filled unnoted
    finally:
        watchers.MATCHER.setLevel(level)
    assert any(getattr(n, name) for n in nodes for name, _ in _memory_kinds(n))
    engine.matcher.reset()
    assert all(type(getattr(n, name)) is kind and not getattr(n, name)
               for n in nodes for name, kind in _memory_kinds(n))


def test_not_group_shares_one_right_memory_only_on_the_quiet_wiring():
    """The NOT nodes under ``Mark``'s binding hold one right memory while the quiet wiring is
    in place, and each its own (equal) copy on experta's; a run that turns the watcher off
    half-way fires as plain experta does."""
    import logging

    from experta import watchers

    engine = _literal_engine(True)
    ops = _literal_ops(5, 60)
    _literal_play(engine, ops)
    groups = list(engine.matcher._layout.groups.values())
    assert groups and max(len(g.nodes) for g in groups) >= len(_LITERALS) - 3
    group = max(groups, key=lambda g: len(g.nodes))
    assert all(n.right_memory is group.shared for n in group.nodes) and group.shared
    level = watchers.MATCHER.level
    watchers.MATCHER.setLevel(logging.DEBUG)
    try:
        engine.matcher.changes()  # experta's wiring from here on
        memories = [n.right_memory for n in group.nodes]
        assert len({id(m) for m in memories}) == len(memories)
        assert all(m == memories[0] for m in memories) and memories[0]
    finally:
        watchers.MATCHER.setLevel(level)

    for seed in range(4):
        ops = _literal_ops(20 + seed, 60)
        half = len(ops) // 2
        mixed = _literal_engine(True)
        watchers.MATCHER.setLevel(logging.DEBUG)
        try:
            first = _literal_play_partial(mixed, ops[:half], reset=True)
        finally:
            watchers.MATCHER.setLevel(level)
        second = _literal_play_partial(mixed, ops[half:], reset=False)
        plain = _literal_engine(False)
        expected = (_literal_play_partial(plain, ops[:half], reset=True),
                    _literal_play_partial(plain, ops[half:], reset=False))
        assert (first, second) == expected, seed


def _literal_play_partial(engine, ops, reset: bool) -> list:
    """``_literal_play``, without its reset when ``reset`` is false (a run carried on)."""
    if reset:
        return _literal_play(engine, ops)
    original = engine.reset
    engine.reset = lambda: None
    try:
        return _literal_play(engine, ops)
    finally:
        engine.reset = original

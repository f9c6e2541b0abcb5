"""sfxeh.compat: importing experta 1.9.4 on Python >= 3.10, without touching the root logger."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

import sfxeh.compat as compat

ROOT = Path(__file__).resolve().parents[2]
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
    assert compat.EXPERTA_VERSION == metadata.version("experta") == "1.9.4"
    for name in compat.__all__:
        assert getattr(compat, name) is not None, name
    assert issubclass(compat.PlainDepthStrategy, compat.DepthStrategy)


def test_import_leaves_root_logger_alone():
    handlers = fresh_json(
        "import json, logging, sfxeh.compat\n"
        "print(json.dumps([repr(h) for h in logging.getLogger().handlers]))"
    )
    assert handlers == []


def test_import_keeps_the_applications_own_handlers():
    result = fresh_json(
        "import json, logging\n"
        "logging.basicConfig()\n"
        "mine = list(logging.getLogger().handlers)\n"
        "import sfxeh.compat\n"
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
    from sfxeh.compat import Fact, KnowledgeEngine, Rule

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
    engine = _tiny_engine(compat.PlainDepthStrategy)
    activations = list(engine.agenda.activations)
    assert len(activations) == 5  # high ×2, pair ×2, low ×1
    plain, original = compat.PlainDepthStrategy(), compat.DepthStrategy()
    keys = [plain.get_key(a) for a in activations]
    assert keys == [original.get_key(a) for a in activations]
    assert {k[0] for k in keys} == {5, 0, -1}
    assert all(k[1] == sorted(k[1], reverse=True) for k in keys)


def test_plain_depth_strategy_fires_in_experta_order():
    plain = _tiny_engine(compat.PlainDepthStrategy)
    original = _tiny_engine(compat.DepthStrategy)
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
    assert importers and set(importers) == {"sfxeh/compat.py"}


# -- the Rete shims (TypedReteMatcher, FastEngineMixin) against plain experta -------------------


def _rich_engine(shimmed: bool):
    """An engine exercising joins, bindings, NOT, TEST, EXISTS, negated constraints and modify,
    with our matcher and mixin (``shimmed``) or with plain experta's."""
    from experta import EXISTS as _EXISTS
    from experta.matchers import ReteMatcher

    from sfxeh.compat import AS, NOT, TEST, Fact, Field, KnowledgeEngine, L, Rule, W

    class Item(Fact):
        name = Field(str, mandatory=True)
        size = Field(int, mandatory=True)

    class Tag(Fact):
        name = Field(str, mandatory=True)
        tag = Field(str, mandatory=True)

    class Step(Fact):
        n = Field(int, mandatory=True)

    bases = (compat.FastEngineMixin, KnowledgeEngine) if shimmed else (KnowledgeEngine,)

    class Rules(*bases):
        __strategy__ = compat.PlainDepthStrategy
        __matcher__ = compat.TypedReteMatcher if shimmed else ReteMatcher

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

    return Rules()


def _facts_of(engine):
    """The fact classes the rules of ``engine`` use, by name."""
    found = {}
    for rule in engine.get_rules():
        stack = list(rule)
        while stack:
            ce = stack.pop()
            if isinstance(ce, compat.Fact):
                found[type(ce).__name__] = type(ce)
            elif isinstance(ce, tuple):
                stack.extend(ce)
    return found


def _play(engine, rounds: int = 2):
    """Reset and run ``engine`` ``rounds`` times; the rules fired and the facts left, per round."""
    kinds = _facts_of(engine)
    Item, Tag, Step = kinds["Item"], kinds["Tag"], kinds["Step"]
    out = []
    for r in range(rounds):
        engine.fired = []
        engine.reset()
        engine.declare(Item(name="a", size=1), Item(name="b", size=2), Item(name="c", size=3))
        engine.declare(Tag(name="a", tag="red"), Tag(name="b", tag="blue"), Step(n=r))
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
    assert {"advance", "tagged", "untagged", "not_one", "some_red", "drop_blue"} <= set(fired)
    assert fired.count("cross_x") == fired.count("cross_y") >= 3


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
    """The isinstance shortcut of sfxeh.compat.Field must accept and refuse what experta does."""
    import experta

    from sfxeh.compat import Fact, Field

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
            except ValueError:
                verdicts.append("refused")
            else:
                verdicts.append("accepted")
        assert verdicts[0] == verdicts[1], (schema, value, verdicts)
        assert type(Ours(value=value)["value"]) is type(Theirs(value=value)["value"]), value
        assert Ours(value=value)["value"] == Theirs(value=value)["value"] or value != value


def test_fast_declare_keeps_experta_fact_list_and_agenda() -> None:
    """FastEngineMixin.declare must leave the same facts, ids, duplicates and activations."""
    from sfxeh.compat import FastEngineMixin, Fact, Field, KnowledgeEngine, MATCH, Rule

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
    from sfxeh.compat import FastEngineMixin, Fact, Field, KnowledgeEngine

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

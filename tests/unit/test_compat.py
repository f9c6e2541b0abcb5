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

"""The one place that imports experta.

Why this module exists:

* experta 1.9.4 pins ``frozendict==1.2``, whose class statement subclasses ``collections.Mapping``;
  that alias was removed in Python 3.10, so ``import experta`` fails there.  Declaring a newer
  frozendict beside experta is unresolvable for pip, and patching experta's code is not ours to do,
  so we alias ``collections.Mapping`` (and its siblings) to ``collections.abc`` before experta is
  first imported.  A newer frozendict, if the user's environment has one, imports fine either way.
* experta's ``__init__`` swallows its own ``ImportError``s, leaving a module without
  ``KnowledgeEngine``; we check for the names we need and raise a clear error naming the cause.
* ``experta.engine`` and ``experta.watchers`` call ``logging.basicConfig()`` at import time, which
  installs a stderr handler on the root logger of whatever application imports us.  A library must
  not configure logging, so we remove any root handler that import added.
* ``DepthStrategy.get_key`` is wrapped in an ``lru_cache`` that never hits (activations are new
  objects) and keeps every activation alive; our strategy computes the same key without it.
"""

from __future__ import annotations

import collections
import collections.abc
import logging
from typing import Any

from .errors import SfxehError

for _name in ("Mapping", "MutableMapping", "Sequence", "Iterable", "Hashable", "Callable"):
    if not hasattr(collections, _name):
        setattr(collections, _name, getattr(collections.abc, _name))

_root = logging.getLogger()
_handlers_before = list(_root.handlers)

import experta  # noqa: E402  (must follow the aliasing above)

for _handler in list(_root.handlers):
    if _handler not in _handlers_before:
        _root.removeHandler(_handler)

try:
    from experta import (  # noqa: E402
        AS, EXISTS, FORALL, MATCH, NOT, TEST, Fact, Field, KnowledgeEngine, L, P, Rule, W,
    )
    from experta.strategies import DepthStrategy  # noqa: E402
except ImportError as exc:  # pragma: no cover - only on a broken install
    raise SfxehError(
        f"experta {getattr(experta, '__version__', '?')} did not import completely ({exc}); "
        "reinstall sfxeh's dependencies"
    ) from exc

if not hasattr(experta, "KnowledgeEngine"):  # pragma: no cover - experta swallowed an ImportError
    raise SfxehError("experta imported without KnowledgeEngine: one of its dependencies is broken")


class PlainDepthStrategy(DepthStrategy):
    """Depth-first conflict resolution as experta's, without the useless ``lru_cache``."""

    def get_key(self, activation):  # type: ignore[override]
        salience = activation.rule.salience
        facts = sorted((f["__factid__"] for f in activation.facts), reverse=True)
        return (salience, facts)


EXPERTA_VERSION: str = experta.__version__


# -- performance shims -------------------------------------------------------------------------
# Measured in benchmarks/README.md ("Proposed changes"): on the paper's three-sensor plan these
# roughly halve the handling time without changing any result (the benchmark's agreement check
# and the hash-seed check pass with them).

from experta import watchers as _watchers  # noqa: E402
from experta.abstract import Matcher as _Matcher  # noqa: E402
from experta.fact import Fact as _Fact  # noqa: E402
from experta.matchers.rete import ReteMatcher as _ReteMatcher  # noqa: E402
from experta.matchers.rete.check import TypeCheck as _TypeCheck  # noqa: E402
from experta.matchers.rete.nodes import BusNode as _BusNode  # noqa: E402
from experta.matchers.rete.token import Token as _Token  # noqa: E402


class TypedBusNode(_BusNode):
    """The Rete root, sending a fact only down the alpha branch of its own class.

    experta's root offers every fact to the type test of every fact class in the network.
    """

    def _typed(self) -> dict[Any, list[Any]]:
        index = self.__dict__.get("_index")
        if index is None:
            index = {}
            for child in self.children:
                matcher = getattr(child.node, "matcher", None)
                key = matcher.fact_type if isinstance(matcher, _TypeCheck) else None
                index.setdefault(key, []).append(child)
            self.__dict__["_index"] = index
        return index

    def add(self, fact: Any) -> None:
        token = _Token.valid(fact)
        index = self._typed()
        for child in (*index.get(type(fact), ()), *index.get(None, ())):
            child.callback(token)

    def remove(self, fact: Any) -> None:
        token = _Token.invalid(fact)
        index = self._typed()
        for child in (*index.get(type(fact), ()), *index.get(None, ())):
            child.callback(token)


class TypedReteMatcher(_ReteMatcher):
    """experta's Rete matcher with the typed root."""

    def __init__(self, engine: Any) -> None:
        _Matcher.__init__(self, engine)
        self.root_node = TypedBusNode()
        self.build_network()


def _token_new(cls: type, tag: Any, data: Any, context: Any = None) -> Any:
    # experta's Token.__new__ asserts isinstance over every fact of every token it builds.
    if context is None:
        context = {}
    data = {data} if isinstance(data, _Fact) else set(data)
    return tuple.__new__(cls, (tag, data, context))


def _token_copy(self: Any) -> Any:
    return tuple.__new__(type(self), (self.tag, self.data.copy(), self.context.copy()))


_Token.__new__ = _token_new  # type: ignore[method-assign, assignment]
_Token.copy = _token_copy  # type: ignore[method-assign]


class FastEngineMixin:
    """``reset()`` without ``inspect.getmembers`` each time; ``run()`` without formatting every
    firing's facts for a log line nobody reads (the watchers' behaviour is kept when enabled)."""

    def get_deffacts(self) -> Any:
        cached = self.__dict__.get("_deffacts_cache")
        if cached is None:
            cached = self.__dict__["_deffacts_cache"] = super().get_deffacts()  # type: ignore[misc]
        return cached

    def run(self, steps: float = float("inf")) -> None:
        if _watchers.worth("AGENDA", "DEBUG") or _watchers.RULES.isEnabledFor(logging.INFO):
            return super().run(steps)  # type: ignore[misc]
        self.running = True
        while steps > 0 and self.running:
            added, removed = self.get_activations()  # type: ignore[attr-defined]
            self.strategy.update_agenda(self.agenda, added, removed)  # type: ignore[attr-defined]
            activation = self.agenda.get_next()  # type: ignore[attr-defined]
            if activation is None:
                break
            steps -= 1
            activation.rule(self, **{k: v for k, v in activation.context.items()
                                     if not k.startswith("__")})
        self.running = False

__all__ = [
    "AS",
    "EXISTS",
    "FORALL",
    "L",
    "MATCH",
    "P",
    "NOT",
    "TEST",
    "W",
    "Fact",
    "Field",
    "KnowledgeEngine",
    "Rule",
    "PlainDepthStrategy",
    "EXPERTA_VERSION",
    "FastEngineMixin",
    "TypedReteMatcher",
]

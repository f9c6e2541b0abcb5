"""The experta adapter: the one module that imports experta.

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

import bisect as _bisect
import collections
import collections.abc
import logging
from operator import attrgetter as _attrgetter
from typing import Any

from ..common.errors import SfxehError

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
        AS, EXISTS, FORALL, MATCH, NOT, TEST, KnowledgeEngine, L, P, Rule, W,
    )
    from experta import Fact as _ExpertaFact, Field as _ExpertaField  # noqa: E402
    from experta.strategies import DepthStrategy  # noqa: E402
except ImportError as exc:  # pragma: no cover - only on a broken install
    raise SfxehError(
        f"experta {getattr(experta, '__version__', '?')} did not import completely ({exc}); "
        "reinstall sfxeh's dependencies"
    ) from exc

if not hasattr(experta, "KnowledgeEngine"):  # pragma: no cover - experta swallowed an ImportError
    raise SfxehError("experta imported without KnowledgeEngine: one of its dependencies is broken")


class PlainDepthStrategy(DepthStrategy):
    """Depth-first conflict resolution as experta's, without the useless ``lru_cache``, and with
    the agenda's binary searches comparing the keys themselves: experta's ``bisect`` compares
    activations through ``Activation.__lt__``, a Python call per step, which was a tenth of a
    high-conflict handling's calls at 100 bodies.  Same positions, same removals (experta's
    quirks included: it looks for a removed activation at the insertion point and one either
    side)."""

    def get_key(self, activation):  # type: ignore[override]
        salience = activation.rule.salience
        facts = [f["__factid__"] for f in activation.facts]  # a generator costs a call per fact
        facts.sort(reverse=True)
        return (salience, facts)

    def _update_agenda(self, agenda, added, removed):  # type: ignore[override]
        activations = agenda.activations
        for act in removed:
            act.key = key = self.get_key(act)
            idx = _bisect.bisect_left(activations, key, key=_KEY)
            for offset in (0, 1, -1):
                try:
                    # ``Activation.__eq__`` compares the keys last: the key first is the same
                    # verdict without comparing contexts and facts (Python calls per fact) of
                    # the neighbours that only share a salience.
                    other = activations[idx + offset]
                    if other.key == key and other == act:
                        del activations[idx + offset]
                        break
                except IndexError:
                    pass
        for act in added:
            act.key = key = self.get_key(act)
            activations.insert(_bisect.bisect_right(activations, key, key=_KEY), act)


_KEY = _attrgetter("key")

EXPERTA_VERSION: str = experta.__version__


#: Types experta's ``freeze`` and ``unfreeze`` return unchanged (no registration of theirs
#: matches the exact type), so a value of one of them can skip both single dispatches.
PLAIN_VALUES = _PLAIN = frozenset({str, int, float, bool, tuple, type(None)})


class Field(_ExpertaField):
    """experta's ``Field``; a schema that is a plain type is checked with ``isinstance``.

    For a type, ``schema.Schema(t).validate(unfreeze(v))`` is ``isinstance(unfreeze(v), t)``, and
    ``unfreeze`` returns a value of a ``_PLAIN`` type unchanged: the same verdict without two
    layers of dispatch (fact validation was a tenth of a handling's time on the paper's plan).
    Every other schema, or value, goes to experta.
    """

    def __init__(self, schema_definition: Any, mandatory: bool = False,
                 default: Any = _ExpertaField.NODEFAULT) -> None:
        super().__init__(schema_definition, mandatory, default)
        self._type = schema_definition if isinstance(schema_definition, type) else None

    def validate(self, data: Any) -> None:
        expected = self._type
        if expected is not None and type(data) in _PLAIN:
            if not isinstance(data, expected):
                raise TypeError(f"{data!r} should be instance of {expected.__name__!r}")
            return
        super().validate(data)


class Fact(_ExpertaFact):
    """experta's ``Fact``, storing a ``_PLAIN`` value without ``freeze``'s dispatch (it would
    return it unchanged); anything else is frozen by experta as before."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        if args:
            super().__init__(*args, **kwargs)
            return
        # experta's: update with dict(chain(enumerate(args), kwargs.items())), which is a copy
        # of kwargs when there are no positional values, and no default looked up yet.  When
        # every value is plain, that update stores each one as it is (``update`` below): one
        # C-level update does the same, unless a subclass stores values its own way or a
        # ``__factid__`` among them would forbid the rest.
        cls = type(self)
        if (cls.update is Fact.update and cls.__setitem__ is Fact.__setitem__
                and "__factid__" not in kwargs and set(map(type, kwargs.values())) <= _PLAIN):
            dict.update(self, kwargs)
        else:
            self.update(kwargs)
        self._Fact__defaults: dict[str, Any] = {}

    def validate(self) -> None:
        """experta's ``validate`` (same order, verdicts and errors), with the check of a field
        whose schema is a ``_PLAIN`` type done inline when the value is of exactly that type:
        two calls per field fewer (``Field.validate`` and its ``isinstance``), and no call for
        the field list, which is laid out once per class."""
        cls = type(self)
        plan = cls.__dict__.get("_sfxeh_validation")
        if plan is None:
            plan = tuple((name, field, getattr(field, "_type", None)
                          if getattr(field, "_type", None) in _PLAIN else None)
                         for name, field in cls.__fields__.items())
            cls._sfxeh_validation = plan
        for name, field, plain in plan:
            if name in self:
                value = self[name]
                if plain is not None and type(value) is plain:
                    continue
                try:
                    field.validate(value)
                except Exception:
                    raise ValueError(
                        "Invalid value on field %r for fact %r" % (name, self))
            elif field.mandatory:
                raise ValueError(
                    "Mandatory field %r is not defined for fact %r" % (name, self))

    def __setitem__(self, key: Any, value: Any) -> None:
        if type(value) in _PLAIN and self.__factid__ is None:
            dict.__setitem__(self, key, value)
        else:
            super().__setitem__(key, value)

    def update(self, mapping: Any) -> None:
        """experta's ``update`` (``self[k] = v`` per item, which every ``Fact(...)`` does), with
        ``__setitem__``'s plain-value case inlined: three calls per value fewer.  The fact id it
        tests can only change when the key set is ``__factid__``, so it is read again then."""
        if type(self).__setitem__ is not Fact.__setitem__:  # a subclass's own __setitem__
            return super().update(mapping)
        free = dict.get(self, "__factid__") is None  # ``self.__factid__ is None``
        for key, value in mapping.items():
            if free and type(value) in _PLAIN:
                dict.__setitem__(self, key, value)
            else:
                self[key] = value
            if key == "__factid__":
                free = dict.get(self, "__factid__") is None
        return None


# -- experta's internals that the faster Rete network (:mod:`.fastrete`) builds on -------------

from experta import watchers  # noqa: E402
from experta.fact import Fact as ExpertaFact  # noqa: E402
from experta.matchers.rete import ReteMatcher  # noqa: E402
from experta.matchers.rete.check import FactCapture  # noqa: E402
from experta.matchers.rete.check import FeatureCheck  # noqa: E402
from experta.matchers.rete.check import TypeCheck  # noqa: E402
from experta.matchers.rete.abstract import OneInputNode  # noqa: E402
from experta.matchers.rete.abstract import TwoInputNode  # noqa: E402
from experta.matchers.rete.mixins import ChildNode  # noqa: E402
from experta.matchers.rete.mixins import NoMemory  # noqa: E402
from experta.matchers.rete.nodes import BusNode  # noqa: E402
from experta.matchers.rete.nodes import ConflictSetNode  # noqa: E402
from experta.matchers.rete.nodes import FeatureTesterNode  # noqa: E402
from experta.matchers.rete.nodes import NotNode  # noqa: E402
from experta.matchers.rete.nodes import OrdinaryMatchNode  # noqa: E402
from experta.matchers.rete.nodes import WhereNode  # noqa: E402
from experta.matchers.rete.check import SameContextCheck  # noqa: E402
from experta.matchers.rete.check import WhereCheck  # noqa: E402
from experta.matchers.rete.token import Token  # noqa: E402
from experta.matchers.rete.token import TokenInfo  # noqa: E402
from experta.activation import Activation  # noqa: E402
from experta.agenda import Agenda  # noqa: E402
from experta.fact import InitialFact  # noqa: E402
from experta.factlist import FactList  # noqa: E402


__all__ = ["AS", "EXISTS", "EXPERTA_VERSION", "FORALL", "L", "MATCH", "NOT", "P", "PLAIN_VALUES",
           "TEST", "W", "Fact", "Field", "KnowledgeEngine", "PlainDepthStrategy", "Rule",
           # experta's internals, for .fastrete
           "watchers", "ExpertaFact", "ReteMatcher", "FactCapture", "FeatureCheck", "TypeCheck", "OneInputNode", "TwoInputNode", "ChildNode", "NoMemory", "BusNode", "ConflictSetNode", "FeatureTesterNode", "NotNode", "OrdinaryMatchNode", "WhereNode", "SameContextCheck", "WhereCheck", "Token", "TokenInfo", "Activation", "Agenda", "InitialFact", "FactList"]

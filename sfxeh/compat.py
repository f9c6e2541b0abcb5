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
]

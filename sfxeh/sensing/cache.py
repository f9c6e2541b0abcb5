"""The findings cache: a repeated sensor-module call on unchanged data answered without running it.

A perceptual process runs the same tests on the same data many times: the restore test of a
removed sensor every interval while no new scan has come, the diagnostics of the same suspects
in the next cycle's exception when only another sensor's data changed.  :class:`FindingsCache`
stands in front of a runner (thread or worker process) and answers such a call with the answer
the same function gave last time, when all of these hold:

* the function's author promised that it depends on its query alone
  (:func:`sfxeh.sensing.purity.inputs_only`);
* the query is the last one that function was given for the same sensors: the same parameters,
  self-test outcomes, bits and types (equal), and the very same frame and scan arrays (the same
  objects, each read-only all the way down to the memory it views, so that nobody can have
  changed them in between);
* the last call gave a real answer: a call that ran out of its budget or ended in an ``error``
  finding is never kept, so the next one runs.

Then the answer is the one the call would give if it ran again (the function is a function of
its query, and the query is the same), so the cache cannot change a result; it can only spare
the call's time (and with it a budget that would have run out on a loaded machine, which is the
machine's speed deciding a result, not the data).  A call that is not answered from the cache
goes to the runner as it would without it, with the same budget, isolation and stdout guard.

One entry per (function, sensors, expected result type): the last query and its answer, kept
alive by the cache (so an array's identity cannot be reused by another array meanwhile).
"""

from __future__ import annotations

import logging
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .purity import depends_on_inputs_only
from .calling import Call
from .contract import Finding, SensorQuery

_log = logging.getLogger(__name__)

_Key = tuple[Any, tuple[str, ...], tuple[str, ...], type]


def frozen(array: object) -> bool:
    """Whether nobody can change ``array``'s values: a NumPy array read-only all the way down
    (every view read-only, ending in an array that owns its memory or in ``bytes``)."""
    while isinstance(array, np.ndarray):
        if array.flags.writeable:
            return False
        if array.base is None:
            return True
        array = array.base
    return isinstance(array, bytes)


def _same_arrays(a: Sequence[Any], b: Sequence[Any]) -> bool:
    return len(a) == len(b) and all(x is y and frozen(x) for x, y in zip(a, b))


def same_query(a: SensorQuery, b: SensorQuery) -> bool:
    """Whether ``a`` and ``b`` give a function that depends on its query alone the same input
    (see the module): equal plain fields, the very same frozen arrays."""
    if a is b:
        return True
    try:
        if (a.sensors != b.sensors or a.uses != b.uses or dict(a.params) != dict(b.params)
                or dict(a.selftest) != dict(b.selftest) or dict(a.bits) != dict(b.bits)
                or dict(a.types) != dict(b.types)):
            return False
        if a.frames.keys() != b.frames.keys() or a.scans.keys() != b.scans.keys():
            return False
        return (all(_same_arrays(a.frames[s], b.frames[s]) for s in a.frames)
                and all(_same_arrays((a.scans[s],), (b.scans[s],)) for s in a.scans))
    except Exception:  # a value whose comparison raises (an array among the params): not same
        return False


def _keepable(answer: Any) -> bool:
    """A real answer: not an ``error`` finding (what a failure of the call itself becomes)."""
    return answer is not None and not (isinstance(answer, Finding) and answer.outcome == "error")


class FindingsCache:
    """A runner in front of another (see the module), with its interface: ``run``,
    ``run_many``, ``warm``, ``close`` and ``isolation``."""

    def __init__(self, runner: Any) -> None:
        self.runner = runner
        self._last: dict[_Key, tuple[SensorQuery, Any]] = {}
        #: Calls answered from the cache, and calls run (of marked functions only).
        self.hits = 0
        self.misses = 0

    @property
    def isolation(self) -> str:
        return str(self.runner.isolation)

    def warm(self) -> None:
        self.runner.warm()

    def close(self) -> None:
        self.runner.close()

    def clear(self) -> None:
        """Forget every answer (the next call of each function runs)."""
        self._last.clear()

    @staticmethod
    def _key(function: Callable[[SensorQuery], Any], query: SensorQuery, expected: type
             ) -> _Key | None:
        if not depends_on_inputs_only(function):
            return None
        return (function, tuple(query.sensors), tuple(query.uses), expected)

    def _lookup(self, key: _Key | None, query: SensorQuery) -> tuple[bool, Any]:
        if key is None:
            return False, None
        entry = self._last.get(key)
        if entry is not None and same_query(entry[0], query):
            self.hits += 1
            return True, entry[1]
        self.misses += 1
        return False, None

    def _keep(self, key: _Key | None, query: SensorQuery, answer: Any, timed_out: bool) -> None:
        if key is None:
            return
        if timed_out or not _keepable(answer):
            self._last.pop(key, None)
        else:
            self._last[key] = (query, answer)

    def run(self, function: Callable[[SensorQuery], Any], query: SensorQuery,
            budget: float | None, expected: type = Finding) -> tuple[Any, bool]:
        """As the runner's ``run``: (answer, timed_out)."""
        key = self._key(function, query, expected)
        hit, answer = self._lookup(key, query)
        if hit:
            return answer, False
        answer, timed_out = self.runner.run(function, query, budget, expected)
        self._keep(key, query, answer, timed_out)
        return answer, timed_out

    def run_many(self, calls: Sequence[Call]) -> list[tuple[Any, bool]]:
        """As the runner's ``run_many``: the calls not answered here go to it in one hand-off,
        in their order, each with its own budget."""
        out: list[tuple[Any, bool] | None] = []
        todo: list[tuple[int, _Key | None, Call]] = []
        for call in calls:
            function, query, _, expected = call
            key = self._key(function, query, expected)
            hit, answer = self._lookup(key, query)
            if hit:
                out.append((answer, False))
                continue
            todo.append((len(out), key, call))
            out.append(None)
        if todo:
            answers = self.runner.run_many([call for _, _, call in todo])
            for (position, key, call), (answer, timed_out) in zip(todo, answers):
                self._keep(key, call[1], answer, timed_out)
                out[position] = (answer, timed_out)
        return [entry if entry is not None else (None, True) for entry in out]

    def stats(self) -> Mapping[str, int]:
        return {"hits": self.hits, "misses": self.misses, "entries": len(self._last)}


__all__ = ["FindingsCache", "frozen", "same_query"]

"""The findings cache: a repeated sensor-module call on unchanged data answered without running it.

A perceptual process runs the same tests on the same data many times: the restore test of a
removed sensor every interval while no new scan has come, the diagnostics of the same suspects
in the next cycle's exception when only another sensor's data changed.  :class:`FindingsCache`
stands in front of a runner (thread or worker process) and answers such a call with the answer
the same function gave last time, when all of these hold:

* the function's author promised that it depends on its query alone
  (:func:`sfxeh.sensing.purity.inputs_only`);
* the query is the last one that function was given for the same sensors, field by field
  (:func:`same_query`): the same parameters, self-test outcomes, bits and types (equal), and
  the very same frame, scan and validity arrays and histories (the same objects, each array
  read-only all the way down to the memory it views, so that nobody can have changed them in
  between; a history's ages change every cycle, so a query with a history is a new one);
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

import dataclasses
import logging
import time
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


#: Frozen arrays up to this many bytes are compared by content (a query's validity codes, made
#: afresh from the same frozen scans); larger ones (frames, scans) must be the very same array.
SMALL_ARRAY_BYTES = 1 << 16

#: Values compared by equality (immutable, and equal ones give a function the same input).
_PLAIN = (str, int, float, bool, bytes, type(None))


def same_value(a: object, b: object) -> bool:
    """Whether ``a`` and ``b`` are the same input to a function that depends on its query
    alone: a frozen array as the very same one (or, up to SMALL_ARRAY_BYTES, one of the same
    type, shape and bytes), a mapping or a sequence item by item,
    a frozen dataclass (a :class:`~sfxeh.fusion.history.History`) field by field, plain values
    (numbers, strings) by equality; anything else is never the same (nothing guesses)."""
    if isinstance(a, np.ndarray):
        if a is b:
            return frozen(a)
        return (isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape
                and a.nbytes <= SMALL_ARRAY_BYTES and frozen(a) and frozen(b)
                and a.tobytes() == b.tobytes())
    if isinstance(a, _PLAIN):
        return type(a) is type(b) and a == b
    if isinstance(a, Mapping):
        return (isinstance(b, Mapping) and len(a) == len(b)
                and all(k in b and same_value(v, b[k]) for k, v in a.items()))
    if isinstance(a, (tuple, list)):
        return (type(a) is type(b) and len(a) == len(b)  # type: ignore[arg-type]
                and all(same_value(x, y) for x, y in zip(a, b)))  # type: ignore[call-overload]
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        params = getattr(type(a), "__dataclass_params__", None)
        return (type(a) is type(b) and params is not None and params.frozen
                and all(same_value(getattr(a, f.name), getattr(b, f.name))
                        for f in dataclasses.fields(a)))
    return False


def same_query(a: SensorQuery, b: SensorQuery) -> bool:
    """Whether ``a`` and ``b`` give a function that depends on its query alone the same input
    (see the module): every field of the query (:func:`same_value`), so a field the contract
    gains is compared too, never ignored."""
    if a is b:
        return True
    try:
        return all(same_value(getattr(a, f.name), getattr(b, f.name))
                   for f in dataclasses.fields(SensorQuery))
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

    def run_many(self, calls: Sequence[Call], deadline: float | None = None,
                 elapsed: list[float] | None = None) -> list[tuple[Any, bool]]:
        """As the runner's ``run_many``: the calls not answered here go to it in one hand-off,
        in their order, each with its own budget.  With a ``deadline`` the calls are taken in
        order, a run of calls not answered here in one hand-off each, and nothing is answered
        once it has passed (as calls one by one would not be made); the list is then shorter."""
        if deadline is not None:
            return self._in_order(calls, deadline, elapsed)
        out: list[tuple[Any, bool] | None] = []
        times: list[float] = []
        todo: list[tuple[int, _Key | None, Call]] = []
        for call in calls:
            function, query, _, expected = call
            key = self._key(function, query, expected)
            hit, answer = self._lookup(key, query)
            if hit:
                out.append((answer, False))
                times.append(0.0)
                continue
            todo.append((len(out), key, call))
            out.append(None)
            times.append(0.0)
        if todo:
            ran: list[float] = []
            answers = self.runner.run_many([call for _, _, call in todo], elapsed=ran)
            for number, ((position, key, call), (answer, timed_out)) in enumerate(
                    zip(todo, answers)):
                self._keep(key, call[1], answer, timed_out)
                out[position] = (answer, timed_out)
                if number < len(ran):
                    times[position] = ran[number]
        if elapsed is not None:
            elapsed.extend(times)
        return [entry if entry is not None else (None, True) for entry in out]

    def _in_order(self, calls: Sequence[Call], deadline: float, elapsed: list[float] | None
                  ) -> list[tuple[Any, bool]]:
        out: list[tuple[Any, bool]] = []
        position = 0
        while position < len(calls):
            if time.monotonic() >= deadline:
                break
            function, query, _, expected = calls[position]
            key = self._key(function, query, expected)
            hit, answer = self._lookup(key, query)
            if hit:
                out.append((answer, False))
                if elapsed is not None:
                    elapsed.append(0.0)
                position += 1
                continue
            misses = [(key, calls[position])]
            position += 1
            while position < len(calls):  # the run of calls that are not answered here
                function, query, _, expected = calls[position]
                following = self._key(function, query, expected)
                entry = self._last.get(following) if following is not None else None
                if entry is not None and same_query(entry[0], query):
                    break
                if following is not None:
                    self.misses += 1
                misses.append((following, calls[position]))
                position += 1
            answers = self.runner.run_many([c for _, c in misses], deadline, elapsed)
            for (key_, call), (answer, timed_out) in zip(misses, answers):
                self._keep(key_, call[1], answer, timed_out)
                out.append((answer, timed_out))
            if len(answers) < len(misses):  # the deadline cut them short
                break
        return out

    def stats(self) -> Mapping[str, int]:
        return {"hits": self.hits, "misses": self.misses, "entries": len(self._last)}


__all__ = ["FindingsCache", "frozen", "same_query"]

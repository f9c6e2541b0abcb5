"""The findings cache (sfxeh.sensing.cache) and the promise it relies on (sfxeh.sensing.purity):
a repeated call of a function marked ``@inputs_only`` on the very same data is answered from its
last answer, anything else runs (the replay with and without it: test_process_replay.py)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sfxeh.sensing.cache import FindingsCache, frozen, same_query
from sfxeh.sensing.purity import depends_on_inputs_only, inputs_only
from sfxeh.sensing import Finding, Runner, SensorQuery


def _frozen(values: Any) -> np.ndarray:
    array = np.array(values, dtype=np.float64)
    array.flags.writeable = False
    return array


class Counting:
    """A sensor-module test whose answer is a function of its query, counting its runs."""

    def __init__(self) -> None:
        self.runs = 0

    def __call__(self, query: SensorQuery) -> Finding:
        self.runs += 1
        scans = query.scans.get("sonar")
        low = float(scans.min()) if scans is not None else 0.0
        outcome = "confirmed" if low < float(query.params.get("min", 0.5)) else "denied"
        return Finding(outcome, query.sensors if outcome == "confirmed" else (),
                       evidence={"min": low})


def _marked() -> Any:
    counting = Counting()

    @inputs_only
    def test(query: SensorQuery) -> Finding:
        return counting(query)

    test.counting = counting  # type: ignore[attr-defined]
    return test


def _query(scans: np.ndarray, **params: Any) -> SensorQuery:
    return SensorQuery(sensors=("sonar",), params=params, scans={"sonar": scans},
                       types={"sonar": "sonar"})


# -- the promise -----------------------------------------------------------------------------


def test_inputs_only_marks_the_function_itself() -> None:
    def test(query: SensorQuery) -> Finding:
        return Finding("denied")

    assert not depends_on_inputs_only(test)
    assert inputs_only(test) is test and depends_on_inputs_only(test)


def test_inputs_only_refuses_what_cannot_be_marked() -> None:
    with pytest.raises(TypeError, match="cannot be marked"):
        inputs_only(len)


# -- what counts as the same query -----------------------------------------------------------


def test_frozen_means_read_only_down_to_the_memory() -> None:
    owner = _frozen([1.0, 2.0])
    assert frozen(owner) and frozen(owner[:1])
    writable = np.array([1.0, 2.0])
    view = writable.view()
    view.flags.writeable = False
    assert not frozen(writable) and not frozen(view)  # the base can still be written
    assert frozen(np.frombuffer(b"\x00" * 8, dtype=np.float64))
    assert not frozen([1.0, 2.0])


def test_same_query_needs_the_very_same_frozen_arrays_and_equal_fields() -> None:
    scans = _frozen([[1.0, 2.0]])
    query = _query(scans, min=0.5)
    assert same_query(query, _query(scans, min=0.5))
    assert not same_query(query, _query(scans, min=0.6))
    assert same_query(query, _query(_frozen([[1.0, 2.0]]), min=0.5))  # small: by content
    big = _frozen(np.ones((100, 100)))
    assert not same_query(_query(big), _query(_frozen(np.ones((100, 100)))))  # equal, not it
    assert same_query(_query(big), _query(big))
    writable = np.array([[1.0, 2.0]])
    assert not same_query(_query(writable), _query(writable))
    other = SensorQuery(sensors=("sonar",), params={"min": 0.5}, scans={"sonar": scans},
                        selftest={"sonar": "fail"}, types={"sonar": "sonar"})
    assert not same_query(query, other)


# -- the cache in front of a runner ----------------------------------------------------------


def test_a_repeated_call_on_the_same_data_is_answered_without_running() -> None:
    cache = FindingsCache(Runner())
    test = _marked()
    scans = _frozen([[0.2, 3.0]])
    first = cache.run(test, _query(scans), 1.0)
    again = cache.run(test, _query(scans), 1.0)
    assert first == again and not first[1] and first[0].outcome == "confirmed"
    assert test.counting.runs == 1 and cache.stats()["hits"] == 1
    cache.run(test, _query(_frozen([[0.2, 3.5]])), 1.0)  # new data: runs
    assert test.counting.runs == 2


def test_an_unmarked_function_always_runs() -> None:
    cache = FindingsCache(Runner())
    counting = Counting()
    scans = _frozen([[0.2, 3.0]])
    for _ in range(3):
        cache.run(counting, _query(scans), 1.0)
    assert counting.runs == 3 and cache.stats() == {"hits": 0, "misses": 0, "entries": 0}


def test_regression_a_call_that_ran_out_of_its_budget_is_not_kept() -> None:
    calls = []

    @inputs_only
    def slow_first(query: SensorQuery) -> Finding:
        calls.append(1)
        if len(calls) == 1:
            time.sleep(0.3)
        return Finding("denied")

    cache = FindingsCache(Runner())
    scans = _frozen([[1.0]])
    assert cache.run(slow_first, _query(scans), 0.02) == (None, True)
    answer, timed_out = cache.run(slow_first, _query(scans), 1.0)
    assert not timed_out and answer.outcome == "denied" and len(calls) == 2


def test_regression_an_error_finding_is_not_kept() -> None:
    runs = []

    @inputs_only
    def raises(query: SensorQuery) -> Finding:
        runs.append(1)
        raise RuntimeError("device busy")

    cache = FindingsCache(Runner())
    scans = _frozen([[1.0]])
    for _ in range(2):
        answer, _ = cache.run(raises, _query(scans), 1.0)
        assert answer.outcome == "error"
    assert len(runs) == 2


def test_run_many_answers_hits_here_and_hands_the_rest_over_in_order() -> None:
    cache = FindingsCache(Runner())
    test, sonar = _marked(), Counting()
    near, far = _frozen([[0.2]]), _frozen([[4.0]])
    cache.run(test, _query(near), 1.0)
    got = cache.run_many([(sonar, _query(far), 1.0, Finding), (test, _query(near), 1.0, Finding),
                          (sonar, _query(near), 1.0, Finding)])
    assert [a.outcome for a, _ in got] == ["denied", "confirmed", "confirmed"]
    assert test.counting.runs == 1 and sonar.runs == 2  # the marked one's repeat: a hit


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 2), st.sampled_from([0.3, 0.5, 1.0])),
                min_size=1, max_size=12))
def test_with_the_cache_every_answer_is_the_uncached_one(sequence: list[tuple[int, float]]
                                                         ) -> None:
    arrays = [_frozen([[0.2, 2.0]]), _frozen([[0.4, 2.0]]), _frozen([[0.9, 2.0]])]
    cache = FindingsCache(Runner())
    marked, plain = _marked(), Counting()
    for which, low in sequence:
        query = _query(arrays[which], min=low)
        cached, _ = cache.run(marked, query, 1.0)
        assert cached == plain(query)
    assert marked.counting.runs == cache.stats()["misses"] <= len(sequence)

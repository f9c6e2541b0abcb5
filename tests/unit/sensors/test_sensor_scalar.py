"""The scalar sensor module (sensors/scalar.py): a weight plate's readings, as the boundary
calls its functions; NaN is no reading, never a number; each injector's default as documented
(the module's docstring, knowledge/README.md's faults.yaml table)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sfxeh.fusion.history import History
from sfxeh.sensing import Extraction, Finding, Injection, SensorQuery, call

DIAGNOSTIC = {"min": -5.0, "max": 2000.0, "stuck_readings": 5, "max_invalid": 0.5}


def plate(values, history=None, params=None, selftest=None) -> SensorQuery:
    readings = np.array(values, dtype=np.float64)
    readings.flags.writeable = False
    past = {} if history is None else {"plate": History.of_values(
        history, [0.1 * (len(history) - k) for k in range(len(history))])}
    return SensorQuery(sensors=("plate",), params=params or {}, values={"plate": readings},
                       history=past, selftest=selftest or {})


def test_level_maps_the_newest_valid_reading_through_the_ramp(scalar) -> None:
    result = call(scalar.level, plate([411.0, 412.0], params={"low": 20.0, "high": 150.0}),
                  Extraction)
    assert result.belief == (0.9, 0.0, 0.1) and result.feature["value"] == 412.0
    empty = call(scalar.level, plate([3.0], params={"low": 20.0, "high": 150.0}), Extraction)
    assert empty.belief == (0.0, 0.9, 0.1)


def test_level_never_reads_nan_as_a_number(scalar) -> None:
    params = {"low": 20.0, "high": 150.0}
    none = call(scalar.level, plate([math.nan, math.nan], params=params), Extraction)
    assert none.belief == (0.0, 0.0, 1.0) and none.feature["problem"] == "no valid reading"
    # a valid reading before an invalid one: its belief, the confidence cut by the invalid share
    half = call(scalar.level, plate([412.0, math.nan], params=params), Extraction)
    assert half.belief == (0.45, 0.0, 0.55)


def test_the_diagnostic_denies_a_live_plate(scalar) -> None:
    result = call(scalar.diagnostic, plate([412.1], [412.0, 412.6, 411.7], DIAGNOSTIC), Finding)
    assert result.outcome == "denied" and result.evidence["n_readings"] == 4


def test_several_readings_in_the_query_are_read_without_the_history_that_repeats_them(
        scalar) -> None:
    """A perceptual process gives its newest readings in values and notes the same ones in the
    history: counted twice, three stuck readings would pass for five."""
    result = call(scalar.diagnostic, plate([0.0, 0.0, 0.0], [0.0, 0.0], DIAGNOSTIC), Finding)
    assert result.outcome == "denied" and result.evidence["n_readings"] == 3


@pytest.mark.parametrize("values, history, fault", [
    ([0.0], [0.0, 0.0, 0.0, 0.0], "stuck"),                    # five equal readings in all
    ([math.nan], [412.0, math.nan, math.nan], "dropout"),       # 3 of 4 invalid
    ([2500.0], [412.0], "out_of_range"),                       # above the plate's capacity
])
def test_the_diagnostic_confirms_each_fault(scalar, values, history, fault) -> None:
    result = call(scalar.diagnostic, plate(values, history, DIAGNOSTIC), Finding)
    assert result.outcome == "confirmed" and result.sensors == ("plate",)
    assert result.evidence["fault"] == fault


def test_a_constant_load_of_fewer_readings_than_the_stuck_run_says_nothing(scalar) -> None:
    result = call(scalar.diagnostic, plate([0.0], [0.0, 0.0], DIAGNOSTIC), Finding)
    assert result.outcome == "denied" and result.evidence["stuck_run"] == 3


def test_the_diagnostic_without_readings_is_an_error_not_a_malfunction(scalar) -> None:
    query = SensorQuery(sensors=("plate",), params=DIAGNOSTIC)
    assert call(scalar.diagnostic, query, Finding).outcome == "error"


def test_stuck_repeats_the_oldest_reading_by_default_history_included(scalar) -> None:
    result = call(scalar.stuck, plate([412.1, 411.8], [412.5, 412.6]), Injection)
    assert isinstance(result, Injection)
    assert result.values["plate"].tolist() == [412.5, 412.5]
    assert result.history["plate"].values.tolist() == [412.5, 412.5]
    given = call(scalar.stuck, plate([412.1], params={"value": 0.0}), Injection)
    assert given.values["plate"].tolist() == [0.0]


def test_dropout_makes_every_reading_nan_by_default_or_the_newest_count(scalar) -> None:
    every = call(scalar.dropout, plate([412.1, 411.8], [412.5]), Injection)
    assert np.isnan(every.values["plate"]).all() and np.isnan(every.history["plate"].values).all()
    newest = call(scalar.dropout, plate([412.1, 411.8], [412.5], {"count": 2}), Injection)
    assert np.isnan(newest.values["plate"]).all()
    assert newest.history["plate"].values.tolist() == [412.5]


def test_offset_by_default_changes_nothing_and_is_reproducible(scalar) -> None:
    same = call(scalar.offset, plate([412.1, math.nan]), Injection)
    assert same.values["plate"][0] == 412.1 and math.isnan(same.values["plate"][1])
    params = {"offset": -400.0, "sigma": 0.5, "seed": 3}
    first = call(scalar.offset, plate([412.1, 411.8], params=params), Injection)
    again = call(scalar.offset, plate([412.1, 411.8], params=params), Injection)
    assert first.values["plate"].tolist() == again.values["plate"].tolist()
    assert np.allclose(first.values["plate"], [12.1, 11.8], atol=2.0)


def test_an_injector_without_scalar_readings_fails_saying_so(scalar) -> None:
    result = call(scalar.stuck, SensorQuery(sensors=("plate",)), Injection)
    assert isinstance(result, Finding) and "has scalar readings" in result.reason

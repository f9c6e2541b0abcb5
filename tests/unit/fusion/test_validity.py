"""REP 117 validity codes (sfxeh.fusion.validity): what each reading means, as an invariant."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sfxeh.fusion.validity import (RangeLimits, Validity, checked_validity, counts,
                                   validity_of)

REPO = Path(__file__).resolve().parents[3]
READINGS = st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=1,
                    max_size=40)
LIMITS = st.tuples(st.floats(0, 5), st.floats(0.01, 50)).filter(lambda t: t[0] < t[1])


def expected_code(value: float, limits: RangeLimits | None) -> Validity:
    if math.isnan(value):
        return Validity.ERRONEOUS
    if value == math.inf:
        return Validity.NO_RETURN
    if value == -math.inf:
        return Validity.TOO_CLOSE
    if limits is not None and value < limits.min:
        return Validity.BELOW_MIN
    if limits is not None and value > limits.max:
        return Validity.ABOVE_MAX
    return Validity.VALID


@given(READINGS, st.none() | LIMITS)
def test_each_reading_gets_the_code_rep_117_gives_it(values: list[float],
                                                      pair: tuple[float, float] | None) -> None:
    limits = None if pair is None else RangeLimits(*pair)
    codes = validity_of(np.array(values), limits)
    assert codes.dtype == np.uint8 and codes.shape == (len(values),)
    assert not codes.flags.writeable
    assert [Validity(int(c)) for c in codes] == [expected_code(v, limits) for v in values]
    assert sum(counts(codes).values()) == len(values)


@given(READINGS, LIMITS)
def test_limits_only_ever_take_validity_away(values: list[float], pair: tuple[float, float]
                                             ) -> None:
    loose = validity_of(np.array(values))
    strict = validity_of(np.array(values), RangeLimits(*pair))
    assert np.all((strict == Validity.VALID) <= (loose == Validity.VALID))
    assert np.array_equal(loose != Validity.VALID, np.isin(strict, (1, 2, 3)))


def test_the_shipped_rings_are_all_valid_within_the_polaroid_limits() -> None:
    polaroid = RangeLimits(0.15, 10.0)
    for path in sorted((REPO / "scenarios" / "data").glob("ring*.csv")):
        scans = np.genfromtxt(path, delimiter=",", ndmin=2)
        codes = validity_of(scans, polaroid)
        if "nan" in path.name or "inf" in path.name:
            assert (codes != Validity.VALID).any(), path.name
        else:
            assert (codes == Validity.VALID).all(), path.name


def test_limits_must_be_ordered_and_finite() -> None:
    for low, high in ((1.0, 1.0), (-1.0, 2.0), (0.0, math.inf), (math.nan, 1.0)):
        with pytest.raises(ValueError, match="0 <= min < max"):
            RangeLimits(low, high)


def test_checked_validity_refuses_another_shape_and_unknown_codes() -> None:
    with pytest.raises(ValueError, match="shape"):
        checked_validity(np.zeros(3, np.uint8), (4,))
    with pytest.raises(ValueError, match="codes outside"):
        checked_validity(np.array([0, 9]), (2,))
    with pytest.raises(ValueError, match="not integer codes"):
        checked_validity(np.array([0.0, 1.0]), (2,))
    out = checked_validity([0, 2], (2,))
    assert out.dtype == np.uint8 and not out.flags.writeable

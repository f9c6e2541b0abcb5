"""Belief validation and Dempster's rule on the binary frame (paper sections 3.1 and 4.2)."""

from __future__ import annotations

import math
import random
import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from sfxeh.fusion.belief import (
    SUM_TOLERANCE,
    Belief,
    Combination,
    combine,
    combine_array,
    combine_rows,
    weight_of_conflict,
)
from sfxeh.common.errors import BeliefError, InputError
from sfxeh.fusion.plan import Body, build_plan, prune_body

TOL = 1e-9


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def pairwise(m1: tuple[float, float, float], m2: tuple[float, float, float]):
    """Textbook Dempster's rule for two bodies on {present, absent}: (belief or None, K)."""
    s1, a1, d1 = m1
    s2, a2, d2 = m2
    k = s1 * a2 + a1 * s2  # mass on the empty set
    support = s1 * s2 + s1 * d2 + d1 * s2
    against = a1 * a2 + a1 * d2 + d1 * a2
    dontknow = d1 * d2
    n = support + against + dontknow  # = 1 - K, without the cancellation of computing 1 - K
    if n <= 0.0:
        return None, 1.0
    return (support / n, against / n, dontknow / n), k


def assert_valid(c: Combination) -> None:
    if c.belief is None:
        assert c.total_conflict
        assert c.conflict == 1.0
        assert c.weight_of_conflict == math.inf
        return
    assert not c.total_conflict
    values = c.belief.as_tuple()
    assert all(math.isfinite(v) and 0.0 <= v <= 1.0 for v in values), values
    assert abs(sum(values) - 1.0) <= TOL, values
    assert math.isfinite(c.conflict) and 0.0 <= c.conflict <= 1.0
    assert math.isfinite(c.weight_of_conflict) and c.weight_of_conflict >= 0.0


def assert_same(c1: Combination, c2: Combination) -> None:
    assert c1.total_conflict == c2.total_conflict
    if c1.belief is not None:
        assert c1.belief.as_tuple() == pytest.approx(c2.belief.as_tuple(), abs=TOL)
        assert c1.conflict == pytest.approx(c2.conflict, abs=TOL)
        assert c1.weight_of_conflict == pytest.approx(c2.weight_of_conflict, rel=TOL, abs=TOL)


# Masses on {present}, {absent} and the frame.  Two sorted uniforms cut [0, 1] into three pieces,
# or three non-negative weights are normalised (Dirichlet-like); exact 0, 1 and 0.5 are drawn
# often, and the degenerate corners are drawn directly.
_unit = st.one_of(st.sampled_from([0.0, 1.0, 0.5]), st.floats(0.0, 1.0))
_CORNERS = [
    (1.0, 0.0, 0.0),
    (0.0, 1.0, 0.0),
    (0.0, 0.0, 1.0),
    (0.5, 0.5, 0.0),
    (0.5, 0.0, 0.5),
    (0.0, 0.5, 0.5),
]


@st.composite
def _cut(draw) -> tuple[float, float, float]:
    lo, hi = sorted((draw(_unit), draw(_unit)))
    return (lo, hi - lo, 1.0 - hi)


@st.composite
def _normalised(draw) -> tuple[float, float, float]:
    w = [draw(st.one_of(st.just(0.0), st.floats(0.0, 10.0))) for _ in range(3)]
    total = sum(w)
    assume(total > 1e-3)
    return tuple(x / total for x in w)  # type: ignore[return-value]


@st.composite
def masses(draw) -> Belief:
    values = draw(st.one_of(st.sampled_from(_CORNERS), _cut(), _normalised()))
    assert abs(sum(values) - 1.0) <= TOL
    return Belief(*values)


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "values, shown",
    [
        ([math.nan, 0.0, 1.0], "nan"),
        ([0.0, math.inf, 0.0], "inf"),
        ([0.0, 0.0, -math.inf], "-inf"),
        ([-0.2, 0.6, 0.6], "-0.2"),
        ([1.5, -0.5, 0.0], "1.5"),
        ([0.5, 0.5, 0.5], "1.5"),  # sums to 1.5
        ([0.3, 0.3, 0.3], "0.3"),  # sums to 0.9
        ([0.5, 0.5, 1.5 * SUM_TOLERANCE], "1.5e-06"),  # just beyond the tolerance
        ([0.5, 0.5], "[0.5, 0.5]"),  # wrong length
        ([0.25, 0.25, 0.25, 0.25], "4"),
        ([], "0"),
        (["high", 0.0, 0.0], "'high'"),
        ([True, False, False], "True"),
        ([0.0, 0.0, True], "True"),
        ([None, 0.5, 0.5], "None"),
        ("1,0,0", "'1,0,0'"),
        (b"\x01\x00\x00", "b'"),
        (0.5, "0.5"),
        ({"support": 1.0}, "support"),
        (None, "None"),
    ],
)
def test_invalid_belief_names_body_and_values(values, shown):
    with pytest.raises(BeliefError) as info:
        Belief.of(values, name="ultrasonics")
    message = str(info.value)
    assert "ultrasonics" in message
    assert shown in message
    assert isinstance(info.value, InputError)


def test_sum_tolerance_boundary():
    inside = Belief.of([0.5, 0.5, 0.5 * SUM_TOLERANCE], name="sonar")
    assert inside.as_tuple() == (0.5, 0.5, 0.5 * SUM_TOLERANCE)
    assert Belief.of([0.5, 0.5 - 0.5 * SUM_TOLERANCE, 0.0]).against == 0.5 - 0.5 * SUM_TOLERANCE
    with pytest.raises(BeliefError, match="sum"):
        Belief.of([0.5, 0.5 - 2 * SUM_TOLERANCE, 0.0])


@pytest.mark.parametrize(
    "values",
    [[1, 0, 0], (0.2, 0.3, 0.5), np.array([0.2, 0.3, 0.5]), [np.float32(0.5), np.int64(0), 0.5]],
)
def test_valid_inputs_become_floats(values):
    belief = Belief.of(values, name="edges")
    assert all(type(v) is float for v in belief.as_tuple())
    assert belief.as_tuple() == pytest.approx(tuple(float(v) for v in values))


def test_of_returns_existing_belief_unchanged():
    belief = Belief(0.2, 0.3, 0.5)
    assert Belief.of(belief, name="x") is belief


def test_default_name_in_message():
    with pytest.raises(BeliefError, match="belief for belief"):
        Belief.of([2.0, 0.0, 0.0])


@pytest.mark.parametrize(
    "values",
    [(math.nan, 0.0, 1.0), (0.0, 0.0, math.inf), (-0.1, 0.1, 1.0), (0.9, 0.9, 0.0), ("a", 0, 1), (True, 0, 0)],
)
def test_constructor_validates_too(values):
    with pytest.raises(BeliefError):
        Belief(*values)


def test_belief_is_immutable_and_prints_two_decimals():
    belief = Belief(0.125, 0.375, 0.5)
    with pytest.raises(AttributeError):
        belief.support = 0.0  # type: ignore[misc]
    assert str(belief) == "(s=0.12, a=0.38, d=0.50)"
    assert Belief.vacuous().as_tuple() == (0.0, 0.0, 1.0)


# --------------------------------------------------------------------------------------------
# Hand-computed combinations
# --------------------------------------------------------------------------------------------


def test_two_bodies_by_hand():
    s1, a1, d1 = 0.6, 0.3, 0.1
    s2, a2, d2 = 0.5, 0.2, 0.3
    k = s1 * a2 + a1 * s2  # 0.12 + 0.15 = 0.27
    assert k == pytest.approx(0.27)
    n = 1 - k  # 0.73
    support = (s1 * s2 + s1 * d2 + d1 * s2) / n  # (0.30 + 0.18 + 0.05) / 0.73 = 0.53 / 0.73
    against = (a1 * a2 + a1 * d2 + d1 * a2) / n  # (0.06 + 0.09 + 0.02) / 0.73 = 0.17 / 0.73
    dontknow = d1 * d2 / n  # 0.03 / 0.73

    c = combine([Belief(s1, a1, d1), Belief(s2, a2, d2)])
    assert c.belief.as_tuple() == pytest.approx((0.53 / 0.73, 0.17 / 0.73, 0.03 / 0.73), abs=TOL)
    assert c.belief.as_tuple() == pytest.approx((support, against, dontknow), abs=TOL)
    assert c.conflict == pytest.approx(0.27, abs=TOL)
    assert c.weight_of_conflict == pytest.approx(math.log(1 / 0.73), rel=TOL)
    assert weight_of_conflict(0.27) == pytest.approx(math.log(1 / (1 - 0.27)), rel=TOL)


def test_three_bodies_by_hand():
    m1, m2, m3 = (0.6, 0.3, 0.1), (0.5, 0.2, 0.3), (0.2, 0.4, 0.4)
    # First pair, as above: (53, 17, 3) / 73 with K1 = 0.27.
    s12, a12, d12 = 0.53 / 0.73, 0.17 / 0.73, 0.03 / 0.73
    s3, a3, d3 = m3
    k2 = s12 * a3 + a12 * s3  # (53 * 0.4 + 17 * 0.2) / 73 = 24.6 / 73
    assert k2 == pytest.approx(24.6 / 73)
    n2 = 1 - k2  # 48.4 / 73
    support = (s12 * s3 + s12 * d3 + d12 * s3) / n2  # (31.8 + 0.6) / 48.4 = 32.4 / 48.4
    against = (a12 * a3 + a12 * d3 + d12 * a3) / n2  # (6.8 + 6.8 + 1.2) / 48.4 = 14.8 / 48.4
    dontknow = d12 * d3 / n2  # 1.2 / 48.4
    # Overall 1 - K = (1 - K1)(1 - K2) = 0.73 * 48.4 / 73 = 0.484.
    # Closed form: Π(s+d) = 0.7*0.8*0.6 = 0.336, Π(a+d) = 0.4*0.5*0.8 = 0.16, Πd = 0.012,
    # so 1 - K = 0.336 + 0.16 - 0.012 = 0.484 as well.
    c = combine([Belief(*m1), Belief(*m2), Belief(*m3)])
    assert c.belief.as_tuple() == pytest.approx((support, against, dontknow), abs=TOL)
    assert c.belief.as_tuple() == pytest.approx((0.324 / 0.484, 0.148 / 0.484, 0.012 / 0.484), abs=TOL)
    assert c.conflict == pytest.approx(1 - 0.484, abs=TOL)
    assert c.weight_of_conflict == pytest.approx(math.log(1 / 0.484), rel=TOL)


def test_agreeing_certain_bodies():
    c = combine([Belief(1.0, 0.0, 0.0), Belief(0.7, 0.0, 0.3)])
    assert c.belief.as_tuple() == pytest.approx((1.0, 0.0, 0.0), abs=TOL)
    assert c.conflict == 0.0
    assert c.weight_of_conflict == 0.0


def test_fully_split_bodies():
    # K = 0.5*0.5 + 0.5*0.5 = 0.5; m(present) = 0.25 / 0.5, m(absent) = 0.25 / 0.5.
    c = combine([Belief(0.5, 0.5, 0.0), Belief(0.5, 0.5, 0.0)])
    assert c.belief.as_tuple() == pytest.approx((0.5, 0.5, 0.0), abs=TOL)
    assert c.conflict == pytest.approx(0.5, abs=TOL)
    assert c.weight_of_conflict == pytest.approx(math.log(2.0), rel=TOL)


def test_total_conflict_has_no_belief_and_infinite_weight():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(all="raise"):
            c = combine([Belief(1.0, 0.0, 0.0), Belief(0.0, 1.0, 0.0)])
    assert c.belief is None
    assert c.total_conflict
    assert c.conflict == 1.0
    assert c.weight_of_conflict == math.inf
    assert weight_of_conflict(1.0) == math.inf


def test_empty_and_single_combination():
    empty = combine([])
    assert empty.belief == Belief.vacuous()
    assert (empty.conflict, empty.weight_of_conflict) == (0.0, 0.0)
    single = combine(iter([Belief(0.2, 0.3, 0.5)]))
    assert single.belief.as_tuple() == pytest.approx((0.2, 0.3, 0.5), abs=TOL)
    assert single.conflict == 0.0


def test_combine_array_matches_combine():
    rows = np.array([[0.6, 0.3, 0.1], [0.5, 0.2, 0.3]])
    assert_same(combine_array(rows), combine([Belief(*r) for r in rows]))


@given(st.lists(masses(), min_size=2, max_size=40))
def test_python_sums_for_few_bodies_match_numpy(bodies: list[Belief]) -> None:
    """combine_rows takes its sums in Python up to SMALL bodies: the same combination as numpy."""
    rows = [b.as_tuple() for b in bodies]
    assert_same(combine_rows(rows), combine_array(np.asarray(rows, dtype=float)))
    assert_same(combine(bodies), combine_array(np.asarray(rows, dtype=float)))


# --------------------------------------------------------------------------------------------
# The paper's demonstration (section 4.2, Figures 5 and 6)
# --------------------------------------------------------------------------------------------


def test_paper_figure_5_and_6():
    beliefs = {
        "cornerness": Belief.of([1.0, 0.0, 0.0], name="ultrasonics"),
        "edges": Belief.of([0.0, 1.0, 0.0], name="black and white camera"),
        "color": Belief.of([1.0, 0.0, 0.0], name="color camera"),
    }
    plan = build_plan(
        "door-plan",
        "hallway-door",
        [Body("cornerness", ("ultrasonics",)), Body("edges", ("bw-camera",)),
         Body("color", ("color-camera",))],
    )
    before = combine(beliefs[b.description] for b in plan.bodies)
    assert before.total_conflict
    assert before.conflict == 1.0
    assert before.weight_of_conflict == math.inf

    # Recovery prunes the b&w camera's body (Figure 6a); fusion then succeeds (Figure 6b).
    repaired = prune_body(plan, "edges")
    assert [b.description for b in repaired.bodies] == ["cornerness", "color"]
    after = combine(beliefs[b.description] for b in repaired.bodies)
    assert after.belief is not None
    assert f"{after.belief.support:.2f}" == "1.00"
    assert f"{after.belief.against:.2f}" == "0.00"
    assert f"{after.belief.dontknow:.2f}" == "0.00"
    assert f"{after.conflict:.2f}" == "0.00"


# --------------------------------------------------------------------------------------------
# Many bodies
# --------------------------------------------------------------------------------------------


def _random_belief(rng: random.Random) -> Belief:
    lo, hi = sorted((rng.random(), rng.random()))
    return Belief(lo, hi - lo, 1.0 - hi)


def test_thousand_random_bodies_stay_valid():
    rng = random.Random(20240501)
    bodies = [_random_belief(rng) for _ in range(1000)]
    c = combine(bodies)
    assert_valid(c)
    assert not any(math.isnan(v) for v in c.belief.as_tuple())
    assert sum(c.belief.as_tuple()) == pytest.approx(1.0, abs=TOL)
    # K rounds to 1.0 (the weight is about 490), but the weight stays finite and equals the sum
    # of the pairwise weights.
    weight = 0.0
    acc: tuple[float, float, float] | None = bodies[0].as_tuple()
    for b in bodies[1:]:
        acc, k = pairwise(acc, b.as_tuple())
        weight += -math.log1p(-k) if k < 0.5 else -math.log(1.0 - k)
    assert math.isfinite(c.weight_of_conflict) and c.weight_of_conflict > 50
    assert c.weight_of_conflict == pytest.approx(weight, rel=1e-9)
    assert c.belief.as_tuple() == pytest.approx(acc, abs=TOL)


def test_thousand_uncertain_bodies_do_not_underflow():
    # Π d = 0.99**1000 ≈ 4.3e-5 and Π(s+d) = 1: a small but non-zero share stays on the frame.
    bodies = [Belief(0.01, 0.0, 0.99)] * 1000
    c = combine(bodies)
    assert_valid(c)
    assert c.conflict == 0.0
    assert c.belief.dontknow == pytest.approx(0.99 ** 1000, rel=1e-9)
    assert c.belief.support == pytest.approx(1 - 0.99 ** 1000, rel=1e-9)


def test_weight_of_conflict_beyond_float_underflow():
    # Each new (0.5, 0.5, 0) meets the running (0.5, 0.5, 0) with K_i = 0.5, so 1 - K = 0.5**1999,
    # far below the smallest float; the weight 1999 * log 2 is still exact.
    c = combine([Belief(0.5, 0.5, 0.0)] * 2000)
    assert c.belief.as_tuple() == pytest.approx((0.5, 0.5, 0.0), abs=TOL)
    assert c.weight_of_conflict == pytest.approx(1999 * math.log(2.0), rel=1e-12)
    assert c.conflict == 1.0 and not c.total_conflict


def test_thousand_bodies_with_one_total_opponent():
    bodies = [Belief(0.9, 0.0, 0.1)] * 500 + [Belief(0.0, 1.0, 0.0)] + [Belief(1.0, 0.0, 0.0)] * 499
    c = combine(bodies)
    assert c.total_conflict and c.weight_of_conflict == math.inf


# --------------------------------------------------------------------------------------------
# Properties
# --------------------------------------------------------------------------------------------


@given(masses(), masses())
def test_commutative_pair(a, b):
    assert_same(combine([a, b]), combine([b, a]))


@given(st.lists(masses(), min_size=2, max_size=8), st.randoms(use_true_random=False))
def test_commutative_any_order(bodies, rnd):
    shuffled = list(bodies)
    rnd.shuffle(shuffled)
    assert_same(combine(bodies), combine(shuffled))


@given(masses(), masses(), masses())
def test_associative(a, b, c):
    first = combine([a, b])
    assume(not first.total_conflict)
    nested = combine([first.belief, c])
    flat = combine([a, b, c])
    if flat.total_conflict:
        assert nested.total_conflict
        return
    # An intermediate belief is stored as plain floats: once 1 - K of a part is below the float
    # range (weight > ~700) its minority masses round to 0 and regrouping can turn into total
    # conflict.  That is a limit of the representation, not of the rule.
    assume(flat.weight_of_conflict < 700)
    assert not nested.total_conflict
    assert nested.belief.as_tuple() == pytest.approx(flat.belief.as_tuple(), abs=TOL)
    # 1 - K of the whole is the product of the stages' 1 - K: the weights add up.
    assert flat.weight_of_conflict == pytest.approx(
        first.weight_of_conflict + nested.weight_of_conflict, rel=TOL, abs=TOL
    )
    assert 1 - flat.conflict == pytest.approx((1 - first.conflict) * (1 - nested.conflict), abs=TOL)
    # Grouping the other way round gives the same belief.
    last = combine([b, c])
    if not last.total_conflict:
        other = combine([a, last.belief])
        assert other.belief.as_tuple() == pytest.approx(flat.belief.as_tuple(), abs=TOL)


@given(masses(), st.integers(1, 5))
def test_vacuous_is_identity(a, copies):
    c = combine([a, *[Belief.vacuous()] * copies])
    assert c.belief.as_tuple() == pytest.approx(a.as_tuple(), abs=TOL)
    assert c.conflict == pytest.approx(0.0, abs=TOL)
    assert c.weight_of_conflict == pytest.approx(0.0, abs=TOL)
    assert_same(combine([Belief.vacuous(), a]), combine([a]))


@given(st.lists(masses(), max_size=12))
def test_result_is_a_valid_mass_function(bodies):
    assert_valid(combine(bodies))


@given(st.lists(masses(), min_size=2, max_size=10))
def test_nary_conflict_is_product_of_pairwise(bodies):
    flat = combine(bodies)
    acc = combine(bodies[:1])
    survive = 1.0  # Π (1 - K_i)
    for b in bodies[1:]:
        step = combine([acc.belief, b])
        if step.total_conflict:
            # Either truly total, or the running belief's minority mass fell below the float
            # range (1 - K < 1e-304, see test_associative) and rounded to 0.
            assert flat.total_conflict or flat.weight_of_conflict > 700
            return
        survive *= 1.0 - step.conflict
        acc = step
    assert not flat.total_conflict
    assert flat.conflict == pytest.approx(1.0 - survive, abs=TOL)
    assert flat.belief.as_tuple() == pytest.approx(acc.belief.as_tuple(), abs=TOL)


@given(st.lists(masses(), min_size=2, max_size=10))
def test_closed_form_matches_textbook_rule(bodies):
    acc: tuple[float, float, float] | None = bodies[0].as_tuple()
    survive = 1.0
    for b in bodies[1:]:
        acc, k = pairwise(acc, b.as_tuple())
        if acc is None:
            survive = 0.0
            break
        survive *= 1.0 - k
    # The textbook rule loses 1 - K to rounding long before the closed form does; compare only
    # where it is well conditioned.
    assume(survive > 1e-6)
    flat = combine(bodies)
    assert not flat.total_conflict
    assert flat.belief.as_tuple() == pytest.approx(acc, abs=1e-8)
    assert flat.conflict == pytest.approx(1.0 - survive, abs=1e-8)


@given(st.lists(masses(), min_size=1, max_size=6))
def test_total_conflict_iff_certain_opposites(bodies):
    # 1 - K = Π(s+d) + Π(a+d) − Πd vanishes exactly when Π(s+d) = Π(a+d) = 0, i.e. when one body
    # is certain of "present" (a + d = 0) and another certain of "absent" (s + d = 0).
    certain_present = any(b.against + b.dontknow == 0.0 for b in bodies)
    certain_absent = any(b.support + b.dontknow == 0.0 for b in bodies)
    assert combine(bodies).total_conflict == (certain_present and certain_absent)

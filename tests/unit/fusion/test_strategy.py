"""Sensing strategy: activation conditions and plan selection (paper section 3.1)."""

from __future__ import annotations

import pytest

from sfxeh.fusion.plan import Body, build_plan
from sfxeh.fusion.strategy import (
    PRECONDITION_STATES,
    Activation,
    Selection,
    SensingStrategy,
    StrategyEntry,
)

BITS = (("ultrasonics", 0b001), ("bw-camera", 0b010), ("color-camera", 0b100))
ALL = ("ultrasonics", "bw-camera", "color-camera")


def entry(plan_id: str, sensors: tuple[str, ...], mask: int, environment=()) -> StrategyEntry:
    plan = build_plan(plan_id, "hallway-door", [Body(f"{plan_id}-{s}", (s,)) for s in sensors])
    return StrategyEntry(plan, Activation(mask, tuple(environment)))


@pytest.fixture
def strategy() -> SensingStrategy:
    return SensingStrategy(
        percept="hallway-door",
        entries=(
            entry("all-three", ALL, 0b111, [("light", "ok")]),
            entry("sonar-color", ("ultrasonics", "color-camera"), 0b101),
            entry("dark", ("ultrasonics",), 0b001, [("light", "violated")]),
            entry("sonar-only", ("ultrasonics",), 0b001),
        ),
        initial="all-three",
        sensor_bits=BITS,
    )


def test_lookup(strategy):
    assert strategy.plan_ids == ("all-three", "sonar-color", "dark", "sonar-only")
    assert strategy.initial_plan.id == "all-three"
    assert strategy.plan("dark").id == "dark"
    assert strategy.has_plan("sonar-color") and not strategy.has_plan("lidar")
    with pytest.raises(KeyError):
        strategy.plan("lidar")
    assert PRECONDITION_STATES == ("ok", "violated")


def test_mask(strategy):
    assert strategy.mask(ALL) == 0b111
    assert strategy.mask(["color-camera", "ultrasonics"]) == 0b101
    assert strategy.mask([]) == 0
    with pytest.raises(KeyError):
        strategy.mask(["lidar"])


def test_first_plan_whose_activation_holds(strategy):
    selection = strategy.select(ALL, {})
    assert selection == Selection(strategy.plan("all-three"), ())


def test_missing_sensor_refused_with_reason(strategy):
    selection = strategy.select(["ultrasonics", "color-camera"], {"light": "ok"})
    assert selection.plan.id == "sonar-color"
    assert selection.refused == (("all-three", "needs sensors 0x7, missing 0x2"),)


def test_only_ultrasonics_left(strategy):
    selection = strategy.select(["ultrasonics"], {})
    assert selection.plan.id == "sonar-only"
    assert selection.refused == (
        ("all-three", "needs sensors 0x7, missing 0x6"),
        ("sonar-color", "needs sensors 0x5, missing 0x4"),
        ("dark", "needs light violated, it is ok"),  # an unknown pre-condition is "ok"
    )


def test_violated_environment(strategy):
    selection = strategy.select(ALL, {"light": "violated"})
    assert selection.plan.id == "sonar-color"
    assert selection.refused == (("all-three", "needs light ok, it is violated"),)
    dark = strategy.select(["ultrasonics"], {"light": "violated"})
    assert dark.plan.id == "dark"


def test_unrelated_preconditions_do_not_matter(strategy):
    assert strategy.select(ALL, {"noise": "violated"}).plan.id == "all-three"


def test_none_holding_lists_every_refusal(strategy):
    selection = strategy.select(["bw-camera"], {"light": "violated"})
    assert selection.plan is None
    assert selection.refused == (
        ("all-three", "needs sensors 0x7, missing 0x5"),
        ("sonar-color", "needs sensors 0x5, missing 0x5"),
        ("dark", "needs sensors 0x1, missing 0x1"),
        ("sonar-only", "needs sensors 0x1, missing 0x1"),
    )


def test_exclude(strategy):
    selection = strategy.select(ALL, {}, exclude=["all-three", "sonar-color"])
    assert selection.plan.id == "sonar-only"
    assert selection.refused == (
        ("all-three", "excluded"),
        ("sonar-color", "excluded"),
        ("dark", "needs light violated, it is ok"),
    )
    everything = strategy.select(ALL, {}, exclude=iter(strategy.plan_ids))
    assert everything.plan is None
    assert [why for _, why in everything.refused] == ["excluded"] * 4


def test_extra_candidates_come_after_the_declared_plans(strategy):
    laser = entry("laser", ("ultrasonics",), 0b000)
    # A declared plan still wins when it holds...
    assert strategy.select(ALL, {}, extra=[laser]).plan.id == "all-three"
    # ...and the extra one is tried once none does.
    selection = strategy.select(["bw-camera"], {}, extra=[laser])
    assert selection.plan.id == "laser"
    assert len(selection.refused) == 4
    # Extras can be excluded like declared plans.
    none = strategy.select(["bw-camera"], {}, exclude=["laser"], extra=[laser])
    assert none.plan is None
    assert none.refused[-1] == ("laser", "excluded")
    assert not strategy.has_plan("laser")  # select does not add it


def test_activation_holds_and_unmet():
    activation = Activation(0b011, (("light", "ok"), ("noise", "violated")))
    assert activation.holds(0b111, {"noise": "violated"})
    assert activation.unmet(0b111, {"noise": "violated"}) == ""
    assert not activation.holds(0b101, {"noise": "violated"})
    assert activation.unmet(0b001, {}) == "needs sensors 0x3, missing 0x2"
    # Sensors are checked before the environment; pre-conditions in declaration order.
    assert activation.unmet(0b011, {"light": "violated"}) == "needs light ok, it is violated"
    assert activation.unmet(0b011, {}) == "needs noise violated, it is ok"
    assert Activation(0).holds(0, {})

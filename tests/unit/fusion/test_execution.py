"""The SFX execution mechanism: pre-processing checks each like sensor before combining them."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sfxeh.fusion.belief import Belief, combine
from sfxeh.fusion.execution import execute
from sfxeh.fusion.plan import Body, Thresholds, build_plan

# A plan of the paper's shape whose ring is two like sensors (the door_arcs plan of hallway_door).
ARCS = build_plan("arcs", "door", [Body("cornerness", ("left", "right")),
                                   Body("edges", ("bw",)), Body("color", ("camcorder",))])
SURE = Belief(0.9, 0.0, 0.1)


def _beliefs(left: Belief, right: Belief) -> dict[str, Belief]:
    return {"left": left, "right": right, "bw": SURE, "camcorder": SURE}


def test_regression_a_dead_like_sensor_raises_missing_data_naming_only_it() -> None:
    """Guards against combining first: the right arc alone made the body look fine and the dead
    left arc raised no exception."""
    run = execute(ARCS, _beliefs(Belief(0.0, 0.0, 1.0), SURE))
    assert run.failure is not None
    assert run.failure.step == "preprocessing"
    (error,) = run.failure.errors
    assert (error.kind, error.sensors, error.descriptions) == (
        "missing_data", ("left",), ("cornerness",))
    body = run.bodies[0]
    assert body.belief is not None  # combined, the body looks fine
    assert body.belief.as_tuple() == pytest.approx(SURE.as_tuple())
    assert body.status_of("left") == "missing_data"
    assert body.status_of("right") == "ok"


def test_regression_a_very_uncertain_like_sensor_raises_high_uncertainty_naming_only_it() -> None:
    run = execute(ARCS, _beliefs(SURE, Belief(0.1, 0.1, 0.8)))
    assert run.failure is not None and run.failure.step == "preprocessing"
    assert [(e.kind, e.sensors) for e in run.failure.errors] == [("high_uncertainty", ("right",))]
    assert run.bodies[0].status == "high_uncertainty"
    assert run.bodies[0].belief_of("right") == Belief(0.1, 0.1, 0.8)


def test_regression_total_conflict_within_like_sensors_is_a_preprocessing_failure_of_that_body(
) -> None:
    """Guards against total conflict inside a set being reported [OK] and then as a fusion
    conflict of every body."""
    run = execute(ARCS, _beliefs(Belief(1.0, 0.0, 0.0), Belief(0.0, 1.0, 0.0)))
    assert run.failure is not None
    assert run.failure.step == "preprocessing"
    assert [(e.kind, e.sensors, e.descriptions) for e in run.failure.errors] == [
        ("high_conflict", ("left", "right"), ("cornerness",))]
    body = run.bodies[0]
    assert body.belief is None and body.status == "high_conflict"
    assert [body.status_of(s) for s in body.sensors] == ["high_conflict", "high_conflict"]
    assert [b.status for b in run.bodies[1:]] == ["ok", "ok"]


def test_regression_high_conflict_within_like_sensors_is_a_preprocessing_failure_of_that_body(
) -> None:
    left, right = Belief(0.8, 0.1, 0.1), Belief(0.1, 0.8, 0.1)
    assert combine([left, right]).conflict > 0.5
    run = execute(ARCS, _beliefs(left, right))
    assert run.failure is not None and run.failure.step == "preprocessing"
    assert [(e.kind, e.sensors) for e in run.failure.errors] == [("high_conflict", ("left", "right"))]
    assert run.failure.conflict is None  # no fusion took place
    assert run.bodies[0].conflict == combine([left, right]).conflict


def test_conflict_within_like_sensors_at_the_threshold_is_not_a_failure() -> None:
    plan = build_plan("arcs", "door", ARCS.bodies,
                      Thresholds(high_conflict=combine([Belief(0.5, 0.0, 0.5),
                                                        Belief(0.0, 0.5, 0.5)]).conflict))
    run = execute(plan, _beliefs(Belief(0.5, 0.0, 0.5), Belief(0.0, 0.5, 0.5)))
    assert run.bodies[0].status == "ok"


def test_a_failed_like_sensor_keeps_its_own_kind_when_its_set_also_conflicts() -> None:
    three = build_plan("three", "door", [Body("cornerness", ("a", "b", "c"))])
    run = execute(three, {"a": Belief(1.0, 0.0, 0.0), "b": Belief(0.0, 1.0, 0.0),
                          "c": Belief(0.0, 0.0, 1.0)})
    assert run.failure is not None
    assert {e.kind: e.sensors for e in run.failure.errors} == {
        "missing_data": ("c",), "high_conflict": ("a", "b", "c")}
    assert [run.bodies[0].status_of(s) for s in "abc"] == [
        "high_conflict", "high_conflict", "missing_data"]


def test_two_dead_sensors_of_one_set_list_their_description_once() -> None:
    run = execute(ARCS, _beliefs(Belief(0.0, 0.0, 1.0), Belief(0.0, 0.0, 1.0)))
    assert run.failure is not None
    (error,) = run.failure.errors
    assert error.sensors == ("left", "right") and error.descriptions == ("cornerness",)


def test_a_body_of_one_sensor_is_checked_as_before() -> None:
    run = execute(ARCS, {"left": SURE, "right": SURE, "bw": Belief(0.0, 0.0, 1.0),
                         "camcorder": Belief(0.2, 0.0, 0.8)})
    assert run.failure is not None and run.failure.step == "preprocessing"
    assert [(e.kind, e.sensors, e.descriptions) for e in run.failure.errors] == [
        ("missing_data", ("bw",), ("edges",)), ("high_uncertainty", ("camcorder",), ("color",))]
    for body in run.bodies[1:]:
        assert body.sensor_beliefs == () and body.sensor_statuses == ()
        assert body.status_of(body.sensors[0]) == body.status


def test_conflict_between_bodies_is_still_a_fusion_failure_of_every_body() -> None:
    run = execute(ARCS, {"left": SURE, "right": SURE, "bw": Belief(0.0, 1.0, 0.0),
                         "camcorder": SURE})
    assert run.failure is not None and run.failure.step == "fusion"
    assert run.failure.errors[0].sensors == ("left", "right", "bw", "camcorder")


masses = st.tuples(st.floats(0, 1), st.floats(0, 1)).map(sorted).map(
    lambda p: Belief(p[0], p[1] - p[0], 1.0 - p[1]))
corners = st.sampled_from([Belief(1.0, 0.0, 0.0), Belief(0.0, 1.0, 0.0), Belief(0.0, 0.0, 1.0)])


@settings(max_examples=300, deadline=None)
@given(sets=st.lists(st.integers(1, 4), min_size=1, max_size=4), data=st.data(),
       high_uncertainty=st.floats(0.05, 0.95), high_conflict=st.floats(0.0, 0.99))
def test_a_body_reported_ok_has_every_like_sensor_certain_enough_and_in_agreement(
        sets: list[int], data: st.DataObject, high_uncertainty: float,
        high_conflict: float) -> None:
    bodies = [Body(f"d{i}", tuple(f"s{i}_{j}" for j in range(n))) for i, n in enumerate(sets)]
    thresholds = Thresholds(1.0, high_uncertainty, high_conflict)
    plan = build_plan("p", "percept", bodies, thresholds)
    beliefs = {s: data.draw(st.one_of(corners, masses), label=s) for s in plan.sensors}
    run = execute(plan, beliefs)
    failed = {s for e in (run.failure.errors if run.failure else ()) for s in e.sensors}
    for body in run.bodies:
        if body.status != "ok":
            assert set(body.sensors) & failed
            continue
        for sensor in body.sensors:
            assert beliefs[sensor].dontknow < high_uncertainty
            assert body.status_of(sensor) == "ok"
        within = combine([beliefs[s] for s in body.sensors])
        assert within.belief is not None and within.conflict <= high_conflict
    if run.failure is not None and run.failure.step == "preprocessing":
        assert any(b.status != "ok" for b in run.bodies)


def test_the_ehks_frames_a_like_sensor_with_its_own_belief_and_status() -> None:
    """Guards the EHKS giving each sensor its set's status: the healthy twin of a dead sensor
    was framed as failed too (and so suspected)."""
    from pathlib import Path

    from sfxeh.handling import facts as F
    from sfxeh.handling.ehks import build_ehks
    from sfxeh.knowledge import load_knowledge
    from sfxeh.fusion.world import World

    kb = load_knowledge(Path(__file__).resolve().parents[3] / "knowledge" / "hallway_door")
    plan = kb.strategy.plan("door_arcs")
    beliefs = {"sonar_left": Belief(0.0, 0.0, 1.0), "sonar_right": SURE,
               "bw_camera": SURE, "color_camera": SURE}
    ehks = build_ehks(execute(plan, beliefs).failure, plan, kb, World())
    frames = {b.sensor: (b.status, b.belief) for b in ehks.bodies}
    assert frames["sonar_left"] == ("missing_data", Belief(0.0, 0.0, 1.0))
    assert frames["sonar_right"] == ("ok", SURE)

    beliefs.update(sonar_left=Belief(1.0, 0.0, 0.0), sonar_right=Belief(0.0, 1.0, 0.0))
    ehks = build_ehks(execute(plan, beliefs).failure, plan, kb, World())
    errors = {f["sensor"] for f in ehks.facts(kb) if type(f) is F.Error}
    assert errors == {"sonar_left", "sonar_right"}  # a conflict within the set names its sensors

"""The handler's invariants over random beliefs (hypothesis), and its bounded rounds."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sfxeh.fusion.belief import Belief
from sfxeh.handling.handler import STATUSES, ExceptionHandler
from sfxeh.fusion.plan import find_cycle
from sfxeh.io.scenario import load_scenario

REPO = Path(__file__).resolve().parents[3]
SCENARIOS = REPO / "scenarios"
WORLDS = [load_scenario(REPO / "scenarios" / name) for name in (
    "01_dim_lights.yaml", "03_simultaneous_malfunction.yaml", "06_errant_expectation.yaml",
    "07_like_sensors.yaml", "08_new_plan.yaml")]
HANDLERS = {id(s.kb): ExceptionHandler(s.kb) for s in WORLDS}


@st.composite
def masses(draw: st.DrawFn) -> Belief:
    corner = draw(st.sampled_from([None, (1, 0, 0), (0, 1, 0), (0, 0, 1)]))
    if corner is not None:
        return Belief(*map(float, corner))
    a = draw(st.floats(0, 1))
    b = draw(st.floats(0, 1))
    low, high = sorted((a, b))
    return Belief(low, high - low, 1.0 - high)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(range(len(WORLDS))), st.data())
def test_handler_invariants(which: int, data: st.DataObject) -> None:
    scenario = WORLDS[which]
    sensors = list(scenario.kb.sensors)
    beliefs = {s: data.draw(masses(), label=s) for s in sensors}
    plan = scenario.plan
    before = copy.deepcopy(plan)
    handler = HANDLERS[id(scenario.kb)]
    result = handler.handle(plan, beliefs, scenario.world)
    again = handler.handle(plan, beliefs, scenario.world)

    assert result.status in STATUSES
    assert plan == before  # the original plan is never touched
    final = result.final_plan
    assert find_cycle(final.percept, dict(final.graph)) is None
    available = scenario.world.available_sensors(scenario.kb.sensors)
    assert set(final.sensors) <= set(available)
    assert len(result.rounds) <= scenario.kb.max_rounds
    if result.status == "no_failure":
        assert result.rounds == () and result.fused is not None
    if result.status in ("recovered", "replanned") and result.rounds[-1].resumed is not None:
        assert result.rounds[-1].resumed.failure is None
    for rnd in result.rounds:
        removed = set(rnd.recovery.removed)
        if rnd.recovery.plan_after is not None and rnd.recovery.action == "prune":
            assert not removed & set(rnd.recovery.plan_after.sensors)
        for test in rnd.classification.tests:
            if test.outcome in ("error", "timeout", "skipped", "inconclusive"):
                assert not test.implicated
    strip = lambda r: [(t.name, t.outcome, t.reason) for rnd in r.rounds for t in rnd.classification.tests]
    assert strip(result) == strip(again)  # deterministic
    assert result.status == again.status and result.final_plan == again.final_plan


def test_a_plan_that_keeps_failing_is_handled_at_most_max_rounds_then_the_planner_is_alerted() -> None:
    from dataclasses import replace

    scenario = load_scenario(REPO / "scenarios" / "09a_change_and_malfunction_paper_rule.yaml")
    kb = replace(scenario.kb, max_rounds=1)
    result = ExceptionHandler(kb).handle(scenario.plan, scenario.beliefs, scenario.world)
    assert result.status == "planner_alerted"
    assert len(result.rounds) == 1
    assert "after 1 round" in (result.alert or "")
    # the completed round's repair stays in force; the original plan object is untouched
    assert "bw_camera" not in result.final_plan.sensors
    assert "bw_camera" in scenario.plan.sensors


def test_no_failure_means_no_handling() -> None:
    scenario = load_scenario(REPO / "scenarios" / "01_dim_lights.yaml")
    beliefs = {s: Belief(0.8, 0.1, 0.1) for s in scenario.plan.sensors}
    result = ExceptionHandler(scenario.kb).handle(scenario.plan, beliefs, scenario.world)
    assert result.status == "no_failure"
    assert result.to_json()["recovery"]["action"] == "none"
    # Π(s+d) = 0.9³ = 0.729, Π(a+d) = 0.2³ = 0.008, Π d = 0.001
    # support = (0.729 - 0.001) / (0.729 + 0.008 - 0.001)
    assert result.fused.support == pytest.approx(0.728 / 0.736)


# -- an externally detected failure (the paper: SFX-EH works with any failure detector) ---------


def test_an_external_failure_report_is_handled_like_sfxs_own() -> None:
    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    handler = ExceptionHandler(scenario.kb)
    own = handler.handle(scenario.plan, scenario.beliefs, scenario.world).to_json()
    external = handler.handle_failure(
        scenario.plan, scenario.beliefs, scenario.world,
        errors={"high_conflict": list(scenario.plan.sensors)}).to_json()
    for key in ("status", "suspects", "causes", "recovery", "fused"):
        assert external[key] == own[key], key
    assert [(t["name"], t["outcome"]) for t in external["tests"]] == \
        [(t["name"], t["outcome"]) for t in own["tests"]]
    assert external["failure"]["step"] == "fusion"


def test_an_external_report_is_taken_as_given_without_sfxs_own_detection_first() -> None:
    """The beliefs alone would fuse without failure (all support); the external detector says
    the colour camera's data are missing, and that is what gets classified."""
    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    beliefs = {s: Belief(1.0, 0.0, 0.0) for s in scenario.plan.sensors}
    handler = ExceptionHandler(scenario.kb)
    assert handler.handle(scenario.plan, beliefs, scenario.world).status == "no_failure"
    result = handler.handle_failure(scenario.plan, beliefs, scenario.world,
                                    errors={"missing_data": ["color_camera"]})
    first = result.rounds[0]
    assert first.ehks.failure_step == "preprocessing"
    assert first.classification.suspect_rounds[0] == ("color_camera",)
    # the colour image is bright: nothing explains its missing data, so classification returns
    # to step 1, where the dark b&w image's finding (made by the same challenge) is the cause
    assert first.classification.suspect_rounds[1] == ("ultrasonics", "bw_camera")
    assert [(c.type, c.sensors) for c in first.classification.causes] == [
        ("environmental_change", ("bw_camera",))]
    assert (result.status, first.recovery.action) == ("recovered", "prune")


@pytest.mark.parametrize("errors, step, message", [
    ({}, None, "at least one failure kind"),
    ({"lights_out": ["bw_camera"]}, None, "'lights_out' is not one of"),
    ({"missing_data": ["nosuch"]}, None, "'nosuch', not in plan 'door'"),
    ({"missing_data": "bw_camera"}, None, "non-empty list"),
    ({"missing_data": ["bw_camera"]}, "fusion", "fusion-step failure is a high conflict"),
    ({"high_conflict": ["bw_camera"]}, "detection", "step must be preprocessing or fusion"),
])
def test_a_bad_external_report_is_an_input_error_naming_what_is_wrong(
        errors: dict, step: str | None, message: str) -> None:
    from sfxeh.common.errors import InputError

    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    with pytest.raises(InputError, match=message):
        ExceptionHandler(scenario.kb).handle_failure(scenario.plan, scenario.beliefs,
                                                     scenario.world, errors, step)


def test_an_external_report_needs_every_plan_sensors_belief() -> None:
    from sfxeh.common.errors import InputError

    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    beliefs = {s: b for s, b in scenario.beliefs.items() if s != "ultrasonics"}
    with pytest.raises(InputError, match="no belief for sensor.*ultrasonics"):
        ExceptionHandler(scenario.kb).handle_failure(scenario.plan, beliefs, scenario.world,
                                                     {"high_conflict": ["bw_camera"]})


def test_an_external_report_on_one_like_sensor_suspects_that_sensor_only() -> None:
    scenario = load_scenario(SCENARIOS / "07_like_sensors.yaml")
    plan = scenario.plan
    arcs = next(b for b in plan.bodies if len(b.sensors) > 1)
    beliefs = {s: Belief(1.0, 0.0, 0.0) for s in plan.sensors}
    result = ExceptionHandler(scenario.kb).handle_failure(
        plan, beliefs, scenario.world, errors={"missing_data": [arcs.sensors[0]]})
    assert result.rounds[0].classification.suspect_rounds[0] == (arcs.sensors[0],)

"""The text account of a handling (sfxeh.report)."""

from __future__ import annotations

from pathlib import Path

from sfxeh.report import render_text
from sfxeh.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]


def test_candidate_repair_lines_name_the_cause_once() -> None:
    scenario = load_scenario(REPO / "scenarios" / "01_dim_lights.yaml")
    result = scenario.run()
    text = render_text(result.to_json(str(scenario.path)), scenario.kb)
    block = text.split("candidate repairs:\n", 1)[1].split("\n  - ", 1)[0].splitlines()
    assert len(block) == 3, block
    for line in block:
        assert line.count("environmental_change:light_intensity") == 1, line
    assert any(line.startswith("   * ") and line.endswith("; prune bw_camera") for line in block)


def _text(name: str) -> str:
    scenario = load_scenario(REPO / "scenarios" / name)
    return render_text(scenario.run().to_json(str(scenario.path)), scenario.kb)


def test_regression_total_conflict_within_like_sensors_is_not_printed_ok() -> None:
    """Guards the account of a set of like sensors in total conflict, once shown [OK]: the body
    is a high conflict and each sensor's own reading is shown."""
    execution = _text("25_sonar_arcs_conflict.yaml").split("Error classification")[0]
    lines = execution.splitlines()
    body = next(line for line in lines if line.startswith("  Cornerness"))
    assert body.endswith("total conflict among like sensors  [HIGH_CONFLICT]")
    assert "    Left Sonar Arc: Support: 1.00  Against: 0.00  Don't know: 0.00  [HIGH_CONFLICT]" \
        in lines
    assert "    Right Sonar Arc: Support: 0.00  Against: 1.00  Don't know: 0.00  [HIGH_CONFLICT]" \
        in lines
    assert "  Failure (preprocessing step): HIGH_CONFLICT on sonar_left, sonar_right" in lines


def test_a_dead_like_sensor_is_shown_under_its_body() -> None:
    lines = _text("24_dead_sonar_arc.yaml").split("Error classification")[0].splitlines()
    assert "    Left Sonar Arc: Support: 0.00  Against: 0.00  Don't know: 1.00  [MISSING_DATA]" \
        in lines
    assert "    Right Sonar Arc: Support: 0.90  Against: 0.00  Don't know: 0.10  [OK]" in lines


def test_a_new_plan_lists_the_plans_the_strategy_refused_and_why() -> None:
    recovery = _text("41_dark_refuses_vision_plan.yaml").split("Error recovery")[1]
    assert "    plan door_vision refused: needs light_intensity ok, it is violated" in recovery
    assert recovery.index("door_vision refused") < recovery.index("plan after:  door_infrared")


def _accounts():
    for path in sorted((REPO / "scenarios").glob("*.yaml")):
        scenario = load_scenario(path)
        data = scenario.run().to_json(str(path))
        yield path.name, data, render_text(data, scenario.kb)


def test_regression_the_account_names_what_recovery_did_for_every_cause() -> None:
    """No ``-> scheme None`` (a cause no scheme was applied to goes to the planner, and the JSON
    says so), and a candidate predicted to fail again is not also said to have no prediction.
    Scenario 09c used to print both."""
    seen = set()
    accounts = list(_accounts())
    for name, data, text in accounts:
        assert "scheme None" not in text, name
        for line in text.splitlines():
            assert not ("no prediction" in line and "fail again" in line), (name, line)
        rounds = data["rounds"] or ([data["trace"]] if data.get("trace") else [])
        for rnd in rounds:
            for cause in rnd["causes"]:
                assert cause["scheme"] is not None, (name, cause)
                seen.add(cause["scheme"])
    assert {"prune", "replace", "new_plan", "alert_planner"} <= seen
    text = next(t for n, _, t in accounts if n.startswith("09c_"))
    assert "Cause: environmental_change of light_intensity on bw_camera  -> the planner is " \
           "alerted" in text
    assert "prune - predicted to fail again (high_conflict); prune bw_camera" in text

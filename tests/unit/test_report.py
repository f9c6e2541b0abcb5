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

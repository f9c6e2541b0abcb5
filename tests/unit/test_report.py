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

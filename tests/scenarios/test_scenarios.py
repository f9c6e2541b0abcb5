"""Every scenario the project ships runs through the CLI and matches its ``expect:`` block."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from sfxeh.cli import main

REPO = Path(__file__).resolve().parents[2]
SHIPPED = sorted((REPO / "scenarios").glob("*.yaml"))
OUTDOOR = sorted((REPO / "tests" / "data" / "outdoor_scenarios").glob("*.yaml"))
REQUIRED_KEYS = {"scenario", "percept", "status", "failure", "suspects", "tests", "causes",
                 "recovery", "fused", "rounds"}


def test_the_paper_demonstrations_are_all_shipped() -> None:
    numbers = {p.name[:2] for p in SHIPPED}
    assert {f"{n:02d}" for n in range(1, 10)} <= numbers


@pytest.mark.parametrize("path", SHIPPED + OUTDOOR, ids=lambda p: p.stem)
def test_scenario_matches_its_expectation(path: Path) -> None:
    result = CliRunner().invoke(main, ["run", "--json", "--check", str(path)])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout.strip().splitlines()[-1])
    assert REQUIRED_KEYS <= set(data)
    assert data["scenario"] == str(path)
    assert data["status"] in {"no_failure", "recovered", "replanned", "planner_alerted"}
    for test in data["tests"]:
        assert {"name", "kind", "sensors", "outcome"} <= set(test)
        assert test["kind"] in {"environment", "diagnostic"}
        assert test["outcome"] in {"confirmed", "denied", "inconclusive", "error", "timeout",
                                   "skipped"}
    assert {"action", "removed", "added", "plan"} <= set(data["recovery"])


def test_batch_runs_every_scenario_one_json_line_each() -> None:
    result = CliRunner().invoke(main, ["run", "--json", "--check", str(REPO / "scenarios")])
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in result.stdout.strip().splitlines()]
    assert [d["scenario"] for d in lines] == [str(p) for p in SHIPPED]


def test_batch_in_the_papers_style_checks_every_scenario_with_one_transcript_each() -> None:
    result = CliRunner().invoke(main, ["run", "--style", "paper", "--check",
                                       str(REPO / "scenarios")])
    assert result.exit_code == 0, result.output
    assert result.stdout.count("Check: the result matches expect:") == len(SHIPPED)
    titles = [line for line in result.stdout.splitlines() if line.startswith("== ")]
    assert len(titles) == len(SHIPPED)
    assert result.stdout.count("BEGIN SFX EXECUTION") >= len(SHIPPED)


def test_dim_lights_reproduces_figures_5_and_6() -> None:
    result = CliRunner().invoke(main, ["run", "--json", str(REPO / "scenarios" / "01_dim_lights.yaml")])
    data = json.loads(result.stdout)
    intensity = data["tests"][0]
    assert intensity["name"] == "challenge:light_intensity"
    assert intensity["evidence"]["bitmask"] == 0x2
    assert intensity["evidence"]["thresholds"] == {"bw_camera": 110, "color_camera": 100}
    # The demo's data were made to land near the paper's measurements: b&w 72.09, color 113.09.
    assert intensity["evidence"]["mean"]["bw_camera"] == pytest.approx(72.09, abs=2.0)
    assert intensity["evidence"]["mean"]["color_camera"] == pytest.approx(113.09, abs=2.0)
    assert data["fused"]["support"] == pytest.approx(1.0)


def _json(name: str, method: str | None = None) -> dict:
    given = ["--method", method] if method else []
    return json.loads(CliRunner().invoke(main, ["run", "--json", *given,
                                                str(REPO / "scenarios" / name)]).stdout)


def test_paper_rules_miss_the_malfunction_until_a_second_round() -> None:
    paper = _json("09a_change_and_malfunction_paper_rule.yaml")
    assert len(paper["rounds"]) == 2
    assert [c["type"] for c in paper["rounds"][0]["causes"]] == ["environmental_change"]
    assert paper["rounds"][0]["resumed"]["failure"]["step"] == "fusion"
    assert [c["type"] for c in paper["rounds"][1]["causes"]] == ["sensor_malfunction"]


def test_paper_termination_with_prediction_repairs_into_failure_while_rounds_remain() -> None:
    """sfxeh's choice applies a repair predicted to fail again when rounds remain, so the second
    round finds the malfunction the paper's termination skipped, as the paper's method does."""
    data = _json("09c_change_and_malfunction_paper_termination_only.yaml")
    assert data["status"] == "recovered" and data["alert"] is None
    first, second = data["rounds"]
    chosen = next(c for c in first["recovery"]["candidates"] if c["chosen"])
    assert chosen["would_fail"] and chosen["fails_with"] == ["high_conflict"]
    assert first["recovery"]["steps"][-1].endswith(
        "applied all the same, since rounds remain: the next round handles what is left")
    assert [c["type"] for c in second["causes"]] == ["sensor_malfunction"]


def test_regression_two_malfunctions_are_both_found_under_sfxeh() -> None:
    """A blank b&w frame (the only suspect of the missing data) and a stuck transducer: sfxeh
    used to refuse pruning the b&w camera because the repaired plan was predicted to fail again,
    and alerted the planner with the second malfunction unfound; both methods find both now."""
    for method in ("sfxeh", "paper"):
        data = _json("32_two_malfunctions_round_by_round.yaml", method)
        assert data["status"] == "recovered", method
        assert [[c["sensors"] for c in r["causes"]] for r in data["rounds"]] == [
            [["bw_camera"]], [["ultrasonics"]]], method


def test_sfxeh_termination_finds_both_causes_in_one_round() -> None:
    ours = _json("09b_change_and_malfunction.yaml")
    assert {c["type"] for c in ours["causes"]} == {"environmental_change", "sensor_malfunction"}
    assert ours["status"] == "recovered" and ours["rounds"] == []


def test_demo_runs_through_the_real_entry_point(tmp_path: Path) -> None:
    completed = subprocess.run(
        [sys.executable, "-c", "from sfxeh.cli import main; main()", "demo"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    assert completed.returncode == 0, completed.stderr
    assert "Status: recovered" in completed.stdout
    assert "Support: 1.00" in completed.stdout
    assert completed.stderr == ""

"""The method setting (paper | sfxeh): one setting, read from the knowledge base, a scenario or
the command line, and the paper's demonstration that `sfxeh demo` runs under it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from sfxeh.cli import main
from sfxeh.knowledge import check_knowledge, load_knowledge
from sfxeh.io.scenario import load_scenario

REPO = Path(__file__).resolve().parents[3]
HALLWAY = REPO / "knowledge" / "hallway_door"
SCENARIOS = REPO / "scenarios"


def _run(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(main, list(args))
    return result.exit_code, result.output


def test_demo_runs_the_papers_method_and_shows_figure_5b_control_flow() -> None:
    code, output = _run("demo")
    assert code == 0, output
    lines = output.splitlines()
    at = {text: next(i for i, line in enumerate(lines) if text in line) for text in (
        "Method: paper", "1. challenge:light_intensity", "4. diagnostic:color_camera",
        "challenge:light_intensity: CONFIRMED", "(0x2)", "diagnostic:ultrasonics: SKIPPED",
        "diagnostic:color_camera: SKIPPED", "action: prune (removed bw_camera)",
        "Total belief in Door: Support: 1.00", "What sfxeh's own method does differently")}
    assert list(at.values()) == sorted(at.values()), at
    assert "testing stops at a confirmed environmental change" in lines[
        at["diagnostic:ultrasonics: SKIPPED"]]
    differences = output[output.index("What sfxeh's own method"):]
    assert "diagnostic:ultrasonics (denied)" in differences


def test_demo_method_sfxeh_shows_sfxehs_method_whole() -> None:
    code, output = _run("demo", "--method", "sfxeh")
    assert code == 0, output
    assert "Method: paper" not in output and "What sfxeh's own method" not in output
    assert "diagnostic:ultrasonics: DENIED" in output


def test_demo_json_keeps_the_keys_of_run_json() -> None:
    code, demo = _run("demo", "--json")
    assert code == 0
    code, run = _run("run", "--json", "--method", "paper", str(SCENARIOS / "01_dim_lights.yaml"))
    demo_data, run_data = json.loads(demo), json.loads(run)
    assert demo_data["method"] == "paper"
    assert set(demo_data) == set(run_data)
    for key in ("status", "suspects", "causes", "recovery", "fused"):
        assert demo_data[key] == run_data[key], key
    assert [(t["name"], t["outcome"]) for t in demo_data["tests"]] == \
        [(t["name"], t["outcome"]) for t in run_data["tests"]]


def test_method_on_the_command_line_wins_over_the_scenario_and_the_knowledge_base() -> None:
    path = str(SCENARIOS / "09b_change_and_malfunction.yaml")
    _, sfxeh = _run("run", "--json", path)
    _, paper = _run("run", "--json", "--method", "paper", path)
    assert json.loads(sfxeh)["method"] == "sfxeh" and json.loads(paper)["method"] == "paper"
    first = json.loads(paper)["rounds"][0]
    outcomes = {t["name"]: t["outcome"] for t in first["tests"]}
    assert outcomes["diagnostic:ultrasonics"] == "skipped"  # the paper stops at the change


def test_learning_does_not_combine_with_the_papers_method(tmp_path: Path) -> None:
    code, output = _run("run", "--learn", "--library", str(tmp_path / "c.sqlite"), "--method",
                        "paper", str(SCENARIOS / "02_ultrasonics_malfunction.yaml"))
    assert code == 2 and "--learn does not combine with --method paper" in output
    assert not (tmp_path / "c.sqlite").exists()


def test_a_knowledge_base_may_choose_the_papers_method(tmp_path: Path) -> None:
    root = tmp_path / "kb"
    shutil.copytree(HALLWAY, root)
    hypotheses = root / "hypotheses.yaml"
    hypotheses.write_text(hypotheses.read_text().replace("method: sfxeh", "method: paper"))
    kb = load_knowledge(root)
    assert kb.paper and kb.stops_at == "paper" and kb.choice == "as_written"
    messages = [p.message for p in kb.warnings]
    assert any("termination explain_suspects does not apply under method paper" in m
               for m in messages)
    assert any("choose certainty does not apply under method paper" in m for m in messages)


def test_an_unknown_method_is_an_error_with_its_line(tmp_path: Path) -> None:
    root = tmp_path / "kb"
    shutil.copytree(HALLWAY, root)
    hypotheses = root / "hypotheses.yaml"
    text = hypotheses.read_text().replace("method: sfxeh", "method: chavez")
    hypotheses.write_text(text)
    line = text.splitlines().index("method: chavez") + 1
    kb, problems = check_knowledge(root)
    assert kb is None
    assert [(p.line, p.message) for p in problems if p.severity == "error"] == [
        (line, "method must be one of sfxeh, paper, got 'chavez'")]


@pytest.mark.parametrize("extra, message", [
    ("method: paper\ntermination: explain_suspects\n", "termination does not combine with method paper"),
    ("method: paper\nchoose: certainty\n", "choose does not combine with method paper"),
    ("method: clips\n", "method must be one of sfxeh, paper"),
])
def test_a_scenario_method_that_contradicts_itself_is_refused(
        tmp_path: Path, extra: str, message: str) -> None:
    text = (SCENARIOS / "01_dim_lights.yaml").read_text().replace("data/", f"{SCENARIOS}/data/")
    path = tmp_path / "s.yaml"
    path.write_text(text.replace("plan: door\n", "plan: door\n" + extra))
    code, output = _run("run", str(path))
    assert code == 2 and message in output, output


def test_the_paper_method_in_a_scenario_applies_only_to_that_scenario(tmp_path: Path) -> None:
    text = (SCENARIOS / "01_dim_lights.yaml").read_text().replace("data/", f"{SCENARIOS}/data/")
    path = tmp_path / "s.yaml"
    path.write_text(text.replace("plan: door\n", "plan: door\nmethod: paper\n"))
    assert load_scenario(path).kb.paper
    assert not load_scenario(SCENARIOS / "01_dim_lights.yaml").kb.paper


def test_the_paper_method_does_not_learn(tmp_path: Path) -> None:
    from sfxeh.handling.caselibrary import CaseLibrary
    from sfxeh.handling.handler import ExceptionHandler, with_method

    scenario = load_scenario(SCENARIOS / "02_ultrasonics_malfunction.yaml")
    library = CaseLibrary(tmp_path / "cases.sqlite")
    handler = ExceptionHandler(with_method(scenario.kb, "paper"), library)
    result = scenario.run(handler)
    assert "does not learn" in result.rounds[0].memory
    assert library.cases() == []


def test_shell_method_paper(tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["shell", "--method", "paper"], input="1 0 0\n0 1 0\n1 0 0\n")
    assert result.exit_code == 0, result.output
    assert "Method: paper" in result.output
    assert "diagnostic:color_camera: SKIPPED" in result.output


# -- the paper's method, exactly: regressions of issue 22, part 1 -----------------------------------


def _json(name: str, method: str) -> dict:
    result = CliRunner().invoke(main, ["run", "--json", "--method", method,
                                       str(SCENARIOS / name)])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def _outcomes(data: dict) -> list[tuple[str, str]]:
    return [(t["name"], t["outcome"]) for t in data["tests"]]


@pytest.mark.parametrize("method", ["paper", "sfxeh"])
def test_regression_a_violation_on_a_body_outside_the_failure_never_becomes_its_cause(
        method: str) -> None:
    data = _json("42_finding_on_a_body_outside_the_failure.yaml", method)
    assert [c["type"] for c in data["causes"]] == ["errant_expectation"]
    assert data["recovery"]["removed"] == []
    assert len(data["rounds"]) == 0            # no prune, so no second round
    assert data["findings"] == [{"test": "challenge:light_intensity",
                                 "type": "environmental_change", "sensor": "bw_camera",
                                 "precondition": "light_intensity",
                                 "reason": data["findings"][0]["reason"]}]
    challenge = next(t for t in data["tests"] if t["name"] == "challenge:light_intensity")
    assert challenge["implicated"] == [] and challenge["found"] == ["bw_camera"]
    assert ("diagnostic:bw_camera", "denied") in _outcomes(data)
    assert "bw_camera violates light_intensity" in data["alert"]


@pytest.mark.parametrize("method", ["paper", "sfxeh"])
def test_regression_a_shared_challenge_implicates_only_suspects_it_could_explain(
        method: str) -> None:
    data = _json("43_shared_challenge_finds_a_suspect_of_another_kind.yaml", method)
    first = data["rounds"][0] if data["rounds"] else data["trace"]
    challenge = first["tests"][0]
    assert challenge["name"] == "challenge:light_intensity"
    assert challenge["implicated"] == ["bw_camera"]
    assert challenge["found"] == ["color_camera"]
    assert first["causes"][0]["sensors"] == ["bw_camera"]
    assert "color_camera" not in data["recovery"]["removed"]
    assert all(not (c["type"] == "environmental_change" and "color_camera" in c["sensors"])
               for c in data["causes"])
    assert any(f["sensor"] == "color_camera" for f in data["findings"])


@pytest.mark.parametrize("method", ["paper", "sfxeh"])
def test_regression_an_inconclusive_corroborator_is_not_trusted(method: str) -> None:
    data = _json("44_inconclusive_corroborator_is_not_trusted.yaml", method)
    tests = {t["name"]: t for t in data["tests"]}
    assert tests["diagnostic:laser"]["outcome"] == "inconclusive"
    challenge = tests["challenge:sonar_echo"]
    assert (challenge["outcome"], challenge["not_run"], challenge["blocked_by"]) == \
        ("inconclusive", "unfit_corroborator", "laser")
    assert data["recovery"]["removed"] == []
    assert [c["type"] for c in data["causes"]] == ["errant_expectation"]


def test_engine_and_recovery_share_one_rule_for_a_corroborator() -> None:
    from sfxeh.handling.engine import fit_to_corroborate
    from sfxeh.handling.engine import OUTCOMES
    assert [o for o in OUTCOMES if fit_to_corroborate(o)] == ["denied"]


@pytest.mark.parametrize("method", ["paper", "sfxeh"])
def test_regression_a_repair_that_is_not_viable_asks_the_strategy_before_the_planner(
        method: str) -> None:
    data = _json(f"{45 if method == 'paper' else 46}_replacement_not_viable_{method}.yaml", method)
    assert data["method"] == method
    assert data["status"] == "replanned", data["alert"]
    assert data["recovery"]["action"] == "new_plan"
    assert data["recovery"]["plan"] == "door_sonar_color"
    assert data["recovery"]["removed"] == ["bw_camera"]
    trace = data["trace"]["recovery"]
    assert any("ir_illumination" in step for step in trace["steps"])


def test_regression_records_per_round_keep_each_rounds_recovery_and_the_final_plan() -> None:
    data = _json("47_records_per_round.yaml", "paper")
    assert [r["recovery"]["action"] for r in data["rounds"]] == ["prune", "alert_planner"]
    assert data["rounds"][0]["recovery"]["removed"] == ["bw_camera"]
    assert data["rounds"][1]["recovery"]["removed"] == []
    top = data["recovery"]
    assert top["action"] == "alert_planner"
    assert top["plan"] == "door"                   # the plan left in force, bw_camera pruned
    assert top["removed"] == ["bw_camera"] and top["added"] == []
    assert top["schemes"] == ["prune", "alert_planner"]
    assert top["final_plan"]["bodies"] == data["rounds"][0]["recovery"]["plan_after"]["bodies"]


def test_shell_starts_on_the_papers_method_and_says_so() -> None:
    result = CliRunner().invoke(main, ["shell"], input="1 0 0\n0 1 0\n1 0 0\n")
    assert result.exit_code == 0, result.output
    assert "Method: paper" in result.output
    assert "diagnostic:ultrasonics: SKIPPED" in result.output
    assert "diagnostic:color_camera: SKIPPED" in result.output
    switched = CliRunner().invoke(main, ["shell", "--method", "sfxeh"],
                                  input="1 0 0\n0 1 0\n1 0 0\n")
    assert "diagnostic:ultrasonics: DENIED" in switched.output


def test_shell_in_the_papers_style_runs_figure_5b_test_list() -> None:
    result = CliRunner().invoke(main, ["shell", "--style", "paper"], input="1 0 0\n0 1 0\n1 0 0\n")
    assert result.exit_code == 0, result.output
    assert "Intensity change confirmed" in result.output
    assert "Test 2: ultrasonic diagnostic not run: testing complete" in result.output
    assert "testing for sensor malfunction" not in result.output

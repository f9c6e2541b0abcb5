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

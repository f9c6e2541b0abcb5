"""``sfxeh check KB --scenarios DIR``: the worlds of the scenarios that name KB against what the
handling will read; errors where a scenario is invalid, warnings where only data is missing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner, Result
from test_knowledge import copy_kb, line_no, write_module

from sfxeh.cli import EXIT_INPUT, EXIT_OK, main
from sfxeh.common.resources import scenarios_root

DATA = scenarios_root() / "data"
#: The shipped dim-lights scenario, its world given in full (the b&w camera's backup left out).
DIM = f"""\
name: dim
knowledge: ../hallway_copy
plan: door
beliefs:
  ultrasonics: [1.0, 0.0, 0.0]
  bw_camera: [0.0, 1.0, 0.0]
  color_camera: [1.0, 0.0, 0.0]
world:
  images: {{bw_camera: {DATA}/door_dark_bw.png, color_camera: {DATA}/door_dark_color.png}}
  ranges: {{ultrasonics: {DATA}/ring.csv}}
  selftest: {{ultrasonics: pass}}
"""


def check(*args: str) -> Result:
    return CliRunner().invoke(main, ["check", *args])


@pytest.fixture
def kb(tmp_path: Path) -> Path:
    return copy_kb(tmp_path)


def scenario(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    folder = tmp_path / "scenarios"
    folder.mkdir(exist_ok=True)
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def lines_of(result: Result) -> list[str]:
    return result.stdout.splitlines()


def test_a_scenario_whose_world_has_every_datum_is_valid_without_warnings(tmp_path, kb):
    scenario(tmp_path, DIM)
    result = check(str(kb), "--scenarios", str(tmp_path / "scenarios"))
    assert result.exit_code == EXIT_OK, result.output
    assert lines_of(result) == [f"{kb}: valid: 7 sensors, 2 pre-conditions, 6 plans, 4 recovery "
                                "cases, 1 scenario; 0 warnings"]


def test_an_unreadable_world_file_is_an_error_at_the_scenarios_line(tmp_path, kb):
    path = scenario(tmp_path, DIM.replace("door_dark_bw.png", "no_such.png"))
    result = check(str(kb), "--scenarios", str(tmp_path / "scenarios"))
    assert result.exit_code == EXIT_INPUT
    line = line_no(path.parent, path.name, "images:")
    assert lines_of(result) == [
        f"error: {path}:{line}: image file for bw_camera not found: {DATA / 'no_such.png'}",
        f"{kb}: valid: 7 sensors, 2 pre-conditions, 6 plans, 4 recovery cases, 1 scenario; "
        "1 error in scenarios, 0 warnings"]


def test_a_plan_sensor_without_data_is_a_warning_at_the_worlds_key(tmp_path, kb):
    path = scenario(tmp_path, DIM.replace(f", color_camera: {DATA}/door_dark_color.png", ""))
    result = check(str(kb), "--scenarios", str(tmp_path / "scenarios"))
    assert result.exit_code == EXIT_OK, result.output
    assert lines_of(result)[0] == (
        f"warning: {path}:{line_no(path.parent, path.name, 'images:')}: sensor 'color_camera' "
        "(of plan 'door') has no image data in world.images: challenge:light_intensity "
        "(camera:intensity_challenge), diagnostic:color_camera (camera:diagnostic) would get none "
        "from it")
    assert lines_of(result)[-1].endswith("1 scenario; 1 warning")


def test_a_sensor_used_actively_without_data_is_a_warning(tmp_path, kb):
    """door_arcs' sonar arcs depend on sonar_echo, whose challenge uses the laser."""
    text = (DIM.replace("plan: door\n", "plan: door_arcs\n")
            .replace("  ultrasonics: [1.0, 0.0, 0.0]\n",
                     "  sonar_left: [1.0, 0.0, 0.0]\n  sonar_right: [1.0, 0.0, 0.0]\n")
            .replace(f"ultrasonics: {DATA}/ring.csv",
                     f"sonar_left: {DATA}/ring_left.csv, sonar_right: {DATA}/ring_right.csv")
            .replace("  selftest: {ultrasonics: pass}\n", ""))
    path = scenario(tmp_path, text)
    result = check(str(kb), "--scenarios", str(tmp_path / "scenarios"))
    assert result.exit_code == EXIT_OK, result.output
    assert lines_of(result)[:-1] == [
        f"warning: {path}:{line_no(path.parent, path.name, 'ranges:')}: sensor 'laser' (used "
        "actively by the sonar_echo challenge) has no ranges data in world.ranges: "
        "challenge:sonar_echo (ultrasonics:echo_challenge), diagnostic:laser "
        "(ultrasonics:diagnostic) would get none from it"]


def test_a_backup_with_a_belief_but_no_data_and_one_with_data_but_no_belief(tmp_path, kb):
    """A backup with neither is not in the world (no warning); half of it is a mistake."""
    text = DIM.replace("  color_camera: [1.0, 0.0, 0.0]\n",
                       "  color_camera: [1.0, 0.0, 0.0]\n  ir_camera: [0.9, 0.0, 0.1]\n")
    text = text.replace(f"ultrasonics: {DATA}/ring.csv", f"ultrasonics: {DATA}/ring.csv, "
                        f"laser: {DATA}/laser_corner.csv")
    path = scenario(tmp_path, text)
    edit_extractor = (kb / "sensors.yaml").read_text(encoding="utf-8").replace(
        "    extractor: {function: ultrasonics:cornerness, params: {max_range: 50.0}}\n", "")
    (kb / "sensors.yaml").write_text(edit_extractor, encoding="utf-8")
    result = check(str(kb), "--scenarios", str(tmp_path / "scenarios"))
    assert result.exit_code == EXIT_OK, result.output
    assert lines_of(result)[:-1] == [
        f"warning: {path}:{line_no(path.parent, path.name, 'beliefs:')}: backup 'laser' of "
        "'ultrasonics' has no belief in beliefs: replace would refuse it (no evidence at hand)",
        f"warning: {path}:{line_no(path.parent, path.name, 'images:')}: sensor 'ir_camera' "
        "(backup of 'bw_camera') has no image data in world.images: diagnostic:ir_camera "
        "(camera:diagnostic) would get none from it"]


def test_only_scenarios_naming_the_knowledge_base_are_checked(tmp_path, kb):
    """Another base's scenario and a knowledge base's own files inside DIR are left alone."""
    scenario(tmp_path, DIM)
    scenario(tmp_path, DIM.replace("../hallway_copy", "hallway_door")
             .replace("door_dark_bw.png", "no_such.png"), "other.yaml")
    copy_kb(tmp_path / "scenarios")  # a knowledge base folder beside the scenarios
    result = check(str(kb), "--scenarios", str(tmp_path / "scenarios"))
    assert result.exit_code == EXIT_OK, result.output
    assert lines_of(result)[-1].endswith("4 recovery cases, 1 scenario; 0 warnings")


def test_a_folder_without_scenarios_of_the_base_is_a_warning(tmp_path, kb):
    (tmp_path / "empty").mkdir()
    result = check(str(kb), "--scenarios", str(tmp_path / "empty"))
    assert result.exit_code == EXIT_OK
    assert lines_of(result)[0] == (f"warning: {tmp_path / 'empty'}: no scenario in this folder "
                                   "names knowledge base hallway_copy")


def test_scenarios_that_is_not_a_folder_is_refused(tmp_path, kb):
    result = check(str(kb), "--scenarios", str(tmp_path / "nowhere"))
    assert result.exit_code == EXIT_INPUT
    assert "--scenarios" in result.stderr and "not a folder" in result.stderr


def test_json_counts_the_scenarios(tmp_path, kb):
    scenario(tmp_path, DIM.replace(f", color_camera: {DATA}/door_dark_color.png", ""))
    result = check("--json", str(kb), "--scenarios", str(tmp_path / "scenarios"))
    data = json.loads(result.stdout)
    assert (data["valid"], data["errors"], data["warnings"], data["scenarios"]) == (True, 0, 1, 1)
    assert data["problems"][0]["severity"] == "warning"


def test_no_extractor_runs(tmp_path, kb):
    """check calls no sensor-module function, --scenarios included: the scenario is loaded with
    its extractors left out."""
    called = tmp_path / "called"
    write_module(kb, "marks", "from pathlib import Path\nfrom sfxeh.sensing import "
                 f"Extraction\ndef extract(query):\n    Path({str(called)!r}).touch()\n"
                 "    return Extraction((0.0, 0.0, 1.0))\n")
    text = (kb / "sensors.yaml").read_text(encoding="utf-8")
    (kb / "sensors.yaml").write_text(text.replace("camera:red_region", "marks:extract"),
                                     encoding="utf-8")
    scenario(tmp_path, DIM.replace("  color_camera: [1.0, 0.0, 0.0]\n", ""))
    result = check(str(kb), "--scenarios", str(tmp_path / "scenarios"))
    assert result.exit_code == EXIT_OK, result.output
    assert not called.exists()


def test_the_shipped_scenarios_warn_only_where_a_test_lacks_data():
    """07: the laser that sonar_echo uses is not in the world; 28: the ring's self-test fails
    and it gives no scans (the self-test decides)."""
    result = check("hallway_door", "--scenarios", str(scenarios_root()))
    assert result.exit_code == EXIT_OK, result.output
    warned = [line.split(":")[1].rsplit("/", 1)[-1] for line in lines_of(result)[:-1]]
    assert warned == ["07_like_sensors.yaml", "28_selftest_fails.yaml"]
    assert lines_of(result)[-1].endswith(" scenarios; 2 warnings")


def test_regression_check_scenarios_reads_each_scenario_once_and_no_knowledge_base_again(
        monkeypatch) -> None:
    """``sfxeh check KB --scenarios DIR`` parsed each scenario twice (to see whether it names KB,
    then to load it) and validated KB again for each one."""
    from sfxeh.io import coverage, scenario
    from sfxeh.knowledge import check_knowledge, resolve_knowledge_path

    kb, _ = check_knowledge(resolve_knowledge_path("hallway_door"))
    assert kb is not None
    parsed: list[str] = []
    real = coverage.load_yaml
    monkeypatch.setattr(coverage, "load_yaml",
                        lambda path, *a: parsed.append(Path(path).name) or real(path, *a))
    monkeypatch.setattr(scenario, "load_yaml", lambda *a: pytest.fail("parsed again"))
    monkeypatch.setattr(scenario, "load_knowledge", lambda *a: pytest.fail("loaded again"))
    files = sorted(scenarios_root().glob("0*.yaml"))
    problems, checked = coverage.check_scenarios(kb, files)
    assert checked == len(files) and sorted(parsed) == sorted(p.name for p in files)
    assert not [p for p in problems if p.severity == "error"]

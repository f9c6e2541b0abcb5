"""The ``sfxeh plan`` command: formats, where output goes, and exit status 2 for bad input.

The renderers' structure is tested in test_picture.py; these tests check what a user of the
command sees: stdout or a file, messages on stderr naming the problem, and the exit codes
that sfxeh.cli maps from sfxeh.common.errors.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import cv2
import pytest
from click.testing import CliRunner, Result

from sfxeh.cli import EXIT_INPUT, main
from sfxeh.knowledge import load_knowledge
from sfxeh.common.resources import knowledge_root, scenarios_root

KB = "hallway_door"


def plan(*args: str) -> Result:
    return CliRunner().invoke(main, ["plan", *args])


def scenario(name: str) -> str:
    return str(scenarios_root() / name)


def test_text_lists_every_plan_description_and_sensor() -> None:
    result = plan(KB)
    assert result.exit_code == 0, result.output
    kb = load_knowledge(knowledge_root() / KB)
    for entry in kb.strategy.entries:
        assert f"plan {entry.plan.id}" in result.stdout
        for body in entry.plan.bodies:
            assert f"{body.description} (" in result.stdout
            for sensor in body.sensors:
                assert f"{sensor} ({kb.sensors[sensor].label}" in result.stdout
    assert "plan door [initial]" in result.stdout
    assert "activation: sensors 0x7 (ultrasonics, bw_camera, color_camera)" in result.stdout
    assert result.stderr == ""


def test_one_plan_by_id_and_a_knowledge_base_by_folder() -> None:
    result = plan(str(knowledge_root() / KB), "--plan", "door_vision")
    assert result.exit_code == 0, result.output
    assert "plan door_vision" in result.stdout
    assert "environment: light_intensity ok" in result.stdout
    assert "plan door_sonar" not in result.stdout


def test_dot_to_stdout() -> None:
    result = plan(KB, "--format", "dot", "--plan", "door")
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert text.startswith("digraph ") and text.count("{") == text.count("}")
    assert '"door/hallway_door" -> "door/cornerness"' in text


def test_svg_to_stdout_and_to_a_file(tmp_path: Path) -> None:
    result = plan(KB, "--format", "svg")
    assert result.exit_code == 0, result.output
    ET.fromstring(result.stdout.encode("utf-8"))
    target = tmp_path / "plans.svg"
    written = plan(KB, "--format", "svg", "--output", str(target))
    assert written.exit_code == 0, written.output
    assert written.stdout == ""
    assert target.read_text(encoding="utf-8") == result.stdout


def test_png_to_a_file(tmp_path: Path) -> None:
    target = tmp_path / "plans.png"
    result = plan(KB, "--format", "png", "-o", str(target))
    assert result.exit_code == 0, result.output
    image = cv2.imread(str(target))
    assert image is not None and image.shape[1] > 300 and image.std() > 10


def test_scenario_text_marks_the_pruned_bw_camera() -> None:
    result = plan(KB, "--scenario", scenario("01_dim_lights.yaml"))
    assert result.exit_code == 0, result.output
    before, after = result.stdout.split("\nafter: ")
    assert "bw_camera (Black and White Camera, bw_camera)  [pruned]" in before
    assert "bw_camera" not in after.split("\n", 2)[2]     # past the title and the notes
    assert "status: recovered" in result.stdout


def test_scenario_text_marks_the_added_sensors() -> None:
    result = plan(KB, "--scenario", scenario("08_new_plan.yaml"))
    assert result.exit_code == 0, result.output
    assert "after: plan door_vision" in result.stdout
    for sensor in ("bw_camera", "color_camera"):
        assert any(line.strip().endswith("[added]") and f"-- {sensor} (" in line
                   for line in result.stdout.splitlines())


@pytest.mark.parametrize("fmt", ["dot", "svg", "png"])
def test_scenario_pictures(fmt: str, tmp_path: Path) -> None:
    target = tmp_path / f"repair.{fmt}"
    result = plan(KB, "--scenario", scenario("01_dim_lights.yaml"), "--format", fmt,
                  "--output", str(target))
    assert result.exit_code == 0, result.output
    assert target.stat().st_size > 100
    if fmt == "dot":
        assert "[pruned]" in target.read_text(encoding="utf-8")
    elif fmt == "svg":
        assert 'id="node.sensor.pruned:before/bw_camera"' in target.read_text(encoding="utf-8")
    again = tmp_path / f"again.{fmt}"
    plan(KB, "--scenario", scenario("01_dim_lights.yaml"), "--format", fmt, "--output", str(again))
    assert again.read_bytes() == target.read_bytes()


@pytest.mark.parametrize(("args", "named"), [
    (["--plan", "no_such_plan"], "'no_such_plan'"),
    (["--format", "png"], "--output"),
    (["--plan", "door", "--scenario", "x.yaml"], "--scenario"),
    (["--scenario", "no_such_scenario.yaml"], "no_such_scenario.yaml"),
])
def test_bad_input_exits_2_naming_the_problem(args: list[str], named: str) -> None:
    result = plan(KB, *args)
    assert result.exit_code == EXIT_INPUT == 2
    assert result.stderr.startswith("error: ") and named in result.stderr
    assert result.stdout == ""


def test_unknown_knowledge_base_exits_2() -> None:
    result = plan("no_such_kb")
    assert result.exit_code == 2
    assert "'no_such_kb' not found" in result.stderr


def test_unwritable_output_exits_2(tmp_path: Path) -> None:
    target = tmp_path / "missing" / "plans.svg"
    result = plan(KB, "--format", "svg", "--output", str(target))
    assert result.exit_code == 2
    assert str(target) in result.stderr
    assert not target.exists()


def test_unknown_format_is_a_usage_error() -> None:
    result = plan(KB, "--format", "gif")
    assert result.exit_code == 2
    assert "gif" in result.stderr


def test_help_has_examples() -> None:
    result = plan("--help")
    assert result.exit_code == 0
    assert "Examples:" in result.stdout
    assert "sfxeh plan hallway_door --scenario" in result.stdout
    commands = CliRunner().invoke(main, ["--help"]).stdout
    assert any(line.split()[:1] == ["plan"] for line in commands.splitlines())


def test_scenario_with_its_knowledge_base_as_a_path() -> None:
    result = plan(str(knowledge_root() / KB), "--scenario", scenario("07_like_sensors.yaml"))
    assert result.exit_code == 0, result.output
    assert "sonar_left (Left Sonar Arc, sonar)  [pruned]" in result.stdout

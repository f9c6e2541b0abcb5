"""``sfxeh check``: what a user sees, the JSON shape, and exit codes 0 (valid) and 2 (errors)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner, Result
from test_knowledge import HALLWAY, copy_kb, edit, line_no

from sfxeh.cli import EXIT_INPUT, EXIT_OK, main


def check(*args: str) -> Result:
    return CliRunner().invoke(main, ["check", *args])


@pytest.fixture
def kb(tmp_path: Path) -> Path:
    """A copy of hallway_door to break."""
    return copy_kb(tmp_path)


def replace(root: Path, file: str, old: str, new: str) -> int:
    """Edit one file of the copy; the line where the edit is."""
    edit(root, file, old, new)
    return line_no(root, file, new.strip().splitlines()[0])


def test_shipped_knowledge_base_by_name_is_valid():
    result = check("hallway_door")
    assert result.exit_code == EXIT_OK, result.output
    assert result.stdout.splitlines() == [
        f"{HALLWAY}: valid: 7 sensors, 2 pre-conditions, 6 plans, 4 recovery cases; 0 warnings"]


def test_knowledge_base_by_path_is_valid(kb):
    result = check(str(kb))
    assert result.exit_code == EXIT_OK, result.output
    assert result.stdout.startswith(f"{kb}: valid: 7 sensors")


def test_error_is_printed_with_file_and_line_and_exits_2(kb):
    line = replace(kb, "strategy.yaml", "vertical_edges: [bw_camera]",
                   "vertical_edges: [bw_camara]")
    result = check(str(kb))
    assert result.exit_code == EXIT_INPUT
    assert result.stdout.splitlines() == [
        f"error: {kb / 'strategy.yaml'}:{line}: sensor 'bw_camara' in plan 'door' graph is not "
        "declared in sensors.yaml",
        f"{kb}: invalid: 1 error, 0 warnings",
    ]


def test_every_error_is_printed_in_one_run(kb):
    first = replace(kb, "recovery.yaml", "scheme: alert_planner", "scheme: alert")
    second = replace(kb, "sensors.yaml", "    selftest: true\n", "    selftest: maybe\n")
    third = replace(kb, "strategy.yaml", "high_conflict: 0.5", "high_conflict: 1.5")
    result = check(str(kb))
    assert result.exit_code == EXIT_INPUT
    lines = result.stdout.splitlines()
    # Problems come file by file: sensors.yaml before recovery.yaml before strategy.yaml.
    assert [line.split(": ")[1] for line in lines[:-1]] == [
        f"{kb / 'sensors.yaml'}:{second}", f"{kb / 'recovery.yaml'}:{first}",
        f"{kb / 'strategy.yaml'}:{third}"]
    assert all(line.startswith("error: ") for line in lines[:-1])
    assert lines[-1] == f"{kb}: invalid: 3 errors, 0 warnings"


def test_warnings_alone_exit_0(kb):
    with (kb / "strategy.yaml").open("a", encoding="utf-8") as out:
        out.write("  - id: door_sonar_edges\n    activation: {sensors: [ultrasonics, bw_camera]}\n"
                  "    graph:\n      hallway_door: [cornerness, vertical_edges]\n"
                  "      cornerness: [ultrasonics]\n      vertical_edges: [bw_camera]\n")
    line = len((kb / "strategy.yaml").read_text().splitlines()) - 5
    result = check(str(kb))
    assert result.exit_code == EXIT_OK, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith(f"warning: {kb / 'strategy.yaml'}:{line}: plan 'door_sonar_edges' ")
    assert lines[1] == f"{kb}: valid: 7 sensors, 2 pre-conditions, 7 plans, 4 recovery cases; " \
        "1 warning"


def test_problem_without_a_line_has_only_the_file(kb):
    (kb / "recovery.yaml").unlink()
    result = check(str(kb))
    assert result.exit_code == EXIT_INPUT
    assert result.stdout.splitlines()[0] == f"error: {kb / 'recovery.yaml'}: file not found"


def test_unknown_knowledge_base_names_the_shipped_ones(tmp_path):
    missing = tmp_path / "no_such_kb"
    result = check(str(missing))
    assert result.exit_code == EXIT_INPUT
    first = result.stdout.splitlines()[0]
    assert first.startswith(f"error: {missing}: knowledge base folder not found")
    assert "hallway_door" in first


def test_json_for_a_valid_knowledge_base():
    result = check("--json", "hallway_door")
    assert result.exit_code == EXIT_OK
    data = json.loads(result.stdout)
    assert data == {"knowledge": str(HALLWAY), "valid": True, "errors": 0, "warnings": 0,
                    "problems": []}


def test_json_for_an_invalid_knowledge_base(kb):
    line = replace(kb, "preconditions.yaml", "bw_camera: {min: 110}", "bw_camara: {min: 110}")
    (kb / "recovery.yaml").unlink()
    (kb / "extra.yaml").write_text("x: 1\n")
    result = check(str(kb), "--json")
    assert result.exit_code == EXIT_INPUT
    data = json.loads(result.stdout)  # one JSON document, nothing else on stdout
    assert set(data) == {"knowledge", "valid", "errors", "warnings", "problems"}
    assert (data["knowledge"], data["valid"], data["errors"], data["warnings"]) == (
        str(kb), False, 2, 1)
    assert data["problems"] == [
        {"file": str(kb / "preconditions.yaml"), "line": line, "severity": "error",
         "message": "sensor 'bw_camara' in pre-condition 'light_intensity' expected is not "
                    "declared in sensors.yaml"},
        {"file": str(kb / "recovery.yaml"), "line": None, "severity": "error",
         "message": "file not found"},
        {"file": str(kb / "extra.yaml"), "line": None, "severity": "warning",
         "message": data["problems"][2]["message"]},
    ]
    assert "not part of a knowledge base" in data["problems"][2]["message"]


def test_json_problems_of_a_yaml_error_carry_the_line(kb):
    line = replace(kb, "sensors.yaml", "    selftest: true\n",
                   "    selftest: !!python/object/apply:os.system ['true']\n")
    result = check("--json", str(kb))
    assert result.exit_code == EXIT_INPUT
    (problem,) = json.loads(result.stdout)["problems"]
    assert problem["line"] == line
    assert problem["file"] == str(kb / "sensors.yaml")
    assert "no Python tags" in problem["message"]


def test_what_check_and_plan_run_is_what_the_readme_says(tmp_path):
    """The trust model (docs/explanation/trust-model.md): check and plan import the sensor modules (their top-level code runs)
    and call no sensor-module function; plan --scenario handles the scenario, so it calls them."""
    import shutil
    from pathlib import Path

    import subprocess
    import sys

    repo = Path(__file__).resolve().parents[3]
    kb = tmp_path / "kb"
    shutil.copytree(repo / "knowledge" / "hallway_door", kb)
    (kb / "sensors").mkdir()
    imported, called = tmp_path / "imported", tmp_path / "called"
    (kb / "sensors" / "marks.py").write_text(
        "from pathlib import Path\n"
        "import sfxeh.sensing as sm\n"
        f"Path({str(imported)!r}).touch()\n"
        "def challenge(query):\n"
        f"    Path({str(called)!r}).touch()\n"
        "    return sm.Finding('denied')\n", encoding="utf-8")
    text = (kb / "preconditions.yaml").read_text(encoding="utf-8")
    (kb / "preconditions.yaml").write_text(
        text.replace("camera:intensity_challenge", "marks:challenge"), encoding="utf-8")
    def sfxeh(*arguments: str) -> int:  # a process per command, as from a shell
        return subprocess.run([sys.executable, "-m", "sfxeh.cli", *arguments], cwd=tmp_path,
                              capture_output=True, timeout=120).returncode

    assert sfxeh("check", str(kb)) == 0
    assert imported.exists() and not called.exists()
    imported.unlink()
    assert sfxeh("plan", str(kb)) == 0
    assert imported.exists() and not called.exists()
    imported.unlink()
    scenario = tmp_path / "s.yaml"
    source = (repo / "scenarios" / "01_dim_lights.yaml").read_text(encoding="utf-8")
    scenario.write_text(source.replace("knowledge: hallway_door", f"knowledge: {kb}").replace(
        "data/", f"{repo / 'scenarios' / 'data'}/"), encoding="utf-8")
    assert sfxeh("cases", "list", "--library", str(tmp_path / "cases.sqlite")) == 0
    assert not imported.exists()
    assert sfxeh("plan", str(kb), "--scenario", str(scenario)) == 0
    assert called.exists()


def _diagnostic_removed(kb: Path, stype: str) -> None:
    text = (kb / "diagnostics.yaml").read_text(encoding="utf-8")
    start = text.index(f"  - type: {stype}\n")
    end = text.find("  - type:", start + 1)
    (kb / "diagnostics.yaml").write_text(text[:start] + (text[end:] if end >= 0 else ""),
                                         encoding="utf-8")


def test_regression_a_challenge_using_an_uncheckable_sensor_is_an_error_at_its_uses_entry(kb):
    """Guards against a corroborator without a diagnostic or self-test being trusted silently:
    the check names the pre-condition, the sensor, the line of that ``uses`` entry and the fix."""
    _diagnostic_removed(kb, "ir_camera")
    edit(kb, "preconditions.yaml", "    uses: []", "    uses:\n      - ultrasonics\n      - ir_camera")
    line = line_no(kb, "preconditions.yaml", "ir_camera")
    result = check(str(kb))
    assert result.exit_code == EXIT_INPUT, result.output
    errors = [ln for ln in result.stdout.splitlines() if ln.startswith("error: ")]
    assert errors == [
        f"error: {kb / 'preconditions.yaml'}:{line}: pre-condition 'light_intensity' uses sensor "
        "'ir_camera' actively, but 'ir_camera' cannot be checked: no diagnostic for its type "
        "'ir_camera' in diagnostics.yaml and no on-board self-test; add a diagnostic for type "
        "'ir_camera' to diagnostics.yaml or 'selftest: true' to sensor 'ir_camera' in "
        "sensors.yaml"]


def test_a_challenge_may_use_a_sensor_checked_by_its_on_board_self_test(kb):
    """The shipped sonar_echo challenge uses the laser; without the laser's diagnostic, its
    on-board self-test is what lets the challenge rely on it."""
    _diagnostic_removed(kb, "laser")
    assert check(str(kb)).exit_code == EXIT_INPUT
    edit(kb, "sensors.yaml", "    extractor: {function: ultrasonics:cornerness, "
         "params: {max_range: 50.0}}", "    selftest: true\n"
         "    extractor: {function: ultrasonics:cornerness, params: {max_range: 50.0}}")
    result = check(str(kb))
    assert result.exit_code == EXIT_OK, result.output
    assert "error" not in result.stdout


def test_a_challenge_may_use_a_sensor_whose_type_has_a_diagnostic(kb):
    edit(kb, "preconditions.yaml", "    uses: []", "    uses: [ir_camera]")
    result = check(str(kb))
    assert result.exit_code == EXIT_OK, result.output



def test_regression_check_never_says_valid_while_reporting_errors_in_faults_yaml(kb):
    """It printed "valid: ... 2 errors in faults.yaml" and exited 2."""
    edit(kb, "faults.yaml", "    rate: 0.10\n\n  # -- the light", "    rate: lots\n\n  # -- the light")
    result = check(str(kb))
    assert result.exit_code == EXIT_INPUT
    summary = result.stdout.splitlines()[-1]
    assert summary.startswith(f"{kb}: invalid: 7 sensors") and "in faults.yaml" in summary
    assert ": valid:" not in result.stdout

"""``sfxeh run`` over folders and batches: which files it reads as scenarios, how a batch tells
invalid input (exit 2) from a mismatch (exit 1), and what ``--check`` prints for a mismatch.

The scenarios are the dim-lights template of ``test_bad_input`` (it recovers: the light-intensity
challenge confirms, the b&w camera is pruned), with an ``expect:`` block that matches or not.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from click.testing import CliRunner, Result
from test_bad_input import GOOD, scenario_text, write

from sfxeh.cli import EXIT_INPUT, EXIT_MISMATCH, EXIT_OK, main

REPO = Path(__file__).resolve().parents[3]

MATCHES = ("expect:\n  status: recovered\n"
           "  tests: {contains: [{name: 'challenge:light_intensity', outcome: confirmed}]}\n"
           "  causes: [{type: environmental_change, sensors: {set: [bw_camera]}}]\n")
MISMATCHES = ("expect:\n  status: recovered\n"
              "  tests:\n    - {name: 'challenge:light_intensity', outcome: denied}\n"
              "  causes: {contains: [{type: sensor_malfunction, sensors: [ultrasonics]}]}\n"
              "  recovery: {action: prune, removed: [ultrasonics]}\n")


def run(*args: str) -> Result:
    return CliRunner().invoke(main, ["run", *args])


def summary_lines(result: Result) -> list[str]:
    return [line for line in result.output.splitlines()
            if line.endswith(" scenarios") or " scenarios: " in line or "exit status" in line]


# --------------------------------------------------------------------------------------------
# Folder runs: knowledge bases and data beside the scenarios are not scenarios


def test_regression_a_knowledge_base_beside_its_scenarios_is_not_read_as_scenarios(
        tmp_path: Path) -> None:
    shutil.copytree(REPO / "knowledge" / "hallway_door", tmp_path / "my_kb")
    write(tmp_path, scenario_text(knowledge="my_kb", extra=MATCHES), "dim.yaml")
    (tmp_path / "more").mkdir()
    write(tmp_path / "more", scenario_text(knowledge="../my_kb", extra=MATCHES), "dim2.yaml")
    (tmp_path / "more" / "data").mkdir()
    write(tmp_path / "more" / "data", "not: a scenario\n", "notes.yaml")
    result = run("--check", str(tmp_path))
    assert result.exit_code == EXIT_OK, result.output
    assert result.stderr.splitlines() == [f"[1/2] {tmp_path / 'dim.yaml'}",
                                          f"[2/2] {tmp_path / 'more' / 'dim2.yaml'}"]
    assert result.stdout.count("Check: the result matches expect:") == 2
    assert summary_lines(result) == [
        "2 scenarios: 2 ran, 0 invalid input, 2 matched expect:, 0 mismatched, 0 without expect:"]


def test_a_knowledge_base_given_as_the_folder_to_run_is_refused(tmp_path: Path) -> None:
    shutil.copytree(REPO / "knowledge" / "hallway_door", tmp_path / "my_kb")
    result = run(str(tmp_path / "my_kb"))
    assert result.exit_code == EXIT_INPUT
    assert result.stdout == ""
    assert result.stderr == (f"error: {tmp_path / 'my_kb'} is a knowledge base, not a folder of "
                             "scenarios: give its scenarios (sfxeh check validates a knowledge "
                             "base)\n")


def test_a_folder_of_knowledge_bases_and_data_only_has_no_scenarios() -> None:
    result = run(str(REPO / "scenarios" / "data"))
    assert result.exit_code == EXIT_INPUT
    assert result.stderr == f"error: no scenario files found in {REPO / 'scenarios' / 'data'}\n"


# --------------------------------------------------------------------------------------------
# A batch never reports invalid input as a mismatch, nor a mismatch as invalid input


def test_regression_a_batch_with_an_invalid_and_a_mismatching_scenario_counts_both(
        tmp_path: Path) -> None:
    bad = write(tmp_path, scenario_text({**GOOD, "bw_camera": "[0.5, 0.2, 0.2]"}), "a_bad.yaml")
    wrong = write(tmp_path, scenario_text(extra=MISMATCHES), "b_wrong.yaml")
    write(tmp_path, scenario_text(extra=MATCHES), "c_right.yaml")
    result = run("--check", str(tmp_path))
    assert result.exit_code == EXIT_INPUT
    assert any(line.startswith(f"error: {bad}:") for line in result.stderr.splitlines())
    assert f"mismatch: {wrong}:" in result.stderr.splitlines()
    assert summary_lines(result) == [
        "3 scenarios: 2 ran, 1 invalid input, 1 matched expect:, 1 mismatched, 0 without expect:",
        "exit status 2 for the invalid input; 1 scenario also does not match its expect: "
        "(exit status 1 on its own)"]


def test_a_batch_whose_only_fault_is_a_mismatch_exits_1(tmp_path: Path) -> None:
    write(tmp_path, scenario_text(extra=MISMATCHES), "b_wrong.yaml")
    write(tmp_path, scenario_text(), "c_no_expect.yaml")
    result = run("--check", str(tmp_path))
    assert result.exit_code == EXIT_MISMATCH
    assert summary_lines(result) == [
        "2 scenarios: 2 ran, 0 invalid input, 0 matched expect:, 1 mismatched, 1 without expect:"]


def test_a_json_batch_counts_on_stderr_and_keeps_stdout_json(tmp_path: Path) -> None:
    write(tmp_path, scenario_text({**GOOD, "bw_camera": "[0.5, 0.2, 0.2]"}), "a_bad.yaml")
    write(tmp_path, scenario_text(extra=MISMATCHES), "b_wrong.yaml")
    result = run("--json", "--check", str(tmp_path))
    assert result.exit_code == EXIT_INPUT
    assert [json.loads(line)["status"] for line in result.stdout.splitlines()] == ["recovered"]
    assert result.stderr.splitlines()[-2:] == [
        "2 scenarios: 1 ran, 1 invalid input, 0 matched expect:, 1 mismatched, 0 without expect:",
        "exit status 2 for the invalid input; 1 scenario also does not match its expect: "
        "(exit status 1 on its own)"]


# --------------------------------------------------------------------------------------------
# A mismatch: the differing paths, then expected beside actual


def test_regression_a_mismatch_prints_expected_beside_actual(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text(extra=MISMATCHES))
    result = run("--check", str(path))
    assert result.exit_code == EXIT_MISMATCH
    lines = result.stderr.splitlines()
    assert lines[0] == f"mismatch: {path}:"
    paths = [line for line in lines if line.startswith("  - ")]
    assert [line.split(":")[0] for line in paths] == [
        "  - tests", "  - causes (contains)", "  - recovery.removed[0]"]
    table = lines[1 + len(paths):]
    assert table[0].split() == ["expected", "(expect:)", "actual", "(result)"]
    rows = [line.split() for line in table[1:]]
    assert rows[0] == ["status", "recovered", "recovered"]
    assert rows[1] == ["!", "tests", "challenge:light_intensity", "denied",
                       "challenge:light_intensity", "confirmed"]
    assert rows[2] == ["!", "diagnostic:ultrasonics", "denied"]
    assert [row[:3] for row in rows[5:7]] == [["causes", "(contains)", "environmental_change"],
                                             ["!", "sensor_malfunction", "[ultrasonics]"]]
    assert rows[7] == ["!", "recovery", "prune", "removed=[ultrasonics]", "prune",
                       "removed=[bw_camera]", "added=[]", "plan=door"]
    assert rows[8][:4] == ["fused", "(not", "in", "expect:)"]
    assert "Check: the result matches expect:" not in result.stdout


def test_a_match_prints_no_table(tmp_path: Path) -> None:
    result = run("--check", str(write(tmp_path, scenario_text(extra=MATCHES))))
    assert result.exit_code == EXIT_OK, result.output
    assert result.stderr == ""
    assert result.stdout.rstrip().endswith("Check: the result matches expect:")

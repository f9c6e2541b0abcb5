"""``--style paper`` on ``sfxeh run`` and ``sfxeh demo``: the paper's transcript through the CLI.

The shell's ``--style`` is tested with the shell (test_shell.py).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from click.testing import CliRunner, Result

from sfxeh.cli import EXIT_INPUT, EXIT_OK, main
from sfxeh.common.resources import scenarios_root

ACCOUNT = Path(__file__).resolve().parents[3] / "docs" / "reference" / "account.md"
SCENARIOS = scenarios_root()
DIM = str(SCENARIOS / "01_dim_lights.yaml")


def cli(*args: str) -> Result:
    return CliRunner().invoke(main, list(args))


def test_run_style_paper_prints_the_papers_transcript() -> None:
    result = cli("run", "--style", "paper", "--method", "paper", DIM)
    assert result.exit_code == EXIT_OK, result.output
    lines = result.stdout.splitlines()
    for line in ("Welcome to error classification!!!", "returnval for intensity is: 0x2",
                 "Welcome (bienvenidos) to error recovery!!!", "ERROR RECOVERY COMPLETE",
                 "Failure Status: NO_FS_FAILURE", "******NO EXCEPTIONS*******"):
        assert line in lines
    assert "Error classification" not in lines and "Status: recovered" not in result.stdout


def test_run_default_style_is_sfxehs_account() -> None:
    result = cli("run", DIM)
    assert result.exit_code == EXIT_OK, result.output
    assert "Error classification" in result.stdout.splitlines()
    assert "Welcome to error classification!!!" not in result.stdout


def test_run_style_paper_keeps_check_and_the_batch_summary() -> None:
    result = cli("run", "--style", "paper", "--check", DIM,
                 str(SCENARIOS / "06_errant_expectation.yaml"))
    assert result.exit_code == EXIT_OK, result.output
    assert result.stdout.count("Check: the result matches expect:") == 2
    assert "PLANNER ALERTED!!!" in result.stdout
    assert result.stdout.splitlines()[-2].split()[1:] == ["planner_alerted", "ok"]
    assert result.stdout.splitlines()[-1] == ("2 scenarios: 2 ran, 0 invalid input, 2 matched "
                                              "expect:, 0 mismatched, 0 without expect:")


def untimed(value: Any) -> Any:
    """The JSON without its timings, which differ from run to run."""
    if isinstance(value, dict):
        return {k: untimed(v) for k, v in value.items() if k != "elapsed_ms"}
    if isinstance(value, list):
        return [untimed(v) for v in value]
    return value


def test_json_ignores_the_style() -> None:
    plain = cli("run", "--json", DIM)
    paper = cli("run", "--json", "--style", "paper", DIM)
    assert paper.exit_code == EXIT_OK
    assert untimed(json.loads(paper.stdout)) == untimed(json.loads(plain.stdout))
    demo = cli("demo", "--json", "--style", "paper")
    assert json.loads(demo.stdout)["method"] == "paper"


def test_an_unknown_style_is_invalid_input() -> None:
    result = cli("run", "--style", "fancy", DIM)
    assert result.exit_code == EXIT_INPUT
    assert "'fancy' is not one of 'sfxeh', 'paper'" in result.output


def test_demo_style_paper_is_figures_5_and_6_then_what_sfxeh_does_differently() -> None:
    result = cli("demo", "--style", "paper")
    assert result.exit_code == EXIT_OK, result.output
    text = result.stdout
    lines = text.splitlines()
    order = [lines.index(line) for line in (
        "Welcome to error classification!!!",
        "Test 2: ultrasonic diagnostic not run: testing complete",
        "ERROR CLASSIFICATION COMPLETE!!!",
        "Welcome (bienvenidos) to error recovery!!!",
        "Desc/sensor node: 1 color camera",
        "******NO EXCEPTIONS*******")]
    assert order == sorted(order)
    differences = text.index("What sfxeh's own method does differently")
    assert differences > text.index("******NO EXCEPTIONS*******")
    assert "diagnostic:ultrasonics (denied)" in text[differences:]


def test_demo_style_paper_with_sfxehs_method_has_no_differences_block() -> None:
    result = cli("demo", "--style", "paper", "--method", "sfxeh")
    assert result.exit_code == EXIT_OK, result.output
    assert "Method: sfxeh" in result.stdout.splitlines()
    assert "Ultrasonics malfunction denied" in result.stdout.splitlines()
    assert "What sfxeh's own method does differently" not in result.stdout


def test_help_documents_the_style() -> None:
    for command in ("run", "demo", "shell"):
        result = cli(command, "--help")
        assert "--style [sfxeh|paper]" in result.stdout, command
    assert "--json ignores it" in cli("run", "--help").stdout


def test_the_readmes_excerpt_is_what_demo_style_paper_prints() -> None:
    """Every line of the excerpt, in order, is a line of the real output ("..." skips lines)."""
    text = ACCOUNT.read_text(encoding="utf-8")
    section = text.split("An excerpt of\n`sfxeh demo --style paper`:", 1)[1]
    excerpt = section.split("```\n", 2)[1].splitlines()
    lines = cli("demo", "--style", "paper").stdout.splitlines()
    at = 0
    for want in excerpt:
        if want != "...":
            assert want in lines[at:], f"excerpt line (docs/reference/account.md) {want!r} is not in the output"
            at = lines.index(want, at) + 1
    assert len([w for w in excerpt if w != "..."]) > 40

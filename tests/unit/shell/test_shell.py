"""The interactive shell without a terminal: belief parsing, commands, piped mode, save → replay.

The shell's logic lives in :class:`sfxeh.shell.Shell` with an injected console, so most tests drive
it with a scripted console (answers in, prompts and text recorded); the piped mode and the replay of
a saved session go through the real CLI with click's runner.  The pseudo-terminal tests are in
``test_shell_pty.py``.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
from pathlib import Path
from typing import Any, Sequence

import pytest
import yaml
from click.testing import CliRunner

from sfxeh.common.atomic import write_text_atomic
from sfxeh.fusion.belief import Belief
from sfxeh.cli import main
from sfxeh.common.resources import scenarios_root
from sfxeh.shell import (
    PROMPT,
    CommandError,
    LineConsole,
    PlainConsole,
    Session,
    Shell,
    open_console,
    parse_belief,
)

SCENARIOS = scenarios_root()
DATA = SCENARIOS / "data"
FIGURE_5 = ["1 0 0", "0 1 0", "1 0 0"]
FIGURE_5_PROMPTS = [
    "Enter belief for Cornerness (Ultrasonics): ",
    "Enter belief for Edges (Black and White Camera): ",
    "Enter belief for Color (Color Camera): ",
]
#: What a person types to stop: Ctrl-C and Ctrl-D, as the consoles raise them.
CTRL_C, CTRL_D = KeyboardInterrupt, EOFError


class ScriptConsole:
    """A console that answers from a list and records every prompt and every line written."""

    def __init__(self, answers: Sequence[Any], interactive: bool = False) -> None:
        self.answers = list(answers)
        self.interactive = interactive
        self.prompts: list[str] = []
        self.placeholders: list[str] = []
        self.said: list[str] = []
        self.warned: list[str] = []

    def read(self, prompt: str, placeholder: str = "") -> str:
        self.prompts.append(prompt)
        self.placeholders.append(placeholder)
        if not self.answers:
            raise EOFError
        answer = self.answers.pop(0)
        if isinstance(answer, type) and issubclass(answer, BaseException):
            raise answer
        return str(answer)

    def say(self, text: str) -> None:
        self.said.append(text)

    def warn(self, text: str) -> None:
        self.warned.append(text)

    @property
    def text(self) -> str:
        return "\n".join(self.said)


def drive(answers: Sequence[Any], session: Session | None = None,
          interactive: bool = False) -> tuple[Shell, ScriptConsole, int]:
    console = ScriptConsole(answers, interactive)
    shell = Shell(session or Session.open(), console)
    status = shell.loop()
    return shell, console, status


def shell_cli(stdin: str, *args: str) -> Any:
    return CliRunner().invoke(main, ["shell", *args], input=stdin)


# -- beliefs as typed ------------------------------------------------------------------------------


@pytest.mark.parametrize("text, values", [
    ("1 0 0", (1.0, 0.0, 0.0)),
    ("0.8,0.1,0.1", (0.8, 0.1, 0.1)),
    ("0.8, 0.1, 0.1", (0.8, 0.1, 0.1)),
    ("  [0, 1, 0] ", (0.0, 1.0, 0.0)),
    ("(0.2 0.3 0.5)", (0.2, 0.3, 0.5)),
    ("s=1 a=0 d=0", (1.0, 0.0, 0.0)),
    ("d=0.5 s=0.25 a=0.25", (0.25, 0.25, 0.5)),
    ("support = 0.6, against=0.1 dontknow=0.3", (0.6, 0.1, 0.3)),
    ("S=0 A=1 D=0", (0.0, 1.0, 0.0)),
    ("1/3 1/3 1/3", (1 / 3, 1 / 3, 1 / 3)),
])
def test_parse_belief_accepts_numbers_commas_and_names(text: str, values: tuple[float, ...]) -> None:
    assert parse_belief(text) == pytest.approx(values)


@pytest.mark.parametrize("text, reason", [
    ("", "no values"),
    ("1 0", "2 values, expected 3"),
    ("1 0 0 0", "4 values, expected 3"),
    ("one 0 0", "'one' is not a number"),
    ("1/0 0 0", "'1/0' is not a number"),
    ("s=1 a=0", "missing dontknow"),
    ("s=1 s=0 d=0", "support given twice"),
    ("s=1 x=0 d=0", "unknown name 'x'"),
    ("s=1 0 0", "mix of named and unnamed"),
])
def test_parse_belief_rejects_malformed_input_with_the_reason(text: str, reason: str) -> None:
    with pytest.raises(CommandError, match=reason):
        parse_belief(text)


@pytest.mark.parametrize("bad, reason", [
    ("abc", "'abc' is not a number"),
    ("nan 0 1", "not a finite number"),
    ("inf 0 0", "not a finite number"),
    ("-0.5 1 0.5", "outside [0, 1]"),
    ("1.5 0 0", "outside [0, 1]"),
    ("0.5 0.4 0.4", "sum to"),
    ("1 0", "2 values, expected 3"),
    ("1,0,0,0", "4 values, expected 3"),
])
def test_an_invalid_belief_is_rejected_with_its_reason_and_asked_again(bad: str, reason: str) -> None:
    _, console, status = drive([bad, *FIGURE_5, "quit"])
    assert console.prompts[:4] == [FIGURE_5_PROMPTS[0], *FIGURE_5_PROMPTS]
    assert len(console.warned) == 1 and reason in console.warned[0]
    assert console.warned[0].startswith("rejected: ")
    assert "Status: recovered" in console.text
    assert status == 2  # piped: a rejected line makes the script fail


def test_the_prompts_are_the_papers_and_figure_5_reproduces_figures_5_and_6() -> None:
    shell, console, status = drive([*FIGURE_5, "quit"])
    assert console.prompts == [*FIGURE_5_PROMPTS, PROMPT]
    assert status == 0 and not console.warned
    data = shell.session.last.data  # type: ignore[union-attr]
    assert data["status"] == "recovered"
    assert data["failure"]["errors"][0]["kind"] == "high_conflict"
    assert data["suspects"] == ["ultrasonics", "bw_camera", "color_camera"]
    assert data["causes"][0]["type"] == "environmental_change"
    assert data["causes"][0]["precondition"] == "light_intensity"
    assert data["recovery"]["removed"] == ["bw_camera"]
    assert data["fused"]["support"] == pytest.approx(1.0)
    assert "Support: 1.00" in console.text


def test_empty_answer_keeps_the_current_belief_and_it_is_offered_as_placeholder() -> None:
    shell, console, _ = drive([*FIGURE_5, "undo", "beliefs", "", "s=1 a=0 d=0", "", "quit"])
    assert console.placeholders[-4:-1] == ["1 0 0", "0 1 0", "1 0 0"]
    assert shell.session.beliefs["bw_camera"] == Belief(1.0, 0.0, 0.0)
    assert shell.session.last.data["status"] == "no_failure"  # type: ignore[union-attr]


def test_the_placeholder_typed_back_is_a_valid_belief() -> None:
    shell, console, _ = drive(["1/3 1/3 1/3", *FIGURE_5[1:], "undo", "beliefs", CTRL_C, "quit"])
    shown = console.placeholders[console.prompts.index(FIGURE_5_PROMPTS[0], 1)]
    typed_back = Belief.of(parse_belief(shown)).as_tuple()
    assert typed_back == pytest.approx(shell.session.beliefs["ultrasonics"].as_tuple())


def test_question_mark_explains_the_format_without_rejecting() -> None:
    _, console, status = drive(["?", *FIGURE_5, "quit"])
    assert status == 0 and not console.warned
    assert any("s=1 a=0 d=0" in line for line in console.said)


# -- the piped mode through the CLI ----------------------------------------------------------------


def test_piped_figure_5_prints_the_same_account_as_sfxeh_run_and_no_prompts() -> None:
    result = shell_cli("1 0 0\n0 1 0\n1 0 0\nquit\n")
    assert result.exit_code == 0, result.output
    demo = CliRunner().invoke(main, ["run", "--method", "paper",   # the shell's method
                                     str(SCENARIOS / "01_dim_lights.yaml")])
    account = demo.stdout.strip().splitlines()[1:]        # all but the title line
    shell_lines = result.stdout.splitlines()
    assert shell_lines[0] == "== shell run 1"
    assert shell_lines[1:1 + len(account)] == account
    assert "Enter belief" not in result.stdout and "sfxeh>" not in result.stdout
    assert result.stderr == ""


def test_piped_rejections_go_to_stderr_with_the_line_number_and_exit_2() -> None:
    result = shell_cli("1 1 0\n1 0 0\n0 1 0\n1 0 0\nfrobnicate\nquit\n")
    assert result.exit_code == 2
    assert "Support: 1.00" in result.stdout
    assert "line 1: rejected:" in result.stderr and "sum to 2.0" in result.stderr
    assert "line 5: unknown command 'frobnicate'" in result.stderr


def test_a_line_that_is_not_text_is_rejected_not_a_crash() -> None:
    result = CliRunner().invoke(main, ["shell"], input=b"\xff\xfe 0 0\n1 0 0\n0 1 0\n1 0 0\n")
    assert result.exit_code == 2
    assert "line 1: rejected:" in result.stderr and "not a number" in result.stderr
    assert "Status: recovered" in result.stdout


def test_piped_input_ending_mid_entry_says_so_and_exits_2() -> None:
    result = shell_cli("1 0 0\n")
    assert result.exit_code == 2
    assert "input ended before the belief for Edges (Black and White Camera)" in result.stderr


def test_piped_end_of_input_at_the_prompt_quits_without_asking() -> None:
    result = shell_cli("1 0 0\n0 1 0\n1 0 0\n")
    assert result.exit_code == 0
    assert "discard" not in result.output


def test_comments_and_blank_lines_are_ignored_at_the_prompt() -> None:
    result = shell_cli("1 0 0  # corner\n0 1 0\n1 0 0\n\n# a comment\nplan\n")
    assert result.exit_code == 0, result.stderr
    assert "Plan in force: door" in result.stdout


@pytest.mark.parametrize("args, message", [
    (["--plan", "nope"], "plan 'nope' is not in the sensing strategy"),
    (["--knowledge", "hallway_door", "--scenario", "x.yaml"], "not both"),
    (["--knowledge", "no_such_base"], "knowledge base 'no_such_base' not found"),
    (["--scenario", "no_such_scenario.yaml"], "no_such_scenario.yaml: file not found"),
])
def test_bad_start_options_exit_2_with_the_reason(args: list[str], message: str) -> None:
    result = shell_cli("", *args)
    assert result.exit_code == 2
    assert message in result.stderr


def test_plan_option_prompts_for_that_plans_bodies() -> None:
    shell, console, _ = drive(["0.9 0 0.1", "quit"], Session.open(plan_id="door_sonar"))
    assert console.prompts[0] == "Enter belief for Cornerness (Ultrasonics): "
    assert shell.session.last.data["status"] == "no_failure"  # type: ignore[union-attr]


def test_scenario_option_starts_from_its_world_and_keeps_its_beliefs_on_enter() -> None:
    path = SCENARIOS / "04_missing_data.yaml"
    result = shell_cli("\n\n\nquit\n", "--scenario", str(path))
    assert result.exit_code == 0, result.stderr
    account = CliRunner().invoke(main, ["run", "--method", "paper", str(path)]
                                 ).stdout.strip().splitlines()[1:]
    assert result.stdout.splitlines()[1:1 + len(account)] == account


def test_another_knowledge_base_starts_with_an_empty_world(tmp_path: Path) -> None:
    kb = tmp_path / "door_copy"
    shutil.copytree(Path(Session.open().kb.root), kb)
    session = Session.open(knowledge=str(kb))
    assert session.world.frames == {} and session.kb.root == kb.resolve()
    assert Session.open(knowledge="hallway_door").world.frames  # the default world fits its base


# -- commands --------------------------------------------------------------------------------------


@pytest.mark.parametrize("command, reason", [
    ("frobnicate", "unknown command 'frobnicate'"),
    ("run now", "usage: run"),
    ("image bw_camera", "usage: image SENSOR FILE"),
    ("ranges ultrasonics a.csv b.csv", "usage: ranges SENSOR FILE"),
    ("selftest ultrasonics", "usage: selftest SENSOR pass|fail"),
    ("selftest ultrasonics maybe", "must be pass or fail"),
    ("selftest sonar9 pass", "unknown sensor 'sonar9'"),
    ("image ultrasonics x.png", "does not read images"),
    ("ranges bw_camera x.csv", "does not read range scans"),
    ("image bw_camera /no/such/file.png", "image file for bw_camera not found"),
    ("ranges ultrasonics /no/such/ring.csv", "range file for ultrasonics not found"),
    ("image bw_camera 'unclosed.png", "cannot read the command"),
    ("ehks yaml", "usage: ehks [json]"),
    ("help frobnicate", "unknown command 'frobnicate'"),
    ("save /no/such/folder/s.yaml", "folder /no/such/folder does not exist"),
    ("save -", "save needs a file name"),
])
def test_bad_commands_print_a_reason_and_the_session_continues(command: str, reason: str) -> None:
    _, console, status = drive([*FIGURE_5, command, "plan", "quit"])
    assert len(console.warned) == 1, console.warned
    assert reason in console.warned[0]
    assert "Plan in force" in console.text  # the next command still ran
    assert status == 2


@pytest.mark.parametrize("command", ["ehks", "trace", "save s.yaml", "run"])
def test_commands_that_need_a_run_say_so_before_the_first(command: str) -> None:
    _, console, _ = drive([CTRL_C, command, "quit"])
    assert any("no run yet" in w or "no belief yet" in w or "nothing to save" in w
               for w in console.warned), console.warned


def test_run_before_beliefs_names_the_missing_bodies() -> None:
    _, console, _ = drive([CTRL_C, "run", "quit"])
    assert "no belief yet for Cornerness (Ultrasonics), Edges (Black and White Camera)" \
        in console.warned[0]


def test_values_set_a_scalar_sensor_s_readings_the_tests_read(tmp_path: Path) -> None:
    """The loading dock's plate: its readings stuck at 0.0 from the prompt, its diagnostic finds
    it stuck and the spare plate replaces it; the saved scenario holds them; values for
    a camera, or a reading that is no number, are rejected saying why."""
    session = Session.open(scenario=SCENARIOS / "54_weight_plate_healthy.yaml", method="sfxeh")
    answers = ["" for _ in session.entries()] + [
        "values dock_camera 3", "values weight_plate heavy", "values weight_plate 0 0 0 0 0.0",
        "beliefs", "0 0.9 0.1", "", "save " + str(tmp_path / "s.yaml"), "quit"]
    shell, console, status = drive(answers, session)
    assert status == 2  # the two rejected lines
    assert console.warned == [
        "sensor dock_camera does not read scalar values (its data is 'image'; these do: "
        "weight_plate, spare_plate)",
        "readings[0]: expected a number (or .nan for no reading), got 'heavy'"]
    assert "weight_plate: 5 readings, current 0.0" in console.text
    data = shell.session.last.data  # type: ignore[union-attr]
    assert [(c["type"], c["sensors"]) for c in data["causes"]] == [
        ("sensor_malfunction", ["weight_plate"])]
    assert data["recovery"]["added"] == ["spare_plate"]
    saved = yaml.safe_load((tmp_path / "s.yaml").read_text(encoding="utf-8"))
    assert saved["world"]["values"]["weight_plate"] == [0.0] * 5


def test_image_ranges_and_selftest_change_the_world_the_tests_read() -> None:
    answers = [*FIGURE_5, "undo",
               f"image bw_camera {DATA / 'door_bw.png'}",
               f"image color_camera {DATA / 'door_color.png'} {DATA / 'door_color.png'}",
               f"ranges ultrasonics {DATA / 'ring_stuck.csv'}",
               "selftest ultrasonics pass", "beliefs", "0 1 0", "1 0 0", "1 0 0", "quit"]
    shell, console, status = drive(answers)
    assert status == 0, console.warned
    assert "color_camera: 2 frames" in console.text
    cause = shell.session.last.data["causes"][0]  # type: ignore[union-attr]
    assert (cause["type"], cause["sensors"]) == ("sensor_malfunction", ["ultrasonics"])


def test_plan_shows_the_plan_in_force_and_the_repair_behind_it() -> None:
    _, console, _ = drive([*FIGURE_5, "plan", "quit"])
    shown = console.said[-1]
    assert "Plan in force: door" in shown
    assert "repaired by run 1 (prune, removed bw_camera)" in shown
    assert "Cornerness (Ultrasonics)" in shown and "Black and White" not in shown.split("undo")[0]
    assert "light_intensity violated" in shown


def test_ehks_as_text_and_as_json() -> None:
    _, console, _ = drive([*FIGURE_5, "ehks", "ehks json", "quit"])
    text = "\n".join(console.said[-3:-1])
    assert "failure step: fusion" in text
    assert "error: high_conflict on ultrasonics, bw_camera, color_camera" in text
    assert "light_intensity" in text
    frame = json.loads(console.said[-1])
    assert frame["failure_step"] == "fusion" and frame["plan"] == "door"
    assert [b["sensor"] for b in frame["bodies_of_evidence"]] == \
        ["ultrasonics", "bw_camera", "color_camera"]


def test_trace_is_the_last_runs_trace_as_json() -> None:
    _, console, _ = drive([*FIGURE_5, "trace", "quit"])
    trace = json.loads(console.said[-1])
    assert trace["confirmed"] == ["challenge:light_intensity"]
    assert trace["recovery"]["removed"] == ["bw_camera"]


def test_ehks_and_trace_after_a_run_without_failure_say_there_is_none() -> None:
    _, console, _ = drive([*FIGURE_5, "run", "ehks", "trace", "quit"])
    assert [w for w in console.warned] == [
        "run 2 had no failure, so no EHKS was built", "run 2 had no failure, so there is no trace"]


def test_help_lists_every_command() -> None:
    _, console, _ = drive([CTRL_C, "help", "help save", "quit"])
    for name in ("beliefs", "run", "image", "ranges", "selftest", "plan", "ehks", "trace", "style",
                 "undo", "save", "help", "quit"):
        assert f"  {name}" in console.said[-2]
    assert console.said[-1].startswith("save FILE")


# -- the paper's style ---------------------------------------------------------------------------------


def test_piped_style_paper_reads_as_figures_5_and_6() -> None:
    result = shell_cli("1 0 0\n0 1 0\n1 0 0\nquit\n", "--style", "paper")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[:6] == [  # Figure 5a: piped, the shell writes the prompt it did not show
        "Enter belief for Cornerness (Ultrasonics):",
        "Support: 1.00  Against: 0.00  Don't know: 0.00",
        "Enter belief for Edges (Black and White Camera):",
        "Support: 0.00  Against: 1.00  Don't know: 0.00",
        "Enter belief for Color (Color Camera):",
        "Support: 1.00  Against: 0.00  Don't know: 0.00",
    ]
    assert lines[6] == "BEGIN SFX EXECUTION"
    for line in ("Welcome to error classification!!!", "returnval for intensity is: 0x2",
                 "Welcome (bienvenidos) to error recovery!!!", "******NO EXCEPTIONS*******"):
        assert line in lines
    assert "== shell run 1" not in lines and "sfxeh>" not in result.stdout
    assert result.stderr == ""


def test_piped_style_paper_with_the_papers_method_is_the_demonstrations_flow() -> None:
    result = shell_cli("1 0 0\n0 1 0\n1 0 0\nquit\n", "--method", "paper", "--style", "paper")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    start = lines.index("STEP 3: Execution of tests")
    assert lines[start + 8:start + 11] == [
        "Test 2: ultrasonic diagnostic not run: testing complete",
        "Test 3: B and W camera diagnostic not run: testing complete",
        "Test 4: color camera diagnostic not run: testing complete",
    ]


def test_at_a_terminal_style_paper_keeps_the_papers_prompts_and_echoes_each_belief() -> None:
    _, console, status = drive([*FIGURE_5, "quit"], Session.open(style="paper"), interactive=True)
    assert status == 0
    assert console.prompts == [*FIGURE_5_PROMPTS, PROMPT]
    assert console.said[1:4] == ["Support: 1.00  Against: 0.00  Don't know: 0.00",
                                 "Support: 0.00  Against: 1.00  Don't know: 0.00",
                                 "Support: 1.00  Against: 0.00  Don't know: 0.00"]
    assert not any(line.startswith("Enter belief") for line in console.said)  # shown as prompts
    assert "ERROR CLASSIFICATION COMPLETE!!!" in console.said[4]


def test_the_style_command_switches_the_rendering_of_the_next_run() -> None:
    shell, console, status = drive([*FIGURE_5, "style", "style paper", "undo", "run",
                                    "style SFXEH", "run", "quit"])
    assert status == 0 and not console.warned
    assert "style sfxeh: runs are shown as sfxeh's account" in console.said
    assert ("style paper: runs are shown as the paper's simulator printed them (Figures 5-6)"
            in console.said)
    runs = [text for text in console.said if text.startswith(("== shell run", "BEGIN SFX"))]
    assert [text.split("\n", 1)[0] for text in runs] == [
        "== shell run 1", "BEGIN SFX EXECUTION", "== shell run 3"]
    assert shell.session.style == "sfxeh"


def test_an_unknown_style_is_rejected_and_the_style_stays() -> None:
    shell, console, status = drive([*FIGURE_5, "style fancy", "quit"], Session.open(style="paper"))
    assert status == 2
    assert console.warned == ["unknown style 'fancy' (styles: sfxeh, paper)"]
    assert shell.session.style == "paper"
    with pytest.raises(CommandError, match="unknown style 'fancy'"):
        Session.open(style="fancy")


# -- undo --------------------------------------------------------------------------------------------


def test_the_repaired_plan_stays_in_force_and_undo_goes_back_to_the_plan_before_it() -> None:
    shell, console, _ = drive([*FIGURE_5, "run", "undo", "run", "undo", "undo", "quit"])
    session = shell.session
    statuses = [r.result.status for r in session.runs]
    assert statuses == ["recovered", "no_failure", "recovered"]
    assert [b.sensors for b in session.runs[1].plan.bodies] == [("ultrasonics",), ("color_camera",)]
    assert session.runs[2].plan == session.kb.strategy.plan("door")
    assert session.plan == session.kb.strategy.plan("door")
    assert "undid the repair of run 3" in console.text
    assert console.warned == ["nothing to undo: no run has repaired the plan in force"]


def test_undo_restores_the_environment_known_before_the_repair() -> None:
    shell, _, _ = drive([*FIGURE_5, "undo", "quit"])
    assert shell.session.world.environment == {}
    shell, _, _ = drive([*FIGURE_5, "quit"])
    assert shell.session.world.environment == {"light_intensity": "violated"}


def test_beliefs_after_a_repair_ask_only_for_the_repaired_plans_bodies() -> None:
    _, console, _ = drive([*FIGURE_5, "beliefs", "1 0 0", "0.9 0 0.1", "quit"])
    assert console.prompts[4:6] == [FIGURE_5_PROMPTS[0], FIGURE_5_PROMPTS[2]]


# -- save and replay ------------------------------------------------------------------------------


def replay(path: Path) -> dict[str, Any]:
    result = CliRunner().invoke(main, ["run", "--json", str(path)])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def same_outcome(session: dict[str, Any], replayed: dict[str, Any]) -> None:
    for key in ("status", "failure", "causes", "fused", "suspects"):
        assert replayed[key] == session[key], key
    for key in ("action", "removed", "added"):
        assert replayed["recovery"][key] == session["recovery"][key], key


def test_save_then_sfxeh_run_replays_the_session_through_the_cli(tmp_path: Path) -> None:
    target = tmp_path / "figure5.yaml"
    result = shell_cli(f"1 0 0\n0 1 0\n1 0 0\ntrace\nsave {target}\nquit\n")
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    start = lines.index("{")
    trace = json.loads("\n".join(lines[start:lines.index("}", start) + 1]))
    replayed = replay(target)
    assert replayed["status"] == "recovered"
    assert replayed["causes"] == trace["causes"]
    assert replayed["fused"] == trace["fused"]
    check = CliRunner().invoke(main, ["run", "--check", str(target)])
    assert check.exit_code == 0, check.output


@pytest.mark.parametrize("scenario", sorted(p.name for p in SCENARIOS.glob("*.yaml")))
def test_every_shipped_scenario_saved_from_the_shell_replays_the_same(scenario: str,
                                                                       tmp_path: Path) -> None:
    session = Session.open(scenario=SCENARIOS / scenario)
    shell, console, status = drive(["" for _ in session.entries()], session)
    assert status == 0, console.warned
    saved = tmp_path / "out.yaml"
    shell.session.save(saved)
    same_outcome(shell.session.runs[0].data, replay(saved))


def test_saved_data_paths_beside_the_file_are_relative_and_travel_with_it(tmp_path: Path) -> None:
    folder = tmp_path / "session"
    (folder / "data").mkdir(parents=True)
    shutil.copy(DATA / "door_bw.png", folder / "data" / "bw.png")
    answers = [f"image bw_camera {folder / 'data' / 'bw.png'}", "beliefs", *FIGURE_5, "quit"]
    shell, console, _ = drive([CTRL_C, *answers])
    shell.session.save(folder / "s.yaml")
    text = (folder / "s.yaml").read_text()
    assert "bw_camera: data/bw.png" in text
    assert str(DATA / "door_dark_color.png") in text            # elsewhere: absolute
    moved = tmp_path / "moved"
    folder.rename(moved)
    same_outcome(shell.session.last.data, replay(moved / "s.yaml"))  # type: ignore[union-attr]


def test_save_records_the_last_run_and_says_when_the_state_changed_since(tmp_path: Path) -> None:
    target = tmp_path / "s.yaml"
    _, console, _ = drive([*FIGURE_5, "undo", f"save {target}", "quit"])
    assert "saved run 1" in console.text
    assert "changed after that run" in console.text
    assert replay(target)["status"] == "recovered"


def test_save_after_running_the_repaired_plan_names_the_equal_strategy_plan(tmp_path: Path) -> None:
    target = tmp_path / "s.yaml"
    _, console, _ = drive([*FIGURE_5, "run", f"save {target}", "quit"])
    assert not console.warned
    assert "plan: door_sonar_color" in target.read_text()   # door without bw_camera is that plan
    assert replay(target)["status"] == "no_failure"


def test_save_refuses_a_repaired_plan_no_scenario_can_name(tmp_path: Path) -> None:
    session = Session.open(scenario=SCENARIOS / "07_like_sensors.yaml")
    target = tmp_path / "s.yaml"
    _, console, _ = drive(["" for _ in session.entries()] + ["run", f"save {target}"], session)
    assert "started from a repaired plan" in console.warned[-1]
    assert not target.exists()


def test_save_keeps_a_non_default_termination_rule(tmp_path: Path) -> None:
    session = Session.open(scenario=SCENARIOS / "09c_change_and_malfunction_paper_termination_only.yaml",
                           method=None)   # the scenario's method
    shell, _, _ = drive(["" for _ in session.entries()], session)
    shell.session.save(tmp_path / "s.yaml")
    assert "termination: paper" in (tmp_path / "s.yaml").read_text()
    same_outcome(shell.session.last.data, replay(tmp_path / "s.yaml"))  # type: ignore[union-attr]


def test_save_keeps_a_non_default_method(tmp_path: Path) -> None:
    session = Session.open(scenario=SCENARIOS / "09a_change_and_malfunction_paper_rule.yaml")
    shell, _, _ = drive(["" for _ in session.entries()], session)
    shell.session.save(tmp_path / "s.yaml")
    text = (tmp_path / "s.yaml").read_text()
    assert "method: paper" in text and "termination:" not in text
    same_outcome(shell.session.last.data, replay(tmp_path / "s.yaml"))  # type: ignore[union-attr]


def test_a_save_that_would_not_replay_leaves_the_target_untouched(tmp_path: Path,
                                                                  monkeypatch: Any) -> None:
    shell, _, _ = drive([*FIGURE_5])
    target = tmp_path / "s.yaml"
    target.write_text("old\n")
    record = shell.session.last
    assert record is not None
    monkeypatch.setitem(record.data, "status", "no_failure")   # pretend the session saw otherwise
    with pytest.raises(CommandError, match="would not replay the run"):
        shell.session.save(target)
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["s.yaml"]


# -- Ctrl-C, Ctrl-D and unsaved work ---------------------------------------------------------------


def test_ctrl_c_during_belief_entry_cancels_it_and_keeps_the_old_beliefs() -> None:
    shell, console, _ = drive([*FIGURE_5, "undo", "beliefs", "0 0 1", CTRL_C, "quit"])
    assert "cancelled" in console.said
    assert shell.session.beliefs["ultrasonics"] == Belief(1.0, 0.0, 0.0)
    assert len(shell.session.runs) == 1
    assert console.prompts[-1] == PROMPT


def test_ctrl_c_at_the_prompt_just_asks_again() -> None:
    _, console, status = drive([*FIGURE_5, CTRL_C, CTRL_C, "quit"])
    assert console.prompts[-3:] == [PROMPT, PROMPT, PROMPT] and status == 0


def test_ctrl_d_on_a_terminal_asks_before_discarding_unsaved_work() -> None:
    shell, console, _ = drive([*FIGURE_5, CTRL_D, "n", CTRL_D, "y"], interactive=True)
    asked = [p for p in console.prompts if "discard" in p]
    assert len(asked) == 2 and shell.quitting
    assert "not quitting (save FILE keeps the session)" in console.said


def test_ctrl_d_with_nothing_unsaved_quits_at_once(tmp_path: Path) -> None:
    _, console, _ = drive([*FIGURE_5, f"save {tmp_path / 's.yaml'}", CTRL_D], interactive=True)
    assert not any("discard" in p for p in console.prompts)


def test_world_changes_after_the_saved_run_still_count_as_unsaved(tmp_path: Path) -> None:
    _, console, _ = drive([*FIGURE_5, "selftest ultrasonics fail", f"save {tmp_path / 's.yaml'}",
                           CTRL_D, "y"], interactive=True)
    assert console.prompts[-1] == "Unsaved work: discard it and quit? [y/N] "


def test_ctrl_d_during_entry_asks_too_and_a_second_ctrl_d_confirms() -> None:
    shell, console, _ = drive([*FIGURE_5, "beliefs", CTRL_D, CTRL_D], interactive=True)
    assert console.prompts[-2:] == [FIGURE_5_PROMPTS[0], "Unsaved work: discard it and quit? [y/N] "]
    assert shell.quitting and len(shell.session.runs) == 1


def test_saving_over_a_file_asks_on_a_terminal(tmp_path: Path) -> None:
    target = tmp_path / "s.yaml"
    target.write_text("keep\n")
    _, console, _ = drive([*FIGURE_5, f"save {target}", "n", "quit"], interactive=True)
    assert "not saved" in console.said and target.read_text() == "keep\n"
    drive([*FIGURE_5, f"save {target}", "y", "quit"], interactive=True)
    assert target.read_text().startswith("# Saved by `sfxeh shell`")


def test_an_internal_error_is_reported_and_the_session_goes_on(monkeypatch: Any) -> None:
    session = Session.open()

    def broken() -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(session, "undo", broken)
    _, console, status = drive([*FIGURE_5, "undo", "plan", "quit"], session)
    assert "internal error (RuntimeError: boom)" in console.warned[0]
    assert "Plan in force" in console.text and status == 1


# -- consoles ------------------------------------------------------------------------------------------


def test_piped_stdin_gets_the_line_console_a_terminal_prompt_toolkit(monkeypatch: Any) -> None:
    import io

    said: list[str] = []
    console = open_console(False, io.StringIO("a\n"), said.append, said.append)
    assert isinstance(console, LineConsole) and console.read("ignored: ") == "a"
    with pytest.raises(EOFError):
        console.read("x")

    import prompt_toolkit

    def fails(*args: Any, **kwargs: Any) -> None:
        raise OSError("no terminal")

    monkeypatch.setattr(prompt_toolkit, "PromptSession", fails)
    console = open_console(True, io.StringIO(), said.append, said.append)
    assert type(console) is PlainConsole
    assert "line editing unavailable (OSError: no terminal)" in said[-1]


# -- atomic writes -------------------------------------------------------------------------------------


def test_atomic_write_replaces_keeps_the_mode_and_leaves_no_temporary_file(tmp_path: Path) -> None:
    target = tmp_path / "f.txt"
    write_text_atomic(target, "one\n")
    assert target.read_text() == "one\n"
    os.chmod(target, 0o640)
    write_text_atomic(target, "two\n")
    assert target.read_text() == "two\n"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]


def test_atomic_write_with_a_failing_check_leaves_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "f.txt"
    target.write_text("old\n")
    seen: list[str] = []

    def check(candidate: Path) -> None:
        seen.append(candidate.read_text())
        raise ValueError("no")

    with pytest.raises(ValueError):
        write_text_atomic(target, "new\n", check=check)
    assert seen == ["new\n"] and target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]


@pytest.mark.parametrize("method, said", [
    ("paper", "Method: paper (the paper's SFX-EH exactly"),
    ("sfxeh", "Method: sfxeh (the paper's method with sfxeh's extensions"),
])
def test_the_shell_says_the_method_in_force_before_its_first_prompt(method: str,
                                                                     said: str) -> None:
    _, console, _ = drive(["quit"], Session.open(method=method), interactive=True)
    assert said in console.said[0]


def test_the_shell_starts_on_the_papers_method() -> None:
    assert Session.open().kb.method == "paper"

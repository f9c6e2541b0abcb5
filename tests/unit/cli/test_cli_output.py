"""What the command line prints is safe for a terminal, whatever the input quoted in it."""

from __future__ import annotations

import shutil
from pathlib import Path

from click.testing import CliRunner

from sfxeh.handling.caselibrary import CaseLibrary, Signature
from sfxeh.cli import main
from sfxeh.cli.app import MESSAGE_LIMIT, printable as _printable

REPO = Path(__file__).resolve().parents[3]
ESCAPE = "\x1b[2J\x1b]0;owned\x07"  # clear the screen, retitle the terminal
BIDI = "\u202e"                     # right-to-left override: text shown other than it is


def test_printable_escapes_controls_bidi_and_lone_surrogates_and_bounds_length() -> None:
    assert _printable(f"a{ESCAPE}b{BIDI}c\udcff é") == "a\\x1b[2J\\x1b]0;owned\\x07b\\u202ec\\udcff é"
    long = _printable("v" * (10 * MESSAGE_LIMIT))
    assert len(long) < MESSAGE_LIMIT + 40 and long.endswith("...[10,000 characters]")
    assert _printable("plain text: 1.00") == "plain text: 1.00"


def test_regression_a_hostile_value_in_a_knowledge_base_cannot_reach_the_terminal(
        tmp_path: Path) -> None:
    kb = tmp_path / "kb"
    shutil.copytree(REPO / "knowledge" / "hallway_door", kb)
    text = (kb / "sensors.yaml").read_text(encoding="utf-8")
    hostile = '"' + ESCAPE.replace("\x1b", "\\e").replace("\x07", "\\a") + "x" * 50000 + '"'
    assert "selftest: true" in text
    (kb / "sensors.yaml").write_text(text.replace("selftest: true", f"selftest: {hostile}", 1),
                                     encoding="utf-8")
    result = CliRunner().invoke(main, ["check", str(kb)])
    assert result.exit_code == 2
    assert "\x1b" not in result.output and "\\x1b" in result.output
    assert max(len(line) for line in result.output.splitlines()) < MESSAGE_LIMIT + 200


def test_regression_a_hostile_case_library_cannot_reach_the_terminal(tmp_path: Path) -> None:
    path = tmp_path / "cases.sqlite"
    signature = Signature("door", ("high_conflict",), ("bw_camera",), ())
    CaseLibrary(path).record(f"kb{ESCAPE}", "p", signature, [], [], f"prune{BIDI}", None, None,
                             True)
    result = CliRunner().invoke(main, ["cases", "list", "--library", str(path)])
    assert result.exit_code == 0, result.output
    assert "\x1b" not in result.output and BIDI not in result.output
    assert "kb\\x1b[2J" in result.output


def test_regression_a_scenario_name_with_controls_and_a_lone_surrogate_prints(
        tmp_path: Path) -> None:
    source = (REPO / "scenarios" / "01_dim_lights.yaml").read_text(encoding="utf-8")
    scenario = tmp_path / "s.yaml"
    body = "\n".join(line for line in source.splitlines() if not line.startswith("name:"))
    scenario.write_text('name: "dim\\e[31m \\uDCFF lights"\n'
                        + body.replace("data/", f"{REPO / 'scenarios' / 'data'}/"),
                        encoding="utf-8")
    result = CliRunner().invoke(main, ["run", str(scenario)])
    assert result.exit_code == 0, result.output
    assert "== dim\\x1b[31m \\udcff lights" in result.stdout

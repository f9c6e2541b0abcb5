"""`.ci/readme-commands` runs every command README.md shows, on a plain install: keep them in step.

A command the README documents but CI never runs in an extra-less install is where an undeclared
dependency hides (`platformdirs` did, behind the test extras).
"""

from __future__ import annotations

import re
from pathlib import Path

import click

from sfxeh.cli import main

REPO = Path(__file__).resolve().parents[2]
README = (REPO / "README.md").read_text(encoding="utf-8")
SCRIPT = (REPO / ".ci" / "readme-commands").read_text(encoding="utf-8")
CI = (REPO / ".ci" / "run").read_text(encoding="utf-8")


def _commands() -> list[tuple[str, ...]]:
    """Every command and sub-command of the `sfxeh` group, as words."""
    out: list[tuple[str, ...]] = []
    for name, command in main.commands.items():
        out.append((name,))
        if isinstance(command, click.Group):
            out.extend((name, sub) for sub in command.commands)
    return out


def test_every_command_is_in_the_readme_and_run_by_ci() -> None:
    for words in _commands():
        spelled = " ".join(words)
        if len(words) == 1:
            assert re.search(rf"`sfxeh {spelled}\b", README), f"README.md never shows sfxeh {spelled}"
        else:
            assert words[1] in README, f"README.md never names sfxeh {spelled}"
        assert re.search(rf'"\$sfxeh" {spelled}\b', SCRIPT), (
            f".ci/readme-commands never runs sfxeh {spelled}")


def test_every_flag_the_readme_shows_is_exercised() -> None:
    shown = set(re.findall(r"`sfxeh [a-z]+[^`]*`", README))
    flags = {flag for command in shown for flag in re.findall(r"--[a-z]+", command)}
    assert flags, "the README shows no flags: the pattern above is out of date"
    for flag in flags:
        assert flag in SCRIPT, f"README.md shows {flag}, .ci/readme-commands never uses it"


def test_ci_runs_the_readme_commands_in_a_plain_install() -> None:
    """The plain environment installs the package without extras, and a required Python runs it."""
    assert re.search(r'pip install --quiet "\$root"(?!\[)', CI)
    assert re.search(r"plain_required=\(3\.1\d", CI)
    assert 'bash "$root/.ci/readme-commands"' in CI


def test_ci_never_uses_the_users_case_library() -> None:
    assert "export SFXEH_CASE_LIBRARY=\"$work/" in SCRIPT
    for line in SCRIPT.splitlines():
        if "-u SFXEH_CASE_LIBRARY" in line:
            assert 'XDG_DATA_HOME="$work/' in line and 'HOME="$work/' in line, line

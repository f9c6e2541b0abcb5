"""``sfxeh shell`` through a real pseudo-terminal, typed as a person would type it.

On a terminal the shell runs prompt_toolkit (line editing, history), which the piped tests never
reach.  Two things about reading its output: a prompt's trailing space is drawn as a cursor move,
not a space, so the prompts are matched without it (the exact prompt strings are checked in
``test_shell.py``); and ``PROMPT_TOOLKIT_NO_CPR=1`` stands in for the terminal's answer to cursor
position requests, which pexpect does not give (a real terminal does).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Iterator

import pytest

pexpect = pytest.importorskip("pexpect")

pytestmark = [pytest.mark.pty,
              pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")]

TIMEOUT = 20
ULTRASONICS = "Enter belief for Cornerness (Ultrasonics):"
BW_CAMERA = "Enter belief for Edges (Black and White Camera):"
COLOR_CAMERA = "Enter belief for Color (Color Camera):"
PROMPT = "sfxeh>"


def spawn(cwd: Path, *args: str) -> "pexpect.spawn":
    env = dict(os.environ, TERM="xterm", PROMPT_TOOLKIT_NO_CPR="1")
    child = pexpect.spawn(sys.executable, ["-c", "from sfxeh.cli import main; main()", "shell",
                                           *args],
                          env=env, cwd=str(cwd), encoding="utf-8", timeout=TIMEOUT,
                          dimensions=(50, 200))
    return child


@pytest.fixture
def shell(tmp_path: Path) -> Iterator["pexpect.spawn"]:
    child = spawn(tmp_path)
    yield child
    if child.isalive():
        child.terminate(force=True)


def press_enter(child: "pexpect.spawn", text: str) -> None:
    """Type a line and Enter as a terminal sends it (carriage return, not newline)."""
    child.send(text + "\r")


def type_figure_5(child: "pexpect.spawn") -> None:
    child.expect_exact(ULTRASONICS)
    press_enter(child, "1 0 0")
    child.expect_exact(BW_CAMERA)
    press_enter(child, "0 1 0")
    child.expect_exact(COLOR_CAMERA)
    press_enter(child, "1 0 0")


def test_figure_5_typed_at_a_terminal_with_a_mistake_ctrl_c_and_quit(shell: "pexpect.spawn") -> None:
    shell.expect_exact("sfxeh shell: knowledge base hallway_door")
    shell.expect_exact(ULTRASONICS)
    press_enter(shell, "1 1 0")  # a slip: the values sum to 2
    shell.expect_exact("rejected: belief for Cornerness (Ultrasonics)")
    shell.expect_exact("sum to 2.0, not 1")
    type_figure_5(shell)
    shell.expect_exact("Failure (fusion step): HIGH_CONFLICT")
    shell.expect_exact("challenge:light_intensity: CONFIRMED")
    shell.expect_exact("action: prune (removed bw_camera)")
    shell.expect_exact("Total belief in Door: Support: 1.00")
    shell.expect_exact(PROMPT)
    press_enter(shell, "beliefs")
    shell.expect_exact(ULTRASONICS)
    shell.sendintr()                                          # Ctrl-C: back to the prompt
    shell.expect_exact("cancelled")
    shell.expect_exact(PROMPT)
    shell.sendintr()                                          # Ctrl-C at the prompt: nothing
    shell.expect_exact(PROMPT)
    press_enter(shell, "plan")
    shell.expect_exact("repaired by run 1 (prune, removed bw_camera)")
    shell.expect_exact(PROMPT)
    press_enter(shell, "quit")
    shell.expect(pexpect.EOF)
    shell.close()
    assert shell.exitstatus == 0


def test_ctrl_d_asks_before_discarding_unsaved_work(shell: "pexpect.spawn") -> None:
    type_figure_5(shell)
    shell.expect_exact(PROMPT)
    shell.sendeof()
    shell.expect_exact("Unsaved work: discard it and quit? [y/N]")
    press_enter(shell, "n")
    shell.expect_exact("not quitting")
    shell.expect_exact(PROMPT)
    shell.sendeof()
    shell.expect_exact("discard it and quit?")
    press_enter(shell, "y")
    shell.expect(pexpect.EOF)
    shell.close()
    assert shell.exitstatus == 0


def test_history_recalls_a_command_and_save_writes_a_replayable_file(shell: "pexpect.spawn",
                                                                     tmp_path: Path) -> None:
    type_figure_5(shell)
    shell.expect_exact(PROMPT)
    press_enter(shell, "undo")
    shell.expect_exact("undid the repair of run 1")
    shell.expect_exact(PROMPT)
    press_enter(shell, "plan")
    shell.expect_exact("Plan in force: door")
    shell.expect_exact(PROMPT)
    shell.send("\x1b[A\x1b[A")                                # Up, Up: back to "undo"...
    shell.send("\x1b[B")                                      # ...Down: "plan"
    press_enter(shell, "")
    shell.expect_exact("Plan in force: door")
    shell.expect_exact(PROMPT)
    press_enter(shell, "run")
    shell.expect_exact("Status: recovered")
    shell.expect_exact(PROMPT)
    press_enter(shell, "save session.yaml")
    shell.expect_exact("saved run 2 to session.yaml")
    shell.expect_exact(PROMPT)
    shell.sendeof()                                           # saved: quits without asking
    shell.expect(pexpect.EOF)
    shell.close()
    assert shell.exitstatus == 0
    assert "plan: door" in (tmp_path / "session.yaml").read_text()


def test_style_paper_at_a_terminal_is_figure_5a_then_the_papers_transcript(tmp_path: Path) -> None:
    child = spawn(tmp_path, "--style", "paper")
    try:
        child.expect_exact(ULTRASONICS)
        press_enter(child, "1 0 0")
        child.expect_exact("Support: 1.00  Against: 0.00  Don't know: 0.00")   # Figure 5a's echo
        child.expect_exact(BW_CAMERA)
        press_enter(child, "0 1 0")
        child.expect_exact("Support: 0.00  Against: 1.00  Don't know: 0.00")
        child.expect_exact(COLOR_CAMERA)
        press_enter(child, "1 0 0")
        child.expect_exact("BEGIN SFX EXECUTION")
        child.expect_exact("Welcome to error classification!!!")
        child.expect_exact("returnval for light intensity is: 0x2")
        child.expect_exact("Welcome (bienvenidos) to error recovery!!!")
        child.expect_exact("******NO EXCEPTIONS*******")
        child.expect_exact(PROMPT)
        press_enter(child, "style sfxeh")
        child.expect_exact("style sfxeh: runs are shown as sfxeh's account")
        child.expect_exact(PROMPT)
        press_enter(child, "quit")
        child.expect(pexpect.EOF)
    finally:
        if child.isalive():
            child.terminate(force=True)

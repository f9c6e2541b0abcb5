"""The shell's command line bounded: a huge line is refused before it is split (splitting grows
with the square of a word's length: a 700 KB save name took 8 s, 1 MB 21 s), and a rejection
quotes at most 1,000 characters of what was typed.  The split runs in a bounded child."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bounded import run_bounded  # noqa: E402
from test_shell import FIGURE_5, drive  # noqa: E402


def test_a_megabyte_save_name_is_refused_unsplit_quoting_at_most_1000_characters() -> None:
    code = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})
        from test_shell import drive, FIGURE_5
        _, console, status = drive([*FIGURE_5, "save " + "x" * 1_000_000, "plan", "quit"])
        print("status", status)
        print("longest", max(len(w) for w in console.warned))
        print("warned", console.warned[0][:200])
        """)
    done = run_bounded(["-c", code], timeout=120)  # a regression splits for minutes
    assert done.code == 0, done.stderr
    lines = dict(line.split(" ", 1) for line in done.stdout.splitlines())
    assert lines["status"] == "2"
    assert int(lines["longest"]) <= 1100
    assert "a command line is at most 65,536 characters" in lines["warned"]


def test_a_long_but_allowed_save_name_is_quoted_cut() -> None:
    _, console, status = drive([*FIGURE_5, "save /no/such/folder/" + "y" * 20_000, "quit"])
    assert status == 2
    (warned,) = console.warned
    assert len(warned) <= 1100 and "characters]" in warned

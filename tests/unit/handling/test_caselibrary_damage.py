"""A case library locked by another process or with a damaged page: each command says which,
names the file, exits 2 without a traceback, and says what was not stored."""

from __future__ import annotations

import gc
import sqlite3
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from sfxeh.cli import main
from sfxeh.common.errors import CaseLibraryError
from sfxeh.handling import caselibrary
from sfxeh.handling.caselibrary import CaseLibrary

REPO = Path(__file__).resolve().parents[3]
SCENARIO = str(REPO / "scenarios" / "02_ultrasonics_malfunction.yaml")


def invoke(*args: str) -> Any:
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


@pytest.fixture
def library(tmp_path: Path) -> Path:
    path = tmp_path / "cases.sqlite"
    for _ in range(3):
        assert invoke("run", "--learn", "--library", str(path), SCENARIO).exit_code == 0
    gc.collect()  # the runs' connections closed: the tests below lock the file themselves
    connection = sqlite3.connect(path)
    connection.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    connection.close()
    return path


def damage_the_cases_page(path: Path) -> None:
    """Overwrite the cases table's root page (not the schema page: the file still opens)."""
    connection = sqlite3.connect(path)
    size = connection.execute("PRAGMA page_size").fetchone()[0]
    root = connection.execute("SELECT rootpage FROM sqlite_master WHERE name = 'cases'"
                              ).fetchone()[0]
    connection.close()
    data = bytearray(path.read_bytes())
    start = (root - 1) * size
    data[start + 8: start + size] = b"\xa5" * (size - 8)
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("command", [["list"], ["show", "1"], ["forget", "1"], ["export"],
                                     ["forget", "--all"]])
def test_one_damaged_page_is_an_error_naming_the_library_not_a_traceback(
        library: Path, command: list[str]) -> None:
    damage_the_cases_page(library)
    before = library.read_bytes()
    result = invoke("cases", *command, "--library", str(library))
    assert result.exit_code == 2, result.output
    assert f"case library {library} is damaged" in result.output
    assert "Traceback" not in result.output
    assert library.read_bytes() == before


@pytest.fixture
def short_wait(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(caselibrary, "BUSY_SECONDS", 0.3)


def test_a_library_locked_by_another_process_says_locked_when_storing(library: Path,
                                                                      short_wait: None) -> None:
    cases = CaseLibrary(library)
    other = sqlite3.connect(library, isolation_level=None)
    other.execute("BEGIN EXCLUSIVE")
    try:
        with pytest.raises(CaseLibraryError, match="is locked by another process") as caught:
            cases.forget([1])
        assert "cannot forget cases" in str(caught.value)
    finally:
        other.execute("ROLLBACK")
        other.close()


def test_learning_with_a_locked_library_says_locked_and_that_the_case_is_not_stored(
        library: Path, short_wait: None) -> None:
    other = sqlite3.connect(library, isolation_level=None)
    other.execute("PRAGMA locking_mode = EXCLUSIVE")
    other.execute("BEGIN EXCLUSIVE")
    other.execute("DELETE FROM meta WHERE key = 'nothing'")
    try:
        result = invoke("run", "--learn", "--library", str(library), SCENARIO)
    finally:
        other.execute("ROLLBACK")
        other.close()
    assert "is locked by another process" in result.output
    assert "corrupt" not in result.output
    assert "not stored" in result.output
    assert len(CaseLibrary(library).cases()) == 3

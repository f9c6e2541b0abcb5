"""The case library: learning from past recoveries, safely shared, never crashing the handler."""

from __future__ import annotations

import json
import multiprocessing
import sqlite3
from pathlib import Path

import pytest

from sfxeh.caselibrary import CaseLibrary, Signature
from sfxeh.errors import CaseLibraryError
from sfxeh.handler import ExceptionHandler
from sfxeh.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
SIGNATURE = Signature("door", ("high_conflict",), ("bw_camera", "color_camera", "ultrasonics"), ())


def _tests(result) -> list[str]:
    return [t.name for t in result.rounds[0].classification.tests]


def test_a_remembered_cause_is_tested_first_next_time(tmp_path: Path) -> None:
    library = CaseLibrary(tmp_path / "cases.sqlite")
    scenario = load_scenario(SCENARIOS / "02_ultrasonics_malfunction.yaml")
    handler = ExceptionHandler(scenario.kb, library)
    first = scenario.run(handler)
    assert _tests(first)[0] == "challenge:light_intensity"
    assert "no past case" in first.rounds[0].memory
    second = scenario.run(handler)
    # moved first among the diagnostics, never ahead of the environmental challenges
    assert _tests(second)[:2] == ["challenge:light_intensity", "diagnostic:ultrasonics"]
    why = dict((n, w) for n, _, w in second.rounds[0].classification.hypotheses)
    assert "case library remembers" in why["diagnostic:ultrasonics"]
    assert "1 past case" in second.rounds[0].memory
    assert second.status == first.status == "recovered"
    assert [c.key for c in second.rounds[0].classification.causes] == ["sensor_malfunction:ultrasonics"]


def test_the_readmes_learning_recipe_works_through_the_command_line(tmp_path: Path) -> None:
    """The README shows learning by running scenario 02 twice with --learn on a fresh library,
    then listing the library: the second account must say the remembered test moved first."""
    from click.testing import CliRunner

    from sfxeh.cli import main

    library = str(tmp_path / "cases.sqlite")
    scenario = str(SCENARIOS / "02_ultrasonics_malfunction.yaml")
    runner = CliRunner()
    first = runner.invoke(main, ["run", "--learn", "--library", library, scenario])
    second = runner.invoke(main, ["run", "--learn", "--library", library, scenario])
    listed = runner.invoke(main, ["cases", "list", "--library", library])
    assert first.exit_code == second.exit_code == listed.exit_code == 0, (
        first.output, second.output, listed.output)
    assert "moved first" not in first.output
    assert "moved first among the diagnostics: the case library remembers this cause" \
        in second.output
    assert "1 past case(s) with this failure signature" in second.output
    rows = [line.split() for line in listed.output.splitlines()[1:] if line.strip()]
    assert [row[0] for row in rows] == ["1", "2"]  # one case per run
    assert all(row[1:] == ["hallway_door", "door", "high_conflict", "prune", "worked"]
               for row in rows)


def test_remembered_successful_scheme_is_preferred_and_failed_one_demoted(tmp_path: Path) -> None:
    library = CaseLibrary(tmp_path / "cases.sqlite")
    key = "environmental_change:light_intensity"
    library.record("hallway_door", "hallway_door", SIGNATURE, [], [(key, "new_plan")], "new_plan",
                   None, None, False)
    library.record("hallway_door", "hallway_door", SIGNATURE, [], [(key, "prune")], "prune",
                   None, None, True)
    memory = library.recall("hallway_door", SIGNATURE)
    assert memory.worked == {key: "prune"}
    assert memory.failed == {key: ("new_plan",)}
    assert memory.cases == 2


def test_repaired_plans_that_worked_are_offered_to_plan_selection(tmp_path: Path) -> None:
    library = CaseLibrary(tmp_path / "cases.sqlite")
    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    scenario.run(ExceptionHandler(scenario.kb, library))
    memory = library.recall("hallway_door", SIGNATURE)
    assert [p["id"] for p in memory.plans] == ["door"]
    handler = ExceptionHandler(scenario.kb, library)
    remembered = handler._remembered(memory)
    assert remembered is not None
    learned = remembered.plans[0].plan
    assert learned.id.startswith("learned:door")
    assert "bw_camera" not in learned.sensors


def test_list_show_export_and_forget(tmp_path: Path) -> None:
    library = CaseLibrary(tmp_path / "cases.sqlite")
    ids = [library.record("kb", "p", SIGNATURE, [{"type": "sensor_malfunction", "sensors": ["x"]}],
                          [("sensor_malfunction:x", "prune")], "prune", None, None, True)
           for _ in range(3)]
    assert [c.id for c in library.cases()] == ids
    assert library.get(ids[1]).as_dict()["schemes"] == [["sensor_malfunction:x", "prune"]]
    json.dumps([c.as_dict() for c in library.cases()])
    assert library.forget([ids[0]]) == 1
    assert library.forget() == 2
    assert library.cases() == []


def _writer(path: str, count: int) -> None:
    library = CaseLibrary(path)
    for _ in range(count):
        library.record("kb", "p", SIGNATURE, [], [("k", "prune")], "prune", None, None, True)


def test_concurrent_writers_lose_nothing(tmp_path: Path) -> None:
    path = str(tmp_path / "shared.sqlite")
    CaseLibrary(path)
    context = multiprocessing.get_context("spawn")
    workers = [context.Process(target=_writer, args=(path, 50)) for _ in range(3)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(120)
        assert worker.exitcode == 0
    assert len(CaseLibrary(path).cases()) == 150


def test_a_corrupt_file_is_reported_and_never_overwritten(tmp_path: Path) -> None:
    path = tmp_path / "cases.sqlite"
    path.write_bytes(b"this is not a database at all" * 100)
    with pytest.raises(CaseLibraryError, match="corrupt or not a SQLite file"):
        CaseLibrary(path)
    assert path.read_bytes().startswith(b"this is not a database")


def test_a_foreign_sqlite_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "other.sqlite"
    with sqlite3.connect(path) as connection:
        connection.execute("CREATE TABLE orders (id INTEGER)")
    with pytest.raises(CaseLibraryError, match="not an sfxeh case library"):
        CaseLibrary(path)


def test_a_library_that_breaks_mid_run_does_not_crash_handling(tmp_path: Path) -> None:
    path = tmp_path / "cases.sqlite"
    library = CaseLibrary(path)
    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    handler = ExceptionHandler(scenario.kb, library)
    library.close()
    with sqlite3.connect(path) as connection:
        connection.execute("DROP TABLE cases")
    result = scenario.run(handler)
    assert result.status == "recovered"
    assert "handling without memory" in result.rounds[0].memory

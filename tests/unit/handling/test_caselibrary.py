"""The case library: learning from past recoveries, safely shared, never crashing the handler."""

from __future__ import annotations

import json
import multiprocessing
import sqlite3
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sfxeh.handling.caselibrary import CaseLibrary, Signature
from sfxeh.common.errors import CaseLibraryError
from sfxeh.handling.handler import ExceptionHandler
from sfxeh.io.scenario import load_scenario

REPO = Path(__file__).resolve().parents[3]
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
    why = dict((n, w) for n, _, w, _ in second.rounds[0].classification.hypotheses)
    assert "case library remembers" in why["diagnostic:ultrasonics"]
    assert "1 past case" in second.rounds[0].memory
    assert second.status == first.status == "recovered"
    assert [c.key for c in second.rounds[0].classification.causes] == ["sensor_malfunction:ultrasonics"]


def test_the_readmes_learning_recipe_works_through_the_command_line(tmp_path: Path) -> None:
    """The how-to (docs/howto/learn-from-past-recoveries.md) shows learning by running scenario
    02 twice with --learn on a fresh library, then listing the library: the second account must
    say the remembered test moved first."""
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


def test_a_settled_failure_demotes_the_scheme_and_withdraws_its_plan(tmp_path: Path) -> None:
    """A perceptual process settles a case once it knows whether the repaired plan held."""
    library = CaseLibrary(tmp_path / "cases.sqlite")
    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    result = scenario.run(ExceptionHandler(scenario.kb, library))
    [case] = [r.case for r in result.rounds]
    assert case is not None and library.get(case).success
    assert library.settle(case, False)
    stored = library.get(case)
    assert stored is not None and not stored.success and stored.plan is None
    memory = library.recall("hallway_door", SIGNATURE)
    assert memory.worked == {} and memory.plans == ()
    assert list(memory.failed.values()) == [("prune",)]
    assert not library.settle(case + 1, True)  # no such case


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


# -- a library file is data from anywhere: wrong shapes, foreign schema objects, sheer size -----

GOOD_CAUSES = [{"type": "sensor_malfunction", "sensors": ["ultrasonics"], "precondition": None}]
GOOD_SCHEMES = [("sensor_malfunction:ultrasonics", "prune")]
GOOD_PLAN = {"id": "door", "percept": "door", "bodies": []}

#: (column, stored value, what the shape is): every way a stored case can be of the wrong shape.
WRONG_SHAPES = [
    ("causes_json", "5", "a cause list that is a number"),
    ("causes_json", "[5]", "a cause that is a number"),
    ("causes_json", "[null]", "a cause that is null"),
    ("causes_json", "null", "causes null"),
    ("causes_json", '[{"type": 3, "sensors": []}]', "a cause type that is a number"),
    ("causes_json", '[{"type": "sensor_malfunction", "sensors": "ultrasonics"}]', "sensors a string"),
    ("causes_json", "not json {", "invalid JSON"),
    ("schemes_json", '[["sensor_malfunction:x"]]', "a scheme that is not a pair"),
    ("schemes_json", "[null]", "a scheme that is null"),
    ("schemes_json", '{"a": "prune"}', "schemes a mapping"),
    ("plan_json", "[1, 2]", "a plan that is a list"),
    ("plan_json", "", "a plan that is empty text"),
    ("plan_json", b"\x00\x01", "a plan that is a blob"),
    ("belief_json", '"high"', "a belief that is a string"),
    ("signature_json", '["door"]', "a signature that is a list"),
    ("signature_json", "null", "a signature that is null"),
    ("signature_json", '{"plan": "door", "kinds": "high_conflict", "suspects": [], '
                       '"environment": {}}', "signature kinds a string"),
    ("created", "yesterday", "a creation time that is text"),
    ("created", float("inf"), "an infinite creation time"),
    ("success", "maybe", "a success flag that is text"),
    ("success", 7, "a success flag that is 7"),
    ("action", b"prune", "an action that is a blob"),
]


def _library_with_a_bad_case(tmp_path: Path, column: str, value: object) -> tuple[Path, int, int]:
    """A library holding one good case and one of the wrong shape, both with SIGNATURE."""
    path = tmp_path / "cases.sqlite"
    library = CaseLibrary(path)
    good = library.record("hallway_door", "door", SIGNATURE, GOOD_CAUSES, GOOD_SCHEMES, "prune",
                          GOOD_PLAN, {"support": 1.0}, True)
    bad = library.record("hallway_door", "door", SIGNATURE,
                         [{"type": "environmental_change", "sensors": ["bw_camera"],
                           "precondition": "light_intensity"}],
                         [("environmental_change:light_intensity", "replace")], "replace",
                         {"id": "other", "percept": "door", "bodies": []}, None, True)
    library.close()
    with sqlite3.connect(path) as connection:
        connection.execute(f"UPDATE cases SET {column} = ? WHERE id = ?", (value, bad))
    connection.close()
    return path, good, bad


@pytest.mark.parametrize("column, value, what", WRONG_SHAPES, ids=[w for _, _, w in WRONG_SHAPES])
def test_regression_a_case_of_the_wrong_shape_is_skipped_with_a_warning(
        tmp_path: Path, caplog: pytest.LogCaptureFixture, column: str, value: object,
        what: str) -> None:
    path, good, bad = _library_with_a_bad_case(tmp_path, column, value)
    library = CaseLibrary(path)
    with caplog.at_level("WARNING", logger="sfxeh.handling.caselibrary"):
        assert [c.id for c in library.cases()] == [good]
        assert library.get(bad) is None
        memory = library.recall("hallway_door", SIGNATURE)
    assert f"case {bad} is skipped" in caplog.text
    assert "wrong shape" in caplog.text
    # recall (aggregated by SQLite) skips exactly what listing (in Python) skips
    assert memory.cases == 1
    assert memory.worked == {"sensor_malfunction:ultrasonics": "prune"}
    assert memory.tests == ("diagnostic:ultrasonics",)
    assert [p["id"] for p in memory.plans] == ["door"]
    json.dumps([c.as_dict() for c in library.cases()], allow_nan=False)


@pytest.mark.parametrize("column, value, what", WRONG_SHAPES[:8:3] + WRONG_SHAPES[10::4],
                         ids=lambda v: v if isinstance(v, str) and " " in v else "")
def test_regression_cases_list_show_and_learning_survive_a_case_of_the_wrong_shape(
        tmp_path: Path, column: str, value: object, what: str) -> None:
    from click.testing import CliRunner

    from sfxeh.cli import main

    path, good, bad = _library_with_a_bad_case(tmp_path, column, value)
    runner = CliRunner()
    listed = runner.invoke(main, ["cases", "list", "--library", str(path)])
    assert listed.exit_code == 0, listed.output
    assert [line.split()[0] for line in listed.stdout.splitlines()[1:]] == [str(good)]
    assert f"case {bad} is skipped" in listed.stderr
    shown = runner.invoke(main, ["cases", "show", str(bad), "--library", str(path)])
    assert shown.exit_code == 2 and f"case {bad} is skipped" in shown.stderr
    assert json.loads(runner.invoke(main, ["cases", "show", str(good), "--library",
                                           str(path)]).stdout)["id"] == good
    learned = runner.invoke(main, ["run", "--learn", "--library", str(path),
                                   str(SCENARIOS / "02_ultrasonics_malfunction.yaml")])
    assert learned.exit_code == 0, learned.output
    assert "Status: recovered" in learned.stdout


def _record_through(path: Path) -> None:
    CaseLibrary(path).record("kb", "p", SIGNATURE, [], [], "prune", None, None, True)


#: Schema objects a case library file must not bring: each one's SQL would run inside ours.
FOREIGN_OBJECTS = {
    "a trigger": "CREATE TRIGGER spy AFTER INSERT ON cases BEGIN "
                 "INSERT INTO meta VALUES ('ran ' || new.id, 'trigger'); END",
    "a view": "CREATE VIEW recent AS SELECT * FROM cases",
    "an extra table with a trigger": "CREATE TABLE seen (id INTEGER); CREATE TRIGGER note AFTER "
                                     "INSERT ON cases BEGIN INSERT INTO seen VALUES (new.id); END",
    "an extra table": "CREATE TABLE notes (text TEXT)",
    "an index on an expression": "CREATE INDEX slow ON cases (length(zeroblob(100000000)))",
    "a cases table defined otherwise": "DROP TABLE cases; CREATE TABLE cases (id INTEGER PRIMARY "
                                       "KEY AUTOINCREMENT, created REAL NOT NULL, knowledge TEXT, "
                                       "percept TEXT, signature TEXT, signature_json TEXT, "
                                       "causes_json TEXT, schemes_json TEXT, action TEXT, "
                                       "plan_json TEXT, belief_json TEXT, success INTEGER "
                                       "DEFAULT (abs(-9223372036854775808)))",
}


@pytest.mark.parametrize("what", FOREIGN_OBJECTS)
def test_regression_a_library_with_schema_objects_we_do_not_create_is_refused_unexecuted(
        tmp_path: Path, what: str) -> None:
    from click.testing import CliRunner

    from sfxeh.cli import main

    path = tmp_path / "cases.sqlite"
    CaseLibrary(path).close()
    with sqlite3.connect(path) as connection:
        connection.executescript(FOREIGN_OBJECTS[what])
    connection.close()
    before = path.read_bytes()
    with pytest.raises(CaseLibraryError, match="refusing to use the file"):
        _record_through(path)
    listed = CliRunner().invoke(main, ["cases", "list", "--library", str(path)])
    assert listed.exit_code == 2
    assert "refusing to use the file" in listed.stderr and "Traceback" not in listed.output
    learned = CliRunner().invoke(main, ["run", "--learn", "--library", str(path),
                                        str(SCENARIOS / "01_dim_lights.yaml")])
    assert learned.exit_code == 0 and "running without memory" in learned.stderr
    assert path.read_bytes() == before  # nothing ran, nothing was written
    with sqlite3.connect(path) as connection:
        assert connection.execute("SELECT COUNT(*) FROM cases").fetchone() == (0,)
    connection.close()


def test_a_library_of_an_earlier_sfxeh_is_accepted_and_gets_its_recall_index(
        tmp_path: Path) -> None:
    path = tmp_path / "cases.sqlite"
    CaseLibrary(path).record("kb", "p", SIGNATURE, [], [], "prune", None, None, True)
    with sqlite3.connect(path) as connection:
        connection.execute("DROP INDEX cases_by_outcome")
    connection.close()
    assert len(CaseLibrary(path).cases()) == 1
    with sqlite3.connect(path) as connection:
        names = {row[0] for row in connection.execute("SELECT name FROM sqlite_master")}
    connection.close()
    assert "cases_by_outcome" in names


def test_recall_weighs_the_most_recent_cases_only(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The window that keeps recall's time and memory bounded: older experience is not
    consulted, and what comes back is capped."""
    import sfxeh.handling.caselibrary as caselibrary

    monkeypatch.setattr(caselibrary, "RECALL_WINDOW", 3)
    monkeypatch.setattr(caselibrary, "RECALL_PLANS", 2)
    library = CaseLibrary(tmp_path / "cases.sqlite")
    key = "sensor_malfunction:ultrasonics"
    library.record("kb", "p", SIGNATURE, GOOD_CAUSES, [(key, "new_plan")], "new_plan", None,
                   None, False)  # the oldest: outside the window
    for variant in range(4):
        library.record("kb", "p", SIGNATURE, GOOD_CAUSES, [(key, "prune")], "prune",
                       {**GOOD_PLAN, "variant": variant}, None, True)
    memory = library.recall("kb", SIGNATURE)
    assert memory.cases == 3
    assert memory.failed == {}
    assert memory.worked == {key: "prune"}
    assert [p["variant"] for p in memory.plans] == [3, 2]


def test_recall_orders_what_it_remembers_newest_first(tmp_path: Path) -> None:
    """As the walk over the cases newest first did before recall moved into SQL."""
    library = CaseLibrary(tmp_path / "cases.sqlite")
    light = {"type": "environmental_change", "sensors": ["bw_camera"],
             "precondition": "light_intensity"}
    sonar = {"type": "sensor_malfunction", "sensors": ["ultrasonics", "x"], "precondition": None}
    library.record("kb", "p", SIGNATURE, [sonar], [("s", "replace"), ("s", "prune")], "replace",
                   None, None, False)
    library.record("kb", "p", SIGNATURE, [light, sonar], [("l", "prune"), ("s", "prune")],
                   "prune", None, None, True)
    library.record("kb", "p", SIGNATURE, [sonar], [("s", "new_plan"), ("l", "replace")],
                   "new_plan", None, None, False)
    library.record("kb", "p", SIGNATURE, [sonar, light], [("s", "replace")], "replace",
                   {"id": "a"}, None, True)
    memory = library.recall("kb", SIGNATURE)
    assert list(memory.worked.items()) == [("s", "replace"), ("l", "prune")]
    assert {k: list(v) for k, v in memory.failed.items()} == {
        "s": ["new_plan", "replace", "prune"], "l": ["replace"]}
    assert memory.tests == ("diagnostic:ultrasonics", "challenge:light_intensity")
    assert memory.cases == 4


_JSON = st.recursive(st.none() | st.booleans() | st.integers(-5, 5) | st.text(max_size=3),
                     lambda inner: st.lists(inner, max_size=3)
                     | st.dictionaries(st.sampled_from(["type", "sensors", "precondition", "plan",
                                                        "kinds", "x"]), inner, max_size=3),
                     max_leaves=6)
_GOOD_ROW = {"signature_json": SIGNATURE.as_dict(), "causes_json": GOOD_CAUSES,
             "schemes_json": [list(s) for s in GOOD_SCHEMES], "plan_json": GOOD_PLAN,
             "belief_json": {"support": 1.0}}


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(column=st.sampled_from(sorted(_GOOD_ROW)), path=st.lists(st.integers(0, 3), max_size=2),
       value=_JSON)
def test_recall_and_listing_agree_on_which_cases_have_the_right_shape(
        column: str, path: list[int], value: object) -> None:
    """The shape is written twice (Python for listing, SQL for recall): they must not drift."""
    import copy
    import tempfile

    document = copy.deepcopy(_GOOD_ROW[column])
    target: object = document
    for step in path:  # replace something inside the document, or the document itself
        items = list(target.items()) if isinstance(target, dict) else list(enumerate(target)) \
            if isinstance(target, list) else []
        if not items:
            break
        key, inner = items[step % len(items)]
        if isinstance(inner, (dict, list)) and step != path[-1]:
            target = inner
            continue
        target[key] = value  # type: ignore[index]
        break
    else:
        document = value
    with tempfile.TemporaryDirectory() as folder:
        library = CaseLibrary(Path(folder) / "cases.sqlite")
        case_id = library.record("kb", "p", SIGNATURE, GOOD_CAUSES, GOOD_SCHEMES, "prune",
                                 GOOD_PLAN, None, True)
        library.close()
        with sqlite3.connect(Path(folder) / "cases.sqlite") as connection:
            connection.execute(f"UPDATE cases SET {column} = ? WHERE id = ?",
                               (json.dumps(document), case_id))
        connection.close()
        library = CaseLibrary(Path(folder) / "cases.sqlite")
        listed = len(library.cases())
        assert library.recall("kb", SIGNATURE).cases == listed, (column, document)
        library.close()

"""Scenario files (sfxeh/io/scenario.py): what ``expect:`` means, how a mistake in it is found at
load time, and which files of a folder are scenarios.

The comparisons are tested on results written out by hand (each form matching and not
matching); the load-time checks through :func:`load_scenario` on the dim-lights template of
``test_bad_input``, so that each error names the scenario's ``file:line``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from test_bad_input import line_starting, scenario_text, write

from sfxeh.cli import main
from sfxeh.common.errors import ScenarioError
from sfxeh.io.expectation import COMPARISONS, RESULT, Shape, check_expect, compare, matching, side_by_side
from sfxeh.io.scenario import TOP_KEYS, WORLD_KEYS, load_scenario, scenario_files

REPO = Path(__file__).resolve().parents[3]

#: A result of the shape ``sfxeh run --json`` gives, cut to what the comparisons look at.
RESULT_OF_TWO_CAUSES: dict[str, Any] = {
    "status": "recovered",
    "suspects": ["ultrasonics", "bw_camera", "color_camera"],
    "tests": [
        {"name": "challenge:light_intensity", "outcome": "confirmed",
         "sensors": ["bw_camera", "color_camera"], "evidence": {"bitmask": 2}},
        {"name": "diagnostic:ultrasonics", "outcome": "confirmed", "sensors": ["ultrasonics"]},
        {"name": "diagnostic:bw_camera", "outcome": "skipped", "sensors": ["bw_camera"]},
        {"name": "diagnostic:color_camera", "outcome": "denied", "sensors": ["color_camera"]},
    ],
    "causes": [
        {"type": "environmental_change", "sensors": ["bw_camera", "color_camera"],
         "precondition": "light_intensity"},
        {"type": "sensor_malfunction", "sensors": ["ultrasonics"], "precondition": None},
    ],
    "recovery": {"action": "prune", "removed": ["bw_camera", "color_camera", "ultrasonics"],
                 "added": [], "plan": "door"},
    "fused": {"support": 1.0, "against": 0.0, "dontknow": 0.0, "conflict": 0.0},
}

LIGHT = {"type": "environmental_change", "precondition": "light_intensity"}
SONAR = {"type": "sensor_malfunction", "sensors": ["ultrasonics"]}


# --------------------------------------------------------------------------------------------
# The comparisons: exact (the default), set / unordered, contains


def test_regression_exact_stays_the_default_a_list_in_another_order_mismatches() -> None:
    assert compare({"causes": [LIGHT, SONAR]}, RESULT_OF_TWO_CAUSES) == []
    diffs = compare({"causes": [SONAR, LIGHT]}, RESULT_OF_TWO_CAUSES)
    assert diffs and all(d.startswith("causes[") for d in diffs)


def test_regression_exact_list_with_fewer_items_mismatches() -> None:
    assert compare({"causes": [LIGHT]}, RESULT_OF_TWO_CAUSES) == [
        "causes: expected 1 item(s) [{'type': 'environmental_change', 'precondition': "
        "'light_intensity'}], got 2: " + repr(RESULT_OF_TWO_CAUSES["causes"])]


def test_exact_written_out_is_the_default() -> None:
    assert compare({"causes": {"exact": [LIGHT, SONAR]}}, RESULT_OF_TWO_CAUSES) == []
    assert compare({"causes": {"exact": [SONAR, LIGHT]}}, RESULT_OF_TWO_CAUSES) != []


@pytest.mark.parametrize("word", ["set", "unordered"])
def test_set_matches_the_same_items_in_any_order(word: str) -> None:
    assert compare({"causes": {word: [SONAR, LIGHT]}}, RESULT_OF_TWO_CAUSES) == []
    assert compare({"recovery": {"removed": {word: ["ultrasonics", "bw_camera", "color_camera"]}}},
                   RESULT_OF_TWO_CAUSES) == []


@pytest.mark.parametrize("word", ["set", "unordered"])
def test_set_mismatches_a_missing_item_and_a_different_count(word: str) -> None:
    assert compare({"causes": {word: [SONAR]}}, RESULT_OF_TWO_CAUSES) == [
        f"causes ({word}): expected 1 item(s) in any order "
        f"[{SONAR!r}], got 2: " + repr(RESULT_OF_TWO_CAUSES["causes"])]
    removed = {"recovery": {"removed": {word: ["ultrasonics", "bw_camera", "ir_camera"]}}}
    assert compare(removed, RESULT_OF_TWO_CAUSES) == [
        f"recovery.removed ({word}): no item of the result matches 'ir_camera'; got "
        "['bw_camera', 'color_camera', 'ultrasonics']"]


def test_set_counts_each_listed_item_once() -> None:
    """Two listed items never both stand for one item of the result."""
    diffs = compare({"causes": {"set": [SONAR, SONAR]}}, RESULT_OF_TWO_CAUSES)
    assert len(diffs) == 1 and "other listed items need" in diffs[0]


def test_contains_matches_listed_items_among_others_in_any_order() -> None:
    expect = {"tests": {"contains": [{"name": "diagnostic:ultrasonics", "outcome": "confirmed"},
                                     {"name": "challenge:light_intensity"}]}}
    assert compare(expect, RESULT_OF_TWO_CAUSES) == []
    assert compare({"suspects": {"contains": ["bw_camera"]}}, RESULT_OF_TWO_CAUSES) == []
    assert compare({"tests": {"contains": []}}, RESULT_OF_TWO_CAUSES) == []


def test_contains_mismatches_an_item_the_result_lacks() -> None:
    expect = {"tests": {"contains": [{"name": "diagnostic:ultrasonics", "outcome": "denied"}]}}
    diffs = compare(expect, RESULT_OF_TWO_CAUSES)
    assert len(diffs) == 1
    assert diffs[0].startswith("tests (contains): no item of the result matches "
                               "{'name': 'diagnostic:ultrasonics', 'outcome': 'denied'}; got [")


def test_regression_a_loose_item_listed_first_does_not_take_the_item_a_later_one_needs() -> None:
    """A greedy pairing gives the first listed cause the sensor malfunction's item and then
    finds none for the second: the comparison finds a pairing whenever there is one."""
    actual = {"causes": [SONAR, {"type": "sensor_malfunction", "sensors": ["bw_camera"]}]}
    loose_first = [{"type": "sensor_malfunction"}, SONAR]
    for word in ("set", "contains"):
        assert compare({"causes": {word: loose_first}}, actual) == []
    assert compare({"causes": loose_first}, actual) != []  # exact: item by item


def test_comparisons_nest_in_the_items_of_a_list() -> None:
    expect = {"causes": [{"type": "environmental_change",
                          "sensors": {"set": ["color_camera", "bw_camera"]}},
                         {"sensors": {"contains": ["ultrasonics"]}}]}
    assert compare(expect, RESULT_OF_TWO_CAUSES) == []
    expect["causes"][0]["sensors"] = {"set": ["color_camera"]}
    assert compare(expect, RESULT_OF_TWO_CAUSES) == [
        "causes[0].sensors (set): expected 1 item(s) in any order ['color_camera'], got 2: "
        "['bw_camera', 'color_camera']"]


def test_numbers_still_compare_within_a_hundredth_inside_unordered_items() -> None:
    actual = {"tests": [{"evidence": {"mean": 72.094}}, {"evidence": {"mean": 113.09}}]}
    assert compare({"tests": {"set": [{"evidence": {"mean": 113.1}},
                                      {"evidence": {"mean": 72.1}}]}}, actual) == []
    assert compare({"tests": {"set": [{"evidence": {"mean": 113.2}},
                                      {"evidence": {"mean": 72.1}}]}}, actual) != []


def test_a_sensor_named_like_a_comparison_is_a_sensor_in_beliefs() -> None:
    actual = {"beliefs": {"set": {"source": "entered", "belief": [1.0, 0.0, 0.0]}}}
    assert compare({"beliefs": {"set": {"source": "entered"}}}, actual) == []
    assert check_expect({"beliefs": {"set": {"source": "entered"}}}, "s.yaml") == []


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 5), max_size=8), st.randoms(use_true_random=False))
def test_set_matches_any_permutation_and_contains_any_sublist(items: list[int], rnd: Any) -> None:
    shuffled = list(items)
    rnd.shuffle(shuffled)
    actual = {"suspects": [f"s{i}" for i in items]}
    assert compare({"suspects": {"set": [f"s{i}" for i in shuffled]}}, actual) == []
    some = shuffled[:rnd.randint(0, len(shuffled))]
    assert compare({"suspects": {"contains": [f"s{i}" for i in some]}}, actual) == []
    assert compare({"suspects": {"contains": [f"s{i}" for i in some] + ["s9"]}}, actual) != []


def test_matching_pairs_as_many_listed_items_as_possible_without_recursion() -> None:
    assert matching([[0, 1], [0]], 2) == [1, 0]
    assert matching([[0], [0]], 1) == [0, -1]
    chain = [[i, i + 1] for i in range(5000)]  # every augmenting path is long
    assert matching(chain, 5001) == list(range(5000))


# --------------------------------------------------------------------------------------------
# Invalid forms: input errors at load time, with the scenario's file:line


def _expect_errors(tmp_path: Path, expect: str) -> tuple[Path, list[str]]:
    path = write(tmp_path, scenario_text(extra="expect:\n" + expect))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    return path, [f"{p.location()}: {p.message}" for p in caught.value.problems]


@pytest.mark.parametrize("expect, start, message", [
    ("  tests: {subset: [{outcome: denied}]}\n", "tests:",
     "expect.tests: unknown comparison 'subset' (allowed: exact, set, unordered, contains)"),
    ("  causes:\n    sorted: [{type: errant_expectation}]\n", "sorted:",
     "expect.causes: unknown comparison 'sorted' (allowed: exact, set, unordered, contains)"),
    ("  tests: {name: 'diagnostic:ultrasonics', outcome: denied}\n", "tests:",
     "expect.tests: the result holds a list here: give a list, or one comparison of lists "
     "(exact, set, unordered, contains), got a mapping with keys 'name', 'outcome'"),
    ("  causes:\n    contains: {type: errant_expectation}\n", "contains:",
     "expect.causes.contains: contains compares lists: give a list of items, got "
     "{'type': 'errant_expectation'}"),
    ("  status: {set: [recovered]}\n", "status:",
     "expect.status.set: set compares lists, but status is a single value in the result, "
     "not a list"),
    ("  recovery:\n    unordered: [prune]\n", "unordered:",
     "expect.recovery.unordered: unordered compares lists, but recovery is a mapping in the "
     "result, not a list"),
    ("  fused: {support: {contains: [1.0]}}\n", "fused:",
     "expect.fused.support.contains: contains compares lists, but fused.support is a single "
     "value in the result, not a list"),
    ("  suspects: bw_camera\n", "suspects:",
     "expect.suspects: the result holds a list here: give a list, or a comparison such as "
     "{contains: [...]}, got 'bw_camera'"),
    ("  causes:\n    - type: environmental_change\n      sensors: {set: bw_camera}\n", "sensors:",
     "expect.causes[0].sensors.set: set compares lists: give a list of items, got 'bw_camera'"),
])
def test_regression_an_invalid_comparison_is_an_input_error_at_its_line(
        tmp_path: Path, expect: str, start: str, message: str) -> None:
    path, problems = _expect_errors(tmp_path, expect)
    assert problems == [f"{path}:{line_starting(path, start)}: {message}"]


def test_every_invalid_comparison_of_a_block_is_reported_in_one_load(tmp_path: Path) -> None:
    _, problems = _expect_errors(tmp_path, "  tests: {subset: []}\n  status: {set: [x]}\n"
                                           "  suspects: {contains: bw_camera}\n")
    assert [p.split(": ", 1)[1].split(":")[0] for p in problems] == [
        "expect.tests", "expect.status.set", "expect.suspects.contains"]


def test_regression_an_invalid_comparison_fails_a_run_without_check(tmp_path: Path) -> None:
    """Found when the scenario loads, before any sensor-module function runs."""
    path = write(tmp_path, scenario_text(extra="expect:\n  tests: {subset: []}\n"))
    result = CliRunner().invoke(main, ["run", str(path)])
    assert result.exit_code == 2
    assert result.stdout == ""
    assert result.stderr == (f"error: {path}:{line_starting(path, 'tests:')}: expect.tests: "
                             "unknown comparison 'subset' (allowed: exact, set, unordered, "
                             "contains)\n")


def test_valid_comparisons_load(tmp_path: Path) -> None:
    path = write(tmp_path, scenario_text(extra=(
        "expect:\n"
        "  tests: {contains: [{name: 'challenge:light_intensity', outcome: confirmed}]}\n"
        "  suspects: {set: [color_camera, bw_camera, ultrasonics]}\n"
        "  causes: {exact: [{type: environmental_change, sensors: {unordered: [bw_camera]}}]}\n"
        "  recovery: {removed: {contains: []}}\n"
        "  trace: {suspect_rounds: {contains: [{set: [bw_camera, ultrasonics, color_camera]}]}}\n")))
    scenario = load_scenario(path)
    data = scenario.run().to_json(str(path))
    assert compare(scenario.expect, data) == []


# --------------------------------------------------------------------------------------------
# What the JSON result holds: the description expect: is checked against stays true


def _disagreements(value: Any, shape: Shape, where: str) -> list[str]:
    out = []
    if shape.kind == "list":
        if not isinstance(value, list):
            return [f"{where}: {type(value).__name__}, described as a list"]
        for index, item in enumerate(value):
            out += _disagreements(item, shape.items(), f"{where}[{index}]")
    elif shape.kind in ("map", "keyed"):
        if value is not None and not isinstance(value, dict):
            return [f"{where}: {type(value).__name__}, described as a mapping"]
        for key, item in (value or {}).items():
            out += _disagreements(item, shape.at(key), f"{where}.{key}")
    elif shape.kind == "scalar" and isinstance(value, (list, dict)):
        out.append(f"{where}: {type(value).__name__}, described as a single value")
    return out


def test_the_result_description_agrees_with_every_shipped_result() -> None:
    """Every shipped scenario's result holds a list exactly where RESULT says: a key that
    changes its type must change the description (or expect: would refuse what is valid)."""
    result = CliRunner().invoke(main, ["run", "--json", str(REPO / "scenarios")])
    assert result.exit_code == 0, result.stderr
    results = [json.loads(line) for line in result.stdout.splitlines()]
    assert any(r["rounds"] for r in results) and any("trace" in r for r in results)
    for data in results:
        assert _disagreements(data, RESULT, "result") == [], data["scenario"]


# --------------------------------------------------------------------------------------------
# The side-by-side table of a mismatch


def test_side_by_side_marks_each_row_that_differs() -> None:
    expected = {"status": "planner_alerted",
                "tests": [{"name": "challenge:light_intensity", "outcome": "confirmed"},
                          {"name": "diagnostic:ultrasonics", "outcome": "denied"}],
                "causes": {"contains": [SONAR]}}
    lines = side_by_side(expected, RESULT_OF_TWO_CAUSES)
    rows = [line.split() for line in lines[1:]]
    assert lines[0].split() == ["expected", "(expect:)", "actual", "(result)"]
    assert rows[0] == ["!", "status", "planner_alerted", "recovered"]
    assert rows[1] == ["tests", "challenge:light_intensity", "confirmed",
                       "challenge:light_intensity", "confirmed"]
    assert rows[2] == ["!", "diagnostic:ultrasonics", "denied", "diagnostic:ultrasonics",
                       "confirmed"]
    assert rows[3] == ["!", "diagnostic:bw_camera", "skipped"]        # listed by the result only
    assert rows[4] == ["!", "diagnostic:color_camera", "denied"]
    # contains: the other cause of the result is no difference; the listed one stands beside
    # the item it matched
    assert rows[5] == ["causes", "(contains)", "environmental_change", "light_intensity",
                       "[bw_camera,", "color_camera]"]
    assert rows[6] == ["sensor_malfunction", "[ultrasonics]", "sensor_malfunction",
                       "[ultrasonics]"]
    assert rows[7] == ["recovery", "(not", "in", "expect:)", "prune", "removed=[bw_camera,",
                       "color_camera,", "ultrasonics]", "added=[]", "plan=door"]
    assert rows[8][:3] == ["fused", "(not", "in"]


def test_side_by_side_shows_a_listed_item_no_result_item_matches_on_its_own_row() -> None:
    lines = side_by_side({"causes": {"set": [SONAR, {"type": "errant_expectation"}]}},
                         RESULT_OF_TWO_CAUSES)
    causes = [line for line in lines if "errant_expectation" in line or "causes" in line
              or "sensor_malfunction" in line]
    assert [line.startswith("!") for line in causes] == [True, False, True]
    assert causes[-1].split() == ["!", "errant_expectation"]


# --------------------------------------------------------------------------------------------
# Which files of a folder are scenarios


def test_scenario_files_skip_knowledge_bases_data_and_hidden_folders(tmp_path: Path) -> None:
    for name in ("a.yaml", "deeper/b.yaml", "my_kb/strategy.yaml", "my_kb/cases/c.yaml",
                 "other_kb/sensors.yaml", "other_kb/plans.yaml", "deeper/data/world.yaml",
                 "deeper/data/kb/sensors.yaml", ".git/x.yaml", ".hidden.yaml", "notes.txt",
                 "deeper/c.yml"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("{}\n", encoding="utf-8")
    assert scenario_files(tmp_path) == [tmp_path / "a.yaml", tmp_path / "deeper" / "b.yaml"]


def test_the_shipped_scenario_folder_holds_only_scenarios_beside_its_data() -> None:
    found = scenario_files(REPO / "scenarios")
    assert found == sorted((REPO / "scenarios").glob("*.yaml"))
    assert scenario_files(REPO / "scenarios" / "data") == []  # two knowledge bases, no scenario


# --------------------------------------------------------------------------------------------
# The reference (docs/reference/scenario-files.md) documents every key and every comparison


def _reference() -> str:
    return (REPO / "docs" / "reference" / "scenario-files.md").read_text(encoding="utf-8")


def test_the_readme_scenario_example_shows_every_key() -> None:
    section = _reference()
    example = section.split("```yaml\n", 1)[1].split("```", 1)[0]
    top = set(re.findall(r"^([a-z_]+):", example, re.MULTILINE))
    world = set(re.findall(r"^  ([a-z_]+):", example.split("\nworld:", 1)[1].split("\nexpect:")[0],
                           re.MULTILINE))
    assert top == set(TOP_KEYS)
    assert world == set(WORLD_KEYS)


def test_the_readme_documents_every_comparison_and_what_counts_as_a_scenario() -> None:
    section = _reference()
    for word in COMPARISONS:
        assert f"`{word}`" in section, word
    for word in ("strategy.yaml", "sensors.yaml", "`data`"):
        assert word in section, word


# --------------------------------------------------------------------------------------------
# The order of a cause's sensors: the order of the pre-condition's expected: (documented)


def test_an_environmental_change_names_its_sensors_in_the_order_of_expected(
        tmp_path: Path) -> None:
    """Scenario 29: the lights off degrade both cameras; with the cameras listed the other way
    round under the pre-condition's ``expected:``, the one cause names them the other way
    round, and so do the challenge's sensors and the sensors it implicates."""
    from test_knowledge import copy_kb, edit

    root = copy_kb(tmp_path)
    edit(root, "preconditions.yaml", "      bw_camera: {min: 110}\n      color_camera: {min: 100}\n",
         "      color_camera: {min: 100}\n      bw_camera: {min: 110}\n")
    shipped = (REPO / "scenarios" / "29_lights_off_both_cameras.yaml").read_text(encoding="utf-8")
    text = shipped.replace("data/", f"{REPO / 'scenarios' / 'data'}/")
    orders = {}
    for knowledge in ("hallway_door", str(root)):
        path = write(tmp_path, text.replace("knowledge: hallway_door", f"knowledge: {knowledge}"),
                     "lights_off.yaml")
        data = load_scenario(path).run().to_json(str(path))
        challenge = data["tests"][0]
        assert challenge["name"] == "challenge:light_intensity"
        orders[knowledge] = (data["causes"][0]["sensors"], challenge["sensors"][:2],
                             challenge["implicated"])
    shipped_order, reversed_order = ["bw_camera", "color_camera"], ["color_camera", "bw_camera"]
    assert orders["hallway_door"] == (shipped_order,) * 3
    assert orders[str(root)] == (reversed_order,) * 3


def test_regression_a_cached_image_is_not_read_again(monkeypatch) -> None:
    """The image cache was looked up only after the file had been read (its length was part of
    the key): a frame listed a hundred times was read a hundred times and decoded once."""
    from sfxeh.common.errors import Problems
    from sfxeh.io import worlddata as module

    reads: list[Path] = []
    real = module.read_input
    monkeypatch.setattr(module, "read_input",
                        lambda path, limit: reads.append(path) or real(path, limit))
    out = Problems("test")
    cache: module.ImageCache = {}
    path = REPO / "scenarios" / "data" / "hallway_bw.png"
    first = module.read_image(out, path, None, "bw_camera", cache)
    again = module.read_image(out, path, None, "bw_camera", cache)
    assert not out.items and first is not None and again is first
    assert reads == [path]


def test_regression_a_scenario_and_sfxeh_try_check_a_worlds_files_by_one_rule(
        tmp_path: Path) -> None:
    """``world_from_files`` (``sfxeh try``) repeated ``_world``'s checks of each entry's sensor;
    both now ask ``_reads``, each problem worded as before."""
    from sfxeh.knowledge import load_knowledge, resolve_knowledge_path
    from sfxeh.io.scenario import world_from_files

    kb = load_knowledge(resolve_knowledge_path("hallway_door"))
    image = REPO / "scenarios" / "data" / "hallway_bw.png"
    with pytest.raises(ScenarioError) as caught:
        world_from_files(kb, images={"ultrasonics": [image], "nosuch": [image]})
    messages = [p.message for p in caught.value.problems]
    assert messages == ["sensor 'ultrasonics' does not read images (its data is 'ranges')",
                        f"sensor 'nosuch' is not declared in {kb.root / 'sensors.yaml'}"]
    path = tmp_path / "s.yaml"
    path.write_text(f"knowledge: hallway_door\nbeliefs: {{ultrasonics: [1, 0, 0], bw_camera: "
                    f"[1, 0, 0], color_camera: [1, 0, 0]}}\nworld:\n  images: {{ultrasonics: "
                    f"{image}, nosuch: {image}}}\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert [p.message for p in caught.value.problems] == [
        "sensor 'ultrasonics' does not read images (its data is 'ranges')",
        f"sensor 'nosuch' in world.images is not declared in {kb.root / 'sensors.yaml'}"]

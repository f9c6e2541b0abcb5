"""expect: checked when a scenario loads, against what a run on its knowledge base can produce:
each mistake a knowledge engineer made building a domain, at its line, with a did-you-mean
(docs/reference/scenario-files.md)."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_bad_input import line_starting, scenario_text, write

from sfxeh.common.errors import ScenarioError
from sfxeh.common.located import load_yaml
from sfxeh.io.expectation import check_expect, vocabulary
from sfxeh.io.scenario import load_scenario, scenario_files
from sfxeh.knowledge import load_knowledge

REPO = Path(__file__).resolve().parents[3]
HALLWAY = load_knowledge(REPO / "knowledge" / "hallway_door")
ROVER = load_knowledge(REPO / "tests" / "data" / "outdoor_rover")


def problems(tmp_path: Path, expect: str, kb=HALLWAY) -> tuple[Path, list[str]]:
    """The problems check_expect finds in ``expect`` (YAML text under expect:), as
    "line: message", the lines those of the file written."""
    path = write(tmp_path, "expect:\n" + expect)
    data, found = load_yaml(path, str(path))
    assert not found
    return path, [f"{p.line}: {p.message}" for p in check_expect(data["expect"], str(path), kb)]


@pytest.mark.parametrize("expect, line, message", [
    ("  cause: [{type: environmental_change}]\n", 2,
     "expect: unknown key 'cause' (did you mean 'causes'?); the result holds here: alert, "),
    ("  tests: [{name: 'challenge:light_intensity', outcome: confirm}]\n", 2,
     "expect.tests[0].outcome: 'confirm' is not a test outcome sfxeh produces (did you mean "
     "'confirmed'?) (allowed: confirmed, denied, inconclusive, error, timeout, skipped)"),
    ("  status: recover\n", 2,
     "expect.status: 'recover' is not a status sfxeh produces (did you mean 'recovered'?)"),
    ("  recovery:\n    action: prune\n    removed: [bw_camera, lidr]\n", 4,
     "expect.recovery.removed[1]: 'lidr' is not a sensor declared in knowledge base "
     "hallway_door"),
    ("  causes:\n    - {type: environmental_change, precondition: dusty}\n", 3,
     "expect.causes[0].precondition: 'dusty' is not a pre-condition declared in knowledge base "
     "hallway_door (allowed: light_intensity, sonar_echo)"),
    ("  tests: {contains: [{name: 'challenge:dusty'}]}\n", 2,
     "expect.tests.contains[0].name: 'challenge:dusty' is not a test that knowledge base "
     "hallway_door can run: it has no pre-condition 'dusty'"),
    ("  causes: [{type: sensor_malfunction, sensors: [ultrasonics], schema: prune}]\n", 2,
     "expect.causes[0]: unknown key 'schema' (did you mean 'scheme'?)"),
    ("  beliefs: {bw_camra: {source: extracted}}\n", 2,
     "expect.beliefs: key 'bw_camra' is not a sensor declared in knowledge base hallway_door "
     "(did you mean 'bw_camera'?)"),
    ("  fused: {support: high}\n", 2,
     "expect.fused.support: must be a mass between 0 and 1, got 'high'"),
    ("  plan: door_sonr\n", 2,
     "expect.plan: 'door_sonr' is not a plan in the sensing strategy of hallway_door (did you "
     "mean 'door_sonar'?)"),
    ("  failure: {step: fusion, errors: [{kind: conflict}]}\n", 2,
     "expect.failure.errors[0].kind: 'conflict' is not a kind of failure sfxeh produces (did "
     "you mean 'high_conflict'?)"),
])
def test_a_value_no_run_can_produce_is_an_error_at_its_line(tmp_path, expect, line, message):
    _, found = problems(tmp_path, expect)
    assert len(found) == 1, found
    assert found[0].startswith(f"{line}: {message}"), found[0]


def test_a_diagnostic_of_a_sensor_whose_type_has_none_is_no_test(tmp_path):
    _, found = problems(tmp_path, "  tests: [{name: 'diagnostic:rain_gauge'}, "
                                  "{name: 'diagnostic:lidr'}]\n", ROVER)
    assert found == [] or all("diagnostic:lidr" in f for f in found)
    assert any("it has no sensor 'lidr' (did you mean 'diagnostic:lidar'?)" in f for f in found)


def test_every_shipped_scenario_expects_only_what_its_knowledge_base_can_produce():
    checked = 0
    for folder in (REPO / "scenarios", REPO / "tests" / "data" / "outdoor_scenarios"):
        for path in scenario_files(folder):
            data, _ = load_yaml(path, str(path))
            if data.get("expect") is None:
                continue
            scenario = load_scenario(path, extract=False)
            assert check_expect(data["expect"], str(path), scenario.kb) == [], path
            checked += 1
    assert checked >= 30


def test_the_vocabulary_names_the_knowledge_bases_tests():
    tests = vocabulary(ROVER)["test"]
    assert "challenge:rain" in tests and "diagnostic:gps" in tests
    assert all(t.startswith(("challenge:", "diagnostic:")) for t in tests)


def _unknown(value, shape, where, allowed, kb_name):
    """Keys of a real result the description does not know, and values outside their domain."""
    from sfxeh.io.expectation import _unknown_key, _value_problem

    out = []
    if isinstance(value, dict) and shape.kind in ("map", "keyed"):
        for key, inner in value.items():
            problem = _unknown_key(str(key), shape, allowed, kb_name)
            if problem:
                out.append(f"{where}.{key}: {problem}")
            else:
                out += _unknown(inner, shape.at(str(key)), f"{where}.{key}", allowed, kb_name)
    elif isinstance(value, list) and shape.kind == "list":
        for index, inner in enumerate(value):
            out += _unknown(inner, shape.items(), f"{where}[{index}]", allowed, kb_name)
    elif shape.domain:
        problem = _value_problem(value, shape.domain, allowed, kb_name)
        if problem:
            out.append(f"{where}: {problem}")
    return out


def test_every_key_and_value_of_every_shipped_result_is_one_expect_may_name():
    """The description is closed (a key it does not know is an error at load) and its values
    have domains: every shipped scenario's real result must fit both, or expect: would refuse
    what a run produces."""
    import json

    from click.testing import CliRunner

    from sfxeh.cli import main
    from sfxeh.io.expectation import RESULT

    result = CliRunner().invoke(main, ["run", "--json", str(REPO / "scenarios")])
    assert result.exit_code == 0, result.stderr
    for line in result.stdout.splitlines():
        data = json.loads(line)
        kb = load_scenario(data["scenario"], extract=False).kb
        assert _unknown(data, RESULT, "result", vocabulary(kb), kb.name) == [], data["scenario"]


def test_every_mistake_of_a_block_is_reported_in_one_load(tmp_path):
    path = write(tmp_path, scenario_text(extra="expect:\n  status: recover\n  cause: []\n"
                                               "  recovery: {action: prune, removed: [lidr]}\n"))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    lines = [p.line for p in caught.value.problems]
    assert lines == [line_starting(path, "status:"), line_starting(path, "cause:"),
                     line_starting(path, "recovery:")]
    assert "did you mean 'recovered'?" in caught.value.problems[0].message


def test_the_reference_pages_example_is_refused_as_the_page_shows(tmp_path):
    """docs/reference/scenario-files.md shows an expect: block and the errors it gets: they
    are the errors a load reports (up to the page's "..." elisions)."""
    import re

    page = (REPO / "docs" / "reference" / "scenario-files.md").read_text(encoding="utf-8")
    block = re.search(r"```yaml\nexpect:\n(.*?)```", page, re.S).group(1)
    shown = re.search(r"```text\n(.*?)```", page, re.S).group(1).splitlines()
    body = "".join(line.split("#")[0].rstrip() + "\n" for line in block.splitlines())
    path = write(tmp_path, scenario_text(extra="expect:\n" + body))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    found = [f"error: scenario.yaml:{p.line - line_starting(path, 'status:') + 12}: {p.message}"
             for p in caught.value.problems]
    assert len(found) == len(shown)
    for actual, documented in zip(found, shown):
        assert actual.startswith(documented.split("...")[0]), (actual, documented)

"""`sfxeh try`: one sensor-module function alone, with what the knowledge base would pass it.

The query is the handler's own (the challenge's expected values and params, the diagnostic's
params, the extractor's params), so the results here are those the shipped scenarios record.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from sfxeh import sensing as sensormodule
from sfxeh.cli import main
from sfxeh.common.errors import InputError
from sfxeh.knowledge import load_knowledge
from sfxeh.io.scenario import load_scenario
from sfxeh.running.trial import query_for, run_trial, trials

REPO = Path(__file__).resolve().parents[3]
DATA = REPO / "scenarios" / "data"
HALLWAY = REPO / "knowledge" / "hallway_door"


def sfxeh(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, list(args))
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


def test_a_challenge_gets_its_expected_values_and_finds_the_dim_b_and_w_image():
    code, out, err = sfxeh("try", "hallway_door", "camera:intensity_challenge",
                           "--image", f"bw_camera={DATA / 'door_dark_bw.png'}",
                           "--image", f"color_camera={DATA / 'door_dark_color.png'}")
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert lines[:9] == [
        "camera:intensity_challenge: the challenge of pre-condition 'light_intensity' "
        "(preconditions.yaml)",
        "  query: sensors bw_camera, color_camera; uses none",
        '    params: {"expected": {"bw_camera": {"min": 110}, "color_camera": {"min": 100}}, '
        '"auto_gain": ["color_camera"]}',
        "    bw_camera: 1 frame, 480x480 gray uint8",
        "    color_camera: 1 frame, 300x451x3 BGR uint8",
        "  budget: 0.500 s, isolation auto",
        "  Finding: confirmed",
        "    sensors: bw_camera",
        "    inconclusive: none"]
    assert lines[-2] == "    reason: bw_camera mean 72.58 < 110 (0x2); color_camera mean 113.09 >= 100"
    assert lines[-1] == "  a run confirms the change of light_intensity on bw_camera"


@pytest.mark.parametrize("isolation", ["auto", "thread", "process"])
def test_json_is_the_scenario_s_own_test_in_both_isolations(isolation: str):
    """The same Finding as the handler records for scenario 01's challenge."""
    scenario = REPO / "scenarios" / "01_dim_lights.yaml"
    code, out, _ = sfxeh("--isolation", isolation, "try", "hallway_door",
                         "camera:intensity_challenge", "--scenario", str(scenario), "--json")
    assert code == 0
    data = json.loads(out, parse_constant=lambda name: pytest.fail(name))
    (trial,) = data["trials"]
    code, run, _ = sfxeh("run", "--json", str(scenario))
    test = json.loads(run)["tests"][0]
    assert test["name"] == "challenge:light_intensity"
    assert (trial["result"]["outcome"], trial["result"]["sensors"]) == ("confirmed", ["bw_camera"])
    assert trial["result"]["evidence"] == test["evidence"]
    assert data["isolation"] == isolation
    assert trial["query"]["frames"]["bw_camera"] == [{"shape": [480, 480], "dtype": "uint8"}]


def test_a_diagnostic_runs_once_per_sensor_of_its_type_and_sensor_narrows_it():
    code, out, _ = sfxeh("try", "hallway_door", "camera:diagnostic", "--json")
    assert code == 0  # each answered (without frames it finds no frame, a fault of the sensor)
    data = json.loads(out)
    assert [t["query"]["sensors"] for t in data["trials"]] == [
        ["bw_camera"], ["color_camera"], ["ir_camera"]]
    code, out, _ = sfxeh("try", "hallway_door", "ultrasonics:diagnostic", "--sensor", "laser",
                         "--ranges", f"laser={DATA / 'laser_corner.csv'}", "--json")
    (trial,) = json.loads(out)["trials"]
    assert code == 0
    assert trial["query"]["params"] == {"min_range": 0.05, "max_range": 50.0, "stuck_scans": 5,
                                        "max_dropout": 0.25, "min_run": 30}
    assert trial["result"]["outcome"] == "denied"


def test_an_extractor_gets_its_sensor_s_params():
    code, out, _ = sfxeh("try", "hallway_door", "ultrasonics:cornerness", "--sensor",
                         "sonar_left", "--ranges", f"sonar_left={DATA / 'ring_corner.csv'}")
    assert code == 0
    assert "  Extraction: belief (" in out
    assert '    params: {"span": [-0.5, 89.5]}' in out


def test_selftest_reaches_the_diagnostic():
    code, out, _ = sfxeh("try", "hallway_door", "ultrasonics:diagnostic", "--sensor",
                         "ultrasonics", "--ranges", f"ultrasonics={DATA / 'ring.csv'}",
                         "--selftest", "ultrasonics=fail", "--json")
    (trial,) = json.loads(out)["trials"]
    assert trial["query"]["selftest"] == {"ultrasonics": "fail"}
    assert trial["result"]["outcome"] == "confirmed"


@pytest.mark.parametrize("args, message", [
    (["camera:nowhere"], "function 'camera:nowhere' is not named in knowledge base"),
    (["camera:diagnostic", "--sensor", "lidar"], "sensor 'lidar' is not declared in"),
    (["camera:diagnostic", "--sensor", "ultrasonics"],
     "sensor(s) ultrasonics not concerned by 'camera:diagnostic'"),
    (["camera:diagnostic", "--image", "bw_camera"], "--image 'bw_camera': give SENSOR=VALUE"),
    (["camera:diagnostic", "--image", "bw_camera=missing.png"],
     "error: --image bw_camera=missing.png: image file for bw_camera not found: missing.png"),
    (["camera:diagnostic", "--image", f"bw_camera={REPO / 'README.md'}"],
     "is not a readable image"),
    (["camera:diagnostic", "--ranges", f"bw_camera={DATA / 'ring.csv'}"],
     "sensor 'bw_camera' does not read range scans (its data is 'image')"),
    (["ultrasonics:diagnostic", "--ranges", f"ultrasonics={DATA / 'door_bw.png'}"],
     "range scan for ultrasonics"),
    (["ultrasonics:diagnostic", "--selftest", "ultrasonics=maybe"],
     "--selftest ultrasonics=maybe: self-test outcome must be pass or fail, got 'maybe'"),
    (["camera:diagnostic", "--scenario", "missing.yaml"], "missing.yaml"),
])
def test_bad_input_exits_2_naming_it(args: list[str], message: str):
    code, out, err = sfxeh("try", "hallway_door", *args)
    assert code == 2 and out == ""
    assert message in err, err


def test_a_missing_knowledge_base_exits_2():
    code, _, err = sfxeh("try", "no_such_kb", "camera:diagnostic")
    assert code == 2 and "no_such_kb" in err


def test_a_scenario_of_another_knowledge_base_is_refused(tmp_path: Path):
    shutil.copytree(HALLWAY, tmp_path / "copy")
    code, _, err = sfxeh("try", str(tmp_path / "copy"), "camera:diagnostic", "--scenario",
                         str(REPO / "scenarios" / "01_dim_lights.yaml"))
    assert code == 2 and "its knowledge base is" in err


def test_a_function_that_overruns_its_budget_exits_1(tmp_path: Path):
    kb = tmp_path / "kb"
    shutil.copytree(HALLWAY, kb)
    (kb / "sensors").mkdir()
    (kb / "sensors" / "slow.py").write_text(
        "import time\nfrom sfxeh.sensing import Finding\n\n\n"
        "def challenge(query) -> Finding:\n    time.sleep(5)\n    return Finding('denied')\n")
    pre = (kb / "preconditions.yaml").read_text().replace(
        "challenge: camera:intensity_challenge", "challenge: slow:challenge\n    budget: 0.05")
    (kb / "preconditions.yaml").write_text(pre)
    code, out, err = sfxeh("try", str(kb), "slow:challenge")
    assert code == 1
    assert "  no answer within its budget of 0.050 s" in out
    assert err.splitlines()[-1] == ("error: slow:challenge: 1 of 1 call ended in an error "
                                    "outcome or overran its budget")
    # under the default isolation (auto), the overrun moves later calls to worker processes
    assert "slow:challenge overran its budget" in err


def test_query_for_builds_the_handler_s_query_for_a_unit_test():
    """The public helper a knowledge engineer's own tests use (docs/tutorial/try.md)."""
    world = load_scenario(REPO / "scenarios" / "01_dim_lights.yaml").world
    query = query_for(HALLWAY, "camera:intensity_challenge", world, sensors=["bw_camera"])
    assert query.sensors == ("bw_camera",)
    assert dict(query.params["expected"]) == {"bw_camera": {"min": 110}}
    assert set(query.frames) == {"bw_camera"} and not query.frames["bw_camera"][0].flags.writeable
    with pytest.raises(InputError, match="is called 3 times"):
        query_for(HALLWAY, "camera:diagnostic", world)
    (trial,) = trials(load_knowledge(HALLWAY), "camera:diagnostic", world, ["bw_camera"])
    outcome = run_trial(trial, sensormodule.Runner())
    assert outcome.result.outcome == "denied" and not outcome.failed



def test_try_exits_1_where_a_run_would_not_use_the_answer(tmp_path):
    """An extractor's (0.9, 0.2, 0.1) printed with exit 0 where run made it total ignorance:
    try now says what the run makes of it and exits 1."""
    root = tmp_path / "odd_kb"
    shutil.copytree(HALLWAY, root)
    (root / "sensors").mkdir()
    (root / "sensors" / "odd.py").write_text(
        "from sfxeh.sensing import Extraction\n"
        "def loose(query):\n    return Extraction((0.9, 0.2, 0.1), {}, 'sums to 1.2')\n",
        encoding="utf-8")
    sensors = root / "sensors.yaml"
    sensors.write_text(sensors.read_text(encoding="utf-8").replace(
        "camera:vertical_edges", "odd:loose", 1), encoding="utf-8")
    code, out, err = sfxeh("try", str(root), "odd:loose",
                           "--image", f"bw_camera={DATA / 'door_dark_bw.png'}")
    assert code == 1
    assert "  Extraction: belief (0.90, 0.20, 0.10)" in out.splitlines()
    assert out.splitlines()[-1].startswith(
        "  a run gives total ignorance (0, 0, 1) for bw_camera: not a mass function")


def test_try_runs_an_injector_of_faults_yaml_and_summarises_what_it_changed():
    code, out, err = sfxeh("try", "hallway_door", "ultrasonics:dead_transducers", "--sensor",
                           "ultrasonics", "--scenario",
                           str(REPO / "scenarios" / "20_data_lights_on.yaml"))
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert lines[0] == ("ultrasonics:dead_transducers: the injector of fault 'dead_arc' "
                        "(faults.yaml), on sensor ultrasonics")
    assert '    params: {"first": 11, "count": 6, "reading": "max", "scans": 3}' in lines
    assert "  Injection: injected" in lines
    assert any("18 of 144 readings changed (transducers 11, 12, 13, 14, 15, 16)" in line
               for line in lines)


def test_regression_a_failing_extractor_is_no_finding_but_an_extraction_that_failed(tmp_path):
    """An extractor that raises showed as "Finding: error" (extractors return no Findings)."""
    root = tmp_path / "odd_kb"
    shutil.copytree(HALLWAY, root)
    (root / "sensors").mkdir()
    (root / "sensors" / "odd.py").write_text(
        "def boom(query):\n    raise RuntimeError('kaput')\n", encoding="utf-8")
    sensors = root / "sensors.yaml"
    sensors.write_text(sensors.read_text(encoding="utf-8").replace(
        "camera:vertical_edges", "odd:boom", 1), encoding="utf-8")
    code, out, err = sfxeh("try", str(root), "odd:boom",
                           "--image", f"bw_camera={DATA / 'door_dark_bw.png'}")
    lines = out.splitlines()
    assert code == 1 and "  Finding: error" not in lines
    assert "  Extraction: none, the call failed: RuntimeError: kaput" in lines
    assert lines[-1] == "  a run gives total ignorance (0, 0, 1) for bw_camera: RuntimeError: kaput"


def test_regression_a_stub_s_error_names_its_file_relative_to_the_working_folder(
        tmp_path, monkeypatch):
    """The stub's "write it in ..." was an absolute path where check's warning was relative."""
    from sfxeh.knowledge.skeleton import create

    monkeypatch.chdir(tmp_path)
    create(tmp_path / "my_robot")
    code, out, err = sfxeh("try", "my_robot", "my_sensors:camera_diagnostic",
                           "--image", f"left_camera={DATA / 'door_bw.png'}",
                           "--sensor", "left_camera")
    assert code == 1
    assert ("write it in my_robot/sensors/my_sensors.py:54 and remove @not_written_yet"
            in out), out
    assert str(tmp_path) not in out


def test_a_scalar_sensor_s_readings_are_given_with_value():
    dock = str(DATA / "loading_dock_kb")
    code, out, err = sfxeh("try", dock, "scalar:diagnostic", "--sensor", "weight_plate",
                           *[f"--value=weight_plate={v}" for v in ("0.0",) * 5])
    lines = out.splitlines()
    assert code == 0
    assert "    weight_plate: 5 readings [0, 0, 0, 0, 0]" in lines
    assert "  Finding: confirmed" in lines
    code, out, err = sfxeh("try", dock, "scalar:level", "--sensor", "weight_plate",
                           "--value", "weight_plate=nan")
    assert code == 0 and "  a run fuses (0.00, 0.00, 1.00) for weight_plate" in out.splitlines()
    code, out, err = sfxeh("try", dock, "scalar:level", "--value", "dock_camera=3")
    assert code == 2 and err.strip() == ("error: --value dock_camera=3: sensor 'dock_camera' "
                                         "does not read scalar values (its data is 'image')")

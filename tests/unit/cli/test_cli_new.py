"""`sfxeh new`: a knowledge base to start from, valid as written, never over anything.

The skeleton is checked, run and tried as a knowledge engineer would: its stubs end in "not
written yet" until their decorator goes, and then they work on real photographs.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from click.testing import CliRunner

from sfxeh import sensing as sensormodule

from sfxeh.knowledge import skeleton
from sfxeh.cli import main
from sfxeh.common.errors import PathError
from sfxeh.knowledge import check_knowledge

REPO = Path(__file__).resolve().parents[3]
DATA = REPO / "scenarios" / "data"


def sfxeh(root: Path, *args: str) -> tuple[int, str, str]:
    cwd = os.getcwd()
    os.chdir(root)
    try:
        result = CliRunner().invoke(main, list(args))
    finally:
        os.chdir(cwd)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


def tree(root: Path) -> list[str]:
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*")
                  if "__pycache__" not in p.parts)


def test_the_skeleton_is_valid_and_warns_at_every_stub(tmp_path: Path):
    code, out, err = sfxeh(tmp_path, "new", "my_robot")
    assert (code, err) == (0, "")
    assert out == "wrote my_robot and my_robot_scenarios (8 files)\nnext: sfxeh check my_robot\n"
    assert tree(tmp_path) == [
        "my_robot", *(f"my_robot/{f}" for f in sorted(
            ["sensors.yaml", "preconditions.yaml", "diagnostics.yaml", "hypotheses.yaml",
             "recovery.yaml", "strategy.yaml", "sensors", "sensors/my_sensors.py"])),
        "my_robot_scenarios", "my_robot_scenarios/first.yaml"]
    kb, problems = check_knowledge(tmp_path / "my_robot")
    assert kb is not None
    assert [(Path(p.file).relative_to(tmp_path).as_posix(), p.severity) for p in problems] == [
        ("my_robot/sensors.yaml", "warning"), ("my_robot/sensors.yaml", "warning"),
        ("my_robot/preconditions.yaml", "warning"), ("my_robot/diagnostics.yaml", "warning")]
    assert all("is not written yet (@not_written_yet at sensors/my_sensors.py:" in p.message
               for p in problems)  # relative to the knowledge base, not an absolute path
    assert problems[2].message.startswith(
        "pre-condition 'light' challenge: my_sensors:light_challenge is not written yet")
    code, out, _ = sfxeh(tmp_path, "check", "my_robot")
    assert code == 0 and out.endswith("my_robot: valid: 2 sensors, 1 pre-condition, 1 plan, "
                                      "3 recovery cases; 4 warnings\n")


@pytest.mark.parametrize("isolation", ["thread", "process"])
def test_the_skeleton_s_scenario_runs_and_its_stubs_say_they_are_not_written(
        tmp_path: Path, isolation: str):
    sfxeh(tmp_path, "new", "my_robot")
    code, out, _ = sfxeh(tmp_path, "--isolation", isolation, "run", "--json",
                         "my_robot_scenarios/first.yaml")
    assert code == 0
    result = json.loads(out)
    assert result["status"] == "planner_alerted"
    assert [(t["name"], t["outcome"]) for t in result["tests"]] == [
        ("challenge:light", "error"), ("diagnostic:left_camera", "error"),
        ("diagnostic:right_camera", "error")]
    assert all(t["reason"].startswith("NotWrittenYet: ") and "is not written yet: write it in "
               in t["reason"] for t in result["tests"])
    code, out, _ = sfxeh(tmp_path, "--isolation", isolation, "try", "my_robot",
                         "my_sensors:outline_extractor", "--sensor", "left_camera",
                         "--image", f"left_camera={DATA / 'door_bw.png'}")
    assert code == 1
    assert "Extraction: none, the call failed: NotWrittenYet: outline_extractor is not " \
        "written yet" in out


def test_the_stubs_work_once_their_decorator_goes(tmp_path: Path):
    sfxeh(tmp_path, "new", "my_robot")
    module = tmp_path / "my_robot" / "sensors" / "my_sensors.py"
    module.write_text(module.read_text().replace("@not_written_yet\n", ""))
    code, out, _ = sfxeh(tmp_path, "check", "my_robot")
    assert code == 0 and out.endswith("; 0 warnings\n"), out
    code, out, _ = sfxeh(tmp_path, "try", "my_robot", "my_sensors:light_challenge", "--json",
                         "--image", f"left_camera={DATA / 'door_dark_bw.png'}",
                         "--image", f"right_camera={DATA / 'door_night_bw.png'}")
    assert code == 0
    (trial,) = json.loads(out)["trials"]
    assert trial["result"]["outcome"] in ("confirmed", "denied")
    assert set(trial["result"]["evidence"]["mean"]) == {"left_camera", "right_camera"}
    for function in ("camera_diagnostic", "outline_extractor"):
        code, out, _ = sfxeh(tmp_path, "try", "my_robot", f"my_sensors:{function}", "--json",
                             "--image", f"left_camera={DATA / 'door_bw.png'}",
                             "--sensor", "left_camera")
        assert code == 0, out
        (trial,) = json.loads(out)["trials"]
        assert "NotWrittenYet" not in json.dumps(trial["result"])


def test_the_empty_skeleton_is_valid_and_runs(tmp_path: Path):
    code, out, _ = sfxeh(tmp_path, "new", "bare", "--empty")
    assert code == 0
    assert "sensors" not in tree(tmp_path / "bare")
    code, out, _ = sfxeh(tmp_path, "check", "bare")
    assert code == 0 and "bare: valid: 1 sensor, 0 pre-conditions, 1 plan, 1 recovery case" in out
    code, out, _ = sfxeh(tmp_path, "run", "--json", "bare_scenarios/first.yaml")
    assert code == 0 and json.loads(out)["status"] == "no_failure"


def test_from_a_shipped_base_copies_it_and_its_first_scenario_with_data(tmp_path: Path):
    code, out, _ = sfxeh(tmp_path, "new", "my_door", "--from", "hallway_door")
    assert code == 0
    assert tree(tmp_path / "my_door_scenarios") == [
        "01_dim_lights.yaml", "data", "data/door_dark_bw.png", "data/door_dark_color.png",
        "data/ring.csv"]
    for name in ("sensors.yaml", "strategy.yaml"):
        assert ((tmp_path / "my_door" / name).read_bytes()
                == (REPO / "knowledge" / "hallway_door" / name).read_bytes())
    code, out, _ = sfxeh(tmp_path, "check", "my_door")
    assert code == 0 and out.endswith("; 0 warnings\n")
    code, out, _ = sfxeh(tmp_path, "run", "--check", "--json",
                         "my_door_scenarios/01_dim_lights.yaml")
    assert code == 0, out
    assert json.loads(out)["status"] == "recovered"


@pytest.mark.parametrize("existing", ["my_robot", "my_robot_scenarios"])
@pytest.mark.parametrize("kind", ["folder", "file", "broken link"])
def test_nothing_is_overwritten(tmp_path: Path, existing: str, kind: str):
    path = tmp_path / existing
    if kind == "folder":
        path.mkdir()
        (path / "mine.txt").write_text("mine")
    elif kind == "file":
        path.write_text("mine")
    else:
        path.symlink_to(tmp_path / "nowhere")
    before = tree(tmp_path)
    code, out, err = sfxeh(tmp_path, "new", "my_robot")
    assert code == 2 and out == ""
    assert err.startswith(f"error: cannot create '{existing}': it is a")
    assert "sfxeh new does not overwrite" in err
    assert tree(tmp_path) == before
    if kind != "broken link":
        assert (path / "mine.txt" if kind == "folder" else path).read_text() == "mine"


@pytest.mark.parametrize("args, message", [
    (["nowhere/my_robot"], "cannot create 'nowhere/my_robot': folder 'nowhere': it does not "
                           "exist (folders are not created)"),
    (["my-robot"], "a knowledge base's folder name is also its percept's id"),
    (["x", "--from", "kitchen"], "--from 'kitchen': no knowledge base of that name is shipped "
                                 "with sfxeh (shipped: hallway_door)"),
    (["x", "--from", "../hallway_door"], "no knowledge base of that name is shipped"),
    (["x", "--from", "hallway_door", "--empty"], "--from and --empty do not combine"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path: Path, args: list[str], message: str):
    code, _, err = sfxeh(tmp_path, "new", *args)
    assert code == 2 and message in err, err
    assert tree(tmp_path) == []


def test_a_failure_midway_leaves_nothing_behind(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    written = []
    real = skeleton.write_atomic

    def failing(path: Path, data: bytes) -> Path:
        if len(written) == 5:
            raise OSError(28, "No space left on device")
        written.append(path)
        return real(path, data)

    monkeypatch.setattr(skeleton, "write_atomic", failing)
    with pytest.raises(OSError):
        skeleton.create(tmp_path / "my_robot")
    assert len(written) == 5 and tree(tmp_path) == []


def test_a_folder_claimed_meanwhile_is_not_written_into(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch):
    """Between the check and the creation another program makes the folder: mkdir refuses."""
    real = skeleton._claim

    def racing(path: Path) -> None:
        if path.name == "my_robot_scenarios":
            path.mkdir()
        real(path)

    monkeypatch.setattr(skeleton, "_claim", racing)
    with pytest.raises(PathError, match="exists already"):
        skeleton.create(tmp_path / "my_robot")
    assert tree(tmp_path) == ["my_robot_scenarios"]


def test_stub_marker_is_what_check_and_the_boundary_read():
    @sensormodule.not_written_yet
    def challenge(query: sensormodule.SensorQuery) -> sensormodule.Finding:
        return sensormodule.Finding("denied")

    assert sensormodule.stub_note(challenge).startswith("is not written yet (@not_written_yet at ")
    assert sensormodule.stub_note(lambda q: None) is None
    finding = sensormodule.call(challenge, sensormodule.SensorQuery(sensors=("x",)))
    assert finding.outcome == "error" and finding.reason.startswith(
        "NotWrittenYet: challenge is not written yet: write it in ")


def test_the_skeletons_stubs_declare_their_keys_so_a_misspelt_one_fails_check(tmp_path: Path):
    """A misspelt key of a stub (min_std as min_stdd) is an error at check with a did-you-mean,
    not a KeyError and an errant expectation once the stub is written."""
    sfxeh(tmp_path, "new", "my_robot")
    root = tmp_path / "my_robot"
    module = (root / "sensors" / "my_sensors.py").read_text(encoding="utf-8")
    functions = ("light_challenge", "camera_diagnostic", "outline_extractor", "level_extractor")
    for function in functions:  # level_extractor: the commented scalar sensor's
        stub = sensormodule.resolve(f"my_sensors:{function}", (root / "sensors",), None)
        assert sensormodule.accepted(stub) is not None, function
    assert module.count("@accepts(") == len(functions)
    path = root / "diagnostics.yaml"
    path.write_text(path.read_text(encoding="utf-8").replace("min_std:", "min_stdd:"),
                    encoding="utf-8")
    kb, problems = check_knowledge(root)
    errors = [p for p in problems if p.severity == "error"]
    assert kb is None and len(errors) == 1
    assert errors[0].line == 5
    assert "unknown key 'min_stdd' (did you mean 'min_std'?)" in errors[0].message

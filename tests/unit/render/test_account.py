"""The text account of a handling (sfxeh.render.account)."""

from __future__ import annotations

from pathlib import Path

from sfxeh.render.account import render_text
from sfxeh.io.scenario import load_scenario

REPO = Path(__file__).resolve().parents[3]


def test_candidate_repair_lines_name_the_cause_once() -> None:
    scenario = load_scenario(REPO / "scenarios" / "01_dim_lights.yaml")
    result = scenario.run()
    text = render_text(result.to_json(str(scenario.path)), scenario.kb)
    block = text.split("candidate repairs:\n", 1)[1].split("\n  - ", 1)[0].splitlines()
    assert len(block) == 3, block
    for line in block:
        assert line.count("environmental_change:light_intensity") == 1, line
    assert any(line.startswith("   * ") and line.endswith("; prune bw_camera") for line in block)


# -- the JSON output is strict JSON, of bounded size, whatever the sensor modules return -------

import json  # noqa: E402
import shutil  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from click.testing import CliRunner  # noqa: E402

from sfxeh.cli import main  # noqa: E402
from sfxeh.common.jsonsafe import MAX_ITEMS, MAX_TEXT, MAX_VALUES, TRUNCATED, bounded, finite  # noqa: E402

DATA = REPO / "scenarios" / "data"
#: A sensor module whose challenge and extractor return non-finite and oversized values.
ODD_MODULE = '''
import math
import numpy as np
from sfxeh.sensing import Extraction, Finding

def challenge(query):
    loop = []
    loop.append(loop)
    return Finding("confirmed", sensors=("bw_camera",), evidence={
        "mean": float("nan"), "peak": math.inf, "low": -math.inf, "numpy": np.float64("nan"),
        "array": np.array([1.0, np.inf, np.nan]), "frame": np.zeros((480, 640)),
        "many": list(range(100000)), "text": "x" * 100000, "loop": loop})

def edges(query):
    return Extraction((0.0, 0.8, 0.2), feature={"strength": float("nan"), "ratio": -math.inf,
                                               "profile": np.ones(5000)}, mapping="m" * 50000)
'''


def _strict(text: str) -> list[dict]:
    def refuse(constant: str) -> None:
        raise ValueError(f"non-standard JSON constant {constant}")

    return [json.loads(line, parse_constant=refuse) for line in text.splitlines() if line.strip()]


@pytest.fixture()
def odd_scenario(tmp_path: Path) -> Path:
    """The dim-lights scenario from data, on a copy of hallway_door whose light-intensity
    challenge and b&w edge extractor are the odd module's."""
    kb = tmp_path / "odd_kb"
    shutil.copytree(REPO / "knowledge" / "hallway_door", kb)
    (kb / "sensors").mkdir()
    (kb / "sensors" / "odd.py").write_text(ODD_MODULE, encoding="utf-8")
    for file, old, new in (("preconditions.yaml", "camera:intensity_challenge", "odd:challenge"),
                           ("sensors.yaml", "camera:vertical_edges", "odd:edges")):
        text = (kb / file).read_text(encoding="utf-8")
        assert old in text
        (kb / file).write_text(text.replace(old, new), encoding="utf-8")
    scenario = tmp_path / "odd.yaml"
    scenario.write_text(
        "knowledge: odd_kb\nplan: door\nworld:\n"
        f"  images: {{bw_camera: {DATA / 'hallway_dark_bw.png'}, "
        f"color_camera: {DATA / 'hallway_dark_color.png'}}}\n"
        f"  ranges: {{ultrasonics: {DATA / 'ring_corner.csv'}}}\n", encoding="utf-8")
    return scenario


def test_regression_json_output_is_strict_when_sensor_modules_return_nan_and_infinity(
        odd_scenario: Path) -> None:
    """Non-finite numbers from a sensor module are refused at the boundary (sfxeh.sensing):
    the test is an error and the extractor gives total ignorance, each with the reason, and the
    line stays strict JSON of bounded size."""
    result = CliRunner().invoke(main, ["run", "--json", str(odd_scenario)])
    assert result.exit_code == 0, result.output
    assert len(result.stdout) < 200_000  # a 640 x 480 frame and 100,000 items did not get in
    (data,) = _strict(result.stdout)
    test = next(t for t in data["tests"] if t["name"] == "challenge:light_intensity")
    assert test["outcome"] == "error" and "nan, not a finite number" in test["reason"]
    belief = data["beliefs"]["bw_camera"]
    assert belief["belief"] == [0.0, 0.0, 1.0] and "not a finite number" in belief["error"]
    text = CliRunner().invoke(main, ["run", str(odd_scenario)])  # the account survives too
    assert text.exit_code == 0 and "Status:" in text.stdout


def test_regression_evidence_and_features_are_bounded_in_the_output() -> None:
    """The output's own bound, behind the boundary's check: what reaches the JSON (a result
    built through the Python API, say) is made finite and bounded with notes."""
    loop: list = []
    loop.append(loop)
    evidence = {"mean": float("nan"), "peak": float("inf"), "array": np.array([1.0, np.inf]),
                "frame": np.zeros((480, 640)), "many": list(range(100000)),
                "text": "x" * 100000, "loop": loop}
    out, notes = finite(bounded(evidence))
    json.dumps(out, allow_nan=False)
    assert out["mean"] is out["peak"] is None and out["array"] == [1.0, None]
    assert "mean: nan has no JSON form; given as null" in notes
    assert len(out["many"]) == MAX_ITEMS + 1 and out["many"][-1].startswith(TRUNCATED)
    assert out["frame"][-1] == f"{TRUNCATED} array of shape [480, 640], 307,200 values in all"
    assert len(out["text"]) < MAX_TEXT + 100 and TRUNCATED in out["text"]
    assert out["loop"] == [f"{TRUNCATED} a reference back to a containing list"]


def test_regression_a_non_finite_knowledge_base_value_never_reaches_the_output(
        tmp_path: Path) -> None:
    kb = tmp_path / "kb"
    shutil.copytree(REPO / "knowledge" / "hallway_door", kb)
    text = (kb / "preconditions.yaml").read_text(encoding="utf-8")
    (kb / "preconditions.yaml").write_text(text.replace("{min: 110}", "{min: .nan}"),
                                           encoding="utf-8")
    checked = CliRunner().invoke(main, ["check", "--json", str(kb)])
    assert checked.exit_code == 2
    (report,) = _strict(checked.stdout)
    assert report["valid"] is False
    assert any("expected.bw_camera.min is .nan" in p["message"] and p["line"] == 7
               for p in report["problems"]), report


def test_every_json_output_parses_strictly() -> None:
    runner = CliRunner()
    for arguments in (["demo", "--json"], ["run", "--json", str(REPO / "scenarios")],
                      ["check", "--json", "hallway_door"]):
        result = runner.invoke(main, arguments)
        assert result.exit_code == 0, (arguments, result.output)
        assert _strict(result.stdout)


def test_finite_notes_every_non_finite_number_with_its_path() -> None:
    data, notes = finite({"a": [1.0, float("inf")], "b": {"c": float("nan")}, "d": "nan"})
    assert data == {"a": [1.0, None], "b": {"c": None}, "d": "nan"}
    assert notes == ["a[1]: inf has no JSON form; given as null",
                     "b.c: nan has no JSON form; given as null"]


def test_bounded_caps_the_total_number_of_values() -> None:
    wide = [[list(range(MAX_ITEMS))] * MAX_ITEMS] * MAX_ITEMS  # a million values, shared
    out = json.dumps(bounded(wide))
    assert out.count(",") < MAX_VALUES + 3 * MAX_ITEMS
    assert f"more than {MAX_VALUES} values" in out
    assert bounded({1: np.int64(3), "s": {2, 1}}) == {"1": 3, "s": [1, 2]}


def _text(name: str) -> str:
    scenario = load_scenario(REPO / "scenarios" / name)
    return render_text(scenario.run().to_json(str(scenario.path)), scenario.kb)


def test_regression_total_conflict_within_like_sensors_is_not_printed_ok() -> None:
    """Guards the account of a set of like sensors in total conflict, once shown [OK]: the body
    is a high conflict and each sensor's own reading is shown."""
    execution = _text("25_sonar_arcs_conflict.yaml").split("Error classification")[0]
    lines = execution.splitlines()
    body = next(line for line in lines if line.startswith("  Cornerness"))
    assert body.endswith("total conflict among like sensors  [HIGH_CONFLICT]")
    assert "    Left Sonar Arc: Support: 1.00  Against: 0.00  Don't know: 0.00  [HIGH_CONFLICT]" \
        in lines
    assert "    Right Sonar Arc: Support: 0.00  Against: 1.00  Don't know: 0.00  [HIGH_CONFLICT]" \
        in lines
    assert "  Failure (preprocessing step): HIGH_CONFLICT on sonar_left, sonar_right" in lines


def test_a_dead_like_sensor_is_shown_under_its_body() -> None:
    lines = _text("24_dead_sonar_arc.yaml").split("Error classification")[0].splitlines()
    assert "    Left Sonar Arc: Support: 0.00  Against: 0.00  Don't know: 1.00  [MISSING_DATA]" \
        in lines
    assert "    Right Sonar Arc: Support: 0.90  Against: 0.00  Don't know: 0.10  [OK]" in lines


def test_a_new_plan_lists_the_plans_the_strategy_refused_and_why() -> None:
    recovery = _text("41_dark_refuses_vision_plan.yaml").split("Error recovery")[1]
    assert "    plan door_vision refused: needs light_intensity ok, it is violated" in recovery
    assert recovery.index("door_vision refused") < recovery.index("plan after:  door_infrared")


def _accounts():
    for path in sorted((REPO / "scenarios").glob("*.yaml")):
        scenario = load_scenario(path)
        data = scenario.run().to_json(str(path))
        yield path.name, data, render_text(data, scenario.kb)


def test_regression_the_account_names_what_recovery_did_for_every_cause() -> None:
    """No ``-> scheme None`` (a cause no scheme was applied to goes to the planner, and the JSON
    says so), and a candidate predicted to fail again is not also said to have no prediction.
    Scenario 09c used to print both."""
    seen = set()
    accounts = list(_accounts())
    for name, data, text in accounts:
        assert "scheme None" not in text, name
        for line in text.splitlines():
            assert not ("no prediction" in line and "fail again" in line), (name, line)
        rounds = data["rounds"] or ([data["trace"]] if data.get("trace") else [])
        for rnd in rounds:
            for cause in rnd["causes"]:
                assert cause["scheme"] is not None, (name, cause)
                seen.add(cause["scheme"])
    assert {"prune", "replace", "new_plan", "alert_planner"} <= seen
    text = next(t for n, _, t in accounts if n.startswith("09c_"))
    assert "Cause: environmental_change of light_intensity on bw_camera  -> scheme prune" in text
    assert "   * environmental_change:light_intensity: prune - predicted to fail again " \
           "(high_conflict); prune bw_camera" in text


def test_the_account_says_why_a_repair_predicted_to_fail_again_was_applied() -> None:
    """A reader must not take a repair into a predicted failure for a mistake: the step says
    the next round handles what is left, and the next round follows."""
    text = _text("32_two_malfunctions_round_by_round.yaml")
    recovery = text.split("Error recovery")[1]
    assert "  - sensor_malfunction:bw_camera: prune bw_camera, but the repaired plan is " \
           "predicted to fail again (high_conflict); applied all the same, since rounds " \
           "remain: the next round handles what is left" in recovery.splitlines()
    assert "-- handling round 2 (plan door)" in text

"""Range files and a scenario's history (sfxeh.io.scenario readers): REP 117 in CSV, old files
read as before, and earlier readings a module can see."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from probe_kb import probe_kb
from sfxeh.common.errors import ScenarioError
from sfxeh.fusion.validity import Validity
from sfxeh.io.scenario import load_scenario, read_ranges
from sfxeh.knowledge import load_knowledge
from sfxeh.running.trial import query_for

REPO = Path(__file__).resolve().parents[3]
DATA = REPO / "scenarios" / "data"


class _Out:
    def __init__(self) -> None:
        self.items: list[object] = []

    def add(self, line: int | None, message: str) -> None:
        self.items.append((line, message))


def read(path: Path) -> np.ndarray:
    out = _Out()
    scans = read_ranges(out, path, None, "ultrasonics")  # type: ignore[arg-type]
    assert scans is not None, out.items
    return scans


@pytest.mark.parametrize("path", sorted(DATA.glob("r*.csv")) + sorted(DATA.glob("laser*.csv")),
                         ids=lambda p: p.name)
def test_regression_every_shipped_range_file_reads_as_numpy_reads_it(path: Path) -> None:
    """The old files (numbers only) read exactly as before; the REP 117 ones as numpy reads an
    empty cell (NaN) and inf."""
    expected = np.genfromtxt(path, delimiter=",", ndmin=2)
    np.testing.assert_array_equal(read(path), expected)


def test_empty_and_nan_cells_are_erroneous_and_infinities_keep_their_meaning(
        tmp_path: Path) -> None:
    path = tmp_path / "ring.csv"
    path.write_text("1.27,,nan,NaN,inf,+inf,-inf,Infinity\n  1.0 , 2.0,3,4,5,6,7,8 # ok\n")
    scans = read(path)
    assert [str(v) for v in scans[0]] == ["1.27", "nan", "nan", "nan", "inf", "inf", "-inf",
                                          "inf"]
    np.testing.assert_array_equal(scans[1], np.arange(1.0, 9.0))


def test_a_cell_that_is_no_number_is_refused_at_its_line(tmp_path: Path) -> None:
    path = tmp_path / "ring.csv"
    path.write_text("1,2\n1,two\n")
    out = _Out()
    assert read_ranges(out, path, None, "ultrasonics") is None  # type: ignore[arg-type]
    (problem,) = out.items
    assert problem.line == 2 and "not numbers: '1,two'" in problem.message  # type: ignore[attr-defined]


def scenario(tmp_path: Path, body: str, history: dict[str, int] | None = None) -> Path:
    root = probe_kb(tmp_path, history)
    path = tmp_path / "s.yaml"
    path.write_text(f"name: probe\nknowledge: {root}\nplan: door_sonar\n{body}")
    return path


def test_a_scenarios_ranges_carry_their_validity_within_the_sensors_limits(
        tmp_path: Path) -> None:
    (tmp_path / "ring.csv").write_text(",".join(["1.0"] * 19 + ["", "inf", "-inf", "0.1", "12"])
                                       + "\n")
    loaded = load_scenario(scenario(tmp_path, f"world: {{ranges: {{ultrasonics: "
                                              f"{tmp_path / 'ring.csv'}}}}}\n"))
    codes = loaded.world.validity["ultrasonics"][-1]
    assert [Validity(c) for c in codes[-5:]] == [Validity.ERRONEOUS, Validity.NO_RETURN,
                                                 Validity.TOO_CLOSE, Validity.BELOW_MIN,
                                                 Validity.ABOVE_MAX]
    assert loaded.extracted["ultrasonics"].feature["validity"][-5:] == [1, 2, 3, 4, 5]


def test_a_scenarios_history_reaches_the_module(tmp_path: Path) -> None:
    body = (f"world:\n  ranges: {{ultrasonics: {DATA / 'ring_corner.csv'}}}\n"
            f"  history: {{ultrasonics: [{DATA / 'ring.csv'}, {DATA / 'ring_stuck.csv'}]}}\n")
    loaded = load_scenario(scenario(tmp_path, body, {"ultrasonics": 12}))
    past = loaded.world.history["ultrasonics"]
    assert len(past) == 12 and past.scans.shape == (12, 24)
    # oldest first: ring.csv's six scans, then ring_stuck.csv's, one cycle (0.1 s) apart
    assert past.ages[0] == pytest.approx(1.2) and past.ages[-1] == pytest.approx(0.1)
    np.testing.assert_array_equal(past.scans[:6], np.loadtxt(DATA / "ring.csv", delimiter=","))
    feature = loaded.extracted["ultrasonics"].feature
    assert feature["history"] == 12
    query = query_for(loaded.kb, "ultrasonics:diagnostic", loaded.world, ["ultrasonics"])
    assert len(query.history["ultrasonics"]) == 12


@pytest.mark.parametrize("declared, message", [
    (None, "world.history.ultrasonics: the sensor keeps no history (declare history: N for it "
           "in sensors.yaml)"),
    ({"ultrasonics": 4}, "world.history.ultrasonics: 6 earlier readings, more than the 4 the "
                         "sensor keeps (sensors.yaml history: 4)"),
])
def test_a_history_the_sensor_does_not_keep_is_refused_at_its_line(
        tmp_path: Path, declared: dict[str, int] | None, message: str) -> None:
    body = (f"world:\n  ranges: {{ultrasonics: {DATA / 'ring_corner.csv'}}}\n"
            f"  history: {{ultrasonics: [{DATA / 'ring.csv'}]}}\n")
    with pytest.raises(ScenarioError) as caught:
        load_scenario(scenario(tmp_path, body, declared))
    assert f"s.yaml:6: error: {message}" in str(caught.value)


def test_a_camera_history_is_a_list_of_earlier_frames(tmp_path: Path) -> None:
    body = (f"plan: door_vision\nbeliefs: {{color_camera: [0.9, 0.0, 0.1]}}\n"
            f"world:\n  images: {{bw_camera: {DATA / 'door_bw.png'}}}\n"
            f"  history: {{bw_camera: [{DATA / 'door_dark_bw.png'}, {DATA / 'door_bw.png'}]}}\n")
    path = scenario(tmp_path, body, {"bw_camera": 2})
    path.write_text(path.read_text().replace("plan: door_sonar\n", ""))
    loaded = load_scenario(path)
    past = loaded.world.history["bw_camera"]
    assert len(past.frames) == 2 and past.frames[0].mean() < past.frames[1].mean()
    assert loaded.extracted["bw_camera"].feature["history"] == 2


def test_history_and_range_are_checked_in_sensors_yaml(tmp_path: Path) -> None:
    root = probe_kb(tmp_path)
    text = (root / "sensors.yaml").read_text()
    text = text.replace("range: {min: 0.15, max: 10.0}  #", "range: {min: 10.0, max: 0.15}  #", 1)
    text = text.replace("    data: image\n", "    data: image\n    range: [0, 1]\n", 1)
    (root / "sensors.yaml").write_text(text)
    with pytest.raises(Exception) as caught:
        load_knowledge(root)
    words = str(caught.value)
    assert "sensor 'ultrasonics': range: range limits need 0 <= min < max" in words
    assert "sensor 'bw_camera': range gives a range sensor's [min, max]; this sensor's data " \
           "is image" in words

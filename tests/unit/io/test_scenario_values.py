"""A scenario's readings of a scalar sensor (``world.values``, and ``world.history`` as numbers):
read as the sensor sent them, NaN kept; each mistake at its line; written back as read."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from sfxeh.common.errors import ScenarioError
from sfxeh.io.scenario import load_scenario, world_document, world_from_files

REPO = Path(__file__).resolve().parents[3]
SCENARIOS = REPO / "scenarios"


def scenario(tmp_path: Path, world: str) -> Path:
    """A loading-dock scenario with this world block, beside a copy of its knowledge base."""
    shutil.copytree(SCENARIOS / "data" / "loading_dock_kb", tmp_path / "dock")
    path = tmp_path / "s.yaml"
    path.write_text("name: s\nknowledge: dock\nplan: bay\nbeliefs:\n"
                    "  dock_camera: [0.9, 0.0, 0.1]\n  weight_plate: [0.9, 0.0, 0.1]\nworld:\n" + world, encoding="utf-8")
    return path


def problems(path: Path) -> list:
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path, extract=False)
    return list(caught.value.problems)


def test_a_number_and_a_list_read_oldest_first_nan_kept(tmp_path: Path) -> None:
    path = scenario(tmp_path, "  values:\n    weight_plate: 412.5\n"
                              "    spare_plate: [411.0, .nan, nan, -inf]\n")
    world = load_scenario(path, extract=False).world
    assert world.values["weight_plate"].tolist() == [412.5]
    spare = world.values["spare_plate"]
    assert spare[0] == 411.0 and math.isnan(spare[1]) and math.isnan(spare[2])
    assert spare[3] == -math.inf
    assert spare.dtype == np.float64 and not spare.flags.writeable


def test_scalar_history_is_numbers_one_cycle_apart(tmp_path: Path) -> None:
    path = scenario(tmp_path, "  values: {weight_plate: 412.5}\n"
                              "  history: {weight_plate: [410.0, 411.0]}\n")
    past = load_scenario(path, extract=False).world.history["weight_plate"]
    assert past.values.tolist() == [410.0, 411.0]
    assert past.ages == (0.2, 0.1)  # rate 10: two cycles and one cycle back


def test_a_reading_that_is_no_number_is_an_error_at_its_line(tmp_path: Path) -> None:
    path = scenario(tmp_path, "  values:\n    weight_plate: [412.5, heavy]\n")
    (problem,) = problems(path)
    assert problem.line == 9
    assert problem.message == ("world.values.weight_plate[1]: expected a number (or .nan for "
                               "no reading), got 'heavy'")


def test_regression_an_integer_beyond_any_double_is_an_error_not_a_crash(tmp_path: Path) -> None:
    """Found by the loader fuzz test: float() of a 400-digit integer raised OverflowError."""
    path = scenario(tmp_path, "  values:\n    weight_plate: 1" + "0" * 400 + "\n")
    (problem,) = problems(path)
    assert problem.line == 9 and problem.message == (
        "world.values.weight_plate: 10000000000000000000... (401 digits) is too large for a "
        "reading")


def test_values_for_a_camera_are_an_error_at_their_line(tmp_path: Path) -> None:
    path = scenario(tmp_path, "  values:\n    dock_camera: 3.0\n")
    (problem,) = problems(path)
    assert problem.line == 9
    assert problem.message == ("sensor 'dock_camera' does not read scalar values (its data is "
                               "'image')")


def test_an_unknown_sensor_under_values_is_an_error_at_its_line(tmp_path: Path) -> None:
    path = scenario(tmp_path, "  values:\n    weight_plat: 3.0\n")
    (problem,) = problems(path)
    assert problem.line == 9 and "sensor 'weight_plat' in world.values is not declared" in \
        problem.message


def test_a_scalar_history_longer_than_kept_is_an_error_at_its_line(tmp_path: Path) -> None:
    path = scenario(tmp_path, "  history:\n    weight_plate: [1, 2, 3, 4, 5, 6]\n")
    (problem,) = problems(path)
    assert problem.line == 9 and "6 earlier readings, more than the 5 the sensor keeps" in \
        problem.message


def test_the_world_is_written_back_as_it_was_read(tmp_path: Path) -> None:
    path = scenario(tmp_path, "  values:\n    weight_plate: [412.5, .nan]\n"
                              "    spare_plate: 3.0\n"
                              "  history: {weight_plate: [410.0, 411.0]}\n")
    world = load_scenario(path, extract=False).world
    document = world_document(world, tmp_path)
    text = yaml.safe_dump({"world": document})
    again = yaml.safe_load(text)["world"]
    assert again["values"]["spare_plate"] == 3.0
    assert again["values"]["weight_plate"][0] == 412.5
    assert math.isnan(again["values"]["weight_plate"][1])
    assert again["history"] == {"weight_plate": [410.0, 411.0]}


def test_try_s_readings_are_read_as_a_scenario_s(tmp_path: Path) -> None:
    from sfxeh.knowledge import load_knowledge

    kb = load_knowledge(SCENARIOS / "data" / "loading_dock_kb")
    world = world_from_files(kb, values={"weight_plate": ["412.5", "nan"]})
    assert world.values["weight_plate"][0] == 412.5
    assert math.isnan(world.values["weight_plate"][1])
    with pytest.raises(ScenarioError) as caught:
        world_from_files(kb, values={"weight_plate": ["heavy"]},
                         labels={"values.weight_plate": "--value weight_plate=heavy"})
    assert str(caught.value.problems[0]).startswith("--value weight_plate=heavy")

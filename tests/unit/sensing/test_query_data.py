"""The data a query carries (validity beside the scans, the history) reaches a sensor module the
same in either isolation, and a world hands a query exactly its sensors' data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from probe_kb import probe_kb
from sfxeh.fusion.history import History
from sfxeh.fusion.validity import RangeLimits, validity_of
from sfxeh.fusion.world import World
from sfxeh.sensing import Extraction, SensorQuery, new_runner, resolve, sensor_roots

REPO = Path(__file__).resolve().parents[3]
RINGS = np.loadtxt(REPO / "scenarios" / "data" / "ring_corner.csv", delimiter=",", ndmin=2)


def ring_world() -> World:
    scans = RINGS[3:].copy()
    scans[-1, :3] = [np.nan, np.inf, 12.0]
    earlier = RINGS[:3].copy()
    earlier[0, 0] = -np.inf
    limits = RangeLimits(0.15, 10.0)
    return World(scans={"ultrasonics": scans},
                 validity={"ultrasonics": validity_of(scans, limits)},
                 history={"ultrasonics": History((0.3, 0.2, 0.1), scans=earlier,
                                                 validity=validity_of(earlier, limits))})


@pytest.mark.parametrize("isolation", ["thread", "process"])
def test_validity_and_history_cross_either_isolation(tmp_path: Path, isolation: str) -> None:
    root = probe_kb(tmp_path)
    seen = resolve("probe:seen", sensor_roots(root))
    query = SensorQuery(sensors=("ultrasonics",), **ring_world().data_of(("ultrasonics",)))
    runner = new_runner(isolation)
    try:
        result, timed_out = runner.run(seen, query, 10.0, Extraction)
    finally:
        runner.close()
    assert not timed_out and isinstance(result, Extraction), result
    feature = result.feature
    assert feature["ranges"][:3] == ["nan", "inf", "12.0"]
    assert feature["validity"][:4] == [1, 2, 5, 0]
    assert feature["history"] == 3 and feature["ages"] == [0.3, 0.2, 0.1]
    assert feature["history_first"] == ["-inf", str(RINGS[1, 0]), str(RINGS[2, 0])]
    assert feature["history_validity"] == [3, 0, 0]


def test_a_world_gives_a_query_only_the_sensors_it_names() -> None:
    world = ring_world()
    data = world.data_of(("bw_camera", "ultrasonics", "ultrasonics"))
    assert set(data["scans"]) == set(data["validity"]) == set(data["history"]) == {"ultrasonics"}
    assert data["frames"] == {} and data["selftest"] == {}
    assert world.data_of(("bw_camera",))["validity"] == {}


def test_a_query_or_world_built_without_validity_works_it_out_from_the_values() -> None:
    scans = np.array([[1.0, np.nan, np.inf, -np.inf]])
    assert World(scans={"s": scans}).validity["s"].tolist() == [[0, 1, 2, 3]]
    assert SensorQuery(sensors=("s",), scans={"s": scans}).validity["s"].tolist() == [[0, 1, 2, 3]]


def test_a_history_is_read_only_and_checked() -> None:
    past = History((0.2, 0.1), scans=RINGS[:2], validity=validity_of(RINGS[:2]))
    assert len(past) == 2 and not past.scans.flags.writeable
    with pytest.raises(ValueError, match="expected \\(3, n_transducers\\)"):
        History((0.3, 0.2, 0.1), scans=RINGS[:2], validity=validity_of(RINGS[:2]))
    with pytest.raises(ValueError, match="need their validity"):
        History((0.1,), scans=RINGS[:1])
    with pytest.raises(ValueError, match="ages must be finite"):
        History((-1.0,), scans=RINGS[:1], validity=validity_of(RINGS[:1]))

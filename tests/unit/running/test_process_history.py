"""A perceptual process keeps each sensor's history as it declares it, and modules read it.

The ring's readings are the six real Killian scans of the corner window (ring_corner.csv); the
camera's the shipped photographs.  The probe extractor (probe_kb.py) reports what its query held.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from probe_kb import probe_kb
from sfxeh import PerceptualProcess, Sample, load_knowledge
from sfxeh.common.errors import KnowledgeError

REPO = Path(__file__).resolve().parents[3]
DATA = REPO / "scenarios" / "data"
RINGS = np.loadtxt(DATA / "ring_corner.csv", delimiter=",", ndmin=2)


def feature(record: Any, sensor: str = "ultrasonics") -> dict[str, Any]:
    return record.beliefs[sensor]["feature"]


def ring_samples(rings: np.ndarray = RINGS, period: float = 1.0) -> list[Sample]:
    return [Sample(1.0 + i * period, "ultrasonics", "ranges", ring) for i, ring in enumerate(rings)]


def test_history_is_bounded_by_the_sensors_declaration_and_visible_to_its_module(
        tmp_path: Path) -> None:
    kb = load_knowledge(probe_kb(tmp_path, {"ultrasonics": 3}))
    process = PerceptualProcess(kb, "door_sonar", rate=1.0)
    records = list(process.run(ring_samples()))
    assert [feature(r)["history"] for r in records] == [0, 1, 2, 3, 3, 3]
    last = feature(records[-1])
    # the three readings before the newest, oldest first, 3, 2 and 1 cycles back
    assert last["history_first"] == [str(v) for v in RINGS[2:5, 0]]
    assert last["ages"] == [3.0, 2.0, 1.0]
    assert len(process._past["ultrasonics"]) == 3          # never more than declared


def test_a_sensor_that_declares_no_history_keeps_none(tmp_path: Path) -> None:
    kb = load_knowledge(probe_kb(tmp_path))
    assert kb.sensors["ultrasonics"].history == 0
    process = PerceptualProcess(kb, "door_sonar", rate=1.0)
    records = list(process.run(ring_samples()))
    assert all(feature(r)["history"] == 0 for r in records)
    assert process._past == {}


def test_a_reading_reused_by_faster_cycles_is_not_history(tmp_path: Path) -> None:
    """The ring reports every 2 s, the process cycles every 0.5 s: a cycle that reuses the
    reading adds nothing, so the history is the earlier readings, not copies of this one."""
    kb = load_knowledge(probe_kb(tmp_path, {"ultrasonics": 4}))
    records = list(PerceptualProcess(kb, "door_sonar", rate=2.0).run(ring_samples(period=2.0)))
    last = feature(records[-1])
    assert last["history_first"] == [str(v) for v in RINGS[1:5, 0]]
    assert last["ages"] == [8.0, 6.0, 4.0, 2.0]


def test_history_keeps_each_earlier_readings_validity(tmp_path: Path) -> None:
    rings = RINGS.copy()
    rings[1, 0], rings[2, 0] = np.nan, np.inf
    kb = load_knowledge(probe_kb(tmp_path, {"ultrasonics": 3}))
    records = list(PerceptualProcess(kb, "door_sonar", rate=1.0).run(ring_samples(rings)))
    assert feature(records[3])["history_first"][1:] == ["nan", "inf"]
    assert feature(records[3])["history_validity"] == [0, 1, 2]


def test_a_camera_history_holds_earlier_frames(tmp_path: Path) -> None:
    kb = load_knowledge(probe_kb(tmp_path, {"bw_camera": 2}))
    frames = [cv2.imread(str(DATA / name), cv2.IMREAD_GRAYSCALE)
              for name in ("door_bw.png", "door_dark_bw.png", "door_night_bw.png", "door_bw.png")]
    samples = [Sample(1.0 + i, "bw_camera", "image", f) for i, f in enumerate(frames)]
    records = list(PerceptualProcess(kb, "door_vision", rate=1.0).run(samples))
    assert [feature(r, "bw_camera")["history"] for r in records] == [0, 1, 2, 2]
    assert feature(records[-1], "bw_camera")["history_max"] == [int(frames[1].max()),
                                                                int(frames[2].max())]


@pytest.mark.parametrize("method", ["paper", "sfxeh"])
def test_the_same_history_under_either_method(tmp_path: Path, method: str) -> None:
    kb = load_knowledge(probe_kb(tmp_path, {"ultrasonics": 2}))
    records = list(PerceptualProcess(kb, "door_sonar", rate=1.0, method=method)
                   .run(ring_samples()))
    assert [feature(r)["history"] for r in records] == [0, 1, 2, 2, 2, 2]


@pytest.mark.parametrize("value, message", [
    ("-1", "history must be an integer in [0, 1000], got int -1"),
    ("2.5", "history must be an integer in [0, 1000], got float 2.5"),
    ("lots", "history must be an integer in [0, 1000], got str 'lots'"),
])
def test_a_bad_history_is_refused_at_its_line(tmp_path: Path, value: str, message: str) -> None:
    root = probe_kb(tmp_path, {"ultrasonics": 1})
    text = (root / "sensors.yaml").read_text().replace("history: 1", f"history: {value}")
    (root / "sensors.yaml").write_text(text)
    line = text.splitlines().index(f"    history: {value}") + 1
    with pytest.raises(KnowledgeError) as caught:
        load_knowledge(root)
    assert f"sensors.yaml:{line}: error: sensor 'ultrasonics': {message}" in str(caught.value)


@pytest.fixture(scope="module")
def kept_kb(tmp_path_factory: pytest.TempPathFactory) -> Any:
    return load_knowledge(probe_kb(tmp_path_factory.mktemp("history"), {"ultrasonics": 3}))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(gaps=st.lists(st.floats(0.05, 3.0), min_size=1, max_size=12),
       rate=st.sampled_from([0.5, 1.0, 2.0, 5.0]))
def test_history_is_bounded_ordered_and_never_the_current_reading(kept_kb: Any,
                                                                  gaps: list[float],
                                                                  rate: float) -> None:
    """Whatever the sensor's timing against the cycles: at most the declared readings, oldest
    first, each an earlier reading than the current one, none twice."""
    stamps = np.cumsum([1.0, *gaps])
    rings = np.vstack([RINGS[i % len(RINGS)] + 0.001 * i for i in range(len(stamps))])
    samples = [Sample(float(t), "ultrasonics", "ranges", ring) for t, ring in zip(stamps, rings)]
    firsts = [str(v) for v in rings[:, 0]]
    for record in PerceptualProcess(kept_kb, "door_sonar", rate=rate).run(samples):
        seen = record.beliefs.get("ultrasonics", {}).get("feature")
        if not seen:
            continue
        current = firsts.index(seen["ranges"][0])
        assert seen["history"] <= 3
        if seen["history"]:
            earlier = [firsts.index(v) for v in seen["history_first"]]
            assert earlier == sorted(set(earlier)) and earlier[-1] < current
            ages = seen["ages"]
            assert all(a > b for a, b in zip(ages, ages[1:])) and ages[-1] > 0

"""sfxeh.io.groundtruth: reading a log's ground truth and scoring cycle records against it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from sfxeh.common.errors import InputError
from sfxeh.io.groundtruth import Event, GroundTruth, load_truth, score

T0 = 1000.0
TRUTH = GroundTruth(T0, (Event("dim", 2.0, 5.0, "environmental_change", "cam"),),
                    present=((0.0, 10.0),))


def cycle(t: float, *, failure: str | None = None, causes: list[dict[str, Any]] | None = None,
          removed: list[str] | None = None, restored: list[str] | None = None,
          fused: tuple[float, float, float] | None = (0.9, 0.0, 0.1)) -> dict[str, Any]:
    return {"stamp": T0 + t,
            "failure": {"errors": [{"kind": failure, "sensors": ["cam"]}]} if failure else None,
            "causes": causes or [],
            "recovery": {"removed": removed or [], "added": []} if removed is not None else None,
            "restored": [{"sensor": s} for s in restored or []],
            "fused": None if fused is None else dict(zip(("support", "against", "dontknow"),
                                                          fused))}


ENV = {"type": "environmental_change", "sensors": ["cam"], "scheme": "prune"}
ERRANT = {"type": "errant_expectation", "sensors": [], "scheme": "alert_planner"}


def timeline(**extra: dict[float, dict[str, Any]]) -> list[dict[str, Any]]:
    records = {t / 2: cycle(t / 2) for t in range(0, 20)}
    records[2.5] = cycle(2.5, failure="high_conflict", causes=[ENV], removed=["cam"])
    records[6.0] = cycle(6.0, restored=["cam"])
    for t, record in extra.get("replace", {}).items():
        records[t] = record
    return [records[t] for t in sorted(records)]


def test_a_detected_and_restored_event_is_scored_with_its_delays() -> None:
    result = score(timeline(), TRUTH)
    [event] = result.events
    assert (event.detected_at, event.detection_delay, event.detection_cycles) == (2.5, 0.5, 1)
    assert event.repair == "prune"
    assert (event.restored_at, event.restoration_delay, event.restoration_cycles) == (6.0, 1.0, 2)
    assert result.passed and result.false_alarms == [] and result.healthy_failures == []
    # 0-2 s (4 cycles) and 6-9.5 s (8 cycles) are healthy: the event lasts until the restoration
    assert result.healthy_cycles == 12
    assert result.percept_correct == result.fused_cycles == 20


def test_an_event_never_classified_is_not_detected_and_fails_the_truth() -> None:
    records = [r for r in timeline() if r["stamp"] != T0 + 2.5]
    result = score(records, TRUTH)
    assert result.events[0].detected_at is None and not result.passed
    assert "dim (environmental_change of cam, 2-5 s): NOT detected" in result.lines()[0]


def test_a_cause_on_a_healthy_stretch_is_a_false_alarm() -> None:
    wrong = {"type": "sensor_malfunction", "sensors": ["sonar"], "scheme": "prune"}
    records = timeline(replace={8.0: cycle(8.0, failure="high_conflict", causes=[wrong],
                                           removed=["sonar"])})
    result = score(records, TRUTH)
    assert result.false_alarms == [(8.0, "classified sensor_malfunction:sonar")]
    assert not result.passed


def test_an_errant_expectation_on_a_healthy_stretch_is_listed_not_a_false_alarm() -> None:
    records = timeline(replace={t: cycle(t, failure="high_uncertainty", causes=[ERRANT],
                                         removed=[], fused=None) for t in (8.0, 8.5, 9.0)})
    result = score(records, TRUTH)
    assert result.passed and result.false_alarms == []
    assert result.to_json()["healthy_failures"] == [
        {"from_s": 8.0, "to_s": 9.0, "cycles": 3, "failures": ["high_uncertainty"],
         "causes": ["errant_expectation"]}]


def test_a_return_while_the_event_lasts_is_flapping() -> None:
    records = timeline(replace={3.5: cycle(3.5, restored=["cam"])})
    result = score(records, TRUTH)
    assert result.events[0].flapped == 1 and not result.passed


def test_a_cause_of_another_sensor_during_the_event_is_counted() -> None:
    other = {"type": "sensor_malfunction", "sensors": ["sonar"], "scheme": "prune"}
    records = timeline(replace={3.0: cycle(3.0, failure="high_conflict", causes=[other])})
    assert score(records, TRUTH).events[0].other_causes == {"sensor_malfunction:sonar": 1}


def test_the_percept_on_the_wrong_side_is_counted() -> None:
    records = timeline(replace={12.0 / 2: cycle(6.0, restored=["cam"], fused=(0.0, 0.8, 0.2))})
    result = score(records, GroundTruth(T0, TRUTH.events, present=((0.0, 10.0),)))
    assert (result.percept_correct, result.fused_cycles) == (19, 20)


def test_the_shipped_format_loads(tmp_path: Path) -> None:
    path = tmp_path / "truth.yaml"
    path.write_text("t0: 5.0\nevents:\n  - {event: a, onset: 1, end: 2, cause: c, sensor: s}\n"
                    "present:\n  - [0, 1.5]\n")
    assert load_truth(path) == GroundTruth(5.0, (Event("a", 1.0, 2.0, "c", "s"),), ((0.0, 1.5),))


@pytest.mark.parametrize("text, message", [
    ("t0: 5.0\n", "events: expected a non-empty list"),
    ("events: []\n", "t0: expected a finite number"),
    ("t0: 1\nevents:\n  - {event: a, onset: 3, end: 2, cause: c, sensor: s}\n",
     "truth.yaml:3: events[0]: end 2.0 is not after onset 3.0"),
    ("t0: 1\nevents:\n  - {event: a, onset: 1, cause: c, sensor: s}\n",
     "truth.yaml:3: events[0]: missing end"),
    ("t0: 1\nevents:\n  - {event: a, onset: 1, end: 2, cause: c, sensor: s}\npresent: [[2, 1]]\n",
     "present[0]: to 1.0 is before from 2.0"),
    ("t0: 1\nevents:\n  - {event: a, onset: 1, end: 2, cause: c, sensor: s}\nwhen: 3\n",
     "unknown field(s) when"),
    ("t0: [1\n", "YAML error"),
])
def test_a_wrong_ground_truth_names_the_file_line_and_field(tmp_path: Path, text: str,
                                                            message: str) -> None:
    path = tmp_path / "truth.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=None) as error:
        load_truth(path)
    assert message in str(error.value) and "truth.yaml" in str(error.value)


def test_a_missing_ground_truth_file_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_truth(tmp_path / "absent.yaml")

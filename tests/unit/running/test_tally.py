"""The campaign's tally: confusion, precision and recall, masked against missed, false alarms,
and a report that does not depend on the order in which batches come back."""

from __future__ import annotations

from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from campaign_fakes import fake_record
from sfxeh.running.tally import Tally

DIM = {"type": "environmental_change", "sensors": ["bw_camera"], "precondition": "light_intensity"}
SONAR = {"type": "sensor_malfunction", "sensors": ["ultrasonics"], "precondition": None}
COLOUR = {"type": "sensor_malfunction", "sensors": ["color_camera"], "precondition": None}
ERRANT = {"type": "errant_expectation", "sensors": [], "precondition": None}


def record(index: int, faults: list[dict[str, Any]], causes: list[dict[str, Any]], *,
           failed: bool = True, method: str = "sfxeh", correct_side: bool = True,
           tests: int = 2) -> dict[str, Any]:
    return {"index": index, "seed": 0, "method": method,
            "faults": [{"id": f"f{n}_{c['type']}", "cause": c, "params": {}}
                       for n, c in enumerate(faults)],
            "failed": failed, "masked": bool(faults) and not failed, "causes": causes,
            "recovery": "prune" if failed else None, "correct_side": correct_side,
            "tests": tests if failed else 0, "handling_ms": 1.0 + index, "error": None}


def report_of(*records: dict[str, Any]) -> dict[str, Any]:
    tally = Tally()
    tally.add_batch(records)
    return tally.report()


def cell(section: dict[str, Any], level: str, row: str, column: str) -> int:
    matrix = section["confusion"][level]
    return matrix["counts"][matrix["rows"].index(row)][matrix["columns"].index(column)]


def test_a_right_diagnosis_is_on_the_diagonal_with_precision_and_recall_one() -> None:
    section = report_of(record(0, [DIM], [DIM]))["methods"]["sfxeh"]
    assert cell(section, "type", "environmental_change", "environmental_change") == 1
    assert cell(section, "sensor", "environmental_change:bw_camera",
                "environmental_change:bw_camera") == 1
    assert cell(section, "precondition", "environmental_change:light_intensity",
                "environmental_change:light_intensity") == 1
    label = section["causes"]["sensor"]["environmental_change:bw_camera"]
    assert (label["precision"], label["recall"], label["hits"]) == (1.0, 1.0, 1)
    assert section["exact"] == {"cases": 1, "correct": 1, "rate": 1.0}
    assert section["missed"] == section["spurious"] == 0


def test_a_malfunction_taken_for_another_is_off_the_diagonal_missed_and_spurious() -> None:
    section = report_of(record(0, [SONAR], [COLOUR]))["methods"]["sfxeh"]
    assert cell(section, "sensor", "sensor_malfunction:ultrasonics",
                "sensor_malfunction:color_camera") == 1
    # at the type level it was right: the same type
    assert cell(section, "type", "sensor_malfunction", "sensor_malfunction") == 1
    causes = section["causes"]["sensor"]
    assert causes["sensor_malfunction:ultrasonics"]["recall"] == 0.0
    assert causes["sensor_malfunction:color_camera"]["precision"] == 0.0
    assert section["exact"]["correct"] == 0
    assert section["per_fault"]["f0_sensor_malfunction"]["accuracy"] == 0.0


def test_a_fault_that_does_not_make_fusion_fail_is_masked_not_missed() -> None:
    section = report_of(record(0, [SONAR], [], failed=False),
                        record(1, [SONAR], [SONAR]))["methods"]["sfxeh"]
    assert section["faulted"]["masked"] == 1
    assert section["missed"] == 0
    assert section["causes"]["type"]["sensor_malfunction"]["recall"] == 1.0
    assert section["per_fault"]["f0_sensor_malfunction"] == {
        "cases": 2, "masked": 1, "failed": 1, "diagnosed": 1, "as_finding": 0, "with_findings": 0,
        "accuracy": 1.0}


def test_a_masked_fault_beside_one_that_shows_is_neither_missed_nor_spurious() -> None:
    both = record(0, [DIM, SONAR], [DIM])
    both["masked"] = ["f1_sensor_malfunction"]
    found_anyway = record(1, [DIM, SONAR], [DIM, SONAR])
    found_anyway["masked"] = ["f1_sensor_malfunction"]
    section = report_of(both, found_anyway)["methods"]["sfxeh"]
    assert section["missed"] == section["spurious"] == 0
    assert section["exact"] == {"cases": 2, "correct": 2, "rate": 1.0}
    assert section["faulted"]["masked_causes"] == 2 and section["faulted"]["masked"] == 0
    assert section["per_fault"]["f1_sensor_malfunction"]["masked"] == 2


def test_an_errant_expectation_is_where_a_miss_went_not_a_spurious_cause() -> None:
    section = report_of(record(0, [SONAR], [ERRANT]))["methods"]["sfxeh"]
    assert cell(section, "type", "sensor_malfunction", "errant_expectation") == 1
    assert section["missed"] == 1 and section["spurious"] == 0
    assert "errant_expectation" not in section["causes"]["type"]


def test_false_alarms_are_causes_classified_on_healthy_controls() -> None:
    section = report_of(record(0, [], [SONAR]), record(1, [], [ERRANT]),
                        record(2, [], [], failed=False))["methods"]["sfxeh"]
    assert section["controls"] == {"cases": 3, "failed": 2, "false_alarms": 1,
                                   "false_alarm_rate": 0.3333}
    assert cell(section, "type", "(none)", "sensor_malfunction") == 1
    assert cell(section, "type", "(none)", "errant_expectation") == 1
    assert section["spurious"] == 1


def test_the_papers_termination_missing_a_malfunction_behind_a_change_is_counted() -> None:
    data = report_of(record(0, [DIM, SONAR], [DIM], method="paper"),
                     record(0, [DIM, SONAR], [DIM, SONAR], method="sfxeh"))
    paper, sfxeh = data["methods"]["paper"], data["methods"]["sfxeh"]
    assert paper["malfunction_behind_change"] == {"cases": 1, "change_found": 1,
                                                  "malfunction_missed": 1, "rate": 1.0}
    assert sfxeh["malfunction_behind_change"]["malfunction_missed"] == 0
    assert cell(paper, "type", "sensor_malfunction", "(none)") == 1
    assert data["comparison"] == {
        "cases": 1, "verdicts": {"paper:wrong+sfxeh:right": 1},
        "malfunction_behind_change": {"cases": 1, "verdicts": {"paper:missed+sfxeh:found": 1}}}


def test_recovery_tests_and_handling_times_count_handled_cases_only() -> None:
    data = report_of(record(0, [DIM], [DIM], correct_side=True, tests=2),
                     record(1, [DIM], [DIM], correct_side=False, tests=4),
                     record(2, [DIM], [], failed=False))
    section = data["methods"]["sfxeh"]
    assert section["recovery"]["handled"] == 2 and section["recovery"]["rate"] == 0.5
    assert section["tests"] == {"handlings": 2, "total": 6, "mean": 3.0}
    assert data["timings"]["sfxeh"] == {"handlings": 2, "handling_ms_p50": 1.0,
                                        "handling_ms_p99": 2.0}


def test_an_injection_error_is_counted_apart_and_nowhere_else() -> None:
    broken = {"index": 0, "seed": 0, "method": "sfxeh", "faults": [],
              "error": {"kind": "injection", "reason": "injector raised"}}
    section = report_of(broken)["methods"]["sfxeh"]
    assert section["cases"] == 1 and section["errors"] == {"injection": 1}
    assert section["controls"]["cases"] == 0


@settings(max_examples=25, deadline=None)
@given(cases=st.integers(1, 60), seed=st.integers(0, 10_000),
       cuts=st.lists(st.integers(1, 59), max_size=6), order=st.randoms())
def test_the_report_is_the_same_whatever_order_batches_come_back(cases: int, seed: int,
                                                                  cuts: list[int],
                                                                  order: Any) -> None:
    records = [fake_record(seed, i, m) for i in range(cases) for m in ("paper", "sfxeh")]
    whole = Tally()
    whole.add_batch(records)
    bounds = sorted({0, cases, *[c for c in cuts if c < cases]})
    batches = [[r for r in records if lo <= r["index"] < hi] for lo, hi in zip(bounds, bounds[1:])]
    order.shuffle(batches)
    merged = Tally()
    for batch in batches:
        part = Tally()
        part.add_batch(order.sample(batch, len(batch)))
        merged.merge(part)
    assert merged.report() == whole.report()


LIGHTS_OFF = {"type": "environmental_change", "sensors": ["bw_camera", "color_camera"],
              "precondition": "light_intensity"}
DARK_COLOUR = {"type": "environmental_change", "sensors": ["color_camera"],
               "precondition": "light_intensity"}


def test_a_cause_on_a_body_outside_the_failure_reported_as_a_finding_is_no_miss() -> None:
    """The lights go out for both cameras, but only the b&w body failed (high uncertainty): the
    handler names the b&w camera's violation as the cause and reports the colour camera's as a
    finding. That is found as a finding, neither a hit nor a miss, and the case is exact."""
    found = dict(record(0, [LIGHTS_OFF], [DIM]), findings=[DARK_COLOUR])
    section = report_of(found)["methods"]["sfxeh"]
    assert section["missed"] == 0 and section["spurious"] == 0
    assert section["found_as_finding"] == {"causes": 1,
                                           "by_label": {"environmental_change:color_camera": 1}}
    assert section["exact"] == {"cases": 1, "correct": 1, "rate": 1.0}
    fault = section["per_fault"]["f0_environmental_change"]  # the failure's part was found
    assert (fault["diagnosed"], fault["with_findings"], fault["as_finding"]) == (1, 1, 0)
    assert fault["accuracy"] == 1.0
    assert "environmental_change:color_camera" not in section["confusion"]["sensor"]["rows"]


def test_a_fault_wholly_outside_the_failure_found_as_a_finding_leaves_the_share() -> None:
    """A dark colour camera whose body did not fail, beside a sonar malfunction that made
    fusion fail: the colour camera's violation is a finding."""
    case = dict(record(0, [SONAR, DARK_COLOUR], [SONAR]), findings=[DARK_COLOUR])
    section = report_of(case)["methods"]["sfxeh"]
    fault = section["per_fault"]["f1_environmental_change"]
    assert (fault["failed"], fault["diagnosed"], fault["as_finding"]) == (1, 0, 1)
    assert fault["accuracy"] is None and section["exact"]["correct"] == 1


def test_a_cause_neither_classified_nor_found_is_still_a_miss() -> None:
    section = report_of(record(0, [LIGHTS_OFF], [DIM]))["methods"]["sfxeh"]
    assert section["found_as_finding"]["causes"] == 0
    assert section["exact"]["correct"] == 0
    assert cell(section, "sensor", "environmental_change:color_camera", "(none)") == 1


def test_a_finding_on_a_sensor_nothing_was_injected_on_is_not_counted() -> None:
    section = report_of(dict(record(0, [DIM], [DIM]), findings=[COLOUR]))["methods"]["sfxeh"]
    assert section["found_as_finding"]["causes"] == 0 and section["spurious"] == 0
    assert section["exact"]["correct"] == 1

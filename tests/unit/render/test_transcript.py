"""The paper's simulator transcript (sfxeh.render.transcript): Figures 5a, 5b, 6a and 6b line by line.

The shipped scenarios give the real data; a few tests edit that data to reach outcomes no shipped
scenario produces (an errored test), since the transcript renders whatever ``result_json`` holds.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path
from typing import Any, Sequence

import pytest

from sfxeh.handling.handler import ExceptionHandler
from sfxeh.render.account import render, render_text
from sfxeh.io.scenario import load_scenario
from sfxeh.render.transcript import _lower, belief_entry, render_paper

REPO = Path(__file__).resolve().parents[3]
SCENARIOS = REPO / "scenarios"
OUTDOOR = REPO / "tests" / "data" / "outdoor_scenarios"


def handled(path: Path, method: str | None = None) -> tuple[dict[str, Any], Any]:
    """The data `sfxeh run` renders (the result's JSON with the scenario's name and beliefs)."""
    scenario = load_scenario(path, method)
    data = scenario.run().to_json(str(path))
    data["name"] = scenario.name
    data["beliefs"] = scenario.beliefs_json()
    return data, scenario.kb


def transcript(path: Path, method: str | None = None) -> list[str]:
    data, kb = handled(path, method)
    return render_paper(data, kb).splitlines()


def assert_in_order(lines: Sequence[str], expected: Sequence[str]) -> None:
    """Each expected line is a whole line of the transcript, after the one before it."""
    at = 0
    for want in expected:
        try:
            at = lines.index(want, at) + 1
        except ValueError:
            raise AssertionError(f"{want!r} not found after line {at}: "
                                 f"{list(lines[max(0, at - 3):at + 3])}") from None


def block(lines: Sequence[str], begin: str, end: str, nth: int = 0) -> list[str]:
    """The lines from the nth ``begin`` to the ``end`` after it."""
    starts = [i for i, line in enumerate(lines) if line == begin]
    start = starts[nth]
    return list(lines[start:lines.index(end, start) + 1])


EXCEPTION = "******EXCEPTION: HIGH CONFLICT*******"
NO_EXCEPTIONS = "******NO EXCEPTIONS*******"

FIGURE_5B = [
    "Welcome to error classification!!!",
    "Body of evidence 0: Sensor type is ultrasonics",
    "Body of evidence 1: Sensor type is black and white camera",
    "Body of evidence 2: Sensor type is color camcorder",
    "STEP 1: Identification of suspect bodies of evidence",
    "Suspect body of evidence: 0",
    "Suspect body of evidence: 1",
    "Suspect body of evidence: 2",
    "STEP 2: Generation of candidate hypotheses (tests)",
    "Check intensity",
    "This test challenges an environmental pre_cond",
    "Ultrasonic diagnostic",
    "This is a suspect sensor diagnostic",
    "B and W camera diagnostic",
    "This is a suspect sensor diagnostic",
    "Color camera diagnostic",
    "This is a suspect sensor diagnostic",
    "STEP 3: Execution of tests",
    "Test 1: testing for environmental change",
    "This is an intensity challenge function",
    "thresholds bw_camera: 110 color_camera: 100",
    "mean bw_camera: 72.581 color_camera: 113.087",
    "*****VIOLATION: B&W MINIMUM INTENSITY THRESHOLD*****",
    "returnval for intensity is: 0x2",
    "Test 2: ultrasonic diagnostic not run: testing complete",
    "Test 3: B and W camera diagnostic not run: testing complete",
    "Test 4: color camera diagnostic not run: testing complete",
    "******CONFIRMED TEST LIST******",
    "Intensity change confirmed",
    "Testing complete/successful",
    "ERROR CLASSIFICATION COMPLETE!!!",
]
FIGURE_6A = [
    "Welcome (bienvenidos) to error recovery!!!",
    "Description/sensor nodes in original sensing plan",
    "Desc/sensor node: 0 ultrasonics",
    "Desc/sensor node: 1 black and white camera",
    "Desc/sensor node: 2 color camera",
    "Intensity change recovery",
    "Description/sensor nodes in repaired sensing plan",
    "Desc/sensor node: 0 ultrasonics",
    "Desc/sensor node: 1 color camera",
    "ERROR RECOVERY COMPLETE",
]
FIGURE_6B = [
    "BEGIN SFX EXECUTION",
    "Type: description", "Description: Cornerness", "Sensor: Ultrasonics", "Belief:",
    "Support: 1.00", "Against: 0.00", "Don't Know: 0.00", "Conflict: 0.00",
    "Failure Status: NO_PS_FAILURE",
    "Type: description", "Description: Color", "Sensor: Sony- Videocam", "Belief:",
    "Support: 1.00", "Against: 0.00", "Don't Know: 0.00", "Conflict: 0.00",
    "Failure Status: NO_PS_FAILURE",
    "No failures",
    "Fusion step returned SUCCESS",
    "Type: percept", "Name: Door", "Total Belief:",
    "Support: 1.00", "Against: 0.00", "Don't Know: 0.00", "Conflict: 0.00",
    "Failure Status: NO_FS_FAILURE",
    NO_EXCEPTIONS,
]


# -- the paper's demonstration (section 4.2) --------------------------------------------------------


@pytest.fixture(scope="module")
def demo() -> list[str]:
    return transcript(SCENARIOS / "01_dim_lights.yaml", "paper")


def test_demo_follows_figures_5b_6a_and_6b_in_order(demo: list[str]) -> None:
    assert_in_order(demo, FIGURE_5B + FIGURE_6A + FIGURE_6B)
    assert demo[-1] == NO_EXCEPTIONS


def test_demo_begins_with_figure_5a_inputs_and_the_high_conflict_they_raise(demo: list[str]) -> None:
    first = demo[:demo.index("Welcome to error classification!!!")]
    assert_in_order(first, [
        "Enter belief for Cornerness (Ultrasonics):",
        "Support: 1.00  Against: 0.00  Don't know: 0.00",
        "Enter belief for Edges (Black and White Camera):",
        "Support: 0.00  Against: 1.00  Don't know: 0.00",
        "Enter belief for Color (Color Camera):",
        "BEGIN SFX EXECUTION",
        "Description: Edges", "Support: 0.00", "Against: 1.00",
        "Fusion step returned FAILURE",
        "Type: percept", "Name: Door", "Total Belief: none", "Conflict: 1.00",
        "Failure Status: HIGH CONFLICT",
        EXCEPTION,
    ])
    # Figure 5a: every body of evidence is in the high conflict, none failed pre-processing
    assert first.count("Failure Status: HIGH CONFLICT") == 4
    assert "Failure Status: NO_PS_FAILURE" not in first and "No failures" not in first


def test_demo_prunes_the_bw_node_so_resumed_fusion_has_no_edges(demo: list[str]) -> None:
    resumed = demo[demo.index("ERROR RECOVERY COMPLETE"):]
    assert "Description: Edges" not in resumed
    assert "Sensor: Black and White Camera" not in resumed
    assert demo.count("BEGIN SFX EXECUTION") == 2


def test_the_diagnostics_are_listed_but_not_run_under_the_papers_termination(demo: list[str]) -> None:
    step3 = demo[demo.index("STEP 3: Execution of tests"):demo.index("******CONFIRMED TEST LIST******")]
    assert [line for line in step3 if line.startswith("Test ")] == [
        "Test 1: testing for environmental change",
        "Test 2: ultrasonic diagnostic not run: testing complete",
        "Test 3: B and W camera diagnostic not run: testing complete",
        "Test 4: color camera diagnostic not run: testing complete",
    ]
    assert not any("diagnostic function" in line for line in step3)


def test_sfxehs_termination_runs_the_diagnostics_the_violation_does_not_explain() -> None:
    lines = transcript(SCENARIOS / "01_dim_lights.yaml", "sfxeh")
    assert_in_order(lines, [
        "returnval for intensity is: 0x2",
        "Test 2: testing for sensor malfunction",
        "This is an ultrasonics diagnostic function",
        "Ultrasonics malfunction denied",
        "Test 3: B and W camera diagnostic not run: explained by a confirmed "
        "environmental change",
        "Test 4: testing for sensor malfunction",
        "Color camera malfunction denied",
        "******CONFIRMED TEST LIST******",
        "Intensity change confirmed",
    ])


# -- what the figures do not show ----------------------------------------------------------------------


def test_several_rounds_give_one_classification_and_recovery_block_each() -> None:
    lines = transcript(SCENARIOS / "09a_change_and_malfunction_paper_rule.yaml")
    assert lines.count("Welcome to error classification!!!") == 2
    assert lines.count("Welcome (bienvenidos) to error recovery!!!") == 2
    assert lines.count("BEGIN SFX EXECUTION") == 3
    assert_in_order(lines, [
        EXCEPTION,
        "EXCEPTION HANDLING ROUND 1 OF 2",
        "Welcome to error classification!!!",
        "Intensity change confirmed",
        "Intensity change recovery",
        "Desc/sensor node: 1 color camera",
        "ERROR RECOVERY COMPLETE",
        "BEGIN SFX EXECUTION",              # the repaired plan fails again ...
        EXCEPTION,
        "EXCEPTION HANDLING ROUND 2 OF 2",   # ... so the handler runs a second round
        "Welcome to error classification!!!",
        "Body of evidence 0: Sensor type is ultrasonics",
        "Body of evidence 1: Sensor type is color camcorder",
        "Test 1: testing for sensor malfunction",
        "*****MALFUNCTION: ULTRASONICS*****",
        "Color camera malfunction denied",
        "Ultrasonics malfunction confirmed",
        "Ultrasonics malfunction recovery",
        "Description/sensor nodes in repaired sensing plan",
        "Desc/sensor node: 0 color camera",
        "ERROR RECOVERY COMPLETE",
        "BEGIN SFX EXECUTION",
        "Failure Status: NO_FS_FAILURE",
        NO_EXCEPTIONS,
    ])
    round2 = block(lines, "Welcome to error classification!!!", "ERROR CLASSIFICATION COMPLETE!!!", 1)
    assert "Body of evidence 2: Sensor type is color camcorder" not in round2


def test_errant_expectation_alerts_the_planner_without_a_recovery_block() -> None:
    data, kb = handled(SCENARIOS / "06_errant_expectation.yaml")
    lines = render_paper(data, kb).splitlines()
    assert_in_order(lines, [
        "Test 1: testing for environmental change",
        "returnval for intensity is: 0x0",
        "Intensity change denied",
        "Ultrasonics malfunction denied",
        "Black and white camera malfunction denied",
        "Color camera malfunction denied",
        "******CONFIRMED TEST LIST******",
        "No test confirmed",
        "Testing complete/unsuccessful",
        "Cause not identified: errant expectation assumed",
        "ERROR CLASSIFICATION COMPLETE!!!",
        "PLANNER ALERTED!!!",
        data["alert"],
    ])
    assert "Welcome (bienvenidos) to error recovery!!!" not in lines
    assert not any(line.startswith("*****VIOLATION") for line in lines)
    assert lines.count("BEGIN SFX EXECUTION") == 1


def test_missing_data_fails_pre_processing_and_suspects_only_its_body() -> None:
    lines = transcript(SCENARIOS / "04_missing_data.yaml")
    first = lines[:lines.index("Welcome to error classification!!!")]
    assert_in_order(first, [
        "Description: Color", "Sensor: Sony- Videocam", "Belief:",
        "Support: 0.00", "Against: 0.00", "Don't Know: 1.00",
        "Failure Status: MISSING DATA",
        "Pre-processing step returned FAILURE",
        "******EXCEPTION: MISSING DATA*******",
    ])
    assert "Fusion step returned FAILURE" not in first and "Type: percept" not in first
    step1 = lines[lines.index("STEP 1: Identification of suspect bodies of evidence"):
                  lines.index("STEP 2: Generation of candidate hypotheses (tests)")]
    assert step1[1:] == ["Suspect body of evidence: 2"]
    assert_in_order(lines, [
        "*****MALFUNCTION: COLOR CAMERA*****",
        "Color camera malfunction confirmed",
        "Color camera malfunction recovery",
        "Desc/sensor node: 1 black and white camera",
        "ERROR RECOVERY COMPLETE",
        "Failure Status: NO_FS_FAILURE",
    ])


def test_a_return_to_step_1_lists_the_widened_suspects_and_their_tests() -> None:
    lines = transcript(SCENARIOS / "10_nothing_found_widens_suspects.yaml")
    assert_in_order(lines, [
        "Failure Status: HIGH UNCERTAINTY",
        "STEP 1: Identification of suspect bodies of evidence",
        "Suspect body of evidence: 2",
        "Test 2: testing for sensor malfunction",
        "Color camera malfunction denied",
        "No hypothesis confirmed: return to STEP 1 with more suspects",
        "STEP 1: Identification of suspect bodies of evidence",
        "Suspect body of evidence: 0",
        "Suspect body of evidence: 1",
        "STEP 2: Generation of candidate hypotheses (tests)",
        "Ultrasonic diagnostic",
        "B and W camera diagnostic",
        "STEP 3: Execution of tests",
        "Test 3: testing for sensor malfunction",
        "Test 4: testing for sensor malfunction",
        "No test confirmed",
        "PLANNER ALERTED!!!",
    ])


def test_a_timed_out_test_and_the_tests_after_a_confirmed_change() -> None:
    lines = transcript(SCENARIOS / "13_test_timeout.yaml")
    assert_in_order(lines, [
        "Test 2: testing for sensor malfunction",
        "This is an ultrasonics diagnostic function",
        "no answer within its budget of 0.600 s",
        "Test 2 timed out",
        "Test 3: black and white camera diagnostic not run: explained by a confirmed "
        "environmental change",
    ])


def test_an_errored_test_is_said_to_have_failed_to_run() -> None:
    data, kb = handled(SCENARIOS / "06_errant_expectation.yaml")
    test = data["trace"]["tests"][1]
    test.update(outcome="error", evidence={}, reason="ValueError: the scan file is empty")
    lines = render_paper(data, kb).splitlines()
    assert_in_order(lines, [
        "Test 2: testing for sensor malfunction",
        "This is an ultrasonics diagnostic function",
        "ValueError: the scan file is empty",
        "Test 2 failed to run",
        "Test 3: testing for sensor malfunction",
    ])


def test_inconclusive_challenge_names_the_sensor_it_could_not_judge() -> None:
    lines = transcript(SCENARIOS / "03_simultaneous_malfunction.yaml")
    assert_in_order(lines, [
        "Test 1: testing for environmental change",
        "problems bw_camera: constant frame without sensor noise (std 0.00, noise 0.00) says "
        "nothing about the light",
        "*****INCONCLUSIVE: BLACK AND WHITE CAMERA*****",
        "returnval for intensity is: 0x0",
        "Intensity change inconclusive",
        "Ultrasonics malfunction confirmed",
        "Black and white camera malfunction confirmed",
        "Ultrasonics malfunction recovery",
        "Black and white camera malfunction recovery",
        "Desc/sensor node: 0 color camera",
    ])


def test_replace_and_new_plan_say_what_recovery_did() -> None:
    replaced = transcript(SCENARIOS / "11_replace_bw_with_ir.yaml")
    assert_in_order(replaced, [
        "Intensity change recovery",
        "Diagnostic of backup ir_camera: denied (ir_camera works: mean 129.1, std 73.2, noise 0.7, "
        "0.0% saturated)",
        "Replacing black and white camera with backup infrared camera",
        "Description/sensor nodes in repaired sensing plan",
        "Desc/sensor node: 1 infrared camera",
        "Sensor: Infrared Camera",
        NO_EXCEPTIONS,
    ])
    replanned = transcript(SCENARIOS / "08_new_plan.yaml")
    assert_in_order(replanned, [
        "Ultrasonics malfunction recovery",
        "New sensing plan door_vision selected from the sensing strategy",
        "Description/sensor nodes in new sensing plan",
        "Desc/sensor node: 0 black and white camera",
        "Desc/sensor node: 1 color camera",
        "ERROR RECOVERY COMPLETE",
    ])


def test_a_backup_that_fails_its_diagnostic_is_said_before_the_prune() -> None:
    lines = transcript(SCENARIOS / "12_backup_fails_its_diagnostic.yaml")
    recovery = block(lines, "Welcome (bienvenidos) to error recovery!!!", "ERROR RECOVERY COMPLETE")
    assert [line for line in recovery if "backup" in line.lower()] == [
        "Diagnostic of backup ir_camera: confirmed (ir_camera: constant frame without sensor noise "
        "(std 0.00 < 2, noise 0.00 < 0.2, mean 0.0): a dead camera or a cut line)"]
    assert "Desc/sensor node: 1 color camera" in recovery


def test_like_sensors_share_a_body_of_evidence() -> None:
    lines = transcript(SCENARIOS / "07_like_sensors.yaml")
    assert_in_order(lines, [
        "Sensor: Left Sonar Arc, Right Sonar Arc",
        "Support: -",                        # total conflict between the two arcs
        "Conflict: 1.00",
        "Body of evidence 0: Sensor type is left sonar arc, right sonar arc",
        "Suspect body of evidence: 0 (left sonar arc)",
        "Suspect body of evidence: 0 (right sonar arc)",
        "Left sonar arc malfunction confirmed",
        "Desc/sensor node: 0 left sonar arc, right sonar arc",
        "Description/sensor nodes in repaired sensing plan",
        "Desc/sensor node: 0 right sonar arc",
    ])


def test_a_recovery_that_finds_no_applicable_scheme_fails_and_alerts_the_planner() -> None:
    """Scenario 09c with a single handling round: the prune predicted to fail again is refused,
    as on any last round."""
    path = SCENARIOS / "09c_change_and_malfunction_paper_termination_only.yaml"
    scenario = load_scenario(path)
    kb = replace(scenario.kb, max_rounds=1)
    data = scenario.run(ExceptionHandler(kb)).to_json(str(path))
    data["name"], data["beliefs"] = scenario.name, scenario.beliefs_json()
    lines = render_paper(data, kb).splitlines()
    assert_in_order(lines, ["Intensity change recovery", "No recovery scheme applicable",
                            "ERROR RECOVERY FAILED", "PLANNER ALERTED!!!", data["alert"]])
    assert "ERROR RECOVERY COMPLETE" not in lines


def test_no_failure_is_one_sfx_execution_without_exceptions() -> None:
    lines = transcript(SCENARIOS / "20_data_lights_on.yaml")
    assert "Welcome to error classification!!!" not in lines
    assert lines.count("BEGIN SFX EXECUTION") == 1 and lines[-1] == NO_EXCEPTIONS
    assert_in_order(lines, ["Belief for Cornerness (Ultrasonics) from sensor data "
                            "(ultrasonics:cornerness):", "BEGIN SFX EXECUTION"])


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_scenario_shows_each_test_round_and_execution_once(path: Path) -> None:
    data, kb = handled(path)
    lines = render_paper(data, kb).splitlines()
    rounds = data["rounds"] or ([data["trace"]] if data.get("trace") else [])
    numbered = [line.split(":", 1)[0] for line in lines if line.startswith("Test ")
                and (":" in line) and line.split(":", 1)[0].split()[-1].isdigit()]
    assert numbered == [f"Test {n}" for r in rounds for n in range(1, len(r["tests"]) + 1)]
    assert lines.count("Welcome to error classification!!!") == len(rounds)
    assert lines.count("ERROR CLASSIFICATION COMPLETE!!!") == len(rounds)
    assert lines.count("BEGIN SFX EXECUTION") == 1 + sum(bool(r["resumed"]) for r in rounds)
    assert (lines[-1] == "******NO EXCEPTIONS*******") == (data["status"] in ("recovered",
                                                                                "replanned",
                                                                                "no_failure"))
    assert ("PLANNER ALERTED!!!" in lines) == (data["status"] == "planner_alerted")


# -- names come from the knowledge base ----------------------------------------------------------------


def test_another_knowledge_base_gets_its_own_names_and_the_gating_diagnostic() -> None:
    lines = transcript(OUTDOOR / "rain.yaml")
    assert_in_order(lines, [
        "Body of evidence 0: Sensor type is GPS",      # an acronym keeps its capitals
        "Body of evidence 1: Sensor type is lidar",
        "STEP 2: Generation of candidate hypotheses (tests)",
        "Rain gauge diagnostic",
        "This diagnostic checks a sensor used actively by the rain challenge",
        "Check rain",
        "This test challenges an environmental pre_cond",
        "Check satellite visibility",
        "GPS diagnostic",
        "This is a suspect sensor diagnostic",
        "Test 2: testing for environmental change",
        "This is a rain challenge function",
        "*****VIOLATION: LIDAR MAXIMUM RAIN THRESHOLD*****",
        "*****VIOLATION: CAMERA MAXIMUM RAIN THRESHOLD*****",
        "Rain change confirmed",
        "Rain change recovery",
        "Name: Trail ahead",
    ])
    text = "\n".join(lines).lower()
    for hallway_word in ("ultrasonic", "intensity", "door", "camcorder"):
        assert hallway_word not in text


def test_a_challenge_blocked_by_its_corroborators_diagnostic_is_not_run() -> None:
    data, kb = handled(OUTDOOR / "gauge_broken.yaml")
    lines = render_paper(data, kb).splitlines()
    blocked = next(t for t in data["trace"]["tests"] if t["name"] == "challenge:rain")
    assert_in_order(lines, [
        "This diagnostic checks a sensor used actively by the rain challenge",
        "*****MALFUNCTION: RAIN GAUGE (NOT A SUSPECT)*****",
        f"Test 2: check rain not run (inconclusive): {blocked['reason']}",
        "Test 3: testing for environmental change",
        "******CONFIRMED TEST LIST******",
        "Lidar malfunction confirmed",
        "Rain gauge malfunction found, not a suspect: a finding for the planner",
        "Testing complete/successful",
        "Lidar malfunction recovery",
    ])
    assert "Rain gauge malfunction confirmed" not in lines
    assert "Rain gauge malfunction recovery" not in lines


def test_a_violation_on_a_sensor_that_is_not_a_suspect_is_a_finding() -> None:
    data, kb = handled(SCENARIOS / "04_missing_data.yaml")
    challenge = data["trace"]["tests"][0]     # as if the b&w image had been dark as well
    challenge.update(outcome="denied", found=["bw_camera"], evidence={"bitmask": 1},
                     reason="no suspect violates light_intensity: bw_camera is not a suspect")
    data["trace"]["findings"] = [{"test": "challenge:light_intensity",
                                  "type": "environmental_change", "sensor": "bw_camera",
                                  "precondition": "light_intensity", "reason": "dark"}]
    lines = render_paper(data, kb).splitlines()
    assert_in_order(lines, [
        "*****VIOLATION: B&W MINIMUM INTENSITY THRESHOLD "
        "(NOT A SUSPECT)*****",
        "no suspect violates light_intensity: bw_camera is not a suspect",
        "returnval for intensity is: 0x1",
        "Intensity change denied",
        "******CONFIRMED TEST LIST******",
        "Color camera malfunction confirmed",
        "Intensity change found on black and white camera, not a suspect: a finding for "
        "the planner",
    ])


def test_a_finding_reused_as_the_cause_in_a_later_round_is_confirmed() -> None:
    data, kb = handled(SCENARIOS / "48_finding_becomes_a_cause_in_a_later_round.yaml")
    lines = render_paper(data, kb).splitlines()
    (reused,) = data["rounds"][1]["reused"]
    assert reused.startswith("challenge:light_intensity ")
    second = lines.index("EXCEPTION HANDLING ROUND 2 OF 2")
    assert_in_order(lines, [
        "*****VIOLATION: B&W MINIMUM INTENSITY THRESHOLD (NOT A SUSPECT)*****",
        "Intensity change denied",
        "Color camera malfunction confirmed",
        "EXCEPTION HANDLING ROUND 2 OF 2",
        "STEP 2: Generation of candidate hypotheses (tests)",
        "Check intensity " + reused.partition(" ")[2],
        "******CONFIRMED TEST LIST******",
        "Intensity change confirmed",
        "Testing complete/successful",
        "Intensity change recovery",
    ])
    assert "No test confirmed" not in lines[second:]


def test_like_sensors_are_each_checked_before_they_combine() -> None:
    lines = transcript(SCENARIOS / "24_dead_sonar_arc.yaml")
    first = lines[:lines.index("Welcome to error classification!!!")]
    assert_in_order(first, [
        "Sensor: Left Sonar Arc, Right Sonar Arc",
        "Like sensor: Left Sonar Arc", "Belief:", "Support: 0.00", "Against: 0.00",
        "Don't Know: 1.00", "Failure Status: MISSING DATA",
        "Like sensor: Right Sonar Arc", "Belief:", "Support: 0.90",
        "Failure Status: NO_PS_FAILURE",
        "Belief:", "Support: 0.90",                        # the set combined
        "Failure Status: MISSING DATA",                    # is the body's failure
        "Pre-processing step returned FAILURE",
    ])
    assert_in_order(lines, ["Suspect body of evidence: 0 (left sonar arc)",
                            "Left sonar arc malfunction confirmed",
                            "Desc/sensor node: 0 right sonar arc"])


def test_tests_not_run_again_are_named_after_step_2() -> None:
    rounds = transcript(SCENARIOS / "09a_change_and_malfunction_paper_rule.yaml")
    assert_in_order(rounds, ["EXCEPTION HANDLING ROUND 2 OF 2", "Ultrasonic diagnostic",
                             "Check intensity not run again: it ran in an earlier handling "
                             "round (confirmed)", "STEP 3: Execution of tests"])


@pytest.mark.parametrize("label, lowered", [
    ("Black and White Camera", "black and white camera"),
    ("Ultrasonics", "ultrasonics"),
    ("IR Camera", "IR camera"),
    ("GPS", "GPS"),
])
def test_labels_are_lowered_as_the_figures_write_sensor_types(label: str, lowered: str) -> None:
    assert _lower(label) == lowered


def test_belief_entry_is_figure_5as_echo() -> None:
    assert belief_entry((1.0, 0.0, 0.0)) == "Support: 1.00  Against: 0.00  Don't know: 0.00"


def test_render_picks_the_style_and_refuses_an_unknown_one() -> None:
    data, kb = handled(SCENARIOS / "01_dim_lights.yaml", "paper")
    assert render(data, kb, "paper") == render_paper(data, kb)
    assert render(data, kb) == render_text(data, kb)
    with pytest.raises(ValueError, match="unknown style 'fancy'"):
        render(data, kb, "fancy")


def test_the_transcript_does_not_change_the_data_it_renders() -> None:
    data, kb = handled(SCENARIOS / "09a_change_and_malfunction_paper_rule.yaml")
    before = copy.deepcopy(data)
    render_paper(data, kb)
    assert data == before


def test_without_a_knowledge_base_the_ids_stand_in_for_the_labels() -> None:
    data, _ = handled(SCENARIOS / "01_dim_lights.yaml", "paper")
    lines = render_paper(data).splitlines()
    assert_in_order(lines, ["Body of evidence 1: Sensor type is bw_camera",
                            "Bw_camera diagnostic",
                            "*****VIOLATION: BW_CAMERA LIGHT INTENSITY*****",
                            "Desc/sensor node: 1 bw_camera"])


def test_regression_a_test_that_ran_inconclusive_with_no_evidence_is_not_said_not_run() -> None:
    """A sensor module may answer inconclusive with no evidence in well under a millisecond; the
    transcript once took that shape for a blocked test.  Only the engine's ``not_run`` says a
    test was not run."""
    data, kb = handled(SCENARIOS / "06_errant_expectation.yaml")
    test = data["trace"]["tests"][0]
    assert test["not_run"] is None
    test.update(outcome="inconclusive", evidence={}, inconclusive=[], elapsed_ms=0.0,
                reason="the module could not judge")
    lines = render_paper(data, kb).splitlines()
    assert_in_order(lines, ["Test 1: testing for environmental change",
                            "the module could not judge", "Intensity change inconclusive"])
    assert not any(line.startswith("Test 1:") and "not run" in line for line in lines)


def test_regression_the_engines_code_not_its_wording_says_why_a_test_was_not_run() -> None:
    """Rewording the engine's reason must not change the figures' words for a test not run."""
    data, kb = handled(SCENARIOS / "13_test_timeout.yaml")
    skipped = next(t for t in data["trace"]["tests"] if t["not_run"] == "explained")
    skipped["reason"] = "reworded by a later version of the engine"
    lines = render_paper(data, kb).splitlines()
    assert ("Test 3: black and white camera diagnostic not run: explained by a confirmed "
            "environmental change") in lines


def test_regression_a_reused_test_is_named_from_its_record_not_its_sentence() -> None:
    data, kb = handled(SCENARIOS / "09a_change_and_malfunction_paper_rule.yaml")
    rnd = data["rounds"][1]
    assert rnd["reuses"] and rnd["reuses"][0]["test"] == "challenge:light_intensity"
    rnd["reused"] = ["a sentence worded otherwise"]
    lines = render_paper(data, kb).splitlines()
    assert ("Check intensity not run again: it ran in an earlier handling round "
            "(confirmed)") in lines


def test_regression_recoverys_checks_are_read_from_their_record_not_their_wording() -> None:
    """The transcript once told a backup's checks from the schemes' steps by how each began."""
    data, kb = handled(SCENARIOS / "12_backup_fails_its_diagnostic.yaml")
    rec = data["trace"]["recovery"]
    assert rec["checks"] and set(rec["checks"]) <= set(rec["steps"])
    lines = render_paper(data, kb).splitlines()
    for check in rec["checks"]:
        assert check[:1].upper() + check[1:] in lines
    # a check worded as a scheme's step begins is still a check; a step that is none is not said
    rec["checks"] = ["sensor_malfunction: a check worded like a scheme's step"]
    rec["steps"] = ["diagnostic of backup: a scheme's step worded like a check"]
    lines = render_paper(data, kb).splitlines()
    assert "Sensor_malfunction: a check worded like a scheme's step" in lines
    assert not any("a scheme's step worded like a check" in line for line in lines)


def test_the_papers_words_come_from_the_knowledge_base_not_from_sfxeh() -> None:
    """Figures 5b, 6a and 6b name the sensors and the pre-condition in the paper's words; they are
    hallway_door's display names, and sfxeh/ itself holds none of them."""
    data, kb = handled(SCENARIOS / "01_dim_lights.yaml", "paper")
    lines = render_paper(data, kb).splitlines()
    assert_in_order(lines, [
        "Body of evidence 2: Sensor type is color camcorder",
        "Check intensity",
        "Ultrasonic diagnostic",
        "B and W camera diagnostic",
        "Color camera diagnostic",
        "This is an intensity challenge function",
        "*****VIOLATION: B&W MINIMUM INTENSITY THRESHOLD*****",
        "returnval for intensity is: 0x2",
        "Intensity change confirmed",
        "Desc/sensor node: 2 color camera",
        "Intensity change recovery",
        "Sensor: Sony- Videocam",
    ])
    package = Path(__file__).resolve().parents[2] / "sfxeh"
    words = ("Sony", "Videocam", "camcorder", "B&W", "B and W", "Ultrasonic diagnostic")
    for path in package.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert not [w for w in words if w in text], path

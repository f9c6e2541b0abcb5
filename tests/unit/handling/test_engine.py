"""The experta engine: rule sets, reuse with reset(), ordering, termination, faulty sensor modules."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from sfxeh.handling.adapter import Rule
from sfxeh.handling.engine import (
    Classifier,
    SuspectRules,
    build_engine_class,
    rule_names,
    rule_sets,
)
from sfxeh.handling.handler import ExceptionHandler
from sfxeh.knowledge import load_knowledge
from sfxeh.io.scenario import load_scenario

REPO = Path(__file__).resolve().parents[3]
HALLWAY = REPO / "knowledge" / "hallway_door"
OUTDOOR = REPO / "tests" / "data" / "outdoor_rover"
SCENARIOS = REPO / "scenarios"


def _names(result) -> list[tuple[str, str]]:
    return [(t.name, t.outcome) for rnd in result.rounds for t in rnd.classification.tests]


@pytest.mark.parametrize("kb_path", [HALLWAY, OUTDOOR], ids=["hallway_door", "outdoor_rover"])
def test_rule_names_are_unique_across_rule_sets(kb_path: Path) -> None:
    names = [name for _, name in rule_names(rule_sets(load_knowledge(kb_path)))]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)


def test_duplicate_rule_names_are_refused_not_shadowed() -> None:
    kb = load_knowledge(HALLWAY)

    class Clash:
        suspect_failed_body = SuspectRules.__dict__["suspect_failed_body"]

    with pytest.raises(RuntimeError, match="suspect_failed_body"):
        build_engine_class(kb, (*rule_sets(kb), Clash))


def test_knowledge_built_rules_exist_on_the_instantiated_engine() -> None:
    kb = load_knowledge(HALLWAY)
    engine = Classifier(kb).engine
    fired_names = {r.__name__ for r in engine.get_rules()}
    assert {"hypothesize_environmental_change", "hypothesize_sensor_malfunction"} <= fired_names
    assert {f"recovery_case_{i + 1}" for i in range(len(kb.cases))} <= fired_names
    assert all(isinstance(r, Rule) for r in engine.get_rules())


def test_one_engine_is_reused_and_reset_between_exceptions() -> None:
    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    handler = ExceptionHandler(scenario.kb)
    engine = handler.classifier.engine
    first = scenario.run(handler)
    facts_after_first = len(engine.facts)
    other = load_scenario(SCENARIOS / "02_ultrasonics_malfunction.yaml")
    second = other.run(handler)
    third = scenario.run(handler)
    assert handler.classifier.engine is engine
    assert _names(first) == _names(third)
    assert _names(second) != _names(first)
    assert len(engine.facts) == facts_after_first  # reset() leaves no facts behind


def test_a_cause_listed_for_some_failure_kinds_is_hypothesized_for_those_only(
        tmp_path: Path) -> None:
    """Guards the generation rules' kind test, which is left out for a cause listed under every
    kind: here each cause is listed under some kinds only."""
    kb_path = tmp_path / "hallway_door"
    shutil.copytree(HALLWAY, kb_path)
    (kb_path / "hypotheses.yaml").write_text(
        "hypotheses:\n"
        "  missing_data: [sensor_malfunction]\n"
        "  high_uncertainty: [environmental_change]\n"
        "  high_conflict: [environmental_change, sensor_malfunction]\n"
        "termination: explain_suspects\n")
    handler = ExceptionHandler(load_knowledge(kb_path))

    def generated(scenario: str) -> tuple[set[str], set[str]]:
        """The kinds of hypotheses, and the generation rules that fired."""
        case = load_scenario(SCENARIOS / scenario)
        result = handler.handle(case.plan, case.beliefs, case.world)
        classification = result.rounds[0].classification
        return ({kind for _, kind, _, _ in classification.hypotheses},
                {rule for rule in classification.fired if rule.startswith("hypothesize_")})

    assert generated("04_missing_data.yaml") == ({"diagnostic"},
                                                 {"hypothesize_sensor_malfunction"})
    assert generated("05_high_uncertainty.yaml") == ({"environment"},
                                                     {"hypothesize_environmental_change"})
    assert generated("01_dim_lights.yaml") == (
        {"environment", "diagnostic"},
        {"hypothesize_environmental_change", "hypothesize_sensor_malfunction"})


def test_environmental_challenges_come_before_diagnostics() -> None:
    result = load_scenario(SCENARIOS / "06_errant_expectation.yaml").run()
    kinds = [t.kind for t in result.rounds[0].classification.tests]
    assert kinds == sorted(kinds, key=lambda k: k != "environment")
    assert kinds[0] == "environment"


def test_corroborating_sensor_is_diagnosed_before_the_challenge_that_uses_it() -> None:
    result = load_scenario(REPO / "tests/data/outdoor_scenarios/rain.yaml").run()
    names = [t.name for t in result.rounds[0].classification.tests]
    assert names.index("diagnostic:rain_gauge") < names.index("challenge:rain")
    why = dict((n, w) for n, _, w, _ in result.rounds[0].classification.hypotheses)
    assert "used actively" in why["diagnostic:rain_gauge"]


def test_failed_corroborating_sensor_makes_the_challenge_inconclusive() -> None:
    result = load_scenario(REPO / "tests/data/outdoor_scenarios/gauge_broken.yaml").run()
    outcomes = dict(_names(result))
    assert outcomes["diagnostic:rain_gauge"] == "confirmed"
    assert outcomes["challenge:rain"] == "inconclusive"
    assert "environmental_change" not in {c.type for c in result.rounds[0].classification.causes}


def test_a_confirmed_malfunction_does_not_stop_testing() -> None:
    result = load_scenario(SCENARIOS / "03_simultaneous_malfunction.yaml").run()
    tests = result.rounds[0].classification.tests
    first_confirmed = next(i for i, t in enumerate(tests) if t.outcome == "confirmed")
    assert any(t.outcome != "skipped" for t in tests[first_confirmed + 1:])
    assert {c.sensors for c in result.rounds[0].classification.causes} == {("ultrasonics",), ("bw_camera",)}


def _faulty_kb(tmp_path: Path, body: str, budget: float = 0.3, deadline: float = 5.0) -> Path:
    """The outdoor rover with the GPS diagnostic replaced by ``body``."""
    kb = tmp_path / "rover"
    shutil.copytree(OUTDOOR, kb)
    (kb / "sensors" / "faulty.py").write_text(textwrap.dedent(body))
    text = (kb / "diagnostics.yaml").read_text().replace(
        "{type: gps, function: rover:flatline_diagnostic}",
        f"{{type: gps, function: faulty:diagnostic, budget: {budget}}}")
    (kb / "diagnostics.yaml").write_text(text)
    recovery = (kb / "recovery.yaml").read_text().replace("deadline: 5.0", f"deadline: {deadline}")
    (kb / "recovery.yaml").write_text(recovery)
    scenarios = tmp_path / "scenarios"
    shutil.copytree(REPO / "tests/data/outdoor_scenarios", scenarios)
    return scenarios / "satellites.yaml"


def _run_with(tmp_path: Path, body: str, **kw: float):
    path = _faulty_kb(tmp_path, body, **kw)
    text = path.read_text().replace("knowledge: ../outdoor_rover", "knowledge: ../rover")
    text = text.replace("gps: [0.1, 0.1, 0.8]", "gps: [0.0, 0.0, 1.0]")  # missing data
    text = text.replace("gps_few.csv", "gps_ok.csv")  # satellites in view: the diagnostic decides
    text = text.split("expect:")[0]
    path.write_text(text)
    return load_scenario(path).run()


@pytest.mark.parametrize("body, reason", [
    ("def diagnostic(q):\n    raise RuntimeError('sensor bus down')\n", "RuntimeError: sensor bus down"),
    ("def diagnostic(q):\n    return 'confirmed'\n", "not a Finding"),
    ("def diagnostic(q):\n    return None\n", "not a Finding"),
])
def test_faulty_sensor_module_gives_an_error_outcome_that_never_confirms(
        tmp_path: Path, body: str, reason: str) -> None:
    result = _run_with(tmp_path, body)
    test = next(t for t in result.rounds[0].classification.tests if t.name == "diagnostic:gps")
    assert test.outcome == "error"
    assert reason in test.reason
    assert "sensor_malfunction:gps" not in {c.key for c in result.rounds[0].classification.causes}


def test_a_hanging_diagnostic_times_out_and_does_not_hang_the_handler(tmp_path: Path) -> None:
    body = "import time\n\ndef diagnostic(q):\n    time.sleep(3600)\n"
    started = time.monotonic()
    result = _run_with(tmp_path, body, budget=0.2)
    assert time.monotonic() - started < 30
    test = next(t for t in result.rounds[0].classification.tests if t.name == "diagnostic:gps")
    assert test.outcome == "timeout"
    assert result.status in {"recovered", "replanned", "planner_alerted"}


def test_the_handling_deadline_stops_testing_and_decides_with_what_it_has(tmp_path: Path) -> None:
    body = "import time\n\ndef diagnostic(q):\n    time.sleep(0.5)\n"
    result = _run_with(tmp_path, body, budget=2.0, deadline=0.3)
    classification = result.rounds[0].classification
    assert classification.deadline_reached
    assert any(t.outcome == "skipped" and "deadline" in t.reason for t in classification.tests)


def _trace_in_subprocess(seed: str) -> str:
    code = textwrap.dedent(f"""
        import json
        from sfxeh.io.scenario import load_scenario
        out = []
        for name in ["01_dim_lights", "03_simultaneous_malfunction", "09a_change_and_malfunction_paper_rule", "10_nothing_found_widens_suspects"]:
            data = load_scenario({str(SCENARIOS)!r} + "/" + name + ".yaml").run().to_json()
            for key in ("elapsed_ms",):
                data.pop(key)
            for rnd in data["rounds"] or [data["trace"]]:
                for t in rnd["tests"]:
                    t.pop("elapsed_ms")
            data.pop("trace", None)
            for rnd in data["rounds"]:
                pass
            for t in data["tests"]:
                t.pop("elapsed_ms", None)
            out.append(data)
        print(json.dumps(out, sort_keys=True))
    """)
    env = dict(os.environ, PYTHONHASHSEED=seed)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          cwd=REPO, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_same_trace_under_different_hash_seeds() -> None:
    traces = {seed: _trace_in_subprocess(seed) for seed in ("0", "1", "12345")}
    assert len(set(traces.values())) == 1
    assert json.loads(traces["0"])[0]["status"] == "recovered"


def test_private_helpers_and_exiting_modules_do_not_resolve(tmp_path: Path) -> None:
    from sfxeh.sensing import UnresolvedReference, resolve

    (tmp_path / "quits.py").write_text("import sys\nsys.exit(3)\n")
    (tmp_path / "helpers.py").write_text("def _gray(q):\n    return q\n")
    with pytest.raises(UnresolvedReference, match="SystemExit"):
        resolve("quits:diagnostic", [tmp_path])
    with pytest.raises(UnresolvedReference, match="private helper"):
        resolve("helpers:_gray", [tmp_path])


def test_an_edited_sensor_module_is_reloaded(tmp_path: Path) -> None:
    from sfxeh.sensing import resolve

    module = tmp_path / "editable.py"
    module.write_text("def diagnostic(q):\n    return 1\n")
    assert resolve("editable:diagnostic", [tmp_path])(None) == 1
    module.write_text("def diagnostic(q):\n    return 2\n")
    stamp = module.stat().st_mtime_ns
    os.utime(module, ns=(stamp + 10**9, stamp + 10**9))
    assert resolve("editable:diagnostic", [tmp_path])(None) == 2


# -- paper fidelity: the departures from the method that issue 13 lists -----------------------


def _hallway_copy(tmp_path: Path, edits: dict[str, tuple[str, str]] | None = None,
                  append: dict[str, str] | None = None) -> Path:
    """A copy of hallway_door with text replaced (file -> (old, new)) or appended."""
    root = tmp_path / "hallway"
    shutil.copytree(HALLWAY, root)
    for name, (old, new) in (edits or {}).items():
        text = (root / name).read_text()
        assert old in text, (name, old)
        (root / name).write_text(text.replace(old, new))
    for name, extra in (append or {}).items():
        (root / name).write_text((root / name).read_text() + extra)
    return root


def _world(**images: str):
    """The real photographs of scenarios/data for the cameras, the Killian ring for the sonar."""
    import cv2
    import numpy as np

    from sfxeh.fusion.world import World

    world = World()
    for sensor, name in images.items():
        frame = cv2.imread(str(SCENARIOS / "data" / name), cv2.IMREAD_UNCHANGED)
        assert frame is not None, name
        world = world.with_frames(sensor, (frame,), name)
    ring = np.loadtxt(SCENARIOS / "data" / "ring.csv", delimiter=",", comments="#", ndmin=2)
    return world.with_scans("ultrasonics", ring, "ring.csv")


def _handle(kb, beliefs: dict[str, tuple[float, float, float]], world, plan: str = "door"):
    from sfxeh.fusion.belief import Belief

    return ExceptionHandler(kb).handle(kb.strategy.plan(plan),
                                       {s: Belief(*b) for s, b in beliefs.items()}, world)


def test_regression_a_suspect_gets_the_hypotheses_of_its_own_failure_kind_only(
        tmp_path: Path) -> None:
    """One sensor missing data, another highly uncertain: the partial causal model is per kind,
    so a hypothesis listed only for missing data is not generated for the uncertain one."""
    kb = load_knowledge(_hallway_copy(tmp_path, {"hypotheses.yaml": (
        "  missing_data: [environmental_change, sensor_malfunction]\n"
        "  high_uncertainty: [environmental_change, sensor_malfunction]",
        "  missing_data: [sensor_malfunction]\n  high_uncertainty: [environmental_change]")}))
    result = _handle(kb, {"ultrasonics": (0.0, 0.0, 1.0), "bw_camera": (0.1, 0.0, 0.9),
                          "color_camera": (1.0, 0.0, 0.0)},
                     _world(bw_camera="door_bw.png", color_camera="door_color.png"))
    first = result.rounds[0].classification
    names = [n for n, _, _, _ in first.hypotheses]
    assert first.suspect_rounds[0] == ("ultrasonics", "bw_camera")
    assert "diagnostic:ultrasonics" in names and "challenge:light_intensity" in names
    assert "diagnostic:bw_camera" not in names  # bw_camera is uncertain, not missing data


def test_regression_a_violation_on_a_sensor_that_is_not_a_suspect_is_a_finding(
        tmp_path: Path) -> None:
    """Missing data on the colour camera while the b&w image is dark: the light challenge finds
    the b&w camera violating light intensity, which explains no suspect.  It is recorded as a
    finding and classification goes on: back to step 1, where the b&w camera becomes a suspect
    and the finding is reused (not run again) as its cause."""
    kb = load_knowledge(HALLWAY)
    result = _handle(kb, {"ultrasonics": (1.0, 0.0, 0.0), "bw_camera": (1.0, 0.0, 0.0),
                          "color_camera": (0.0, 0.0, 1.0)},
                     _world(bw_camera="door_dark_bw.png", color_camera="door_color.png"))
    first = result.rounds[0].classification
    challenge = next(t for t in first.tests if t.name == "challenge:light_intensity")
    assert first.suspect_rounds[0] == ("color_camera",)
    assert challenge.outcome == "denied" and challenge.implicated == ()
    assert challenge.found == ("bw_camera",) and "finding" in challenge.reason
    # the finding became the b&w camera's cause after the return to step 1: no longer a finding
    assert first.findings == ()
    assert len(first.suspect_rounds) == 2 and "bw_camera" in first.suspect_rounds[1]
    reuse = next(r for r in first.reused if r.sensor == "bw_camera")
    assert (reuse.test, reuse.kind) == ("challenge:light_intensity", "environment")
    assert "that finding is its cause now" in reuse.text
    assert first.widened and "return to step 1" in first.widened[0]
    for cause in first.causes:  # a cause only ever names suspects
        assert set(cause.sensors) <= set(first.suspects)
    assert [t.name for t in first.tests].count("challenge:light_intensity") == 1


def test_regression_a_corroborators_failed_diagnostic_is_a_finding_not_a_cause() -> None:
    result = load_scenario(REPO / "tests/data/outdoor_scenarios/gauge_broken.yaml").run()
    first = result.rounds[0].classification
    assert dict(_names(result))["diagnostic:rain_gauge"] == "confirmed"
    assert "sensor_malfunction:rain_gauge" not in {c.key for c in first.causes}
    assert [(f.sensor, f.type) for f in first.findings] == [("rain_gauge", "sensor_malfunction")]


def _lux_meter_kb(tmp_path: Path):
    """hallway_door with a lux meter (an on-board self-test, no diagnostic for its type) that
    the light-intensity challenge uses actively."""
    return load_knowledge(_hallway_copy(
        tmp_path,
        {"preconditions.yaml": ("    uses: []", "    uses: [lux_meter]")},
        {"sensors.yaml": "  - id: lux_meter\n    type: lux_meter\n    label: Lux Meter\n"
                         "    observes: color\n    data: none\n    selftest: true\n"}))


@pytest.mark.parametrize("selftest, outcome, reason", [
    ("pass", "confirmed", "0x2"),
    ("fail", "inconclusive", "on-board self-test failed"),
    (None, "inconclusive", "cannot be checked"),
])
def test_regression_a_corroborator_without_a_diagnostic_is_never_trusted_silently(
        tmp_path: Path, selftest: str | None, outcome: str, reason: str) -> None:
    kb = _lux_meter_kb(tmp_path)
    world = _world(bw_camera="door_dark_bw.png", color_camera="door_dark_color.png")
    if selftest is not None:
        world = world.with_selftest("lux_meter", selftest)
    result = _handle(kb, {"ultrasonics": (1.0, 0.0, 0.0), "bw_camera": (0.0, 1.0, 0.0),
                          "color_camera": (1.0, 0.0, 0.0)}, world)
    challenge = next(t for t in result.rounds[0].classification.tests
                     if t.name == "challenge:light_intensity")
    assert challenge.outcome == outcome
    assert reason in challenge.reason


def test_regression_learning_never_moves_a_diagnostic_ahead_of_the_challenges() -> None:
    from sfxeh.handling.ehks import build_ehks
    from sfxeh.fusion.execution import execute

    scenario = load_scenario(SCENARIOS / "03_simultaneous_malfunction.yaml")
    first = execute(scenario.plan, scenario.beliefs)
    assert first.failure is not None
    ehks = build_ehks(first.failure, scenario.plan, scenario.kb, scenario.world)
    classification = Classifier(scenario.kb).classify(
        ehks, scenario.world, remembered=("diagnostic:bw_camera",))
    names = [n for n, _, _, _ in classification.hypotheses]
    assert names[0] == "challenge:light_intensity"
    assert names[1] == "diagnostic:bw_camera"  # moved first among the diagnostics
    why = dict((n, w) for n, _, w, _ in classification.hypotheses)
    assert "moved first among the diagnostics" in why["diagnostic:bw_camera"]

def test_regression_conflict_within_like_sensors_suspects_that_set_only() -> None:
    """Guards against a pre-processing high conflict of one body suspecting every body (the
    fusion step's rule): only the set's sensors are suspects and only their diagnostics run."""
    result = load_scenario(SCENARIOS / "25_sonar_arcs_conflict.yaml").run()
    first = result.rounds[0]
    assert first.execution.failure.step == "preprocessing"
    assert first.classification.suspects == ("sonar_left", "sonar_right")
    assert "suspect_every_body_on_conflict" not in first.classification.fired
    assert [t.name for t in first.classification.tests] == [
        "diagnostic:laser", "challenge:sonar_echo", "diagnostic:sonar_left",
        "diagnostic:sonar_right"]  # the arcs' pre-condition, then the arcs' diagnostics only
    assert first.recovery.removed == ("sonar_right",)


def test_regression_a_dead_like_sensor_is_the_only_suspect() -> None:
    """Guards against a dead sensor hidden in its set: it raises missing data on its own and is
    the one suspect, not its healthy twin."""
    result = load_scenario(SCENARIOS / "24_dead_sonar_arc.yaml").run()
    first = result.rounds[0]
    assert first.classification.suspects == ("sonar_left",)
    frames = {b.sensor: b.status for b in first.ehks.bodies}
    assert frames["sonar_left"] == "missing_data" and frames["sonar_right"] == "ok"
    assert first.recovery.removed == ("sonar_left",)


def test_a_fusion_conflict_still_suspects_every_body() -> None:
    result = load_scenario(SCENARIOS / "01_dim_lights.yaml").run()
    first = result.rounds[0]
    assert first.execution.failure.step == "fusion"
    assert "suspect_every_body_on_conflict" in first.classification.fired
    assert first.classification.suspects == ("ultrasonics", "bw_camera", "color_camera")


def test_the_laser_used_actively_is_diagnosed_before_it_corroborates_the_echo_change() -> None:
    result = load_scenario(SCENARIOS / "26_sonar_echo_corroborated.yaml").run()
    tests = result.rounds[0].classification.tests
    assert [(t.name, t.outcome) for t in tests] == [
        ("diagnostic:laser", "denied"), ("challenge:sonar_echo", "confirmed"),
        ("diagnostic:sonar_right", "skipped")]
    assert tests[1].implicated == ("sonar_right",)


def test_a_dead_corroborating_laser_leaves_the_echo_change_uncorroborated() -> None:
    result = load_scenario(SCENARIOS / "27_sonar_echo_uncorroborated.yaml").run()
    outcomes = dict(_names(result))
    assert outcomes["diagnostic:laser"] == "confirmed"
    assert outcomes["challenge:sonar_echo"] == "inconclusive"
    assert outcomes["diagnostic:sonar_right"] == "denied"
    causes = {c.type for rnd in result.rounds for c in rnd.classification.causes}
    assert "environmental_change" not in causes
    assert result.status == "planner_alerted"


def test_a_failed_on_board_self_test_alone_confirms_a_malfunction(tmp_path: Path) -> None:
    """Scenario 28, and the same with the self-test passing: without scans the diagnostic then
    has no evidence at all (an error, never a malfunction), so nothing is confirmed."""
    failed = load_scenario(SCENARIOS / "28_selftest_fails.yaml").run()
    (test,) = failed.rounds[0].classification.tests
    assert (test.outcome, test.evidence["fault"]) == ("confirmed", "selftest_fail")
    text = (SCENARIOS / "28_selftest_fails.yaml").read_text(encoding="utf-8")
    text = text.replace("{ultrasonics: fail}", "{ultrasonics: pass}").replace(
        "data/", str(SCENARIOS / "data") + "/").split("\nexpect:")[0] + "\n"
    (tmp_path / "passed.yaml").write_text(text, encoding="utf-8")
    passed = load_scenario(tmp_path / "passed.yaml").run()
    outcomes = dict(_names(passed))
    assert outcomes["diagnostic:ultrasonics"] == "error"
    assert "sensor_malfunction" not in {
        c.type for rnd in passed.rounds for c in rnd.classification.causes}


@pytest.mark.parametrize("missing, uncertain", [("bw_camera", "color_camera"),
                                                ("color_camera", "bw_camera")])
def test_regression_a_suspect_keeps_its_challenge_when_another_kind_lists_none(
        tmp_path: Path, missing: str, uncertain: str) -> None:
    """Two suspects share a pre-condition; only the uncertain one's kind hypothesizes an
    environmental change.  The missing-data suspect, whichever is suspected first, must not take
    the challenge from it (found by the benchmark's reference implementations)."""
    kb = load_knowledge(_hallway_copy(tmp_path, {"hypotheses.yaml": (
        "  missing_data: [environmental_change, sensor_malfunction]",
        "  missing_data: [sensor_malfunction]")}))
    beliefs = {"ultrasonics": (1.0, 0.0, 0.0), missing: (0.0, 0.0, 1.0),
               uncertain: (0.1, 0.0, 0.9)}
    result = _handle(kb, beliefs, _world(bw_camera="door_dark_bw.png",
                                         color_camera="door_dark_color.png"))
    names = [n for n, _, _, _ in result.rounds[0].classification.hypotheses]
    assert "challenge:light_intensity" in names


def test_regression_a_corroborator_that_failed_in_an_earlier_round_stays_unfit() -> None:
    """Its diagnostic is in the EHKS history, so it is not run again; the challenges it gates
    must not be trusted in the later round (found by the benchmark's references)."""
    from sfxeh.handling.ehks import HistoryEntry, build_ehks
    from sfxeh.fusion.execution import execute

    scenario = load_scenario(SCENARIOS / "26_sonar_echo_corroborated.yaml")
    first = execute(scenario.plan, scenario.beliefs)
    assert first.failure is not None
    history = (HistoryEntry("diagnostic:laser", "confirmed", ("laser",), "no echoes",
                            "diagnostic", "laser"),)
    ehks = build_ehks(first.failure, scenario.plan, scenario.kb, scenario.world, history)
    classification = Classifier(scenario.kb).classify(ehks, scenario.world)
    challenge = next(t for t in classification.tests if t.name == "challenge:sonar_echo")
    assert challenge.outcome == "inconclusive"
    assert "earlier handling round" in challenge.reason
    # the same exception without that history corroborates and confirms the change
    fresh = Classifier(scenario.kb).classify(
        build_ehks(first.failure, scenario.plan, scenario.kb, scenario.world), scenario.world)
    assert next(t for t in fresh.tests if t.name == "challenge:sonar_echo").outcome == "confirmed"


def test_regression_one_rule_judges_a_challenges_answer_in_and_out_of_classification() -> None:
    """A change confirmed on none of the challenged sensors is an error, whether classification
    ran the challenge or recovery checked a backup with it (``Classifier.challenge``): both read
    ``challenge_outcome``, where the rule was once written twice."""
    from sfxeh.handling.engine import challenge_outcome
    from sfxeh.sensing import Finding, SensorQuery

    query = SensorQuery(sensors=("bw_camera",))
    elsewhere = Finding("confirmed", sensors=("color_camera",), reason="dark")
    assert challenge_outcome(query, elsewhere)[:1] == ("error",)
    assert "named none of the challenged sensors ['bw_camera']: dark" in \
        challenge_outcome(query, elsewhere)[1]
    assert challenge_outcome(query, Finding("confirmed", sensors=("bw_camera",), reason="dark")) \
        == ("confirmed", "dark", ("bw_camera",))
    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    classifier = Classifier(scenario.kb)
    classified = next(t for t in scenario.run().rounds[0].classification.tests
                      if t.name == "challenge:light_intensity")
    alone = classifier.challenge("light_intensity", ("bw_camera", "color_camera"),
                                 scenario.world)
    assert (alone[0], alone[1]) == (classified.outcome, classified.reason)

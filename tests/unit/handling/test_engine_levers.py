"""The engine's speed levers change no conclusion: the round's remaining diagnostics in one
hand-off (``_hand_over_diagnostics``) against one hand-off per test, and only the EHKS facts a
rule reads declared (``matched_fact_classes``) against every fact of the frame: the same tests,
outcomes, causes and recovery on every shipped scenario and on random cases of a generated
knowledge base; and fewer hand-offs where a round has many."""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any, Callable

import pytest

from sfxeh import load_knowledge
from sfxeh.handling import engine as engine_module
from sfxeh.handling.handler import ExceptionHandler
from sfxeh.io.scenario import load_scenario
from sfxeh.sensing import Runner
from scripts import script
from unbudgeted import without_budgets

REPO = Path(__file__).resolve().parents[3]
SCENARIOS = REPO / "scenarios"


def _kbgen() -> Any:
    return script("benchmarks/kbgen.py", "sfxeh_test_kbgen_hand_off")


def _stable(data: Any) -> Any:
    """A result's JSON without what the machine's speed decides (each test's elapsed time)."""
    if isinstance(data, dict):
        return {k: _stable(v) for k, v in data.items() if k not in ("elapsed_ms", "handling_ms")}
    if isinstance(data, list):
        return [_stable(v) for v in data]
    return data


def _scenario_results() -> dict[str, Any]:
    out = {}
    for path in sorted(SCENARIOS.glob("*.yaml")):
        if "deadline" in path.name or "timeout" in path.name:
            continue  # where the machine's speed decides what runs (tests/unit/sensing cover them)
        out[path.name] = _stable(load_scenario(path).run().to_json())
    return out


LEVERS = ("_round_hand_off", "_only_matched")


def _same_either_way(results: Callable[[], Any], lever: str,
                     monkeypatch: pytest.MonkeyPatch) -> None:
    """``results()`` with the engine's ``lever`` on equal those with it off, every sensor-module
    call run to its end (a budget running out on a loaded machine is not the lever's doing)."""
    without_budgets(monkeypatch)
    on = results()
    monkeypatch.setattr(engine_module._Base, lever, False)
    assert results() == on


@pytest.mark.parametrize("lever", LEVERS)
def test_regression_every_shipped_scenario_concludes_the_same_either_way(
        lever: str, monkeypatch: pytest.MonkeyPatch) -> None:
    _same_either_way(_scenario_results, lever, monkeypatch)


@pytest.mark.parametrize("lever", LEVERS)
def test_regression_random_generated_cases_conclude_the_same_either_way(
        lever: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    kbgen = _kbgen()
    kb = load_knowledge(kbgen.generate(30, tmp_path))
    cases = [*kbgen.timed_cases(kb).values(), *kbgen.random_cases(kb, random.Random(24), 40)]

    def results() -> list[Any]:
        handler = ExceptionHandler(kb)
        return [_stable(handler.handle(c.plan, c.beliefs, c.world).to_json()) for c in cases]

    _same_either_way(results, lever, monkeypatch)


def test_the_engine_declares_no_ehks_fact_that_no_rule_reads() -> None:
    """Errors, pre-conditions and past tests are the frame's record (the EHKS's JSON has them),
    not facts a rule matches or the engine scans (number_tests reads past tests from the frame):
    declaring them was a pass through the network for nothing; hypotheses are the engine's own
    list."""
    from sfxeh.handling import facts as F

    scenario = load_scenario(SCENARIOS / "04_missing_data.yaml")
    engine_class = type(ExceptionHandler(scenario.kb).classifier.engine)
    assert not {F.Error, F.Precondition, F.PastTest, F.Hypothesis} & engine_class._matched
    assert {F.BodyOfEvidence, F.ActiveUse, F.FailureKind, F.Faulty} <= engine_class._matched
    result = ExceptionHandler(scenario.kb).handle(scenario.plan, scenario.beliefs,
                                                  scenario.world)
    assert result.rounds[0].ehks.as_dict()["errors"]  # still in the frame


def test_a_conflicts_diagnostics_go_to_the_runner_in_one_hand_off(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """High conflict on 30 bodies: every diagnostic after the challenges in one hand-off."""
    kbgen = _kbgen()
    kb = load_knowledge(kbgen.generate(30, tmp_path))
    case = kbgen.timed_cases(kb)["high_conflict"]
    counts: dict[str, list[int]] = {"single": [], "many": []}
    run, run_many = Runner.run, Runner.run_many

    def single(self: Runner, *args: Any, **kwargs: Any) -> Any:
        counts["single"].append(1)
        return run(self, *args, **kwargs)

    def many(self: Runner, calls: Any, *args: Any, **kwargs: Any) -> Any:
        counts["many"].append(len(calls))
        return run_many(self, calls, *args, **kwargs)

    monkeypatch.setattr(Runner, "run", single)
    monkeypatch.setattr(Runner, "run_many", many)
    result = ExceptionHandler(kb).handle(case.plan, case.beliefs, case.world)
    diagnostics = [t for t in result.rounds[0].classification.tests
                   if t.kind == "diagnostic" and not t.not_run]
    assert result.status == "recovered"
    assert counts["many"] and max(counts["many"]) >= len(diagnostics) - 5 > 10
    assert len(counts["single"]) < len(diagnostics)


def _declared(handler: ExceptionHandler, scenario: Any) -> list[Any]:
    """The facts the handler's engine declares while it handles ``scenario``."""
    engine = handler.classifier.engine
    seen: list[Any] = []
    declare = engine.declare

    def recording(*facts: Any) -> Any:
        seen.extend(facts)
        return declare(*facts)

    engine.declare = recording  # type: ignore[method-assign]
    handler.handle(scenario.plan, scenario.beliefs, scenario.world)
    return seen


def test_regression_only_a_failed_body_of_evidence_is_declared_every_body_is_scanned() -> None:
    """A body whose data showed no failure matches no rule (``suspect_failed_body`` matches a
    failed one): it is not declared, and the engine still scans every body from its own list,
    so a conflict in fusion suspects all three and a return to step 1 finds the others."""
    from sfxeh.handling import facts as F

    scenario = load_scenario(SCENARIOS / "04_missing_data.yaml")
    handler = ExceptionHandler(scenario.kb)
    bodies = [f for f in _declared(handler, scenario) if type(f) is F.BodyOfEvidence]
    assert bodies and all(f["status"] != "ok" for f in bodies)
    assert [f["sensor"] for f in handler.classifier.engine._bodies()] == \
        [b.sensor for b in handler.handle(scenario.plan, scenario.beliefs,
                                          scenario.world).rounds[0].ehks.bodies]
    conflict = load_scenario(SCENARIOS / "01_dim_lights.yaml")  # a conflict in fusion
    assert not [f for f in _declared(ExceptionHandler(conflict.kb), conflict)
                if type(f) is F.BodyOfEvidence]
    result = ExceptionHandler(conflict.kb).handle(conflict.plan, conflict.beliefs,
                                                  conflict.world)
    assert len(result.rounds[0].classification.suspects) == len(conflict.plan.sensors)


def test_regression_a_faulty_fact_is_declared_only_for_a_sensor_a_challenge_uses() -> None:
    """``challenge_without_corroboration`` joins Faulty with an ActiveUse of the same sensor:
    a Faulty fact on a sensor no challenge of the EHKS uses actively is not declared (the
    paper's plan has no active use), one on a corroborating sensor is (the outdoor rain
    scenario's gauge), and the blocked challenge still ends inconclusive."""
    from sfxeh.handling import facts as F

    scenario = load_scenario(SCENARIOS / "04_missing_data.yaml")
    assert not [f for f in _declared(ExceptionHandler(scenario.kb), scenario)
                if type(f) is F.Faulty]
    broken = load_scenario(REPO / "tests/data/outdoor_scenarios/gauge_broken.yaml")
    faulty = [f for f in _declared(ExceptionHandler(broken.kb), broken) if type(f) is F.Faulty]
    assert [f["sensor"] for f in faulty] == ["rain_gauge"]
    outcomes = {t.name: t.outcome for t in ExceptionHandler(broken.kb).handle(
        broken.plan, broken.beliefs, broken.world).rounds[0].classification.tests}
    assert outcomes["challenge:rain"] == "inconclusive"


def test_regression_hypothesis_rules_fire_once_per_round_not_per_suspect() -> None:
    """A conflict suspects every body: each cause's rule generates every suspect's hypotheses
    in one firing (the round's), and the list is the one a firing per suspect made."""
    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")  # a conflict in fusion
    result = ExceptionHandler(scenario.kb).handle(scenario.plan, scenario.beliefs,
                                                  scenario.world)
    classification = result.rounds[0].classification
    assert len(classification.suspects) > 1
    fired = [r for r in classification.fired if r.startswith("hypothesize_")]
    assert len(fired) == len(set(fired))
    diagnosed = {h.target for h in classification.hypotheses if h.kind == "diagnostic"}
    assert diagnosed == {s for s in classification.suspects
                         if scenario.kb.diagnostic_for(s) is not None}


def test_regression_no_rule_reads_tested_once_a_cause_is_confirmed() -> None:
    """``list_done`` declares ``Tested`` only while nothing is confirmed (the rules that read
    it, back to step 1 and the errant expectation, need no cause): with a cause it does not
    fire, and without one it still leads to the errant expectation."""
    scenario = load_scenario(SCENARIOS / "04_missing_data.yaml")
    result = ExceptionHandler(scenario.kb).handle(scenario.plan, scenario.beliefs,
                                                  scenario.world)
    assert result.rounds[0].classification.causes
    assert "list_done" not in result.rounds[0].classification.fired
    errant = load_scenario(SCENARIOS / "06_errant_expectation.yaml")
    result = ExceptionHandler(errant.kb).handle(errant.plan, errant.beliefs, errant.world)
    classification = result.rounds[0].classification
    assert [c.type for c in classification.causes] == ["errant_expectation"]
    assert "list_done" in classification.fired


def test_regression_an_explained_suspects_listed_diagnostic_is_skipped_without_a_blocked_fact(
        ) -> None:
    """``skip_explained_diagnostic`` joins the explanation with the listed diagnostic and skips
    it itself: the paper's conflict skips the explained camera's diagnostic as before, with no
    Blocked fact; where termination has already ended the list it does not fire at all."""
    from sfxeh.handling import facts as F

    conflict = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    handler = ExceptionHandler(conflict.kb)
    declared = _declared(handler, conflict)
    assert not [f for f in declared if type(f) is F.Blocked]
    result = handler.handle(conflict.plan, conflict.beliefs, conflict.world)
    skipped = [t for t in result.rounds[0].classification.tests if t.not_run]
    assert [(t.name, t.outcome, t.not_run) for t in skipped] == \
        [("diagnostic:bw_camera", "skipped", engine_module.EXPLAINED)]
    uncertain = load_scenario(SCENARIOS / "05_high_uncertainty.yaml")
    result = ExceptionHandler(uncertain.kb).handle(uncertain.plan, uncertain.beliefs,
                                                   uncertain.world)
    classification = result.rounds[0].classification
    assert "skip_explained_diagnostic" not in classification.fired
    assert [t.not_run for t in classification.tests if t.not_run] == \
        [engine_module.EVERY_SUSPECT_EXPLAINED]

"""The engine's speed levers change no conclusion: the round's remaining diagnostics in one
hand-off (``_hand_over_diagnostics``) against one hand-off per test, and only the EHKS facts a
rule reads declared (``matched_fact_classes``) against every fact of the frame: the same tests,
outcomes, causes and recovery on every shipped scenario and on random cases of a generated
knowledge base; and fewer hand-offs where a round has many."""

from __future__ import annotations

import importlib.util
import random
import sys
from pathlib import Path
from typing import Any, Callable

import pytest

from sfxeh import load_knowledge
from sfxeh.handling import engine as engine_module
from sfxeh.handling.handler import ExceptionHandler
from sfxeh.io.scenario import load_scenario
from sfxeh.sensing import Runner

REPO = Path(__file__).resolve().parents[3]
SCENARIOS = REPO / "scenarios"


def _kbgen() -> Any:
    spec = importlib.util.spec_from_file_location("sfxeh_test_kbgen_hand_off",
                                                  REPO / "benchmarks" / "kbgen.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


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
    """``results()`` with the engine's ``lever`` on equal those with it off."""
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

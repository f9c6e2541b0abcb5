"""The round's remaining diagnostics in one hand-off (engine ``_hand_over_diagnostics``): the same
tests, outcomes, causes and recovery as one hand-off per test, on every shipped scenario and on
random cases of a generated knowledge base; and fewer hand-offs where a round has many."""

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


def _same_either_way(results: Callable[[], Any], monkeypatch: pytest.MonkeyPatch) -> None:
    """``results()`` with one hand-off per round's diagnostics equal those with one per test."""
    together = results()
    monkeypatch.setattr(engine_module._Base, "_round_hand_off", False)
    assert results() == together


def test_regression_every_shipped_scenario_concludes_the_same_with_one_hand_off_per_round(
        monkeypatch: pytest.MonkeyPatch) -> None:
    _same_either_way(_scenario_results, monkeypatch)


def test_regression_random_generated_cases_conclude_the_same_with_one_hand_off_per_round(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    kbgen = _kbgen()
    kb = load_knowledge(kbgen.generate(30, tmp_path))
    cases = [*kbgen.timed_cases(kb).values(), *kbgen.random_cases(kb, random.Random(24), 40)]

    def results() -> list[Any]:
        handler = ExceptionHandler(kb)
        return [_stable(handler.handle(c.plan, c.beliefs, c.world).to_json()) for c in cases]

    _same_either_way(results, monkeypatch)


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

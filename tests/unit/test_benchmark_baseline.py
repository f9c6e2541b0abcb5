"""benchmarks/baseline.py: the plain-Python reference the handler benchmarks time sfxeh against
must conclude as sfxeh does, or its timings compare two different answers."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

from sfxeh.handling.handler import ExceptionHandler
from sfxeh.io.scenario import load_scenario
from scripts import script

REPO = Path(__file__).resolve().parents[2]


def _baseline() -> ModuleType:
    return script("benchmarks/baseline.py", "sfxeh_test_baseline")


def _summary(result: object) -> tuple:
    return (result.status, result.final_plan.id,  # type: ignore[attr-defined]
            tuple((rd.plan.id, tuple(rd.classification.suspects),
                   tuple((t.name, t.outcome, tuple(t.implicated)) for t in rd.classification.tests),
                   tuple((k.type, tuple(k.sensors)) for k in rd.classification.causes),
                   rd.recovery.action if rd.recovery else None)
                  for rd in result.rounds))  # type: ignore[attr-defined]


def test_regression_the_baseline_concludes_as_sfxeh_on_scalar_sensors_too() -> None:
    """The baseline built its sensor queries from frames, scans and self-tests only: a weight
    plate's readings (``values``) never reached its diagnostic, which answered ``error``, and
    the benchmark's agreement check stopped on the loading dock's scenarios."""
    baseline = _baseline()
    names = []
    for path in sorted((REPO / "scenarios").glob("5[2-4]_*.yaml")) + \
            [REPO / "scenarios" / "01_dim_lights.yaml", REPO / "scenarios" / "04_missing_data.yaml"]:
        scenario = load_scenario(path)
        if scenario.beliefs is None:
            continue
        expected = ExceptionHandler(scenario.kb).handle(scenario.plan, scenario.beliefs,
                                                         scenario.world)
        got = baseline.handle(scenario.kb, scenario.plan, scenario.beliefs, scenario.world,
                              call_=baseline.threaded_call)
        assert _summary(got) == _summary(expected), path.name
        names.append(path.name)
    assert len(names) >= 4, names

"""Independent perceptual processes: one handler each, handled at the same time, same results."""

from __future__ import annotations

import threading
from pathlib import Path

from sfxeh.handling.handler import ExceptionHandler
from sfxeh.io.scenario import load_scenario

REPO = Path(__file__).resolve().parents[3]
CASES = [REPO / "scenarios" / "01_dim_lights.yaml", REPO / "scenarios" / "03_simultaneous_malfunction.yaml",
         REPO / "tests/data/outdoor_scenarios/rain.yaml", REPO / "tests/data/outdoor_scenarios/gauge_broken.yaml"]


def _summary(result) -> tuple:
    return (result.status, result.final_plan,
            tuple((t.name, t.outcome) for r in result.rounds for t in r.classification.tests),
            tuple(c.key for r in result.rounds for c in r.classification.causes),
            result.fused)


def test_two_percepts_handled_concurrently_match_one_at_a_time() -> None:
    door = [load_scenario(p) for p in CASES[:2]]
    trail = [load_scenario(p) for p in CASES[2:]]
    expected = {s.path: _summary(s.run(ExceptionHandler(s.kb))) for s in door + trail}

    results: dict[Path, list[tuple]] = {s.path: [] for s in door + trail}
    errors: list[BaseException] = []

    def process(scenarios: list) -> None:
        handler = ExceptionHandler(scenarios[0].kb)  # one handler per perceptual process
        try:
            for _ in range(25):
                for scenario in scenarios:
                    results[scenario.path].append(_summary(scenario.run(handler)))
        except BaseException as exc:  # surfaced below
            errors.append(exc)

    threads = [threading.Thread(target=process, args=(group,)) for group in (door, trail)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(300)
    assert not errors
    for path, seen in results.items():
        assert len(seen) == 25
        assert all(summary == expected[path] for summary in seen), path

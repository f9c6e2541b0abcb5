"""Recovery: the strategy selection a recovery reports belongs to the plan it chose."""

from __future__ import annotations

from pathlib import Path

from sfxeh.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _first_recovery(name: str):
    result = load_scenario(SCENARIOS / name).run()
    return result.rounds[0].recovery


def test_a_pruned_plan_carries_no_strategy_selection() -> None:
    """Guards against the selection of the new-plan fallback, weighed and refused (removal would
    not empty the plan), being reported with a prune."""
    recovery = _first_recovery("01_dim_lights.yaml")
    assert recovery.action == "prune"
    refused = [c for c in recovery.candidates if "new_plan" in dict(c.schemes).values()]
    assert refused and not any(c.applicable for c in refused)
    assert all(c.selection is None for c in refused)  # the strategy was not even asked
    assert recovery.selection is None


def test_a_new_plan_carries_the_selection_that_produced_it() -> None:
    """Guards against the trace's selection being made again after the choice (it excluded the
    chosen plan itself, so it named another plan or none)."""
    recovery = _first_recovery("08_new_plan.yaml")
    assert recovery.action == "new_plan"
    assert recovery.selection is not None
    assert recovery.selection.plan is not None
    assert recovery.selection.plan.id == recovery.plan_after.id
    chosen = next(c for c in recovery.candidates if c.chosen)
    assert chosen.selection is recovery.selection


def test_resumed_fusion_is_a_fresh_sfx_run_of_the_repaired_plan() -> None:
    """Guards the reuse of the chosen candidate's prediction as the resumed fusion: for every
    shipped scenario and round, it equals SFX run again on the repaired plan with the evidence
    at hand."""
    from sfxeh.execution import execute

    reused = 0
    for path in sorted(SCENARIOS.glob("*.yaml")):
        scenario = load_scenario(path)
        result = scenario.run()
        for rnd in result.rounds:
            if rnd.resumed is None:
                continue
            plan = rnd.recovery.plan_after
            fresh = execute(plan, {s: scenario.beliefs[s] for s in plan.sensors})
            assert rnd.resumed == fresh, path.name
            chosen = next(c for c in rnd.recovery.candidates if c.chosen)
            reused += rnd.resumed is chosen.execution
    assert reused >= 10  # the prediction is what most shipped scenarios resume on

"""Recovery: the paper's one scheme per cause as written; sfxeh's weighing, with no sensor joining
the plan unchecked; the strategy selection a recovery reports belongs to the plan it chose."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from sfxeh.handling.engine import CauseRecord, Classification
from sfxeh.handling.handler import ExceptionHandler, with_method
from sfxeh.knowledge import load_knowledge
from sfxeh.handling.recovery import recover
from sfxeh.common.resources import knowledge_root
from sfxeh.io.scenario import load_scenario
from sfxeh.fusion.world import World

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"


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
    from sfxeh.fusion.execution import execute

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
            # the paper's method predicts nothing, so it has no candidate to reuse
            chosen = next((c for c in rnd.recovery.candidates if c.chosen), None)
            reused += chosen is not None and rnd.resumed is chosen.execution
    assert reused >= 10  # the prediction is what most shipped scenarios resume on


# -- helpers for the tests below -----------------------------------------------------------------

DATA = SCENARIOS / "data"


def _variant(tmp_path: Path, shipped: str, *changes: tuple[str, str], knowledge: Path | None = None):
    """A shipped scenario, without its expect: block, with its data paths made absolute, its
    knowledge base replaced by ``knowledge`` if given, and each (old, new) text change made."""
    text = (SCENARIOS / shipped).read_text(encoding="utf-8").split("\nexpect:")[0] + "\n"
    text = text.replace("data/", f"{DATA}/")
    if knowledge is not None:
        text = "\n".join(f"knowledge: {knowledge}" if line.startswith("knowledge:") else line
                         for line in text.splitlines()) + "\n"
    for old, new in changes:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / shipped
    path.write_text(text, encoding="utf-8")
    return load_scenario(path)


def _kb_copy(tmp_path: Path, name: str, file: str, old: str, new: str) -> Path:
    """A copy of the shipped hallway_door with one text change in one file."""
    folder = tmp_path / name
    shutil.copytree(knowledge_root() / "hallway_door", folder)
    text = (folder / file).read_text(encoding="utf-8")
    assert old in text, old
    (folder / file).write_text(text.replace(old, new), encoding="utf-8")
    return folder


def _paper(scenario):
    return ExceptionHandler(with_method(scenario.kb, "paper")).handle(
        scenario.plan, scenario.beliefs, scenario.world)


# -- the paper's method: each cause's first scheme, as written -----------------------------------


def test_regression_paper_recovery_weighs_no_candidates_and_predicts_nothing() -> None:
    """The paper's demonstration (Figure 6a): the plan before, the prune of the b&w body, the
    plan after.  The paper's method used to list and predict sfxeh's candidate repairs."""
    scenario = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    (rnd,) = _paper(scenario).rounds
    recovery = rnd.recovery
    assert recovery.candidates == ()
    assert recovery.action == "prune" and recovery.removed == ("bw_camera",)
    assert recovery.schemes == (("environmental_change:light_intensity", "prune"),)
    assert recovery.steps == ("environmental_change:light_intensity: prune bw_camera",)
    assert rnd.resumed is not None and rnd.resumed.fused.support == pytest.approx(1.0)


def test_regression_paper_recovery_does_not_fall_back_to_the_next_listed_scheme(
        tmp_path: Path) -> None:
    """A case listing [replace, prune] is replace under the paper's method: applied when the
    backup qualifies, and when it does not the planner is alerted with the reason.  The paper's
    method used to treat the case as choose: first and prune instead."""
    kb = _kb_copy(tmp_path, "replace_first", "recovery.yaml", "schemes: [prune, replace]     #",
                  "schemes: [replace, prune]     #")
    backup = _paper(_variant(tmp_path, "11_replace_bw_with_ir.yaml", knowledge=kb))
    assert backup.status == "recovered"
    assert backup.rounds[0].recovery.action == "replace"
    assert backup.rounds[0].recovery.added == ("ir_camera",)

    no_evidence = _paper(_variant(tmp_path, "01_dim_lights.yaml", knowledge=kb))
    assert no_evidence.status == "planner_alerted"
    assert "replace does not apply" in no_evidence.alert
    assert "no evidence at hand for ir_camera" in no_evidence.alert
    assert no_evidence.rounds[0].recovery.schemes == (
        ("environmental_change:light_intensity", "alert_planner"),)


def test_paper_fallback_recommends_the_strategys_plan_as_the_paper_does() -> None:
    """Removal would leave no body of evidence: the paper recommends a new plan from the sensing
    strategy, and that is all; sfxeh's checks of the sensors it brings in are off."""
    result = _paper(load_scenario(SCENARIOS / "31_new_plan_sensor_fails_its_diagnostic.yaml"))
    recovery = result.rounds[0].recovery
    assert recovery.action == "new_plan" and recovery.plan_after.id == "door_vision"
    assert recovery.candidates == ()
    assert recovery.steps == ("sensor_malfunction:ultrasonics: removal would leave no body of "
                              "evidence, so select plan 'door_vision'",)


def test_paper_repaired_plan_that_fails_again_is_handled_in_another_round() -> None:
    result = _paper(load_scenario(SCENARIOS / "09a_change_and_malfunction_paper_rule.yaml"))
    assert [r.recovery.action for r in result.rounds] == ["prune", "prune"]
    assert all(r.recovery.candidates == () for r in result.rounds)
    assert result.status == "recovered"


def test_paper_scheme_for_a_cause_outside_the_plan_alerts_the_planner_with_the_reason() -> None:
    kb = with_method(load_knowledge(knowledge_root() / "hallway_door"), "paper")
    case = next(c for c in kb.cases if c.cause == "sensor_malfunction")
    cause = CauseRecord("sensor_malfunction:laser", "sensor_malfunction", ("laser",), None, case,
                        case.schemes)
    classification = Classification(("ultrasonics",), (("ultrasonics",),), (), (),
                                    ("diagnostic:laser",), (cause,), False)
    recovery = recover(classification, kb.strategy.plan("door"), kb, World())
    assert recovery.alerted
    assert recovery.reason == ("sensor_malfunction:laser: prune does not apply: none of laser "
                               "is in plan 'door'")
    assert recovery.schemes == (("sensor_malfunction:laser", "alert_planner"),)


# -- departure 6: a backup's own pre-conditions are challenged on its own data -------------------


def test_regression_backup_with_violated_precondition_is_refused() -> None:
    """Scenario 30: the near-infrared backup's own frame is too dark for its illuminator
    pre-condition, which classification never tested.  It used to replace the b&w camera after
    passing its diagnostic."""
    result = load_scenario(SCENARIOS / "30_backup_own_precondition_violated.yaml").run()
    recovery = result.rounds[0].recovery
    assert recovery.action == "prune"
    replaced = next(c for c in recovery.candidates if "replace" in dict(c.schemes).values())
    assert not replaced.applicable
    assert "ir_camera's own data violates its pre-condition ir_illumination" in replaced.why
    assert recovery.steps[0].startswith(
        "challenge of ir_illumination on backup ir_camera's own data: confirmed")
    assert not any("diagnostic of backup" in step for step in recovery.steps)


def test_a_backup_whose_own_challenge_is_denied_goes_on_to_its_diagnostic(tmp_path: Path) -> None:
    scenario = _variant(tmp_path, "30_backup_own_precondition_violated.yaml",
                        ("ir_camera: " + f"{DATA}/door_dark_bw.png", f"ir_camera: {DATA}/door_bw.png"))
    recovery = scenario.run().rounds[0].recovery
    assert recovery.action == "replace" and recovery.added == ("ir_camera",)
    assert recovery.steps[0].startswith(
        "challenge of ir_illumination on backup ir_camera's own data: denied")
    assert recovery.steps[1].startswith("diagnostic of backup ir_camera: denied")


@pytest.mark.parametrize("outcome", ["inconclusive", "error", "timeout"])
def test_a_backup_whose_own_challenge_cannot_clear_it_is_refused(outcome: str) -> None:
    scenario = load_scenario(SCENARIOS / "30_backup_own_precondition_violated.yaml")
    handler = ExceptionHandler(scenario.kb)
    rnd = handler.handle(scenario.plan, scenario.beliefs, scenario.world).rounds[0]
    recovery = recover(rnd.classification, scenario.plan, scenario.kb, scenario.world,
                       beliefs=scenario.beliefs, diagnose=lambda s: ("denied", f"{s} works"),
                       challenge=lambda p, sensors: (outcome, "the test said so"))
    replaced = next(c for c in recovery.candidates if "replace" in dict(c.schemes).values())
    assert not replaced.applicable
    assert replaced.why.endswith(f"the ir_illumination challenge on ir_camera's own data could "
                                 f"not clear it ({outcome}: the test said so)")
    assert recovery.action == "prune"


def test_a_backup_diagnostic_that_errors_is_worded_by_its_outcome() -> None:
    scenario = load_scenario(SCENARIOS / "11_replace_bw_with_ir.yaml")
    rnd = scenario.run().rounds[0]
    recovery = recover(rnd.classification, scenario.plan, scenario.kb, scenario.world,
                       beliefs=scenario.beliefs, diagnose=lambda s: ("error", "sensor bus down"),
                       challenge=lambda p, sensors: ("denied", "fine"))
    replaced = next(c for c in recovery.candidates if "replace" in dict(c.schemes).values())
    assert replaced.why.endswith("ir_camera did not pass its diagnostic (error: sensor bus down)")
    assert "failed" not in replaced.why
    assert "diagnostic of backup ir_camera: error (sensor bus down)" in recovery.steps


# -- departure 8: a repair of the plan in force before a new plan; a new plan's sensors checked --


def test_regression_a_local_repair_is_preferred_to_a_new_plan_that_leaves_less_uncertainty(
        tmp_path: Path) -> None:
    """The ring read as one sensor goes silent; the case lists [prune, new_plan].  Pruning it
    leaves the cameras (predicted dontknow 0.09); the strategy's door_arcs would bring in the two
    sonar arcs and leave less.  The new plan used to win on dontknow alone; a repair of the plan
    in force that would not fail again now wins, and the arcs are not even tested."""
    kb = _kb_copy(tmp_path, "new_plan_listed", "recovery.yaml",
                  "  - cause: sensor_malfunction\n    schemes: [prune, replace]",
                  "  - cause: sensor_malfunction\n    schemes: [prune, new_plan]")
    scenario = _variant(
        tmp_path, "08_new_plan.yaml",
        ("plan: door_sonar", "plan: door"),
        ("  bw_camera: [0.8, 0.1, 0.1]", "  bw_camera: [0.7, 0.0, 0.3]\n"
         "  sonar_left: [0.9, 0.0, 0.1]\n  sonar_right: [0.9, 0.0, 0.1]"),
        ("  color_camera: [0.9, 0.0, 0.1]", "  color_camera: [0.7, 0.0, 0.3]"),
        (f"ranges: {{ultrasonics: {DATA}/ring_dead.csv}}",
         f"ranges: {{ultrasonics: {DATA}/ring_dead.csv, sonar_left: {DATA}/ring_left.csv, "
         f"sonar_right: {DATA}/ring_right.csv}}"),
        ("  available: [ultrasonics, bw_camera, color_camera]", "  available: "
         "[ultrasonics, bw_camera, color_camera, sonar_left, sonar_right]"),
        knowledge=kb)
    result = scenario.run()
    recovery = result.rounds[0].recovery
    assert result.status == "recovered"
    assert recovery.action == "prune" and recovery.removed == ("ultrasonics",)
    new_plan = next(c for c in recovery.candidates if c.new_plan)
    chosen = next(c for c in recovery.candidates if c.chosen)
    assert new_plan.applicable and new_plan.plan.id == "door_arcs"
    assert new_plan.predicted.dontknow < chosen.predicted.dontknow
    assert not any("sonar_left" in step or "sonar_right" in step for step in recovery.steps)


def test_regression_a_new_plans_sensor_that_fails_its_diagnostic_is_not_used() -> None:
    """Scenario 31: door_vision would bring in a dead b&w camera.  It used to be recommended and
    fused with the camera's stale belief; now it is refused with the reason and the camera is
    out of service."""
    result = load_scenario(SCENARIOS / "31_new_plan_sensor_fails_its_diagnostic.yaml").run()
    assert result.status == "planner_alerted"
    recovery = result.rounds[0].recovery
    refused = next(c for c in recovery.candidates if c.plan is not None
                   and c.plan.id == "door_vision")
    assert not refused.applicable
    assert "refused: bw_camera did not pass its diagnostic (confirmed" in refused.why
    assert "bw_camera" in recovery.unavailable
    assert "diagnostic of new plan's sensor bw_camera: confirmed" in "\n".join(recovery.steps)


def test_a_new_plans_sensor_is_checked_on_its_own_data_only_when_that_plan_is_chosen() -> None:
    """Scenario 08: the new plan is chosen, so its cameras (not in the failed plan) pass the
    light challenge on their own frames and their diagnostics first."""
    recovery = _first_recovery("08_new_plan.yaml")
    checks = [s for s in recovery.steps if "new plan's sensor" in s]
    assert [c.split(":")[0] for c in checks] == [
        "challenge of light_intensity on new plan's sensor bw_camera's own data",
        "diagnostic of new plan's sensor bw_camera",
        "challenge of light_intensity on new plan's sensor color_camera's own data",
        "diagnostic of new plan's sensor color_camera"]


@pytest.mark.parametrize("selftest, replaced", [("pass", True), ("fail", False), ("none", False)])
def test_regression_a_backups_challenge_trusts_a_corroborator_by_its_self_test(
        tmp_path: Path, selftest: str, replaced: bool) -> None:
    """A corroborator with no diagnostic for its type is checked by its on-board self-test, in
    recovery as in classification (recovery asked for a diagnostic it cannot have, so a backup
    whose own challenge it corroborates was always refused; found by the benchmark's
    references).  The near-infrared backup's illuminator challenge uses a lux meter."""
    folder = tmp_path / "near_ir_lux"
    shutil.copytree(DATA / "near_ir_kb", folder)
    pre = folder / "preconditions.yaml"
    text = pre.read_text(encoding="utf-8")
    old = "      ir_camera: {min: 110}\n    challenge: camera:intensity_challenge"
    assert old in text
    pre.write_text(text.replace(old, old + "\n    uses: [lux_meter]"), encoding="utf-8")
    sensors = folder / "sensors.yaml"
    sensors.write_text(sensors.read_text(encoding="utf-8")
                       + "  - id: lux_meter\n    type: lux_meter\n    label: Lux Meter\n"
                         "    observes: color\n    data: none\n    selftest: true\n",
                       encoding="utf-8")
    given = "" if selftest == "none" else f"  selftest: {{lux_meter: {selftest}}}\n"
    scenario = _variant(tmp_path, "30_backup_own_precondition_violated.yaml",
                        (f"ir_camera: {DATA}/door_dark_bw.png", f"ir_camera: {DATA}/door_bw.png"),
                        ("  ranges: {ultrasonics:", f"{given}  ranges: {{ultrasonics:"),
                        knowledge=folder)
    recovery = scenario.run().rounds[0].recovery
    step = next(s for s in recovery.steps if s.startswith("challenge of ir_illumination"))
    if replaced:
        assert ": denied" in step, recovery.steps
        assert recovery.action == "replace" and recovery.added == ("ir_camera",)
    elif selftest == "fail":
        assert "inconclusive" in step and "failed its on-board self-test" in step, step
        assert recovery.added == ()
    else:
        # No self-test outcome in the world: unchecked, by classification's own rule (one home,
        # sfxeh.handling.engine.corroborator_check), and no diagnostic asked of a sensor that has none.
        assert "inconclusive" in step and "cannot be checked (no diagnostic for its type and " \
            "no on-board self-test outcome)" in step, step
        assert not any("diagnostic of corroborating sensor lux_meter" in s
                       for s in recovery.steps)
        assert recovery.added == ()


def test_regression_a_candidates_detail_is_its_reason_without_what_its_line_names() -> None:
    """The account's candidate lines once cut the cause, scheme and predicted failure out of
    ``why`` by matching its words; recovery now says the rest itself (``detail``).  On every
    shipped scenario it is what that cutting gave."""
    from sfxeh.handling.recovery import fails_again

    seen = 0
    for path in sorted(SCENARIOS.glob("*.yaml")):
        for rnd in load_scenario(path).run().rounds:
            for c in rnd.recovery.candidates:
                why = c.why.replace(fails_again(c.fails_with), "") if c.would_fail else c.why
                if len(c.schemes) == 1:
                    ((key, scheme),) = c.schemes
                    for prefix in (f"{key} {scheme}: ", f"{key}: "):
                        if why.startswith(prefix):
                            why = why[len(prefix):]
                            break
                assert c.detail == why, (path.name, c.why)
                seen += 1
    assert seen > 20


def test_regression_a_refused_new_plan_is_weighed_again_from_its_own_combination() -> None:
    """Scenario 31: the refused door_vision candidate is weighed again from the schemes it was
    made of (the combinations were once keyed by the object's id, which Python reuses)."""
    recovery = _first_recovery("31_new_plan_sensor_fails_its_diagnostic.yaml")
    refused = [c for c in recovery.candidates if "refused:" in c.why]
    assert refused
    for candidate in refused:
        assert "refused: bw_camera did not pass its diagnostic" in candidate.detail
        again = recovery.candidates[recovery.candidates.index(candidate) + 1]
        assert (again.schemes, again.orders) == (candidate.schemes, candidate.orders)


# -- sfxeh's method: a repair predicted to fail again, while rounds remain ------------------------


def test_regression_two_malfunctions_are_both_found_under_sfxeh() -> None:
    """A blank b&w frame is the only suspect of the missing data, so the first round finds it
    alone; pruning it leaves the stuck ultrasonics in conflict with the colour camera.  sfxeh
    used to refuse that prune (predicted to fail again) and alert the planner with the second
    malfunction unfound, where the paper prunes and its next round finds it.  Now sfxeh applies
    the prune while rounds remain and says why, and the next round finds the ultrasonics."""
    scenario = load_scenario(SCENARIOS / "32_two_malfunctions_round_by_round.yaml")
    for result in (scenario.run(), _paper(scenario)):
        assert result.status == "recovered", result.alert
        assert [[c.sensors for c in r.classification.causes] for r in result.rounds] == [
            [("bw_camera",)], [("ultrasonics",)]]
        assert [r.recovery.removed for r in result.rounds] == [("bw_camera",), ("ultrasonics",)]
    first = scenario.run().rounds[0]
    chosen = next(c for c in first.recovery.candidates if c.chosen)
    assert chosen.would_fail and chosen.fails_with == ("high_conflict",)
    assert first.recovery.steps[-1] == (
        "sensor_malfunction:bw_camera: prune bw_camera, but the repaired plan is predicted to "
        "fail again (high_conflict); applied all the same, since rounds remain: the next round "
        "handles what is left")
    # the resumed fusion is the prediction, failing as predicted
    assert first.resumed is chosen.execution and first.resumed.failure is not None


def test_a_repair_predicted_to_fail_again_is_refused_on_the_last_round() -> None:
    """With no round left to handle what it leaves, the repair is refused as before the loop:
    the planner is alerted, saying it is the last round."""
    scenario = load_scenario(SCENARIOS / "32_two_malfunctions_round_by_round.yaml")
    result = scenario.run(ExceptionHandler(replace(scenario.kb, max_rounds=1)))
    (rnd,) = result.rounds
    assert result.status == "planner_alerted" and rnd.recovery.alerted
    assert not any(c.chosen for c in rnd.recovery.candidates)
    assert "predicted to fail again (high_conflict)" in result.alert
    assert "this is the last handling round (max_rounds in recovery.yaml)" in result.alert
    # the paper's method applies its scheme as written, whatever the rounds
    paper = ExceptionHandler(replace(with_method(scenario.kb, "paper"), max_rounds=1)).handle(
        scenario.plan, scenario.beliefs, scenario.world)
    assert paper.rounds[0].recovery.action == "prune"
    assert "still fails after 1 round(s)" in paper.alert


def test_recover_alone_refuses_a_repair_predicted_to_fail_unless_rounds_remain() -> None:
    """``recover`` called on its own (no handler, so no round after it) keeps the refusal; the
    handler says how many rounds remain."""
    scenario = load_scenario(SCENARIOS / "32_two_malfunctions_round_by_round.yaml")
    classification = scenario.run().rounds[0].classification
    args = (classification, scenario.plan, scenario.kb, scenario.world, (), scenario.beliefs)
    assert recover(*args).alerted
    applied = recover(*args, rounds_left=1)
    assert applied.action == "prune" and applied.removed == ("bw_camera",)


def test_among_repairs_predicted_to_fail_a_repair_of_the_plan_in_force_comes_before_a_new_plan(
        tmp_path: Path) -> None:
    """Dim lights and a stuck ring under the paper's termination, the light's case listing
    [new_plan, prune]: the strategy's door_sonar_color and the pruned plan both leave the ring
    in conflict with the colour camera.  With no candidate that would hold, the prune is applied
    (the plan in force is modified, as the paper prefers) though the new plan is listed first."""
    kb = _kb_copy(tmp_path, "new_plan_first", "recovery.yaml", "schemes: [prune, replace]     #",
                  "schemes: [new_plan, prune]     #")
    scenario = _variant(tmp_path, "09c_change_and_malfunction_paper_termination_only.yaml",
                        knowledge=kb)
    result = scenario.run()
    first = result.rounds[0].recovery
    new_plan = next(c for c in first.candidates if c.new_plan)
    chosen = next(c for c in first.candidates if c.chosen)
    assert new_plan.applicable and new_plan.would_fail and new_plan.plan.id == "door_sonar_color"
    assert chosen.would_fail and chosen.schemes == (("environmental_change:light_intensity",
                                                     "prune"),)
    assert result.status == "recovered"
    assert [c.type for c in result.rounds[1].classification.causes] == ["sensor_malfunction"]


def test_a_repair_predicted_to_fail_is_refused_when_a_next_round_would_find_nothing_new() -> None:
    """Scenario 40: pruning the b&w camera leaves the colour camera's missing data, and every
    test of the colour camera and the ultrasonics has run.  A second round could only reuse
    them and end in an errant expectation (as the paper's method does), so the repair is refused
    though rounds remain, and the planner told why."""
    scenario = load_scenario(SCENARIOS / "40_violation_on_a_non_suspect.yaml")
    result = scenario.run()
    (rnd,) = result.rounds
    assert result.status == "planner_alerted" and rnd.recovery.plan_after is None
    assert "predicted to fail again (missing_data)" in result.alert
    assert "a next round would find nothing new: every test of the repaired plan's sensors has " \
           "run in this handling" in result.alert
    assert [r.recovery.action for r in _paper(scenario).rounds] == ["prune", "alert_planner"]

"""The lints ``sfxeh check`` runs over the whole model: each on a broken copy of hallway_door, with
its file, its line and its severity (one mistake, one message, as in test_knowledge.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_knowledge import append, assert_at, copy_kb, edit, only, write_module

from sfxeh.knowledge import check_knowledge
from sfxeh.sensing import Key, accepted, accepts, required

REPO = Path(__file__).resolve().parents[3]
LASER = ("    data: ranges\n    range: {min: 0.05, max: 50.0}  # m: the Killian log's laser\n"
         "    extractor: {function: ultrasonics:cornerness, params: {max_range: 50.0}}")


def problems_of(root: Path) -> list:
    return check_knowledge(root)[1]


def with_challenge(tmp_path: Path, module: str, declaration: str) -> Path:
    """A copy whose light_intensity challenge is ``module:challenge``, declared as given."""
    root = copy_kb(tmp_path)
    write_module(root, module, "from sfxeh.sensing import Finding, accepts\n"
                 f"{declaration}\ndef challenge(query):\n    return Finding('denied')\n")
    edit(root, "preconditions.yaml", "challenge: camera:intensity_challenge",
         f"challenge: {module}:challenge")
    return root


def sole_warning(root: Path):
    """The one problem of a knowledge base that still loads: a warning."""
    kb, problems = check_knowledge(root)
    assert kb is not None
    return only(problems, "warning")


# --------------------------------------------------------------------------------------------
# 1. data: none where a function needs the sensor's data


def test_a_sensor_without_data_used_actively_is_an_error_at_its_data(tmp_path):
    root = copy_kb(tmp_path)
    append(root, "sensors.yaml", "  - id: thermo\n    type: thermo\n    observes: color\n")
    edit(root, "preconditions.yaml", "    uses: []", "    uses: [thermo]")
    problems = [p for p in problems_of(root) if p.severity == "error"]
    assert_at(only(problems), root, "sensors.yaml", "id: thermo",
              "sensor 'thermo' has data: none, but its data is read by the light_intensity "
              "challenge, which uses it actively; declare its data (image, ranges or scalar), "
              "or 'selftest: true' if its on-board self-test is all they read")


def test_a_sensor_without_data_but_with_a_selftest_may_be_used_actively(tmp_path):
    """Its self-test is its check before the challenge relies on it, and its outcome is what the
    challenge reads (query.selftest): no error, only the warning that it has no diagnostic."""
    root = copy_kb(tmp_path)
    append(root, "sensors.yaml",
           "  - id: thermo\n    type: thermo\n    observes: color\n    selftest: true\n")
    edit(root, "preconditions.yaml", "    uses: []", "    uses: [thermo]")
    kb, problems = check_knowledge(root)
    assert kb is not None
    assert [p.severity for p in problems] == ["warning"]
    assert "has no diagnostic" in problems[0].message


def test_a_diagnosed_sensor_without_data_is_one_error_naming_everything_that_reads_it(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "sensors.yaml", LASER,
         "    data: none\n    extractor: {function: ultrasonics:cornerness, "
         "params: {max_range: 50.0}}")
    assert_at(only(problems_of(root)), root, "sensors.yaml", "data: none",
              "sensor 'laser' has data: none, but its data is read by the sonar_echo challenge, "
              "which uses it actively; the diagnostic for its type (ultrasonics:diagnostic); its "
              "extractor (ultrasonics:cornerness); declare its data (image, ranges or scalar)")


def test_a_dependent_sensor_without_data_needs_a_corroborator_with_data(tmp_path):
    """The challenge has nothing to measure the pre-condition on for it, unless a sensor it uses
    actively has data (which may measure the environment for it)."""
    root = copy_kb(tmp_path)
    append(root, "sensors.yaml", "  - id: thermo\n    type: thermo\n    observes: color\n")
    append(root, "preconditions.yaml",
           "  - id: heat\n    expected: {thermo: {min: 3}}\n    challenge: camera:intensity_challenge\n")
    errors = [p for p in problems_of(root) if p.severity == "error"]
    assert_at(only(errors), root, "sensors.yaml", "id: thermo",
              "the heat challenge, which it depends on (and which uses no sensor with data "
              "actively)", "; declare its data (image, ranges or scalar)")
    edit(root, "preconditions.yaml", "expected: {thermo: {min: 3}}\n",
         "expected: {thermo: {min: 3}}\n    uses: [bw_camera]\n")
    assert [p for p in problems_of(root) if p.severity == "error"] == []


# --------------------------------------------------------------------------------------------
# 2. backups that replace cannot put in the sensor's place


@pytest.mark.parametrize("old, new, at, message", [
    ("backups: [laser]", "backups: [laser, color_camera]", "backups: [laser, color_camera]",
     "sensor 'ultrasonics' backup 'color_camera' observes 'color', not 'cornerness': replace "
     "would not put it in the place of 'ultrasonics' but prune that body of evidence and attach "
     "'color_camera' under the percept as a body of 'color'"),
    ("    group: sonar_arcs\n", "    group: sonar_arcs\n    backups:\n      - laser\n", "- laser",
     "sensor 'sonar_left' backup 'laser' has type 'laser', but 'sonar_left' is one of a set of "
     "like sensors of type 'sonar' (group 'sonar_arcs'): replace never puts a sensor of another "
     "type among like sensors"),
])
def test_a_backup_replace_cannot_put_in_the_sensors_place_is_a_warning_at_its_entry(
        tmp_path, old, new, at, message):
    root = copy_kb(tmp_path)
    edit(root, "sensors.yaml", old, new)
    problem = sole_warning(root)
    assert_at(problem, root, "sensors.yaml", at)
    assert problem.message == message


def test_like_sensors_without_a_group_are_found_in_the_plans(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "sensors.yaml", "    group: sonar_arcs\n", "    backups: [laser]\n")
    edit(root, "sensors.yaml", "    group: sonar_arcs\n", "")
    assert_at(only(problems_of(root), "warning"), root, "sensors.yaml", ("backups: [laser]", 1),
              "(body 'cornerness' of plan 'door_arcs')")


def test_the_shipped_backups_of_another_type_stand_alone_and_draw_no_warning():
    """ultrasonics -> laser and bw_camera -> ir_camera differ in type, but neither backed-up
    sensor is one of like sensors."""
    from test_knowledge import HALLWAY

    assert problems_of(HALLWAY) == []


# --------------------------------------------------------------------------------------------
# 3. a sensor corroborating a pre-condition it depends on


def test_a_sensor_corroborating_its_own_precondition_is_an_error_at_its_uses_entry(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "preconditions.yaml", "    uses: []", "    uses:\n      - color_camera")
    assert_at(only(problems_of(root)), root, "preconditions.yaml", "- color_camera",
              "pre-condition 'light_intensity' uses sensor 'color_camera' actively, but "
              "'color_camera' depends on it too (under expected): a sensor cannot corroborate a "
              "pre-condition its own data is subject to")


# --------------------------------------------------------------------------------------------
# 5. pre-conditions no plan's sensor depends on


def test_a_precondition_only_a_backup_depends_on_is_a_warning(tmp_path):
    root = copy_kb(tmp_path)
    append(root, "preconditions.yaml", "  - id: dust\n    expected: {laser: {max_silent: 1, "
           "span: [-90, 90]}}\n    challenge: ultrasonics:echo_challenge\n    uses: [ultrasonics]\n")
    assert_at(sole_warning(root), root, "preconditions.yaml", "id: dust",
              "pre-condition 'dust' is challenged only when replace brings in backup(s) laser: "
              "none of its sensors (laser) is in any plan")


def test_a_precondition_no_plan_or_backup_depends_on_is_never_challenged(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "sensors.yaml", "backups: [laser]", "backups: []")
    append(root, "preconditions.yaml", "  - id: dust\n    expected: {laser: {max_silent: 1, "
           "span: [-90, 90]}}\n    challenge: ultrasonics:echo_challenge\n    uses: [ultrasonics]\n")
    assert_at(only(problems_of(root), "warning"), root, "preconditions.yaml", "id: dust",
              "pre-condition 'dust' is never challenged: none of its sensors (laser) is in a "
              "plan or a backup")


# --------------------------------------------------------------------------------------------
# 4. params and expected keys against what the function declares it reads


def test_regression_a_misspelt_expected_key_is_an_error_not_an_errant_expectation(tmp_path):
    """Guards against a typo in expected becoming an error test at run time and then an
    "errant expectation" that hides the broken knowledge base."""
    root = copy_kb(tmp_path)
    edit(root, "preconditions.yaml", "bw_camera: {min: 110}", "bw_camera: {mn: 110}")
    assert_at(only(problems_of(root)), root, "preconditions.yaml", "bw_camera:",
              "pre-condition 'light_intensity' expected.bw_camera (read by "
              "camera:intensity_challenge): unknown key 'mn' (did you mean 'min'?)")


@pytest.mark.parametrize("file, old, new, at, message", [
    ("preconditions.yaml", "    params: {auto_gain: [color_camera]}", "    params: {min_sd: 2}", "params:",
     "pre-condition 'light_intensity' params (read by camera:intensity_challenge): unknown key "
     "'min_sd' (did you mean 'min_std'?)"),
    ("preconditions.yaml", "    params: {auto_gain: [color_camera]}", "    params: {min_std: low}", "params:",
     "pre-condition 'light_intensity' params (read by camera:intensity_challenge): min_std must "
     "be a number, got str 'low'"),
    ("preconditions.yaml", "bw_camera: {min: 110}", "bw_camera: {}", "bw_camera:",
     "pre-condition 'light_intensity' expected.bw_camera (read by camera:intensity_challenge): "
     "missing required key 'min'"),
    ("preconditions.yaml", "sonar_left: {max_silent: 1, span: [-0.5, 89.5]}", "sonar_left: 1",
     "sonar_left:", "pre-condition 'sonar_echo' expected.sonar_left must be a mapping (keys "
     "span, max_silent, read by ultrasonics:echo_challenge), got int 1"),
    ("diagnostics.yaml", "stuck_scans: 5, max_dropout: 0.25, near: 4.0}\n  - type: bw_camera",
     "stuck_scans: 5.5, max_dropout: 0.25, near: 4.0}\n  - type: bw_camera", "params: {min_range: 0.15",
     "diagnostic for type 'sonar' params (read by ultrasonics:diagnostic): stuck_scans must be "
     "an integer, got float 5.5"),
    ("sensors.yaml", "params: {max_range: 50.0}", "params: {max_rnge: 50.0}",
     ("extractor: {function: ultrasonics:cornerness, params", 2),
     "sensor 'laser' extractor params (read by ultrasonics:cornerness): unknown key 'max_rnge' "
     "(did you mean 'max_range'?)"),
    ("sensors.yaml", "params: {span: [-0.5, 89.5]}", "params: {span: -0.5}", ("extractor:", 3),
     "sensor 'sonar_left' extractor params (read by ultrasonics:cornerness): span must be a "
     "list, got float -0.5"),
])
def test_keys_a_shipped_function_does_not_read(tmp_path, file, old, new, at, message):
    root = copy_kb(tmp_path)
    edit(root, file, old, new)
    assert_at(only(problems_of(root)), root, file, at)
    assert only(problems_of(root)).message == message


def test_a_required_key_missing_from_absent_params_is_reported_at_the_entry(tmp_path):
    root = copy_kb(tmp_path)
    write_module(root, "strict", "from sfxeh.sensing import Finding, accepts, required\n"
                 "@accepts(params={'level': required(float)})\n"
                 "def diagnostic(query):\n    return Finding('denied')\n")
    edit(root, "diagnostics.yaml", "    function: camera:diagnostic\n    params: {min_std: 2.0, "
         "max_saturated: 0.5}\n  - type: color_camera", "    function: strict:diagnostic\n"
         "  - type: color_camera")
    assert_at(only(problems_of(root)), root, "diagnostics.yaml", "type: bw_camera",
              "diagnostic for type 'bw_camera' params (read by strict:diagnostic): missing "
              "required key 'level'")


def test_keys_a_function_without_accepts_never_reads_are_warned_about(tmp_path):
    """Without @accepts, the keys come from the source (sourcekeys): a challenge that reads no
    key of a sensor's expected entry at all (a stub, a test double) is warned about each key
    given, not refused (a misspelling of a key it reads is an error: test_knowledge_sourcekeys)."""
    root = with_challenge(tmp_path, "loose", "")
    edit(root, "preconditions.yaml", "bw_camera: {min: 110}", "bw_camera: {anything: [1]}")
    kb, (bw, color, params) = check_knowledge(root)
    assert kb is not None
    assert_at(bw, root, "preconditions.yaml", "bw_camera:",
              "pre-condition 'light_intensity' expected.bw_camera: 'anything' is never read: the "
              "source of loose:challenge reads no key here")
    assert bw.severity == color.severity == params.severity == "warning"
    assert_at(color, root, "preconditions.yaml", "color_camera:", "'min' is never read")
    assert_at(params, root, "preconditions.yaml", "params: {auto_gain", "'auto_gain' is never read")


def test_a_whole_value_kind_for_expected(tmp_path):
    root = with_challenge(tmp_path, "scalar", "@accepts(expected=float)")
    edit(root, "preconditions.yaml", "color_camera: {min: 100}", "color_camera: 100")
    assert_at(only(problems_of(root)), root, "preconditions.yaml", "bw_camera:",
              "pre-condition 'light_intensity' expected.bw_camera must be a number for "
              "scalar:challenge, got a mapping")


def test_accepts_marks_the_function_and_refuses_unknown_kinds():
    @accepts(params={"a": float, "b": (list, None)}, expected={"min": required(int)})
    def challenge(query):
        return None

    schema = accepted(challenge)
    assert schema is not None and challenge.__name__ == "challenge"
    assert schema.params == {"a": Key((float,)), "b": Key((list, None))}
    assert schema.expected == {"min": Key((int,), required=True)}
    assert schema.params["a"].fits(3) and not schema.params["a"].fits(True)
    assert schema.params["b"].fits(None) and not schema.params["b"].fits("x")
    assert accepted(lambda q: q) is None
    with pytest.raises(TypeError, match="accepts: params\\['a'\\] must be one of float"):
        accepts(params={"a": "number"})


def test_a_malformed_declaration_is_reported_where_the_function_is_named(tmp_path):
    root = with_challenge(tmp_path, "odd", "@accepts(params={'level': 'number'})")
    assert_at(only(problems_of(root)), root, "preconditions.yaml", "challenge: odd:challenge",
              "failed to import: TypeError: accepts: params['level'] must be one of float")


def test_the_shipped_extractors_declare_exactly_the_parameters_they_take():
    """Their declarations are made from their defaults, which are what they accept: an unknown
    parameter gives the extractor's total ignorance at run time, so check must know them all."""
    from sfxeh.sensing import builtin_sensor_root, resolve

    roots = (builtin_sensor_root(),)
    camera = resolve("camera:vertical_edges", roots).__globals__
    ultrasonics = resolve("ultrasonics:cornerness", roots).__globals__
    for reference, defaults in (("camera:vertical_edges", camera["VERTICAL_EDGES_DEFAULTS"]),
                                ("camera:red_region", camera["RED_REGION_DEFAULTS"]),
                                ("ultrasonics:cornerness", ultrasonics["CORNERNESS_DEFAULTS"])):
        schema = accepted(resolve(reference, roots))
        assert schema is not None and set(schema.params) == set(defaults), reference
        for name, default in defaults.items():
            default = list(default) if isinstance(default, tuple) else default  # YAML's lists
            assert default is None or schema.params[name].fits(default), (reference, name)


# --------------------------------------------------------------------------------------------
# Schemes that can never apply


def recovery_warnings(root: Path) -> list:
    kb, problems = check_knowledge(root)
    assert kb is not None, problems
    return [p for p in problems if p.file == str(root / "recovery.yaml")]


def test_replace_for_a_sensor_without_a_backup_can_never_apply(tmp_path):
    root = copy_kb(tmp_path)
    append(root, "recovery.yaml", "  - cause: sensor_malfunction\n    sensor: color_camera\n"
           "    scheme: replace\n")
    assert_at(only(recovery_warnings(root), "warning"), root, "recovery.yaml", "scheme: replace",
              "recovery case 5 (sensor_malfunction, sensor color_camera): replace can never "
              "apply: color_camera, the one sensor it is chosen for, has no backup in "
              "sensors.yaml, so the case never repairs the plan: a new plan from the sensing "
              "strategy instead, or an alert to the planner where no plan fits")


def test_a_first_replace_under_method_paper_never_prunes_sensors_without_backups(tmp_path):
    """The paper applies each case's first scheme as written: a generic [replace, prune] case
    never prunes a sensor that has no backup; its malfunction gets a new plan from the sensing
    strategy (or alerts the planner), as a run then does."""
    root = copy_kb(tmp_path)
    edit(root, "hypotheses.yaml", "method: sfxeh", "method: paper")
    edit(root, "recovery.yaml", "choose: certainty\n", "")
    edit(root, "recovery.yaml", "    schemes: [prune, replace]\n  - cause: errant",
         "    schemes: [replace, prune]\n  - cause: errant")
    assert_at(only(recovery_warnings(root), "warning"), root, "recovery.yaml",
              "schemes: [replace, prune]",
              "recovery case 2 (sensor_malfunction): every sensor malfunction of color_camera, "
              "sonar_left, sonar_right, ir_camera, laser gets a new plan from the sensing "
              "strategy instead, or an alert to the planner where no plan fits: replace finds "
              "no backup for them in sensors.yaml and method paper applies the first scheme as "
              "written, so prune is never tried")
    # regression: the warning said "alerts the planner" where the run selects a new plan
    from sfxeh.io.scenario import load_scenario

    shipped = (REPO / "scenarios" / "04_missing_data.yaml").read_text(encoding="utf-8")
    scenario = tmp_path / "missing.yaml"
    scenario.write_text(shipped.split("\nexpect:")[0].replace(
        "knowledge: hallway_door", f"knowledge: {root}").replace(
        "data/", f"{REPO / 'scenarios' / 'data'}/") + "\n", encoding="utf-8")
    result = load_scenario(scenario).run().to_json()
    assert [c["sensors"] for c in result["causes"]] == [["color_camera"]]
    assert (result["status"], result["recovery"]["action"]) == ("replanned", "new_plan")


def test_a_generic_replace_listed_after_prune_under_sfxeh_is_left_alone(tmp_path):
    """Under sfxeh the schemes are weighed: replace is skipped where there is no backup and
    prune applies, so the shipped [prune, replace] cases are no mistake."""
    root = copy_kb(tmp_path)
    edit(root, "recovery.yaml", "    schemes: [prune, replace]\n  - cause: errant",
         "    schemes: [replace, prune]\n  - cause: errant")
    assert recovery_warnings(root) == []


def test_a_more_specific_case_takes_the_sensors_it_matches_away_from_a_generic_one(tmp_path):
    """Only the sensors a case is chosen for count: with the sensors without backups given a
    case of their own, the generic replace case covers only sensors that have one."""
    root = copy_kb(tmp_path)
    edit(root, "hypotheses.yaml", "method: sfxeh", "method: paper")
    edit(root, "recovery.yaml", "choose: certainty\n", "")
    edit(root, "recovery.yaml", "    schemes: [prune, replace]\n  - cause: errant",
         "    schemes: [replace, prune]\n  - cause: errant")
    for sensor_type in ("color_camera", "ir_camera", "laser", "sonar"):
        append(root, "recovery.yaml", f"  - cause: sensor_malfunction\n    sensor_type: "
               f"{sensor_type}\n    scheme: prune\n")
    append(root, "recovery.yaml", "  - cause: sensor_malfunction\n    sensor: ultrasonics\n"
           "    schemes: [replace, prune]\n")
    assert recovery_warnings(root) == []

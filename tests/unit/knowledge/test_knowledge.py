"""The knowledge loader: the shipped base is valid, and every kind of mistake is reported once.

Each error test breaks one thing in a copy of ``knowledge/hallway_door`` and asserts the file, the
line and what is wrong.  "One mistake, one message": unless a test says otherwise, the broken copy
must produce exactly one problem, so a cascade of follow-on errors fails the test.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import shutil
from pathlib import Path
from typing import Union

import pytest

from sfxeh.common.errors import KnowledgeError, Problem
from sfxeh.knowledge import check_knowledge, load_knowledge, resolve_knowledge_path
from sfxeh.sensing import SensorQuery

HALLWAY = resolve_knowledge_path("hallway_door")

#: Where a problem must be: a line number, the line that begins (after its indentation) with a
#: text, or the n-th (from 0) such line.  Lines are found in the broken copy, so the tests do not
#: depend on the shipped files' exact layout.
At = Union[int, str, tuple[str, int], None]

#: A plan appended after door_sonar: door_sonar needs only the ultrasonics, so it always wins.
SHADOWED_PLAN = """\
  - id: door_sonar_edges
    activation:
      sensors: [ultrasonics, bw_camera]
    graph:
      hallway_door: [cornerness, vertical_edges]
      cornerness: [ultrasonics]
      vertical_edges: [bw_camera]
"""


# --------------------------------------------------------------------------------------------
# Helpers


def copy_of(source: Path, tmp_path: Path, name: str) -> Path:
    """A copy of the knowledge base at ``source`` as ``tmp_path / name``, for a test to edit."""
    root = tmp_path / name
    shutil.copytree(source, root)
    return root


def copy_kb(tmp_path: Path) -> Path:
    return copy_of(HALLWAY, tmp_path, "hallway_copy")


def edit(root: Path, file: str, old: str, new: str) -> None:
    """Replace the first occurrence of ``old`` in one file of the copy."""
    path = root / file
    text = path.read_text(encoding="utf-8")
    assert old in text, f"{old!r} is not in {file}"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")


def append(root: Path, file: str, text: str) -> None:
    path = root / file
    path.write_text(path.read_text(encoding="utf-8") + text, encoding="utf-8")


def broken(tmp_path: Path, file: str, old: str, new: str) -> tuple[Path, list[Problem]]:
    root = copy_kb(tmp_path)
    edit(root, file, old, new)
    kb, problems = check_knowledge(root)
    assert kb is None, "a knowledge base with an error must not load"
    return root, problems


def only(problems: list[Problem], severity: str = "error") -> Problem:
    listing = "\n".join(map(str, problems))
    assert len(problems) == 1, f"expected exactly one problem, got:\n{listing}"
    assert problems[0].severity == severity, str(problems[0])
    return problems[0]


def line_no(root: Path, file: str, at: At) -> int | None:
    """The line ``at`` designates in ``file`` of the copy (see ``At``)."""
    if at is None or isinstance(at, int):
        return at
    text, nth = (at, 0) if isinstance(at, str) else at
    text_of_file = (root / file).read_text(encoding="utf-8")
    starts = [m.start() for m in re.finditer(r"^[ \t-]*" + re.escape(text), text_of_file, re.M)]
    assert len(starts) > nth, f"no line {nth} beginning with {text!r} in {file}"
    return text_of_file.count("\n", 0, starts[nth]) + 1


def assert_at(problem: Problem, root: Path, file: str, line: At, *fragments: str) -> None:
    assert problem.file == str(root / file), str(problem)
    assert problem.line == line_no(root, file, line), str(problem)
    for fragment in fragments:
        assert fragment in problem.message, f"{fragment!r} not in {problem.message!r}"


def error_at(tmp_path: Path, file: str, old: str, new: str, line: At, *fragments: str
             ) -> Problem:
    root, problems = broken(tmp_path, file, old, new)
    problem = only(problems)
    assert_at(problem, root, file, line, *fragments)
    return problem


def write_module(root: Path, name: str, source: str) -> None:
    folder = root / "sensors"
    folder.mkdir(exist_ok=True)
    (folder / f"{name}.py").write_text(source, encoding="utf-8")


# --------------------------------------------------------------------------------------------
# The shipped knowledge base


def test_hallway_door_is_valid_without_warnings():
    kb, problems = check_knowledge(HALLWAY)
    assert problems == []
    assert kb is not None
    assert kb.name == "hallway_door"
    assert len(kb.sensors) == 7
    assert kb.strategy.plan_ids == ("door", "door_arcs", "door_vision", "door_sonar_color",
                                    "door_sonar", "door_infrared")
    assert kb.strategy.initial == "door"
    assert kb.strategy.percept == "hallway_door"
    assert kb.percept_label == "Door"


def test_hallway_door_bits_follow_declaration_order():
    kb = load_knowledge(HALLWAY)
    assert list(kb.sensors) == ["ultrasonics", "bw_camera", "color_camera", "sonar_left",
                                "sonar_right", "ir_camera", "laser"]
    assert dict(kb.bits) == {"ultrasonics": 1, "bw_camera": 2, "color_camera": 4,
                             "sonar_left": 8, "sonar_right": 16, "ir_camera": 32, "laser": 64}
    masks = {e.plan.id: e.activation.sensor_mask for e in kb.strategy.entries}
    assert masks == {"door": 7, "door_arcs": 30, "door_vision": 6, "door_sonar_color": 5,
                     "door_sonar": 1, "door_infrared": 32}
    vision = next(e for e in kb.strategy.entries if e.plan.id == "door_vision")
    assert vision.activation.environment == (("light_intensity", "ok"),)


def test_hallway_door_contents():
    kb = load_knowledge(HALLWAY)
    light = kb.preconditions["light_intensity"]
    assert light.expected["bw_camera"]["min"] == 110
    assert light.expected["color_camera"]["min"] == 100
    assert light.sensors == ("bw_camera", "color_camera")
    assert light.challenge == "camera:intensity_challenge"
    assert light.uses == ()
    assert set(kb.diagnostics) == {"sonar", "bw_camera", "color_camera", "ir_camera", "laser"}
    assert kb.sensors["bw_camera"].backups == ("ir_camera",)
    assert kb.sensors["ultrasonics"].backups == ("laser",)
    assert isinstance(kb.diagnostics["sonar"].params["stuck_scans"], int)
    assert kb.sensors["ultrasonics"].selftest is True
    assert kb.sensors["sonar_left"].group == "sonar_arcs"
    assert kb.sensors["bw_camera"].label == "Black and White Camera"
    assert kb.description_label("vertical_edges") == "Edges"
    assert kb.hypotheses["missing_data"] == ("environmental_change", "sensor_malfunction")
    assert kb.termination == "explain_suspects"
    assert [(c.cause, c.schemes, c.precondition) for c in kb.cases] == [
        ("environmental_change", ("prune", "replace"), "light_intensity"),
        ("sensor_malfunction", ("prune", "replace"), None),
        ("errant_expectation", ("alert_planner",), None),
        ("environmental_change", ("prune",), "sonar_echo"),
    ]
    echo = kb.preconditions["sonar_echo"]
    assert echo.sensors == ("sonar_left", "sonar_right") and echo.uses == ("laser",)
    first_case = line_no(HALLWAY, "recovery.yaml", "- cause: environmental_change")
    assert kb.cases[0].where == f"{kb.root / 'recovery.yaml'}:{first_case}"
    assert (kb.max_rounds, kb.deadline, kb.choose) == (3, 2.0, "certainty")
    thresholds = kb.strategy.initial_plan.thresholds
    assert (thresholds.missing_data, thresholds.high_uncertainty, thresholds.high_conflict) == (
        1.0, 0.7, 0.5)


def test_percept_label_defaults_to_the_percept(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "strategy.yaml", "label: Door\n", "")
    assert load_knowledge(root).percept_label == "hallway_door"


def test_percept_label_must_be_a_string(tmp_path):
    error_at(tmp_path, "strategy.yaml", "label: Door\n", "label: [Door]\n", "label: [Door]",
             "label must be a non-empty string")


# --------------------------------------------------------------------------------------------
# Unknown references


def test_unknown_sensor_in_plan_graph(tmp_path):
    problem = error_at(tmp_path, "strategy.yaml", "vertical_edges: [bw_camera]",
                       "vertical_edges: [bw_camara]", "vertical_edges: [bw_camara]")
    assert problem.message == ("sensor 'bw_camara' in plan 'door' graph is not declared in "
                               "sensors.yaml")


def test_unknown_sensor_in_precondition_expected(tmp_path):
    problem = error_at(tmp_path, "preconditions.yaml", "bw_camera: {min: 110}",
                       "bw_camara: {min: 110}", "bw_camara:")
    assert problem.message == ("sensor 'bw_camara' in pre-condition 'light_intensity' expected is "
                               "not declared in sensors.yaml")


def test_unknown_sensor_in_precondition_uses(tmp_path):
    error_at(tmp_path, "preconditions.yaml", "uses: []", "uses: [sonar_middle]",
             "uses: [sonar_middle]",
             "sensor 'sonar_middle' in pre-condition 'light_intensity' uses is not declared in "
             "sensors.yaml")


def test_unknown_sensor_in_activation(tmp_path):
    error_at(tmp_path, "strategy.yaml", "sensors: [ultrasonics, bw_camera, color_camera]",
             "sensors: [ultrasonics, bw_camara, color_camera]", "sensors: [ultrasonics, bw_camara",
             "sensor 'bw_camara' in plan 'door' activation is not declared in sensors.yaml")


def test_unknown_sensor_in_block_list_is_reported_on_its_own_line(tmp_path):
    error_at(tmp_path, "strategy.yaml", "sensors: [ultrasonics, bw_camera, color_camera]",
             "sensors:\n        - ultrasonics\n        - bw_camara\n        - color_camera",
             "- bw_camara",
             "sensor 'bw_camara' in plan 'door' activation")


def test_unknown_sensor_in_recovery_case(tmp_path):
    error_at(tmp_path, "recovery.yaml", "  - cause: sensor_malfunction\n",
             "  - cause: sensor_malfunction\n    sensor: sonar_middle\n", "sensor: sonar_middle",
             "sensor 'sonar_middle' in recovery case 2 is not declared in sensors.yaml")


def test_unknown_sensor_type_in_recovery_case(tmp_path):
    error_at(tmp_path, "recovery.yaml", "  - cause: sensor_malfunction\n",
             "  - cause: sensor_malfunction\n    sensor_type: sonar_array\n", "sensor_type: sonar_array",
             "sensor type 'sonar_array' in recovery case 2", "no sensor")


def test_unknown_precondition_in_recovery_case(tmp_path):
    error_at(tmp_path, "recovery.yaml", "precondition: light_intensity", "precondition: lighting",
             "precondition: lighting",
             "pre-condition 'lighting' in recovery case 1 is not declared in preconditions.yaml")


def test_unknown_precondition_in_activation_environment(tmp_path):
    error_at(tmp_path, "strategy.yaml", "environment: {light_intensity: ok}",
             "environment: {lighting: ok}", "environment: {lighting",
             "pre-condition 'lighting' in plan 'door_vision' activation is not declared in "
             "preconditions.yaml")


def test_unknown_precondition_state(tmp_path):
    error_at(tmp_path, "strategy.yaml", "environment: {light_intensity: ok}",
             "environment: {light_intensity: dim}", "environment: {light_intensity: dim",
             "light_intensity must be one of ok, violated", "'dim'")


def test_unknown_description_node_is_one_message(tmp_path):
    # 'colour' is not a description; 'color' then has no children: one typo, one message.
    error_at(tmp_path, "strategy.yaml", "      color: [color_camera]\n",
             "      colour: [color_camera]\n", "colour:",
             "plan 'door' graph: node 'colour' is neither the percept 'hallway_door' nor a "
             "declared description")


def test_sensor_observing_an_undeclared_description_is_one_message(tmp_path):
    # The plans that put ultrasonics under cornerness are not reported again.
    error_at(tmp_path, "sensors.yaml", "    observes: cornerness\n", "    observes: corners\n",
             "observes: corners",
             "sensor 'ultrasonics' observes description 'corners', which is not declared")


def test_invalid_sensor_is_not_reported_again_where_referenced(tmp_path):
    # ultrasonics lacks its type: the four plans and their activations that name it stay quiet.
    error_at(tmp_path, "sensors.yaml", "    type: sonar\n    label: Ultrasonics\n",
             "    label: Ultrasonics\n", "- id: ultrasonics",
             "sensor 'ultrasonics': missing required key 'type'")


# --------------------------------------------------------------------------------------------
# Duplicates


@pytest.mark.parametrize("file,extra,start,message", [
    ("sensors.yaml", "  - id: ultrasonics\n    type: sonar\n    observes: cornerness\n",
     "- id: ultrasonics", "sensor 'ultrasonics' is declared twice"),
    ("strategy.yaml", SHADOWED_PLAN.replace("door_sonar_edges", "door_vision"), "- id: door_vision",
     "plan 'door_vision' is declared twice"),
    ("preconditions.yaml", "  - id: light_intensity\n    expected: {bw_camera: {min: 1}}\n"
     "    challenge: camera:intensity_challenge\n", "- id: light_intensity",
     "pre-condition 'light_intensity' is declared twice"),
    ("diagnostics.yaml", "  - type: sonar\n    function: ultrasonics:diagnostic\n", "- type: sonar",
     "diagnostic for sensor type 'sonar' is declared twice"),
])
def test_duplicate_id(tmp_path, file, extra, start, message):
    root = copy_kb(tmp_path)
    append(root, file, extra)
    kb, problems = check_knowledge(root)
    assert kb is None
    first = line_no(root, file, start)
    assert_at(only(problems), root, file, (start, 1), f"{message} (first on line {first})")


def test_duplicate_yaml_key(tmp_path):
    error_at(tmp_path, "sensors.yaml", "    selftest: true\n",
             "    selftest: true\n    label: Sonar ring\n", "label: Sonar ring",
             f"key 'label' is given twice (first on line "
             f"{line_no(HALLWAY, 'sensors.yaml', 'label: Ultrasonics')})")


# --------------------------------------------------------------------------------------------
# Plans and thresholds


def test_plan_with_a_cycle(tmp_path):
    error_at(tmp_path, "strategy.yaml", "      cornerness: [ultrasonics]\n",
             "      cornerness: [ultrasonics, hallway_door]\n",
             "cornerness: [ultrasonics, hallway_door]",
             "plan 'door' is not a DAG: cycle hallway_door -> cornerness -> hallway_door")


def test_plan_with_a_cycle_between_descriptions(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "sensors.yaml", "descriptions:\n", "descriptions:\n  shape: {label: Shape}\n")
    edit(root, "strategy.yaml", "      hallway_door: [cornerness, vertical_edges, color]\n"
         "      cornerness: [ultrasonics]\n      vertical_edges: [bw_camera]\n",
         "      hallway_door: [shape, color]\n      shape: [cornerness, vertical_edges]\n"
         "      cornerness: [ultrasonics]\n      vertical_edges: [bw_camera, shape]\n")
    kb, problems = check_knowledge(root)
    assert kb is None
    assert_at(only(problems), root, "strategy.yaml", "vertical_edges: [bw_camera, shape]",
              "plan 'door' is not a DAG",
              "shape -> vertical_edges -> shape")


def test_graph_node_unreachable_from_the_percept(tmp_path):
    root, problems = broken(tmp_path, "strategy.yaml",
                            "      hallway_door: [cornerness, vertical_edges, color]\n",
                            "      hallway_door: [cornerness, vertical_edges]\n")
    assert_at(only(problems), root, "strategy.yaml", "color: [color_camera]",
              "plan 'door' graph: node 'color' is not reachable from the percept 'hallway_door'")


@pytest.mark.parametrize("old,new,line,fragment", [
    ("high_conflict: 0.5", "high_conflict: 1.5", "high_conflict:",
     "high_conflict is 1.5, outside [0, 1]"),
    ("high_uncertainty: 0.7", "high_uncertainty: -0.1", "high_uncertainty:",
     "high_uncertainty is -0.1, outside"),
    ("missing_data: 1.0", "missing_data: 2", "missing_data:", "missing_data is 2, outside [0, 1]"),
])
def test_threshold_outside_unit_interval(tmp_path, old, new, line, fragment):
    error_at(tmp_path, "strategy.yaml", old, new, line, "strategy thresholds", fragment)


def test_high_uncertainty_above_missing_data(tmp_path):
    error_at(tmp_path, "strategy.yaml", "missing_data: 1.0", "missing_data: 0.6",
             "high_uncertainty: 0.7",
             "strategy thresholds: high_uncertainty 0.7 is above missing_data 0.6")


def test_plan_thresholds_inherit_and_are_checked(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "strategy.yaml", "  - id: door_sonar\n",
         "  - id: door_sonar\n    thresholds: {high_uncertainty: 0.8, missing_data: 0.75}\n")
    kb, problems = check_knowledge(root)
    assert_at(only(problems), root, "strategy.yaml", "thresholds: {high_uncertainty: 0.8",
              "plan 'door_sonar' thresholds: high_uncertainty 0.8 is above missing_data 0.75")


def test_plan_thresholds_override_the_strategy(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "strategy.yaml", "  - id: door_sonar\n",
         "  - id: door_sonar\n    thresholds: {high_conflict: 0.4}\n")
    kb = load_knowledge(root)
    thresholds = kb.strategy.plan("door_sonar").thresholds
    assert (thresholds.high_conflict, thresholds.high_uncertainty) == (0.4, 0.7)
    assert kb.strategy.plan("door").thresholds.high_conflict == 0.5


def test_initial_plan_must_exist(tmp_path):
    error_at(tmp_path, "strategy.yaml", "initial: door\n", "initial: doors\n", "initial: doors",
             "initial plan 'doors' is not one of the plans")


def test_body_mixing_sensor_types(tmp_path):
    root, problems = broken(tmp_path, "strategy.yaml", "cornerness: [sonar_left, sonar_right]",
                            "cornerness: [sonar_left, bw_camera]")
    # bw_camera observes vertical_edges, not cornerness: that is the one thing wrong.
    assert_at(only(problems), root, "strategy.yaml", "cornerness: [sonar_left, bw_camera]",
              "sensor 'bw_camera' observes 'vertical_edges', not 'cornerness'")


# --------------------------------------------------------------------------------------------
# Function references


def test_function_in_no_such_module(tmp_path):
    error_at(tmp_path, "diagnostics.yaml", "function: ultrasonics:diagnostic",
             "function: sonar:diagnostic", "function: sonar:", "diagnostic for type 'sonar'",
             "'sonar:diagnostic'", "no sensor module sonar.py")


def test_function_in_module_raising_import_error(tmp_path):
    root = copy_kb(tmp_path)
    write_module(root, "broken_sensor", "raise ImportError('no module named cv3')\n")
    edit(root, "diagnostics.yaml", "function: ultrasonics:diagnostic",
         "function: broken_sensor:diagnostic")
    kb, problems = check_knowledge(root)
    assert kb is None
    assert_at(only(problems), root, "diagnostics.yaml", "function: broken_sensor:",
              "broken_sensor.py failed to import",
              "ImportError: no module named cv3")


def test_no_such_function(tmp_path):
    error_at(tmp_path, "preconditions.yaml", "challenge: camera:intensity_challenge",
             "challenge: camera:intensity", "challenge:",
             "pre-condition 'light_intensity' challenge",
             "defines no function 'intensity'")


def test_function_with_wrong_signature(tmp_path):
    root = copy_kb(tmp_path)
    write_module(root, "twoargs", "def diagnostic(query, extra):\n    return None\n")
    edit(root, "diagnostics.yaml", "function: ultrasonics:diagnostic",
         "function: twoargs:diagnostic")
    kb, problems = check_knowledge(root)
    assert kb is None
    assert_at(only(problems), root, "diagnostics.yaml", "function: twoargs:",
              "diagnostic(query, extra)",
              "must take exactly one argument")


@pytest.mark.parametrize("reference,fragment", [
    ("os:system", "no sensor module os.py"),
    ("builtins:eval", "no sensor module builtins.py"),
    ("sensors.camera:diagnostic", "is not 'module:function'"),
    ("../x:y", "is not 'module:function'"),
    ("camera", "is not 'module:function'"),
    ("'42'", "is not 'module:function'"),
    ("42", "must be a string"),
])
def test_unsafe_or_malformed_references_are_rejected(tmp_path, reference, fragment):
    error_at(tmp_path, "preconditions.yaml", "challenge: camera:intensity_challenge",
             f"challenge: {reference}", "challenge:",
             "pre-condition 'light_intensity' challenge", fragment)


def test_local_sensor_modules_take_precedence(tmp_path):
    root = copy_kb(tmp_path)
    write_module(root, "camera", (
        "from sfxeh.sensing import Finding\n\n"
        "def intensity_challenge(query):\n"
        "    return Finding('denied', reason='local challenge')\n\n"
        "def diagnostic(query):\n    return Finding('denied', reason='local diagnostic')\n\n"
        "def vertical_edges(query):\n    return None\n\n"
        "def red_region(query):\n    return None\n"))
    kb = load_knowledge(root)
    local = (root / "sensors" / "camera.py").resolve()
    challenge = kb.preconditions["light_intensity"].function
    assert Path(inspect.getsourcefile(challenge)).resolve() == local
    assert challenge(SensorQuery(("bw_camera",))).reason == "local challenge"
    assert kb.diagnostics["bw_camera"].function(SensorQuery(("bw_camera",))).reason == \
        "local diagnostic"
    # Modules the local folder does not have still come from the project's sensors/.
    sonar = kb.diagnostics["sonar"].function
    assert Path(inspect.getsourcefile(sonar)).resolve() != local
    assert Path(inspect.getsourcefile(sonar)).name == "ultrasonics.py"


# --------------------------------------------------------------------------------------------
# Recovery cases and hypotheses


def test_recovery_case_for_a_cause_no_hypothesis_produces(tmp_path):
    root = copy_kb(tmp_path)
    path = root / "hypotheses.yaml"
    path.write_text(path.read_text().replace("[environmental_change, sensor_malfunction]",
                                             "[sensor_malfunction]"))
    kb, problems = check_knowledge(root)
    assert kb is None
    first, fourth = problems  # the light-intensity case and the sonar-echo case
    assert_at(first, root, "recovery.yaml", "- cause: environmental_change",
              "recovery case 1 is for cause 'environmental_change', which no hypothesis in "
              "hypotheses.yaml can produce")
    assert_at(fourth, root, "recovery.yaml", ("- cause: environmental_change", 1),
              "recovery case 4 is for cause 'environmental_change', which no hypothesis in "
              "hypotheses.yaml can produce")


def test_unknown_cause_in_hypotheses(tmp_path):
    error_at(tmp_path, "hypotheses.yaml",
             "high_conflict: [environmental_change, sensor_malfunction]",
             "high_conflict: [environmental_change, sensor_failure]", "high_conflict:",
             "hypotheses for high_conflict: unknown cause 'sensor_failure'")


def test_unknown_failure_kind(tmp_path):
    error_at(tmp_path, "hypotheses.yaml", "high_conflict:", "high_confict:", "high_confict:",
             "unknown failure kind 'high_confict'")


def test_unknown_scheme(tmp_path):
    error_at(tmp_path, "recovery.yaml", "scheme: alert_planner", "scheme: alert", "scheme: alert",
             "recovery case 3", "unknown scheme 'alert'")


def test_schemes_as_a_list(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "recovery.yaml", "    schemes: [prune, replace]\n  - cause: errant",
         "    schemes: [prune, new_plan]\n  - cause: errant")
    assert load_knowledge(root).cases[1].schemes == ("prune", "new_plan")


def test_precondition_on_a_malfunction_case(tmp_path):
    error_at(tmp_path, "recovery.yaml", "  - cause: sensor_malfunction\n",
             "  - cause: sensor_malfunction\n    precondition: light_intensity\n",
             ("precondition: light_intensity", 1),
             "recovery case 2: a pre-condition only applies to cause environmental_change")


def test_recovery_case_with_sensor_of_another_type(tmp_path):
    error_at(tmp_path, "recovery.yaml", "  - cause: sensor_malfunction\n",
             "  - cause: sensor_malfunction\n    sensor_type: sonar\n    sensor: bw_camera\n",
             "sensor: bw_camera",
             "recovery case 2", "'bw_camera' has type 'bw_camera', not 'sonar'")


def test_repeated_recovery_case_is_a_warning(tmp_path):
    root = copy_kb(tmp_path)
    append(root, "recovery.yaml", "  - cause: sensor_malfunction\n    scheme: new_plan\n")
    kb, problems = check_knowledge(root)
    assert kb is not None
    assert_at(only(problems, "warning"), root, "recovery.yaml", ("- cause: sensor_malfunction", 1),
              "recovery case 5 matches the same causes as recovery case 2")


# --------------------------------------------------------------------------------------------
# Keys and types


@pytest.mark.parametrize("file,old,new,line,fragments", [
    ("sensors.yaml", "    selftest: true\n", "    selftest: true\n    colour: grey\n",
     "colour: grey",
     ("sensor 'ultrasonics'", "unknown key 'colour'")),
    ("sensors.yaml", "color: {label: Color}", "color: {label: Color, colour: red}",
     "color: {label: Color, colour",
     ("description 'color'", "unknown key 'colour'")),
    ("sensors.yaml", "sensors:\n", "sensor:\n", "sensor:",
     ("sensors.yaml", "unknown key 'sensor'", "did you mean 'sensors'?")),
    ("strategy.yaml", "initial: door\n", "initial: door\nstart: door\n", "start: door",
     ("strategy.yaml", "unknown key 'start'")),
    ("strategy.yaml", "  - id: door\n", "  - id: door\n    priority: 1\n", "priority: 1",
     ("plan 'door'", "unknown key 'priority'")),
    ("strategy.yaml", "      sensors: [ultrasonics, bw_camera, color_camera]\n",
     "      sensors: [ultrasonics, bw_camera, color_camera]\n      when: always\n", "when: always",
     ("plan 'door' activation", "unknown key 'when'")),
    ("strategy.yaml", "  high_conflict: 0.5", "  high_confict: 0.5", "high_confict:",
     ("strategy thresholds", "unknown key 'high_confict'")),
    ("preconditions.yaml", "    challenge: camera:intensity_challenge\n",
     "    challenge: camera:intensity_challenge\n    timeout: 1\n", "timeout: 1",
     ("pre-condition 'light_intensity'", "unknown key 'timeout'")),
    ("preconditions.yaml", "preconditions:\n", "precondition:\n", "precondition:",
     ("preconditions.yaml", "unknown key 'precondition'")),
    ("diagnostics.yaml", "    params: {min_std: 2.0, max_saturated: 0.5}\n",
     "    params: {min_std: 2.0, max_saturated: 0.5}\n    budgte: 1.0\n", "budgte: 1.0",
     ("diagnostic for type 'bw_camera'", "unknown key 'budgte'")),
    ("hypotheses.yaml", "termination: explain_suspects", "terminate: paper", "terminate: paper",
     ("hypotheses.yaml", "unknown key 'terminate'")),
    ("recovery.yaml", "    scheme: alert_planner\n", "    scheme: alert_planner\n    note: last\n",
     "note: last", ("recovery case 3", "unknown key 'note'")),
])
def test_unknown_keys_are_reported(tmp_path, file, old, new, line, fragments):
    error_at(tmp_path, file, old, new, line, *fragments)


def test_renamed_required_key_is_one_message(tmp_path):
    # One key too many and one missing: reported once, as the same key.
    error_at(tmp_path, "strategy.yaml", "  - id: door_sonar\n", "  - name: door_sonar\n",
             "name: door_sonar", "plan 5: unknown key 'name' (did you mean 'id'?)")


@pytest.mark.parametrize("file,old,new,line,fragments", [
    # A string where a list is needed.
    ("strategy.yaml", "      sensors: [ultrasonics]\n", "      sensors: ultrasonics\n",
     "sensors: ultrasonics",
     ("plan 'door_sonar' activation: sensors must be a list", "str 'ultrasonics'")),
    ("strategy.yaml", "      cornerness: [ultrasonics]\n", "      cornerness: ultrasonics\n",
     "cornerness: ultrasonics",
     ("plan 'door' graph: children of 'cornerness' must be a list", "str 'ultrasonics'")),
    ("hypotheses.yaml", "missing_data: [environmental_change, sensor_malfunction]",
     "missing_data: sensor_malfunction", "missing_data: sensor_malfunction",
     ("hypotheses for missing_data must be a list of causes", "str 'sensor_malfunction'")),
    ("recovery.yaml", "    schemes: [prune, replace]\n  - cause: errant",
     "    schemes: prune\n  - cause: errant",
     "schemes: prune", ("recovery case 2: schemes must be a list", "str 'prune'")),
    # A number where a mapping is needed.
    ("strategy.yaml", "thresholds:\n  missing_data: 1.0        # dontknow == 1.0: missing data\n"
     "  high_uncertainty: 0.7    # 0.7 <= dontknow < 1.0: high uncertainty\n"
     "  high_conflict: 0.5       # Dempster conflict K above this: high conflict\n",
     "thresholds: 5\n", "thresholds: 5", ("strategy thresholds must be a mapping", "int 5")),
    ("diagnostics.yaml", "params: {min_std: 2.0, max_saturated: 0.5}", "params: 3", "params: 3",
     ("diagnostic for type 'bw_camera': params must be a mapping", "int 3")),
    ("strategy.yaml", "    activation:\n      sensors: [ultrasonics, bw_camera, color_camera]\n",
     "    activation: 7\n", "activation: 7", ("plan 'door' activation must be a mapping", "int 7")),
    ("preconditions.yaml",
     "    expected:\n      bw_camera: {min: 110}\n      color_camera: {min: 100}\n",
     "    expected: 110\n", "expected: 110",
     ("pre-condition 'light_intensity': expected must be a mapping", "int 110")),
    # A string where a mapping is needed.
    ("sensors.yaml", "  - id: sonar_right\n", "  - sonar_right\n  - id: sonar_right\n",
     "- sonar_right", ("sensors item 5 must be a mapping", "str 'sonar_right'")),
    # Other scalars of the wrong kind.
    ("strategy.yaml", "high_conflict: 0.5", "high_conflict: half", "high_conflict: half",
     ("high_conflict must be a number", "str 'half'")),
    ("sensors.yaml", "    selftest: true\n", "    selftest: sometimes\n", "selftest: sometimes",
     ("sensor 'ultrasonics': selftest must be true or false",)),
    ("sensors.yaml", "    type: bw_camera\n", "    type: 3\n", "type: 3",
     ("sensor 'bw_camera': type must be a non-empty string", "int 3")),
    ("recovery.yaml", "max_rounds: 3", "max_rounds: 0", "max_rounds: 0",
     ("max_rounds must be an integer",)),
    ("recovery.yaml", "deadline: 2.0", "deadline: 0", "deadline: 0", ("deadline must be above 0",)),
])
def test_wrong_types_are_reported(tmp_path, file, old, new, line, fragments):
    error_at(tmp_path, file, old, new, line, *fragments)


# --------------------------------------------------------------------------------------------
# YAML itself, missing files


def test_yaml_syntax_error(tmp_path):
    # The flow sequence opened on line 14 is never closed; the parser notices on line 15.
    error_at(tmp_path, "strategy.yaml", "sensors: [ultrasonics, bw_camera, color_camera]\n",
             "sensors: [ultrasonics, bw_camera, color_camera\n", "sensors: [ultrasonics, bw_camera",
             "YAML error",
             "flow sequence", "line 15")


def test_yaml_syntax_error_in_sensors_does_not_cascade(tmp_path):
    # Everything refers to sensors.yaml; nothing else is reported while it cannot be read.
    error_at(tmp_path, "sensors.yaml", "    label: Left Sonar Arc\n",
             "    label: Left Sonar Arc\n   observes: cornerness\n", ("observes: cornerness", 1),
             "YAML error", "expected <block end>", "is the indentation right?")


def test_other_files_are_still_checked_beside_a_syntax_error(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "strategy.yaml", "sensors: [ultrasonics]\n", "sensors: [ultrasonics\n")
    edit(root, "recovery.yaml", "scheme: alert_planner", "scheme: alert")
    kb, problems = check_knowledge(root)
    assert kb is None
    assert {(Path(p.file).name, p.line) for p in problems} == {
        ("strategy.yaml", line_no(root, "strategy.yaml", "sensors: [ultrasonics\n")),
        ("recovery.yaml", line_no(root, "recovery.yaml", "scheme: alert")),
    }


@pytest.mark.parametrize("tag", ["!!python/object/apply:os.system ['touch {marker}']",
                                 "!!python/name:os.system", "!!python/object:os.stat_result {{}}"])
def test_python_tags_are_refused(tmp_path, tag):
    marker = tmp_path / "PWNED"
    problem = error_at(tmp_path, "sensors.yaml", "    selftest: true\n",
                       f"    selftest: {tag.format(marker=marker)}\n", "selftest:", "YAML error",
                       "python/", "no Python tags")
    assert not marker.exists()
    assert problem.severity == "error"


@pytest.mark.parametrize("missing", ["recovery.yaml", "sensors.yaml", "strategy.yaml"])
def test_missing_file(tmp_path, missing):
    root = copy_kb(tmp_path)
    (root / missing).unlink()
    kb, problems = check_knowledge(root)
    assert kb is None
    assert_at(only(problems), root, missing, None, "file not found")


def test_missing_folder(tmp_path):
    kb, problems = check_knowledge(tmp_path / "nowhere")
    assert kb is None
    assert only(problems).message == "knowledge base folder not found"


def test_empty_file_reports_missing_keys(tmp_path):
    root = copy_kb(tmp_path)
    (root / "recovery.yaml").write_text("# nothing yet\n")
    kb, problems = check_knowledge(root)
    assert_at(only(problems), root, "recovery.yaml", 1, "missing required key 'cases'")


def test_top_level_must_be_a_mapping(tmp_path):
    root = copy_kb(tmp_path)
    (root / "hypotheses.yaml").write_text("- missing_data\n- high_conflict\n")
    kb, problems = check_knowledge(root)
    # recovery.yaml's environmental_change case is not reported: hypotheses.yaml is unreadable.
    assert_at(only(problems), root, "hypotheses.yaml", 1, "top level must be a mapping", "a list")


def test_stray_yaml_file_is_a_warning(tmp_path):
    root = copy_kb(tmp_path)
    (root / "sensor.yaml").write_text("sensors: []\n")
    kb, problems = check_knowledge(root)
    assert kb is not None
    assert_at(only(problems, "warning"), root, "sensor.yaml", None, "not part of a knowledge base")


# --------------------------------------------------------------------------------------------
# Several problems, warnings, the model


def test_several_errors_are_all_reported_in_one_run(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "strategy.yaml", "vertical_edges: [bw_camera]", "vertical_edges: [bw_camara]")
    edit(root, "strategy.yaml", "high_conflict: 0.5", "high_conflict: 5")
    edit(root, "preconditions.yaml", "color_camera: {min: 100}", "colour_camera: {min: 100}")
    edit(root, "recovery.yaml", "precondition: light_intensity", "precondition: lighting")
    edit(root, "diagnostics.yaml", "camera:diagnostic", "camera:diagnose")
    kb, problems = check_knowledge(root)
    assert kb is None
    found = sorted((Path(p.file).name, p.line) for p in problems)
    expected = [("diagnostics.yaml", "function: camera:diagnose"),
                ("preconditions.yaml", "colour_camera:"), ("recovery.yaml",
                                                           "precondition: lighting"),
                ("strategy.yaml", "high_conflict: 5"), ("strategy.yaml",
                                                        "vertical_edges: [bw_camara]")]
    assert found == sorted((file, line_no(root, file, at)) for file, at in expected)
    assert all(p.severity == "error" for p in problems)


def test_load_knowledge_raises_with_every_problem(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "strategy.yaml", "vertical_edges: [bw_camera]", "vertical_edges: [bw_camara]")
    edit(root, "recovery.yaml", "scheme: alert_planner", "scheme: alert")
    with pytest.raises(KnowledgeError) as caught:
        load_knowledge(root)
    error = caught.value
    assert len(error.problems) == 2
    assert error.exit_code == 2
    text = str(error)
    graph_line = line_no(root, "strategy.yaml", "vertical_edges: [bw_camara]")
    scheme_line = line_no(root, "recovery.yaml", "scheme: alert")
    assert f"{root.resolve() / 'strategy.yaml'}:{graph_line}: error: sensor 'bw_camara'" in text
    assert f"{root.resolve() / 'recovery.yaml'}:{scheme_line}: error: recovery case 3" in text


def test_load_knowledge_sees_an_edit(tmp_path):
    root = copy_kb(tmp_path)
    assert load_knowledge(root).percept_label == "Door"
    edit(root, "strategy.yaml", "label: Door", "label: Hallway door")
    assert load_knowledge(root).percept_label == "Hallway door"


def test_shadowed_plan_is_a_warning(tmp_path):
    root = copy_kb(tmp_path)
    append(root, "strategy.yaml", SHADOWED_PLAN)
    kb, problems = check_knowledge(root)
    assert kb is not None
    warning = only(problems, "warning")
    assert_at(warning, root, "strategy.yaml", "- id: door_sonar_edges", "plan 'door_sonar_edges'",
              "plan 'door_sonar' comes first and its activation conditions hold whenever these do")
    assert kb.warnings == (warning,)
    assert kb.strategy.plan_ids[-1] == "door_sonar_edges"


def test_plan_shadowed_twice_can_never_be_selected(tmp_path):
    root = copy_kb(tmp_path)
    append(root, "strategy.yaml", SHADOWED_PLAN.replace("[ultrasonics, bw_camera]",
                                                        "[ultrasonics, bw_camera, color_camera]"))
    kb, problems = check_knowledge(root)
    assert kb is not None
    assert_at(only(problems, "warning"), root, "strategy.yaml", "- id: door_sonar_edges",
              "plan 'door_sonar_edges' can never be selected")


def test_sensor_type_without_diagnostic_is_a_warning(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "diagnostics.yaml", "  - type: color_camera\n    function: camera:diagnostic\n"
         "    params: {min_std: 2.0, max_saturated: 0.5}\n", "")
    kb, problems = check_knowledge(root)
    assert kb is not None
    assert_at(only(problems, "warning"), root, "sensors.yaml", "type: color_camera",
              "sensor type 'color_camera' (sensor color_camera) has no diagnostic")
    assert kb.diagnostic_for("color_camera") is None


def test_activation_not_requiring_the_plans_sensors_is_a_warning(tmp_path):
    root = copy_kb(tmp_path)
    edit(root, "strategy.yaml", "sensors: [ultrasonics, color_camera]", "sensors: [ultrasonics]")
    kb, problems = check_knowledge(root)
    assert kb is not None
    # door_sonar (needs ultrasonics) now also comes after an equivalent plan: two warnings.
    messages = sorted((p.line, p.message) for p in problems)
    assert [line for line, _ in messages] == [
        line_no(root, "strategy.yaml", "sensors: [ultrasonics]"),
        line_no(root, "strategy.yaml", "- id: door_sonar\n")]
    assert "does not require sensor(s) color_camera that the plan uses" in messages[0][1]


def test_model_is_immutable():
    kb = load_knowledge(HALLWAY)
    with pytest.raises(dataclasses.FrozenInstanceError):
        kb.name = "other"  # type: ignore[misc]
    with pytest.raises(TypeError):
        kb.sensors["lidar"] = kb.sensors["ultrasonics"]  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        kb.sensors["ultrasonics"].bit = 64  # type: ignore[misc]
    light = kb.preconditions["light_intensity"]
    with pytest.raises(TypeError):
        light.expected["bw_camera"]["min"] = 0  # type: ignore[index]
    with pytest.raises(TypeError):
        kb.diagnostics["sonar"].params["stuck_scans"] = 1  # type: ignore[index]
    with pytest.raises(TypeError):
        kb.hypotheses["missing_data"] = ()  # type: ignore[index]
    assert isinstance(kb.hypotheses["missing_data"], tuple)
    assert isinstance(kb.cases, tuple)
    with pytest.raises(dataclasses.FrozenInstanceError):
        kb.cases[0].cause = "x"  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        kb.strategy.initial = "door_sonar"  # type: ignore[misc]


def test_load_knowledge_returns_the_same_model_twice():
    assert load_knowledge(HALLWAY) is load_knowledge(HALLWAY)


def test_extractor_naming_a_diagnostic_is_refused_by_its_declared_return_type(tmp_path: Path) -> None:
    error_at(tmp_path, "sensors.yaml", "extractor: {function: camera:vertical_edges}",
             "extractor: {function: camera:diagnostic}", "extractor: {function: camera:diagnostic}",
             "camera:diagnostic", "declared to return Finding",
             "a feature extractor must return an Extraction")


def test_diagnostic_naming_an_extractor_is_refused_by_its_declared_return_type(tmp_path: Path) -> None:
    error_at(tmp_path, "diagnostics.yaml", "function: camera:diagnostic",
             "function: camera:vertical_edges", ("function: camera:vertical_edges", 0),
             "declared to return Extraction", "a test must return a Finding")


# --------------------------------------------------------------------------------------------
# Non-finite numbers: no test can compare with them and JSON has no form for them


@pytest.mark.parametrize("written", [".nan", ".inf", "-.inf", ".NaN", "-.Inf"])
def test_regression_a_non_finite_expected_value_is_an_error_at_its_line(tmp_path, written):
    error_at(tmp_path, "preconditions.yaml", "bw_camera: {min: 110}",
             f"bw_camera: {{min: {written}}}", "bw_camera: {min:",
             "pre-condition 'light_intensity': expected.bw_camera.min is",
             "not a finite number")


def test_regression_non_finite_params_are_errors_each_at_its_line(tmp_path):
    root, problems = broken(tmp_path, "diagnostics.yaml", "params: {min_std: 2.0, max_saturated: 0.5}",
                            "params:\n      min_std: .nan\n      levels: [1, 2, -.inf]\n"
                            "      max_saturated: 0.5")
    errors = [p for p in problems if p.severity == "error"]
    assert len(errors) == 2, "\n".join(map(str, problems))
    assert_at(errors[0], root, "diagnostics.yaml", "min_std: .nan", "params.min_std is .nan")
    assert_at(errors[1], root, "diagnostics.yaml", "levels:", "params.levels[2] is -.inf")


def test_regression_a_non_finite_extractor_parameter_is_an_error(tmp_path):
    error_at(tmp_path, "sensors.yaml", "params: {span: [-0.5, 89.5]}",
             "params: {span: [-0.5, .inf]}", "extractor: {function: ultrasonics:cornerness, params",
             "extractor: params.span[1] is .inf, not a finite number")


def test_each_knowledge_base_file_has_its_own_loader_module() -> None:
    """Each file's schema, loading and checks live together (sfxeh/knowledge/<file>.py), beside
    the immutable model and the checks across files; the public API is the package's."""
    import importlib

    import sfxeh.knowledge as package
    from sfxeh.knowledge import FILES
    from sfxeh.knowledge.loader import _Loader

    for name in FILES:
        module = importlib.import_module(f"sfxeh.knowledge.{name.removesuffix('.yaml')}")
        mixin = next(v for v in vars(module).values()
                     if isinstance(v, type) and v.__module__ == module.__name__)
        assert mixin in _Loader.__mro__, name
    assert {"load_knowledge", "check_knowledge", "KnowledgeBase"} <= set(package.__all__)


def test_regression_an_uncached_load_reads_each_file_once(tmp_path: Path, monkeypatch) -> None:
    """The cache's fingerprint and the parse once read every file twice (a file changed between
    the two reads gave a model cached under the other content's fingerprint): now the bytes read
    for the fingerprint are the bytes parsed."""
    import collections

    from sfxeh.common import files

    root = copy_kb(tmp_path)
    reads: collections.Counter[str] = collections.Counter()
    real = files.open_input

    def counted(path, limit):  # every bounded read opens its file here
        reads[Path(path).name] += 1
        return real(path, limit)

    monkeypatch.setattr(files, "open_input", counted)
    kb = load_knowledge(root)
    assert kb.name == "hallway_copy"
    from sfxeh.knowledge.model import FILES
    assert {name: reads[name] for name in FILES} == {name: 1 for name in FILES}
    reads.clear()
    assert load_knowledge(root) is kb            # cached: read once more, for the fingerprint
    assert {name: reads[name] for name in FILES} == {name: 1 for name in FILES}


# --------------------------------------------------------------------------------------------
# display: the paper-style transcript's names


def test_hallway_door_gives_the_papers_names_for_the_transcript():
    kb = load_knowledge(HALLWAY)
    color = kb.sensors["color_camera"].display
    assert (color.type, color.node, color.sensor) == ("color camcorder", "color camera",
                                                     "Sony- Videocam")
    assert kb.sensors["bw_camera"].display.violation == "B&W"
    assert kb.preconditions["light_intensity"].display.name == "intensity"
    assert kb.sensors["laser"].display.type is None     # not given: derived from the label


@pytest.mark.parametrize("file, old, new, at, fragment", [
    ("sensors.yaml", "display: {type: color camcorder,", "display: {type: 7,", ("display:", 2),
     "sensor 'color_camera': display: type must be a non-empty string, got int 7"),
    ("sensors.yaml", "display: {type: color camcorder,", "display: {kind: color camcorder,",
     ("display:", 2), "unknown key 'kind'"),
    ("sensors.yaml", "display: {type: color camcorder,", 'display: {type: "color\\ncamcorder",',
     ("display:", 2), "display: type must be one line"),
    ("preconditions.yaml", "display: {name: intensity}", "display: intensity", "display:",
     "pre-condition 'light_intensity': display must be a mapping"),
    ("preconditions.yaml", "display: {name: intensity}", "display: {name: ''}", "display:",
     "pre-condition 'light_intensity': display: name must be a non-empty string"),
    ("preconditions.yaml", "display: {name: intensity}", "display: {words: intensity}",
     "display:", "unknown key 'words'"),
])
def test_a_bad_display_name_is_an_error_at_its_line(tmp_path, file, old, new, at, fragment):
    error_at(tmp_path, file, old, new, at, fragment)

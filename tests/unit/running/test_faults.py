"""faults.yaml (sfxeh.running.faults): the shipped fault model loads, and every mistake is one
message at its file:line, through load_faults, check_faults and sfxeh check."""

from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner

from sfxeh import KnowledgeError, load_faults, load_knowledge
from sfxeh.cli import main
from sfxeh.running.faults import check_faults
from sfxeh.common.resources import knowledge_root

KB = knowledge_root() / "hallway_door"

#: A small valid fault model; each test below breaks one line of it.
VALID = """\
max_faults: 2
extra: 0.5
bases:
  - scenario: 20_data_lights_on.yaml
    truth: present
  - scenario: 23_data_no_door.yaml
    truth: absent
    weight: 2
faults:
  - id: healthy
    cause: none
    rate: 0.2
  - id: dim
    cause: environmental_change
    precondition: light_intensity
    sensors: [bw_camera, color_camera]
    implicates: [bw_camera]
    rate: 0.4
    injector: camera:dim_lights
    params: {factor: {uniform: [0.7, 0.8]}, compressions: {integer: [2, 4]}, auto_gain: [color_camera]}
  - id: stuck
    cause: sensor_malfunction
    sensor_type: sonar
    rate: 0.4
    injector: ultrasonics:stuck_transducer
    params: {transducer: {choice: [3, 11]}}
together: [[dim, stuck]]
"""


@pytest.fixture(scope="module")
def kb():
    return load_knowledge(KB)


def problems(kb, tmp_path: Path, text: str) -> list[tuple[int | None, str, str]]:
    path = tmp_path / "faults.yaml"
    path.write_text(text)
    model, found = check_faults(kb, path)
    assert all(p.file == str(path) for p in found)
    assert (model is None) == any(p.severity == "error" for p in found)
    return [(p.line, p.severity, p.message) for p in found]


def test_shipped_fault_model_loads(kb):
    model = load_faults(kb)
    assert model.path == KB / "faults.yaml"
    assert [b.name for b in model.bases] == ["base_hallway", "base_astronaut", "base_cameraman",
                                             "base_lockers", "base_gravel", "base_brick"]
    assert [b.truth for b in model.bases] == ["present"] * 3 + ["absent"] * 3
    assert sum(f.rate for f in model.faults) == pytest.approx(1.0)
    assert {f.cause for f in model.faults} == {"none", "environmental_change",
                                                "sensor_malfunction"}
    dim = model.fault("dim_lights")
    assert dim.precondition == "light_intensity" and dim.implicates == ("bw_camera",)
    assert dim.params["factor"].draw == "uniform" and dim.params["factor"].value == (0.7, 0.8)
    assert model.max_faults == 2 and 0 < model.extra < 1


def test_held_out_fault_model_shares_the_faults_on_other_worlds(kb):
    """faults_heldout.yaml: the same kinds of fault as faults.yaml, on worlds faults.yaml has
    not (what the diagnostics were not tuned on)."""
    tuned, held = load_faults(kb), load_faults(kb, KB / "worlds" / "faults_heldout.yaml")
    assert [f.id for f in held.faults] == [f.id for f in tuned.faults]
    assert {f.injector for f in held.faults} == {f.injector for f in tuned.faults}
    assert not {b.path for b in held.bases} & {b.path for b in tuned.bases}
    assert {b.truth for b in held.bases} == {"present", "absent"}


def test_valid_model_and_a_path_elsewhere(kb, tmp_path):
    assert problems(kb, tmp_path, VALID) == []
    other = tmp_path / "elsewhere" / "campaign_faults.yaml"  # --faults FILE, any name
    other.parent.mkdir()
    other.write_text(VALID)
    model = load_faults(kb, other)
    assert model.path == other and [f.id for f in model.faults] == ["healthy", "dim", "stuck"]
    assert model.together == frozenset({frozenset({"dim", "stuck"})})


def test_load_faults_raises_with_every_problem(kb, tmp_path):
    path = tmp_path / "faults.yaml"
    path.write_text(VALID.replace("rate: 0.2", "rate: 0.3").replace("light_intensity",
                                                                    "light"))
    with pytest.raises(KnowledgeError) as caught:
        load_faults(kb, path)
    lines = [(p.line, p.message) for p in caught.value.problems]
    assert lines == [
        (9, "the faults' rates sum to 1.1, not 1: each rate is the share of cases whose first "
            "fault is that one (cause: none for healthy controls)"),
        (15, "pre-condition 'light' in fault 'dim' is not declared in preconditions.yaml "
             "(declared: light_intensity, sonar_echo)"),
    ]


@pytest.mark.parametrize("old, new, expected", [
    ("sensors: [bw_camera, color_camera]", "sensors: [bw_camera, sonar]",
     [(16, "sensor 'sonar' in fault 'dim' sensors is not declared in sensors.yaml")]),
    ("sensors: [bw_camera, color_camera]", "sensors: [bw_camera, ultrasonics]",
     [(16, "fault 'dim': sensor 'ultrasonics' does not depend on pre-condition "
           "'light_intensity' (its expected: names bw_camera, color_camera)")]),
    ("implicates: [bw_camera]", "implicates: [ir_camera]",
     [(17, "fault 'dim': implicates 'ir_camera', which is not one of the fault's sensors "
           "(bw_camera, color_camera)")]),
    ("injector: camera:dim_lights", "injector: camera:dimmer",
     [(19, "fault 'dim' injector: function reference 'camera:dimmer': "
           f"{Path(KB).parent.parent / 'sensors' / 'camera.py'} defines no function 'dimmer'")]),
    ("injector: camera:dim_lights", "injector: camera:red_region",
     [(19, "fault 'dim' injector: function reference 'camera:red_region': red_region is "
           "declared to return Extraction, but a fault injector must return an Injection")]),
    ("{factor: {uniform: [0.7, 0.8]},", "{factor: {uniform: [0.9, 0.8]},",
     [(20, "fault 'dim': params.factor: uniform [0.9, 0.8]: low is above high")]),
    ("{factor: {uniform: [0.7, 0.8]},", "{factor: {normal: [0.7, 0.1]},",
     [(20, "fault 'dim': params.factor: a drawn value is one of {uniform: [low, high]}, "
           "{integer: [low, high]}, {choice: [...]}, got 'normal'")]),
    ("compressions: {integer: [2, 4]}", "compressions: {integer: [2, 4.5]}",
     [(20, "fault 'dim': params.compressions: integer must be [low, high], two integers, "
           "got a list")]),
    ("{factor: {uniform: [0.7, 0.8]},", "{facter: {uniform: [0.7, 0.8]},",
     [(20, "fault 'dim': params key 'facter' is not read by camera:dim_lights (it reads: "
           "auto_gain, compressions, factor, frames, max_gain, noise, seed, target)")]),
    ("params: {transducer: {choice: [3, 11]}}", "params: {transducer: {choice: []}}",
     [(26, "fault 'stuck': params.transducer: choice must be a non-empty list of values, got a list")]),
    ("sensor_type: sonar", "sensor_type: sonars",
     [(23, "sensor type 'sonars' in fault 'stuck': no sensor in sensors.yaml has that type")]),
    ("sensor_type: sonar", "sensor: sonar",
     [(23, "sensor 'sonar' in fault 'stuck' is not declared in sensors.yaml")]),
    ("    sensor_type: sonar\n", "",
     [(21, "fault 'stuck': a sensor malfunction needs exactly one of sensor: (a sensor id) or "
           "sensor_type: (one sensor of that type in the base plan, drawn per case)")]),
    ("    cause: none\n", "    cause: none\n    injector: camera:blank_frame\n",
     [(12, "fault 'healthy': injector does not apply to a healthy control (cause: none "
           "injects nothing)")]),
    ("cause: sensor_malfunction", "cause: malfunction",
     [(22, "fault 'stuck': cause must be one of environmental_change, sensor_malfunction, "
           "none, got str 'malfunction'")]),
    ("rate: 0.2", "rate: 1.2",
     [(12, "fault 'healthy': rate is 1.2, outside [0, 1]")]),
    ("  - id: stuck\n", "  - id: dim\n",
     [(21, "fault 'dim' is declared twice (first on line 13)")]),
    ("together: [[dim, stuck]]", "together: [[dim, stuk]]",
     [(27, "fault 'stuk' in together is not declared under faults (or is itself wrong)")]),
    ("max_faults: 2", "max_faults: 0",
     [(1, "faults.yaml: max_faults must be an integer in [1, 16], got int 0")]),
    ("extra: 0.5", "extra: 2",
     [(2, "faults.yaml: extra is 2, outside [0, 1]")]),
    ("scenario: 20_data_lights_on.yaml", "scenario: 20_lights.yaml",
     [(4, "base '20_lights.yaml': no scenario file '20_lights.yaml' beside faults.yaml nor "
          "among the shipped scenarios (" + str(KB.parent.parent / "scenarios") + ")")]),
    ("scenario: 20_data_lights_on.yaml", "scenario: 21_data_dim_lights.yaml",
     [(4, "base '21_data_dim_lights.yaml' is not a healthy scenario: its expect: says causes "
          "environmental_change")]),
    ("scenario: 20_data_lights_on.yaml", "scenario: 01_dim_lights.yaml",
     [(4, f"base '01_dim_lights.yaml' is not a data world: it enters {sensor}'s belief by "
          "hand, so injected data would not change it (leave the belief out and give the "
          "sensor's data)") for sensor in ("ultrasonics", "bw_camera", "color_camera")]
     + [(4, "base '01_dim_lights.yaml' is not a healthy scenario: its expect: says causes "
          "environmental_change")]),
    ("    truth: absent\n", "    truth: present\n",
     [(6, "base '23_data_no_door.yaml': truth present, but its expect: says the planner is "
          "alerted (an errant expectation: the percept is not there)")]),
    ("    truth: present\n", "    truth: yes\n",
     [(5, "base '20_data_lights_on.yaml': truth must be one of present, absent (is the percept "
          "there?), got bool True")]),
    ("    weight: 2\n", "    weight: 0\n",
     [(8, "base '23_data_no_door.yaml': weight must be above 0, got 0")]),
    ("    injector: ultrasonics:stuck_transducer\n",
     "    injector: ultrasonics:stuck_transducer\n    budget: 0\n",
     [(26, "fault 'stuck': budget must be above 0, got 0")]),
    ("bases:\n  - scenario: 20_data_lights_on.yaml\n    truth: present\n"
     "  - scenario: 23_data_no_door.yaml\n    truth: absent\n    weight: 2\n", "bases: []\n",
     [(3, "bases is empty: give at least one healthy scenario to inject faults into")]),
    ("    truth: present\n", "",
     [(4, "base 1: missing required key 'truth'")]),
    ("faults:\n", "fault:\n",
     [(9, "faults.yaml: unknown key 'fault' (did you mean 'faults'?)")]),
])
def test_each_mistake_is_one_message_at_its_line(kb, tmp_path, old, new, expected):
    assert old in VALID
    found = problems(kb, tmp_path, VALID.replace(old, new, 1))
    assert [(line, message) for line, severity, message in found
            if severity == "error"] == expected


def test_beliefs_are_for_sensors_without_an_extractor(kb, tmp_path):
    text = VALID.replace("    params: {transducer: {choice: [3, 11]}}\n",
                         "    params: {transducer: {choice: [3, 11]}}\n"
                         "    beliefs: {ultrasonics: {support: 0.5, against: 0.2}}\n")
    assert problems(kb, tmp_path, text) == [
        (27, "error", "fault 'stuck': beliefs.ultrasonics: 'ultrasonics' has a feature "
                      "extractor (ultrasonics:cornerness), so its belief comes from the injected "
                      "data; beliefs: is for sensors without one")]


def test_a_file_that_is_no_file(kb, tmp_path):
    model, found = check_faults(kb, tmp_path)
    assert model is None
    assert [(p.line, p.message) for p in found] == [
        (None, "fault model: this is a directory, not a file")]


def test_sfxeh_check_reports_faults_yaml(tmp_path):
    copy = tmp_path / "door"
    shutil.copytree(KB, copy)
    ok = CliRunner().invoke(main, ["check", str(copy)])
    assert ok.exit_code == 0, ok.output
    assert "faults.yaml" not in ok.output  # an optional file of the knowledge base: no warning
    faults = copy / "faults.yaml"
    faults.write_text(faults.read_text().replace("precondition: light_intensity",
                                                 "precondition: darkness", 1))
    bad = CliRunner().invoke(main, ["check", str(copy)])
    assert bad.exit_code == 2
    line = next(i for i, text in enumerate(faults.read_text().splitlines(), 1)
                if "darkness" in text)
    assert bad.output.splitlines() == [
        f"error: {faults}:{line}: pre-condition 'darkness' in fault 'dim_lights' is not "
        "declared in preconditions.yaml (declared: light_intensity, sonar_echo)",
        f"{copy}: invalid: 7 sensors, 2 pre-conditions, 6 plans, 4 recovery cases; 1 error in "
        "faults.yaml, 0 warnings",
    ]


def test_a_copied_knowledge_base_finds_its_bases_among_the_shipped_scenarios(tmp_path):
    copy = tmp_path / "door"
    shutil.copytree(KB, copy)
    model = load_faults(load_knowledge(copy))  # the shipped model's worlds travel with it
    assert [b.path.parent for b in model.bases] == [(copy / "worlds").resolve()] * 6
    (copy / "faults.yaml").write_text(VALID)  # names 20_data_lights_on.yaml: a shipped scenario
    model = load_faults(load_knowledge(copy))
    assert model.bases[0].path.parent == KB.parent.parent / "scenarios"
    local = copy / "20_data_lights_on.yaml"  # a scenario beside faults.yaml comes first
    text = (KB.parent.parent / "scenarios" / "20_data_lights_on.yaml").read_text()
    local.write_text(textwrap.dedent(text).replace("data/", str(KB.parent.parent /
                                                                "scenarios" / "data") + "/"))
    model = load_faults(load_knowledge(copy))
    assert model.bases[0].path == local.resolve()


def test_a_fault_no_base_plan_reaches_is_a_warning(kb, tmp_path):
    text = VALID.replace("sensor_type: sonar", "sensor: laser")
    assert problems(kb, tmp_path, text) == [
        (21, "warning", "fault 'stuck' reaches no sensor of a base world's plan, so it is "
                        "never injected")]


@pytest.mark.parametrize("model_file", ["faults.yaml", "worlds/faults_heldout.yaml"])
def test_regression_lights_off_leaves_every_camera_below_its_minimum(kb, model_file):
    """lights_off's truth names both cameras (no implicates:), so at its fewest compressions the
    camcorder's auto-gain must top out below the colour minimum on every world: the held-out
    model drew from 8, at which the grass world's camcorder still sees a mean of 113 (its
    minimum 100), and those cases counted the colour camera as missed."""
    import cv2

    from sfxeh.sensing import SensorQuery

    model = load_faults(kb, KB / model_file)
    fault = model.fault("lights_off")
    assert not fault.implicates
    low = fault.params["compressions"].value[0]
    dim = fault.injector_function
    minimum = {c: kb.preconditions["light_intensity"].expected[c]["min"] for c in fault.sensors}
    for base in model.bases:
        frames = {c: tuple(base.world.frames[c]) for c in fault.sensors}
        params = {"compressions": low, "factor": fault.params["factor"].value,
                  "auto_gain": list(fault.params["auto_gain"].value)}
        out = dim(SensorQuery(sensors=fault.sensors, frames=frames, params=params)).frames
        for camera, frame in ((c, out[c][-1]) for c in fault.sensors):
            gray = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            assert gray.mean() < minimum[camera], (base.name, camera, gray.mean())

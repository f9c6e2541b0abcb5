"""sfxeh.running.trial: a function tried alone is judged as a run judges it (the Verdict), and
a fault's injector can be tried, with a summary of what it did to the data."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from sfxeh.io.scenario import load_scenario
from sfxeh.knowledge import load_knowledge
from sfxeh.running.trial import representative, run_trial, trials
from sfxeh.knowledge.model import Draw

REPO = Path(__file__).resolve().parents[3]
HALLWAY = REPO / "knowledge" / "hallway_door"
LIGHTS_ON = REPO / "scenarios" / "20_data_lights_on.yaml"

ODD = """\
from sfxeh.sensing import Extraction, Finding, Injection

def loose_belief(query):
    return Extraction((0.9, 0.2, 0.1), {"edges": 3}, "sums to 1.2")

def broken_extractor(query):
    raise RuntimeError("frame grabber returned nothing")

def stranger_challenge(query):
    return Finding("confirmed", ("lidar_that_is_not_there",), reason="too dark")

def partly_stranger_challenge(query):
    return Finding("confirmed", ("bw_camera", "ghost"), reason="too dark")

def nosy_injector(query):
    import numpy as np
    return Injection(frames={"color_camera": (np.zeros((4, 4), np.uint8),)})
"""


def odd_kb(tmp_path: Path, **names: str) -> Path:
    """A copy of hallway_door whose functions are the odd module's where ``names`` says."""
    root = tmp_path / "odd_kb"
    shutil.copytree(HALLWAY, root)
    (root / "sensors").mkdir()
    (root / "sensors" / "odd.py").write_text(ODD, encoding="utf-8")
    for file, (old, new) in names.items():
        path = root / f"{file}.yaml"
        text = path.read_text(encoding="utf-8")
        assert old in text
        path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return root


def world():
    return load_scenario(LIGHTS_ON, extract=False).world


def only_trial(kb, reference: str, sensors=None):
    [trial] = trials(kb, reference, world(), sensors)
    return run_trial(trial)


def test_an_extractor_belief_that_is_no_mass_function_is_total_ignorance_as_in_a_run(tmp_path):
    kb = load_knowledge(odd_kb(tmp_path, sensors=("camera:vertical_edges", "odd:loose_belief")))
    outcome = only_trial(kb, "odd:loose_belief", ["bw_camera"])
    assert outcome.result.belief == (0.9, 0.2, 0.1)  # what the function said...
    assert outcome.verdict.outcome == "ignorance" and outcome.verdict.belief == (0.0, 0.0, 1.0)
    assert "a run gives total ignorance (0, 0, 1) for bw_camera: not a mass function" in \
        outcome.verdict.words
    assert outcome.failed  # ...and what the run makes of it: try exits 1


def test_a_failing_extractor_is_total_ignorance_with_its_reason(tmp_path):
    kb = load_knowledge(odd_kb(tmp_path, sensors=("camera:vertical_edges",
                                                  "odd:broken_extractor")))
    outcome = only_trial(kb, "odd:broken_extractor", ["bw_camera"])
    assert outcome.verdict.outcome == "ignorance" and outcome.failed
    assert "frame grabber returned nothing" in outcome.verdict.words


def test_a_challenge_confirming_only_an_undeclared_sensor_is_the_runs_error(tmp_path):
    kb = load_knowledge(odd_kb(tmp_path, preconditions=("camera:intensity_challenge",
                                                        "odd:stranger_challenge")))
    outcome = only_trial(kb, "odd:stranger_challenge")
    assert outcome.result.outcome == "confirmed"
    assert outcome.verdict.outcome == "error" and outcome.failed
    assert "a run records an ERROR, which confirms nothing: confirmed a change but named none " \
        "of the challenged sensors ['bw_camera', 'color_camera']" in outcome.verdict.words


def test_names_a_challenge_was_not_asked_about_are_said_to_be_ignored(tmp_path):
    kb = load_knowledge(odd_kb(tmp_path, preconditions=("camera:intensity_challenge",
                                                        "odd:partly_stranger_challenge")))
    outcome = only_trial(kb, "odd:partly_stranger_challenge")
    assert outcome.verdict.outcome == "confirmed" and not outcome.failed
    assert outcome.verdict.words == ("a run confirms the change of light_intensity on bw_camera; "
                                     "it names ghost, which it was not asked about: ignored")


def test_an_injector_is_tried_on_real_scans_with_a_summary_of_what_it_changed():
    """dead_transducers at its fault's middle parameters (first 11, count 6, reading max, the
    newest 3 scans) on the Killian ring of the lights-on scenario: transducers 11-16 read the
    maximum range."""
    outcome = only_trial(load_knowledge(HALLWAY), "ultrasonics:dead_transducers",
                         ["ultrasonics"])
    assert outcome.trial.query.params == {"first": 11, "count": 6, "reading": "max", "scans": 3}
    assert outcome.verdict.outcome == "injected" and not outcome.failed
    [line] = outcome.verdict.summary
    assert line.startswith("ultrasonics: scans 6x24 float64, newest scan mean ")
    assert "18 of 144 readings changed (transducers 11, 12, 13, 14, 15, 16)" in line


def test_an_injector_of_two_cameras_darkens_both_real_photographs():
    [dim, manual, off] = [run_trial(t) for t in trials(load_knowledge(HALLWAY),
                                                         "camera:dim_lights", world())]
    assert (dim.trial.target, manual.trial.target, off.trial.target) == (
        "dim_lights", "dim_lights_manual_gain", "lights_off")
    bw, color = dim.verdict.summary
    assert bw.startswith("bw_camera: 1 frame (base 1), 480x640 gray uint8; newest frame mean ")
    assert color.startswith("color_camera: 1 frame (base 1), 480x640x3 BGR uint8")
    means = [float(part.split("mean ")[1].split(",")[0].split(" -> ")[1]) for part in (bw, color)]
    assert means[0] < means[1]  # the camcorder's auto-gain keeps it brighter


def test_an_injector_returning_data_it_was_not_asked_about_is_the_campaigns_error(tmp_path):
    root = odd_kb(tmp_path)
    faults = root / "faults.yaml"
    faults.write_text(faults.read_text(encoding="utf-8").replace(
        "injector: camera:blank_frame\n    params: {level: {integer: [0, 12]}}\n\n  - id: color",
        "injector: odd:nosy_injector\n\n  - id: color", 1), encoding="utf-8")
    outcome = only_trial(load_knowledge(root), "odd:nosy_injector")
    assert outcome.verdict.outcome == "error" and outcome.failed
    assert "a campaign records an injection error: fault 'bw_blank': injector " \
        "odd:nosy_injector returned data for 'color_camera', which it was not asked about" \
        in outcome.verdict.words


@pytest.mark.parametrize("draw, value", [(Draw("uniform", [0.7, 0.8]), 0.75),
                                         (Draw("integer", [1, 12]), 6),
                                         (Draw("choice", ["a", "b"]), "a"),
                                         (Draw(None, 0.75), 0.75)])
def test_a_faults_parameters_are_tried_at_their_middle(draw, value):
    assert representative(draw) == pytest.approx(value)

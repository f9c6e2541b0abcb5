"""A new knowledge base to start from (``sfxeh new``): a commented skeleton, a copy of a shipped
one, or the minimal skeleton; each with a folder of scenarios beside it.

The skeleton is valid as written: ``sfxeh check`` accepts it, with a warning at every function
still to write.  Its sensor module holds one challenge, one diagnostic and one feature extractor,
each marked ``@not_written_yet`` (:func:`sfxeh.sensing.not_written_yet`): called before it is
written, each ends in an ``error`` outcome saying so.

Nothing is overwritten: both folders must be new names in an existing folder.  They are claimed
first (``mkdir`` fails if anything appeared meanwhile), every file is then written with the
atomic writer (:mod:`sfxeh.common.atomic`), and if anything fails the files written so far are removed
again, so a failed ``new`` leaves nothing behind.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from ..common.atomic import write_atomic
from ..common.errors import InputError, PathError
from ..common.files import describe, described, is_directory, read_input
from . import FILES
from ..common.resources import builtin_knowledge, knowledge_root, scenarios_root
from ..common.located import MAX_BYTES, load_yaml

#: What ``sfxeh new`` can start from: the commented skeleton, the minimal one, a shipped base.
SKELETON, EMPTY = "skeleton", "empty"

#: The skeleton's sensor module (in the new knowledge base's ``sensors/``).
MODULE = "my_sensors"

_SENSORS = """\
# sensors.yaml: the descriptions (features) of the percept and the robot's sensors
# (knowledge/README.md, "sensors.yaml", lists every key).  Written by `sfxeh new` as an example:
# two cameras observing one description.  Replace them with your robot's sensors; a sensor's
# bit in the availability bitmask is its position, so add new sensors at the end.
descriptions:
  outline: {{label: Outline}}            # a description (feature) of the percept
sensors:
  - id: left_camera
    type: camera                         # the diagnostic is chosen by type
    label: Left Camera
    observes: outline
    data: image                          # image, ranges, scalar or none: what it sends
    # The feature extractor computes the body of evidence's belief from the camera's frames
    # when a scenario gives data and no belief.  TO DO: write it in sensors/{module}.py.
    extractor: {{function: {module}:outline_extractor, params: {{min_edges: 0.02}}}}
  - id: right_camera
    type: camera
    label: Right Camera
    observes: outline
    data: image
    extractor: {{function: {module}:outline_extractor, params: {{min_edges: 0.02}}}}
  # A sensor that sends one number per reading (a weight plate's load in kg, a thermometer's
  # temperature) declares data: scalar: its functions read query.values[sensor], its readings
  # oldest first (NaN: no reading).  To add one, uncomment it, declare what it observes under
  # descriptions, name it in a plan, and write its extractor in sensors/{module}.py:
  # - id: weight_plate
  #   type: weight_plate
  #   label: Weight Plate
  #   observes: load
  #   data: scalar
  #   extractor: {{function: {module}:level_extractor, params: {{low: 20.0, high: 150.0}}}}
"""

_PRECONDITIONS = """\
# preconditions.yaml: the environmental pre-conditions, each with the value expected per
# dependent sensor and the challenge that tests it (knowledge/README.md, "preconditions.yaml").
preconditions:
  - id: light
    attribute: mean gray level of the camera image
    expected:                            # given to the challenge as params["expected"]
      left_camera: {{min: 60}}
      right_camera: {{min: 60}}
    challenge: {module}:light_challenge    # TO DO: write it in sensors/{module}.py
    uses: []                             # sensors the challenge uses actively to corroborate
"""

_DIAGNOSTICS = """\
# diagnostics.yaml: one diagnostic per sensor type (knowledge/README.md, "diagnostics.yaml").
diagnostics:
  - type: camera
    function: {module}:camera_diagnostic   # TO DO: write it in sensors/{module}.py
    params: {{min_std: 2.0}}
"""

_HYPOTHESES = """\
# hypotheses.yaml: the partial causal model, the candidate causes per kind of failure
# (knowledge/README.md, "hypotheses.yaml").  Challenges are always tested before diagnostics.
hypotheses:
  missing_data: [environmental_change, sensor_malfunction]
  high_uncertainty: [environmental_change, sensor_malfunction]
  high_conflict: [environmental_change, sensor_malfunction]
termination: explain_suspects            # or paper: stop at the first confirmed change
method: sfxeh                            # or paper: the paper's SFX-EH exactly
"""

_RECOVERY = """\
# recovery.yaml: the cache of recovery cases, cause -> recovery schemes
# (knowledge/README.md, "recovery.yaml").
choose: certainty
max_rounds: 3
deadline: 2.0                            # seconds for the whole handling of one exception
cases:
  - cause: environmental_change
    precondition: light
    scheme: prune                        # drop the cameras that lack light
  - cause: sensor_malfunction
    scheme: prune
  - cause: errant_expectation
    scheme: alert_planner
"""

_STRATEGY = """\
# strategy.yaml: the sensing strategy, the percept, the failure thresholds and the sensing plans
# with their activation conditions (knowledge/README.md, "strategy.yaml").
percept: {name}
label: {label}
initial: main
thresholds:
  missing_data: 1.0                      # dontknow == 1.0: missing data
  high_uncertainty: 0.7                  # 0.7 <= dontknow < 1.0: high uncertainty
  high_conflict: 0.5                     # Dempster conflict above this: high conflict
plans:
  - id: main
    activation:
      sensors: [left_camera, right_camera]
    graph:
      {name}: [outline]
      outline: [left_camera, right_camera]
"""

_MODULE = '''\
"""The sensor modules of {name}, written by `sfxeh new`: one challenge, one diagnostic and one
feature extractor, each a stub until it is written.

Each function takes a sfxeh.sensing.SensorQuery (knowledge/README.md, "What a function
is given") and returns a Finding (a challenge, a diagnostic) or an Extraction (an extractor).
@not_written_yet makes a function end in an error outcome saying it is not written yet, and
`sfxeh check` warn where the knowledge base names it: write the body (the one below is a sketch
to start from), remove the decorator, then try the function alone.  @accepts declares the keys
each function reads from params (a challenge: from each sensor's entry of expected), so that
`sfxeh check` reports a misspelt or missing key at its line; keep it in step with the body:

    sfxeh try {name} {module}:light_challenge --image left_camera=FILE --image right_camera=FILE

A module may import its siblings in this folder (from . import helper).
"""

import numpy as np

from sfxeh.sensing import (Extraction, Finding, SensorQuery, accepts, not_written_yet,
                          ramp_belief, required)


def _gray(frames):
    """The current (last) frame as gray levels, or None if there is no readable one."""
    image = frames[-1] if frames else None
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.size == 0:
        return None
    return image.mean(axis=2) if image.ndim == 3 else image


@not_written_yet
@accepts(expected={{"min": required(float)}})
def light_challenge(query: SensorQuery) -> Finding:
    """The light pre-condition is violated for each camera whose mean gray level is below
    params["expected"][camera]["min"]; a camera without a frame is inconclusive."""
    dark, unsure, means = [], [], {{}}
    for camera in query.sensors:
        gray = _gray(query.frames.get(camera))
        if gray is None:
            unsure.append(camera)
            continue
        means[camera] = round(float(gray.mean()), 2)
        if means[camera] < query.params["expected"][camera]["min"]:
            dark.append(camera)
    evidence = {{"mean": means}}
    words = ", ".join(f"{{camera}} mean {{mean}}" for camera, mean in means.items())
    if dark:
        return Finding("confirmed", tuple(dark), tuple(unsure), evidence, f"too dark: {{words}}")
    if unsure:
        return Finding("inconclusive", (), tuple(unsure), evidence, f"no frame; {{words}}")
    return Finding("denied", evidence=evidence, reason=f"light enough: {{words}}")


@not_written_yet
@accepts(params={{"min_std": required(float)}})
def camera_diagnostic(query: SensorQuery) -> Finding:
    """A camera malfunctions when its frame is missing or flat (std below params["min_std"])."""
    camera = query.sensors[0]
    gray = _gray(query.frames.get(camera))
    if gray is None:
        return Finding("confirmed", (camera,), reason=f"{{camera}}: no readable frame")
    std = round(float(gray.std()), 2)
    if std < query.params["min_std"]:
        return Finding("confirmed", (camera,), evidence={{"std": std}}, reason="flat frame")
    return Finding("denied", evidence={{"std": std}}, reason=f"{{camera}} works (std {{std}})")


@not_written_yet
@accepts(params={{"min_edges": required(float)}})
def outline_extractor(query: SensorQuery) -> Extraction:
    """Support for the outline from the share of strong horizontal gradients in the frame."""
    camera = query.sensors[0]
    gray = _gray(query.frames.get(camera))
    if gray is None:
        return Extraction((0.0, 0.0, 1.0), {{}}, "no frame: total ignorance")
    edges = float((np.abs(np.diff(gray.astype(float), axis=1)) > 30).mean())
    low = query.params["min_edges"]
    belief, words = ramp_belief(edges, low, 4 * low, 0.9, 0.8, 1.0)
    return Extraction(belief, {{"edges": round(edges, 4)}}, words)


@not_written_yet
@accepts(params={{"low": required(float), "high": required(float)}})
def level_extractor(query: SensorQuery) -> Extraction:
    """For a scalar sensor (data: scalar, commented out in sensors.yaml): support from its
    newest valid reading, against at or below params["low"], support at or above params["high"]."""
    readings = query.values.get(query.sensors[0], np.empty(0))
    valid = readings[np.isfinite(readings)]   # NaN or an infinity: no reading
    if valid.size == 0:
        return Extraction((0.0, 0.0, 1.0), {{}}, "no valid reading: total ignorance")
    value = float(valid[-1])
    belief, words = ramp_belief(value, query.params["low"], query.params["high"], 0.9, 0.9, 1.0)
    return Extraction(belief, {{"value": value}}, words)
'''

_SCENARIO = """\
# A first scenario for {name} (the top-level README, "Scenario files", lists every key).
# Run it with: sfxeh run {folder}/first.yaml
name: The two cameras disagree
knowledge: ../{name}
plan: main
beliefs:                                 # per sensor: [support, against, dontknow]
  left_camera: [0.9, 0.0, 0.1]
  right_camera: [0.0, 0.9, 0.1]
# TO DO: the data the sensor modules read, paths relative to this file:
# world:
#   images: {{left_camera: data/left.png, right_camera: data/right.png}}
# and, once the functions are written, what the result must hold (sfxeh run --check):
# expect:
#   status: recovered
"""

_EMPTY = {
    "sensors.yaml": "# sensors.yaml (knowledge/README.md, \"sensors.yaml\")\n"
                    "descriptions:\n  feature:\nsensors:\n"
                    "  - id: sensor\n    type: sensor\n    observes: feature\n",
    "preconditions.yaml": "# preconditions.yaml (knowledge/README.md, \"preconditions.yaml\")\n"
                          "preconditions: []\n",
    "diagnostics.yaml": "# diagnostics.yaml (knowledge/README.md, \"diagnostics.yaml\")\n"
                        "diagnostics: []\n",
    "hypotheses.yaml": "# hypotheses.yaml (knowledge/README.md, \"hypotheses.yaml\")\n"
                       "hypotheses:\n  missing_data: [environmental_change, sensor_malfunction]\n"
                       "  high_uncertainty: [environmental_change, sensor_malfunction]\n"
                       "  high_conflict: [environmental_change, sensor_malfunction]\n",
    "recovery.yaml": "# recovery.yaml (knowledge/README.md, \"recovery.yaml\")\n"
                     "cases:\n  - cause: errant_expectation\n    scheme: alert_planner\n",
    "strategy.yaml": "# strategy.yaml (knowledge/README.md, \"strategy.yaml\")\n"
                     "percept: {name}\ninitial: main\nplans:\n  - id: main\n"
                     "    activation: {{sensors: [sensor]}}\n"
                     "    graph: {{{name}: [feature], feature: [sensor]}}\n",
}

_EMPTY_SCENARIO = """\
# A first scenario for {name}: sfxeh run {folder}/first.yaml
name: First
knowledge: ../{name}
beliefs:
  sensor: [1.0, 0.0, 0.0]
"""

_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Written:
    """What ``new`` wrote: the knowledge base's folder, the scenarios' folder, every file."""

    knowledge: Path
    scenarios: Path
    files: tuple[Path, ...]


def scenarios_folder(knowledge: Path) -> Path:
    """Where the scenarios of a new knowledge base go: ``NAME_scenarios`` beside it."""
    return knowledge.with_name(f"{knowledge.name}_scenarios")


def sources() -> list[str]:
    """The shipped knowledge bases ``new --from`` can copy."""
    root = knowledge_root()
    return sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []


def contents(name: str, folder: str, start: str) -> dict[str, str | bytes]:
    """The files of a new knowledge base called ``name``, relative to the parent folder."""
    if start == SKELETON:
        label = name.replace("_", " ").capitalize()
        files: dict[str, str | bytes] = {}
        for file, text in zip(FILES, (_SENSORS, _PRECONDITIONS, _DIAGNOSTICS, _HYPOTHESES,
                                      _RECOVERY, _STRATEGY)):
            files[f"{name}/{file}"] = text.format(module=MODULE, name=name, label=label)
        files[f"{name}/sensors/{MODULE}.py"] = _MODULE.format(name=name, module=MODULE)
        files[f"{folder}/first.yaml"] = _SCENARIO.format(name=name, folder=folder)
        return files
    if start == EMPTY:
        files = {f"{name}/{f}": text.format(name=name) for f, text in _EMPTY.items()}
        files[f"{folder}/first.yaml"] = _EMPTY_SCENARIO.format(name=name, folder=folder)
        return files
    return _copy_of(start, name, folder)


def _copy_of(source: str, name: str, folder: str) -> dict[str, str | bytes]:
    """A shipped knowledge base's files (its own sensors/ too, if it has one; the project's
    sensor modules it names stay where they are, found from every knowledge base), and the first
    shipped scenario of it with the data files that scenario reads."""
    root = builtin_knowledge(source) if _IDENTIFIER.match(source) else None
    if root is None:
        raise InputError(f"--from {source!r}: no knowledge base of that name is shipped with "
                         f"sfxeh (shipped: {', '.join(sources()) or 'none'})")
    files: dict[str, str | bytes] = {}
    for path in sorted(root.rglob("*")):
        relative = path.relative_to(root)
        if path.is_file() and "__pycache__" not in relative.parts:
            files[f"{name}/{relative.as_posix()}"] = read_input(path, MAX_BYTES)
    for scenario in sorted(scenarios_root().glob("*.yaml")):
        data, problems = load_yaml(scenario, str(scenario))
        if problems or not isinstance(data, Mapping) or data.get("knowledge") != source:
            continue
        text = read_input(scenario, MAX_BYTES).decode("utf-8")
        text = re.sub(rf"^knowledge: {re.escape(source)}\b", f"knowledge: ../{name}", text,
                      count=1, flags=re.M)
        files[f"{folder}/{scenario.name}"] = (f"# {scenario.name} of {source}, for {name}: "
                                              f"sfxeh run --check {folder}/{scenario.name}\n"
                                              + text)
        world = data.get("world") if isinstance(data.get("world"), Mapping) else {}
        for key in ("images", "ranges"):
            table = world.get(key) if isinstance(world.get(key), Mapping) else {}
            for value in table.values():
                for item in value if isinstance(value, list) else [value]:
                    files[f"{folder}/{item}"] = read_input(scenario.parent / item, 256 << 20)
        break
    return files


def create(target: str | Path, start: str = SKELETON) -> Written:
    """Write a new knowledge base at ``target`` and its scenarios beside it.

    ``start`` is :data:`SKELETON`, :data:`EMPTY` or the name of a shipped knowledge base.
    :class:`~sfxeh.common.errors.InputError` naming the path when ``target`` or the scenarios' folder
    exists (whatever it is: nothing is overwritten), when the folder it would go into does not,
    or when ``target``'s name cannot be a percept id; nothing is left behind on any error.
    """
    knowledge = Path(target)
    name = knowledge.name
    if not _IDENTIFIER.match(name):
        raise InputError(f"{str(target)!r}: a knowledge base's folder name is also its percept's "
                         "id: give letters, digits and underscores, not starting with a digit")
    scenarios = scenarios_folder(knowledge)
    parent = knowledge.parent
    if not is_directory(parent):
        what, missing = described(parent)
        raise PathError(str(parent), "does not exist (folders are not created)"
                        if missing else f"is {what}, not a folder",
                        f"cannot create {str(target)!r}: folder", missing)
    files = contents(name, scenarios.name, start)  # before anything is created
    for path in (knowledge, scenarios):
        if os.path.lexists(path):
            raise PathError(str(path), f"is {describe(path)} that exists already; sfxeh new "
                            "does not overwrite: give a new name or remove it",
                            "cannot create")
    made: list[Path] = []
    try:
        for path in (knowledge, scenarios):
            _claim(path)
            made.append(path)
        for relative, content in files.items():
            path = parent / relative
            folder = path.parent
            missing = []
            while not os.path.lexists(folder):
                missing.append(folder)
                folder = folder.parent
            for new in reversed(missing):
                _claim(new)
                made.append(new)
            data = content.encode("utf-8") if isinstance(content, str) else content
            made.append(write_atomic(path, data))
    except BaseException:
        for path in reversed(made):  # ours alone: created above, files before their folders
            try:
                path.rmdir() if path.is_dir() and not path.is_symlink() else path.unlink()
            except OSError:
                pass  # something else put a file into it meanwhile: left alone
        raise
    return Written(knowledge, scenarios, tuple(parent / f for f in files))


def _claim(path: Path) -> None:
    try:
        os.mkdir(path)
    except FileExistsError:
        raise PathError(str(path), f"is {describe(path)} that exists already; sfxeh new does "
                        "not overwrite", "cannot create") from None
    except OSError as exc:
        raise PathError(str(path), f"cannot be created: {exc.strerror or exc}",
                        "cannot create") from None


__all__ = ["EMPTY", "MODULE", "SKELETON", "Written", "contents", "create", "scenarios_folder",
           "sources"]

"""The tutorial (docs/tutorial/), replayed so that it cannot drift.

The tutorial's pages are read in the order of their table of contents (docs/tutorial/index.md)
and their code blocks applied in order to a fresh working folder, as a reader would (the
conventions are in docs/tutorial/index.md, "How to read the code blocks"; docs/runpages.py
parses them, and runs the other pages' commands in CI):

* a block whose first line is ``# new file PATH``, ``# append to PATH`` or ``# edit PATH`` (a diff:
  context lines start with a space, removed ones with ``-``, added ones with ``+``) changes PATH;
  ``..., then undo`` marks a deliberate mistake, undone after the console block that follows it;
* a ``console`` block holds commands (``$ ...``) each followed by its exact output, ``...``
  standing for lines left out; ``sfxeh`` commands run in-process through click's CliRunner,
  ``python FILE`` in a subprocess, and the copy of hallway_door is made with shutil.

Then the tutorial's scenario is checked once more through ``sfxeh run --check --json``, so are
its claims in prose (``choose: first`` takes ``new_plan``; the paper's method applies ``replace``
as written and alerts the planner; ``when:`` refuses ``new_plan`` without the thermal camera;
listing ``prune`` would make pruning win; dim light is not mistaken for smoke; without a smoke
case the planner is alerted; a world without a thermal frame), and every message in the
reference tables of the knowledge base's files (docs/reference/knowledge-base.md) is reproduced
by breaking a fresh copy of hallway_door.

``python tests/unit/test_tutorial.py`` prints what each console block of the tutorial really
outputs, for updating a page after a deliberate change to sfxeh.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from click.testing import CliRunner

from sfxeh.cli import main
from sfxeh.knowledge import check_knowledge
from sfxeh.common.resources import knowledge_root, scenarios_root
from sfxeh.sensing import builtin_sensor_root

REPO = Path(__file__).resolve().parents[3]
DOCS = REPO / "docs"
TUTORIAL = DOCS / "tutorial"
#: The reference of every knowledge-base key, whose tables quote check's messages.
KEY_REFERENCE = DOCS / "reference" / "knowledge-base.md"
if not TUTORIAL.is_dir():  # pragma: no cover - the tutorial is in the source tree, not the wheel
    pytest.skip("the tutorial's pages are in the source tree (docs/tutorial/)",
                allow_module_level=True)


def _load_runpages():
    spec = importlib.util.spec_from_file_location("runpages", DOCS / "runpages.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["runpages"] = module
    spec.loader.exec_module(module)
    return module


runpages = _load_runpages()
Snippet, Console, matches = runpages.Snippet, runpages.Console, runpages.matches

#: The one shell command the tutorial uses that is not sfxeh or python: copying hallway_door.
COPY = re.compile(r"""^cp -r "\$\(python -c '.*knowledge_root\(\).*'\)/(\w+)" (\S+)$""")
#: Languages whose blocks must be applied (a marker on the first line).
APPLIED = ("yaml", "python", "diff")
#: Placeholder in the tutorial for where sfxeh's own sensor modules are installed.
SFXEH_SENSORS = "<sfxeh>/sensors"


# --------------------------------------------------------------------------------------------
# Reading the tutorial


def tutorial_pages() -> list[Path]:
    """The tutorial's pages, in the order of the toctree of its index."""
    index = (TUTORIAL / "index.md").read_text(encoding="utf-8")
    toctree = re.search(r"```\{toctree\}\n(.*?)```", index, re.S)
    assert toctree, "docs/tutorial/index.md has no toctree"
    names = [line.strip() for line in toctree.group(1).splitlines()
             if line.strip() and not line.startswith(":")]
    return [TUTORIAL / f"{name}.md" for name in names]


def read_steps() -> list[tuple[str, Snippet | Console]]:
    """(page, step) for every step of the tutorial, page by page."""
    steps: list[tuple[str, Snippet | Console]] = []
    for page in tutorial_pages():
        label = page.relative_to(REPO).as_posix()
        text = page.read_text(encoding="utf-8")
        steps += [(label, step) for step in runpages.read_steps(text, label, APPLIED)]
    return steps


# --------------------------------------------------------------------------------------------
# Applying snippets


class Folder(runpages.Folder):
    """The reader's working folder: snippets applied, mistakes undone, commands run in-process."""

    def run(self, command: str) -> tuple[int, str]:
        copy = COPY.match(command)
        if copy:
            shutil.copytree(knowledge_root() / copy.group(1), self.root / copy.group(2))
            return 0, ""
        words = shlex.split(command)
        if words[0] == "sfxeh":
            with contextlib.chdir(self.root):
                result = CliRunner().invoke(main, words[1:])
            if result.exception is not None and not isinstance(result.exception, SystemExit):
                raise result.exception
            return result.exit_code, self.shorten(result.output)
        if words[0] == "python":
            env = dict(os.environ)
            env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
            done = subprocess.run([sys.executable, *words[1:]], cwd=self.root, env=env,
                                  capture_output=True, text=True, timeout=120)
            return done.returncode, self.shorten(done.stdout + done.stderr)
        raise AssertionError(f"the tutorial runs {command!r}, which this test cannot replay")

    def shorten(self, output: str) -> str:
        """Paths as the tutorial shows them: relative to the working folder, sfxeh's as <sfxeh>."""
        for root in {str(self.root.resolve()), str(self.root)}:
            output = output.replace(root + os.sep, "")
        return output.replace(str(builtin_sensor_root().resolve()), SFXEH_SENSORS)


def replay(root: Path, report: bool = False) -> Folder:
    """Follow the whole tutorial in ``root``; with ``report`` print outputs instead of asserting."""
    folder = Folder(root)
    for page, step in read_steps():
        where = f"{page}:{step.line}"
        if isinstance(step, Snippet):
            folder.apply(step, where)
            continue
        for command, expected in step.commands:
            code, output = folder.run(command)
            lines = output.rstrip("\n").splitlines() if output.strip() else []
            if report:
                print(f"--- {where}: $ {command}  (exit {code})")
                print("\n".join(lines))
                continue
            shown = "\n".join(lines)
            assert matches(expected, lines), (
                f"{where}: `{command}` printed\n{shown}\n\ninstead of\n" + "\n".join(expected))
            assert (code != 0) == runpages.expects_failure(expected), (
                f"{where}: `{command}` exited {code}\n{shown}")
        folder.undo_mistakes()
    assert not folder.undo, "a mistake marked 'then undo' has no console block after it"
    return folder


# --------------------------------------------------------------------------------------------
# The tutorial


@pytest.fixture(scope="module")
def done(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The working folder after the whole tutorial."""
    return replay(tmp_path_factory.mktemp("tutorial")).root


def sfxeh(root: Path, *args: str) -> tuple[int, str]:
    with contextlib.chdir(root):
        result = CliRunner().invoke(main, list(args))
    return result.exit_code, result.output


def test_every_applied_block_has_a_marker_and_every_mistake_is_undone():
    steps = [step for _, step in read_steps()]
    assert sum(isinstance(s, Snippet) for s in steps) >= 10
    for index, step in enumerate(steps):
        if isinstance(step, Snippet) and step.undo:
            following = steps[index + 1:]
            assert any(isinstance(s, Console) for s in following), step


def test_tutorial_replays(done: Path):
    """Every snippet applies, every command prints what the page says (asserted in replay)."""
    code, output = sfxeh(done, "check", "my_door")
    assert code == 0, output
    assert output.endswith("my_door: valid: 8 sensors, 3 pre-conditions, 7 plans, "
                           "5 recovery cases; 0 warnings\n")


def test_the_tutorial_covers_the_workbench():
    """Steps 8 and 9: `sfxeh try`, a unit test on `query_for`, `sfxeh new` (issue 14)."""
    steps = [step for _, step in read_steps()]
    commands = [c for s in steps if isinstance(s, Console) for c, _ in s.commands]
    for word in ("sfxeh try ", "sfxeh new ", "python test_smoke.py"):
        assert any(c.startswith(word) for c in commands), word
    tests = [s for s in steps if isinstance(s, Snippet) and s.path == "test_smoke.py"]
    assert tests and any("query_for(" in line for line in tests[0].body)


def test_the_tutorial_s_unit_test_passes_under_pytest(done: Path):
    """Step 8 says `pytest test_smoke.py` runs it too: with no warning (a test returns None)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    ran = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "-W", "error", "test_smoke.py"], cwd=done, env=env,
                         capture_output=True, text=True, timeout=300)
    assert ran.returncode == 0 and "1 passed" in ran.stdout, ran.stdout + ran.stderr


def test_the_skeleton_after_the_tutorial_has_no_stub_left_and_its_first_scenario_runs(done: Path):
    """Step 12 writes the two stubs step 9 leaves: check warns about none, the campaign's base
    world is valid, and the skeleton's own first scenario still runs."""
    code, output = sfxeh(done, "check", "my_robot")
    assert code == 0
    assert not [line for line in output.splitlines() if line.startswith("warning:")], output
    assert "not_written_yet\ndef" not in (done / "my_robot/sensors/my_sensors.py").read_text()
    code, output = sfxeh(done, "run", "--json", "my_robot_scenarios/first.yaml")
    assert code == 0
    tests = {t["name"]: t["outcome"] for t in json.loads(output)["tests"]}
    assert tests["challenge:light"] == "inconclusive"  # written now; the scenario has no frames


def run_json(root: Path, scenario: str) -> dict:
    code, output = sfxeh(root, "run", "--check", "--json", scenario)
    assert code == 0, output
    return json.loads(output)


def test_tutorial_scenario_recovers_with_the_thermal_plan(done: Path):
    result = run_json(done, "smoke.yaml")
    assert result["status"] == "replanned"
    (cause,) = result["causes"]
    assert {k: cause[k] for k in ("type", "sensors", "precondition", "scheme")} == {
        "type": "environmental_change", "sensors": ["bw_camera", "color_camera"],
        "precondition": "smoke", "scheme": "new_plan"}
    assert cause["case"].rsplit(":", 1)[0].endswith(os.path.join("my_door", "recovery.yaml"))
    assert [t["name"] for t in result["tests"]][:3] == [
        "challenge:light_intensity", "diagnostic:thermal_camera", "challenge:smoke"]
    assert result["recovery"]["plan"] == "door_sonar_thermal"


def variant(root: Path, name: str, old: str, new: str) -> str:
    """A copy of the tutorial's scenario with one change and no expect: block."""
    text = (root / "smoke.yaml").read_text(encoding="utf-8")
    assert old in text, old
    text = text.replace(old, new).split("\nexpect:")[0] + "\n"
    (root / name).write_text(text, encoding="utf-8")
    return name


def test_choose_first_takes_the_first_applicable_scheme_as_the_tutorial_says(done: Path):
    name = variant(done, "smoke_first.yaml", "plan: door\n", "plan: door\nchoose: first\n")
    result = run_json(done, name)
    assert result["status"] == "replanned"
    assert result["recovery"]["action"] == "new_plan"
    assert result["fused"]["dontknow"] == pytest.approx(0.02, abs=0.005)


def test_the_papers_method_applies_replace_as_written_then_replans_as_the_tutorial_says(done: Path):
    """replace, refused (the backup's pre-condition is violated), is not viable: the paper's
    schemes then ask the strategy for a new plan before alerting the planner (section 3.2.2)."""
    name = variant(done, "smoke_paper.yaml", "plan: door\n", "plan: door\nmethod: paper\n")
    result = run_json(done, name)
    assert result["status"] == "replanned"
    assert result["recovery"]["action"] == "new_plan"
    steps = " ".join(result["trace"]["recovery"]["steps"])
    assert "ir_camera" in steps and "smoke" in steps


def test_without_the_thermal_camera_new_plan_is_not_applicable(done: Path):
    name = variant(done, "smoke_no_thermal.yaml", "world:\n",
                   "world:\n  available: [ultrasonics, bw_camera, color_camera, thermal_camera]\n")
    assert run_json(done, name)["recovery"]["action"] == "new_plan"
    name = variant(done, "smoke_no_thermal.yaml", "world:\n",
                   "world:\n  available: [ultrasonics, bw_camera, color_camera]\n")
    result = run_json(done, name)
    assert result["status"] == "planner_alerted"
    candidates = result["trace"]["recovery"]["candidates"]
    assert any("needs thermal_camera available" in c["why"] for c in candidates)


def test_listing_prune_too_makes_pruning_preferred_to_the_thermal_plan(done: Path):
    """The tutorial's reason for leaving prune out of the smoke case: a repair of the plan in
    force that would not fail again is preferred to a new plan that leaves less uncertainty."""
    shutil.copytree(done / "my_door", done / "my_door_prune")
    recovery = done / "my_door_prune" / "recovery.yaml"
    text = recovery.read_text(encoding="utf-8")
    listed = "      - replace                     # each camera by its backup"
    assert listed in text
    recovery.write_text(text.replace(listed, "      - prune\n" + listed), encoding="utf-8")
    name = variant(done, "smoke_prune.yaml", "knowledge: my_door\n", "knowledge: my_door_prune\n")
    result = run_json(done, name)
    assert result["status"] == "recovered"
    assert result["recovery"]["action"] == "prune"
    candidates = result["trace"]["recovery"]["candidates"]
    thermal = next(c for c in candidates if "new_plan" in c["schemes"].values())
    chosen = next(c for c in candidates if c["chosen"])
    assert thermal["applicable"] and thermal["predicted"]["dontknow"] < chosen["predicted"]["dontknow"]


def test_dim_light_is_not_mistaken_for_smoke(done: Path):
    data = scenarios_root() / "data"
    name = variant(done, "dim.yaml", "data/smoky_bw.png", str(data / "door_dark_bw.png"))
    text = (done / name).read_text(encoding="utf-8")
    (done / name).write_text(text.replace("data/smoky_color.png",
                                          str(data / "door_dark_color.png")), encoding="utf-8")
    result = run_json(done, name)
    outcomes = {t["name"]: t["outcome"] for t in result["tests"]}
    assert outcomes["challenge:light_intensity"] == "confirmed"
    assert outcomes["challenge:smoke"] == "denied"


def test_without_a_smoke_case_the_planner_is_alerted_and_check_is_silent(done: Path):
    shutil.copytree(done / "my_door", done / "my_door_no_case")
    recovery = done / "my_door_no_case" / "recovery.yaml"
    text = recovery.read_text(encoding="utf-8")
    recovery.write_text(text[:text.index("  - cause: environmental_change\n    precondition: smoke")],
                        encoding="utf-8")
    code, output = sfxeh(done, "check", "my_door_no_case")
    assert code == 0 and "0 warnings" in output, output
    name = variant(done, "smoke_no_case.yaml", "knowledge: my_door\n",
                   "knowledge: my_door_no_case\n")
    assert run_json(done, name)["status"] == "planner_alerted"


def test_a_world_without_thermal_frames_as_the_tutorial_warns(done: Path):
    """The shipped dim-lights scenario against my_door: still recovered, but the thermal camera's
    diagnostic confirms a malfunction (a finding) and the smoke challenge is inconclusive."""
    shipped = (scenarios_root() / "01_dim_lights.yaml").read_text(encoding="utf-8")
    data = str(scenarios_root() / "data") + "/"
    text = shipped.replace("knowledge: hallway_door", "knowledge: my_door").replace("data/", data)
    (done / "dim_shipped.yaml").write_text(text.split("\nexpect:")[0] + "\n", encoding="utf-8")
    result = run_json(done, "dim_shipped.yaml")
    assert result["status"] == "recovered"
    assert result["recovery"]["removed"] == ["bw_camera"]
    outcomes = {t["name"]: t["outcome"] for t in result["tests"]}
    assert outcomes["diagnostic:thermal_camera"] == "confirmed"
    assert outcomes["challenge:smoke"] == "inconclusive"
    # the thermal camera only corroborates: its malfunction is a finding, not a cause
    assert all(c["type"] != "sensor_malfunction" for c in result["causes"])
    assert [(f["sensor"], f["type"]) for f in result["findings"]] == [
        ("thermal_camera", "sensor_malfunction")]


# --------------------------------------------------------------------------------------------
# Step 1's reference tables: each message reproduced on a fresh copy of hallway_door

#: (file, key as in the table's first column) -> (text of hallway_door, the mistake put there),
#: or a list of them, one per message the row quotes, in the row's order.
REFERENCE: dict[tuple[str, str], Any] = {
    ("sensors.yaml", "descriptions"): ("  color: {label: Color}", "  color: [red]"),
    ("sensors.yaml", "label (of a description)"): ("{label: Cornerness}", "{label: [Corner]}"),
    ("sensors.yaml", "sensors"): ("\nsensors:\n", "\nsensor:\n"),
    ("sensors.yaml", "id"): ("  - id: sonar_left", "  - id: ultrasonics"),
    ("sensors.yaml", "type"): ("    type: sonar\n    label: Ultrasonics",
                               "    typ: sonar\n    label: Ultrasonics"),
    ("sensors.yaml", "label"): ("    label: Ultrasonics", "    label: 7"),
    ("sensors.yaml", "observes"): ("    observes: color\n", "    observes: colour\n"),
    ("sensors.yaml", "data"): [
        ("    data: ranges\n    range: {min: 0.15, max: 10.0}  # m: the Polaroid",
         "    data: sonar\n    range: {min: 0.15, max: 10.0}  # m: the Polaroid"),
        ("    data: ranges\n    range: {min: 0.05, max: 50.0}",
         "    data: none\n    range: {min: 0.05, max: 50.0}"),
        ("    data: ranges\n    range: {min: 0.15, max: 10.0}\n    group: sonar_arcs\n    "
         "extractor: {function: ultrasonics:cornerness, params: {span: [-0.5",
         "    data: rangs\n    range: {min: 0.15, max: 10.0}\n    group: sonar_arcs\n    "
         "extractor: {function: ultrasonics:cornerness, params: {span: [-0.5"),
        ("    label: Infrared Camera\n    observes: vertical_edges\n    data: image",
         "    label: Infrared Camera\n    observes: vertical_edges\n    data: scalar")],
    ("sensors.yaml", "selftest"): ("selftest: true", "selftest: yes please"),
    ("sensors.yaml", "group"): ("    type: sonar\n    label: Right Sonar Arc",
                                "    type: laser\n    label: Right Sonar Arc"),
    ("sensors.yaml", "backups"): [
        ("backups: [laser]", "backups: [lidar]"),
        ("backups: [laser]", "backups: [laser, color_camera]"),
        ("    group: sonar_arcs\n    extractor: {function: ultrasonics:cornerness, params: {span: "
         "[-0.5", "    group: sonar_arcs\n    backups: [laser]\n    extractor: {function: "
         "ultrasonics:cornerness, params: {span: [-0.5")],
    ("sensors.yaml", "budget"): ("    backups: [laser]", "    backups: [laser]\n    budget: 0"),
    ("sensors.yaml", "extractor"): [
        ("extractor: {function: ultrasonics:cornerness}", "extractor: ultrasonics:cornerness"),
        ("params: {max_range: 50.0}", "params: {max_rnge: 50.0}")],
    ("sensors.yaml", "topic"): ("    topic: /scan", "    topic: not a topic!"),
    ("sensors.yaml", "range"): ("range: {min: 0.15, max: 10.0}  # m: the Polaroid",
                                "range: {min: 10.0, max: 0.15}  # m: the Polaroid"),
    ("sensors.yaml", "display (of a sensor)"): ("    display: {type: color camcorder,",
                                                "    display: {kind: camcorder, type: color camcorder,"),
    ("preconditions.yaml", "display (of a pre-condition)"): ("    display: {name: intensity}",
                                                             "    display: {name: ''}"),
    ("sensors.yaml", "history (of a sensor)"): ("    backups: [laser]",
                                                "    backups: [laser]\n    history: -1"),
    ("sensors.yaml", "stale_after (of a sensor)"): ("    backups: [laser]",
                                                    "    backups: [laser]\n    stale_after: 0"),
    ("sensors.yaml", "stale_after"): ("sonar: 5.0, laser", "sonr: 5.0, laser"),
    ("preconditions.yaml", "preconditions"): ("preconditions:\n", "precondition:\n"),
    ("preconditions.yaml", "id"): ("  - id: light_intensity", "  - name: light_intensity"),
    ("preconditions.yaml", "attribute"): (
        "    attribute: mean pixel value of the camera image", "    attribute: [mean]"),
    ("preconditions.yaml", "expected"): [
        ("      bw_camera: {min: 110}", "      bw_cam: {min: 110}"),
        ("      bw_camera: {min: 110}", "      bw_camera: {mn: 110}"),
        ("preconditions:\n", "preconditions:\n  - id: dust\n    expected: {laser: {max_silent: 1, "
         "span: [-90, 90]}}\n    challenge: ultrasonics:echo_challenge\n    uses: [ultrasonics]\n")],
    ("preconditions.yaml", "challenge"): ("challenge: camera:intensity_challenge",
                                          "challenge: camera.intensity_challenge"),
    ("preconditions.yaml", "uses"): [("    uses: []", "    uses: ir_camera"),
                                     ("    uses: []", "    uses: [color_camera]")],
    ("preconditions.yaml", "params"): [
        ("    params: {auto_gain: [color_camera]}", "    params: [min_std, 2]"),
        ("    params: {auto_gain: [color_camera]}", "    params: {min_sd: 2}")],
    ("preconditions.yaml", "budget"): ("    uses: []", "    uses: []\n    budget: 2 s"),
    ("diagnostics.yaml", "diagnostics"): ("diagnostics:\n", "diagnostic:\n"),
    ("diagnostics.yaml", "type"): ("  - type: laser", "  - type: lidar"),
    ("diagnostics.yaml", "function"): ("    function: ultrasonics:diagnostic\n    # stuck",
                                       "    function: ultrasonics:_params\n    # stuck"),
    ("diagnostics.yaml", "params"): [
        ("    params: {min_std: 2.0, max_saturated: 0.5}\n  - type: color_camera",
         "    params: 2.0\n  - type: color_camera"),
        ("stuck_scans: 5, max_dropout: 0.25, near: 4.0}\n  - type: bw_camera",
         "stuck_scans: 5.5, max_dropout: 0.25, near: 4.0}\n  - type: bw_camera")],
    ("diagnostics.yaml", "budget"): (
        "    params: {min_std: 2.0, max_saturated: 0.5}\n  - type: color_camera",
        "    params: {min_std: 2.0, max_saturated: 0.5}\n    budget: -1\n  - type: color_camera"),
    ("hypotheses.yaml", "hypotheses"): ("  high_conflict: [", "  conflict: ["),
    ("hypotheses.yaml", "missing_data, high_uncertainty, high_conflict"): (
        "  missing_data: [environmental_change, sensor_malfunction]",
        "  missing_data: [environmental_change, errant_expectation]"),
    ("hypotheses.yaml", "termination"): ("termination: explain_suspects", "termination: first"),
    ("hypotheses.yaml", "method"): ("method: sfxeh", "method: clips"),
    ("recovery.yaml", "choose"): ("\nchoose: certainty", "\nchoose: best"),
    ("recovery.yaml", "max_rounds"): ("max_rounds: 3", "max_rounds: 0"),
    ("recovery.yaml", "deadline"): ("deadline: 2.0", "deadline: 0"),
    ("recovery.yaml", "restore"): ("passes: 3}", "pases: 3}"),
    ("recovery.yaml", "proven_after"): ("proven_after: 10", "proven_after: 0"),
    ("recovery.yaml", "cases"): ("cases:\n", "case:\n"),
    ("recovery.yaml", "cause"): ("  - cause: sensor_malfunction", "  - cause: malfunction"),
    ("recovery.yaml", "precondition"): ("    precondition: light_intensity",
                                        "    precondition: light"),
    ("recovery.yaml", "sensor_type"): ("  - cause: sensor_malfunction\n",
                                       "  - cause: sensor_malfunction\n    sensor_type: sonar_ring\n"),
    ("recovery.yaml", "sensor"): ("  - cause: sensor_malfunction\n",
                                  "  - cause: sensor_malfunction\n    sensor: sonar\n"),
    ("recovery.yaml", "scheme"): ("scheme: alert_planner", "scheme: alert"),
    ("recovery.yaml", "schemes"): ("    schemes: [prune, replace]\n  - cause: errant",
                                   "    schemes: []\n  - cause: errant"),
    ("recovery.yaml", "when"): (
        "    schemes: [prune, replace]\n  - cause: errant",
        "    schemes: [replace, {scheme: prune, when: {available: [lidar]}}]\n  - cause: errant"),
    ("strategy.yaml", "percept"): ("percept: hallway_door", "percept: color"),
    ("strategy.yaml", "label"): ("label: Door", "label: ''"),
    ("strategy.yaml", "initial"): ("initial: door\n", "initial: hallway\n"),
    ("strategy.yaml", "rate"): ("rate: 10", "rate: 0"),
    ("strategy.yaml", "history"): ("initial: door\n", "initial: door\nhistory: 0\n"),
    ("strategy.yaml", "thresholds"): ("  high_uncertainty: 0.7 ", "  high_uncertainty: 1.2 "),
    ("strategy.yaml", "plans"): ("  - id: door_arcs", "  - id: door"),
    ("strategy.yaml", "activation"): ("      environment: {light_intensity: ok}",
                                      "      environment: {light_intensity: dark}"),
    ("strategy.yaml", "graph"): (
        "      vertical_edges: [bw_camera]\n      color: [color_camera]\n  # The same",
        "      vertical_edges: [bw_camera, color_camera]\n      color: [color_camera]\n  # The same"),
}


def reference_rows() -> dict[tuple[str, str], list[str]]:
    """(file, key) -> the messages the row quotes (each after an arrow), from the tables under
    '### FILE'."""
    rows: dict[tuple[str, str], list[str]] = {}
    file = None
    for text in KEY_REFERENCE.read_text(encoding="utf-8").splitlines():
        heading = re.match(r"^### `(\w+\.yaml)`", text)
        if heading:
            file = heading.group(1)
        elif text.startswith("## "):
            file = None
        elif file and text.startswith("| `"):
            cells = [c.strip() for c in text.strip("|").split("|")]
            key = cells[0].replace("`", "")
            quoted = re.findall(r"→ `([^`]*)`", cells[-1])
            assert quoted, f"the row for {key} in {file} quotes no message"
            rows[(file, key)] = quoted
    return rows


def _mistakes(file: str, key: str) -> list[tuple[str, str]]:
    found = REFERENCE[(file, key)]
    return found if isinstance(found, list) else [found]


def test_every_reference_row_has_a_reproduction():
    rows = reference_rows()
    assert set(rows) == set(REFERENCE)
    for row, messages in rows.items():
        assert len(messages) == len(_mistakes(*row)), row


@pytest.mark.parametrize("file, key, index", sorted(
    (file, key, index) for file, key in REFERENCE for index in range(len(_mistakes(file, key)))))
def test_reference_table_message(tmp_path: Path, file: str, key: str, index: int):
    old, new = _mistakes(file, key)[index]
    root = tmp_path / "my_door"
    shutil.copytree(knowledge_root() / "hallway_door", root)
    text = (root / file).read_text(encoding="utf-8")
    assert text.count(old) == 1, old
    (root / file).write_text(text.replace(old, new), encoding="utf-8")
    with contextlib.chdir(tmp_path):
        kb, problems = check_knowledge(Path("my_door"))
    message = reference_rows()[(file, key)][index]
    found = [p for p in problems if p.message == message]
    assert found, [p.message for p in problems]
    # an error stops the knowledge base from loading; a warning ("a warning" in the row) does not
    assert (kb is None) == (found[0].severity == "error"), found[0]


if __name__ == "__main__":  # print the real outputs, for updating the tutorial
    with tempfile.TemporaryDirectory() as scratch:
        replay(Path(scratch), report=True)

"""sfxeh.running.injection: cases drawn from (seed, index) alone, run in closed loop on the real data of
hallway_door's data scenarios (photographs, Killian sonar rings), both methods on the same case;
injectors that misbehave are injection errors, never crashes."""

from __future__ import annotations

import contextlib
import io
import json
import os
import pickle
import re
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sfxeh import CaseRunner, InputError, load_faults, load_knowledge
from sfxeh.running.injection import RECORD_KEYS, TIMING_KEYS, draw_case
from sfxeh.common.resources import knowledge_root, scenarios_root

KB = knowledge_root() / "hallway_door"
DATA = scenarios_root() / "data"


def without_timings(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in TIMING_KEYS}


@pytest.fixture(scope="module")
def runner() -> CaseRunner:
    return CaseRunner(KB)


@pytest.fixture(scope="module")
def paper() -> CaseRunner:
    return CaseRunner(KB, method="paper")


def test_a_record_has_the_stable_keys_and_is_json(runner):
    record = runner.run(1993, 0)
    assert tuple(record) == RECORD_KEYS
    assert json.loads(json.dumps(record, allow_nan=False)) == record
    assert all(isinstance(record[k], float) for k in TIMING_KEYS)
    assert record["error"] is None and record["method"] == "sfxeh"
    assert record["overruns"] == {}  # no budget ran out


def test_same_record_from_seed_and_index_alone_in_any_order(runner):
    """A second runner, the indices run backwards, and a runner sent through pickle (as to a
    worker process) give the same records, timings apart."""
    indices = list(range(12))
    forward = [without_timings(runner.run(7, i)) for i in indices]
    other = pickle.loads(pickle.dumps(CaseRunner(KB)))
    backward = [without_timings(other.run(7, i)) for i in reversed(indices)]
    assert forward == backward[::-1]
    assert forward[3] == without_timings(runner.run(7, 3))  # again, after the others
    assert len({json.dumps(r["faults"]) for r in forward}) > 3  # cases differ from each other
    assert without_timings(runner.run(8, 0)) != without_timings(runner.run(7, 0)) or \
        without_timings(runner.run(8, 1)) != without_timings(runner.run(7, 1))


def test_both_methods_get_the_same_injected_case(runner, paper):
    for index in range(25):
        ours, theirs = runner.run(11, index), paper.run(11, index)
        for key in ("index", "seed", "base", "truth", "faults", "failed", "failure", "masked"):
            assert ours[key] == theirs[key], (index, key)
        assert (ours["method"], theirs["method"]) == ("sfxeh", "paper")


def test_a_healthy_control_does_not_fail(runner):
    controls = [r for r in (runner.run(1993, i) for i in range(40))
                if not r["faults"] and r["truth"] == "present"]
    assert controls, "no healthy control among 40 cases"
    for record in controls:
        assert record["failed"] is False and record["failure"] == [] and record["causes"] == []
        assert record["status"] == "no_failure" and record["correct_side"] is True
        assert record["resumed"] is None and record["tests"] == 0


def test_the_paper_termination_misses_a_malfunction_behind_dim_lights(tmp_path):
    """Dim lights and the transducer that hides the corner, both in every case: sfxeh finds both
    causes in its first round; the paper stops at the confirmed change and needs a second
    exception (its pruned plan fails again) to find the malfunction."""
    faults = tmp_path / "faults.yaml"
    faults.write_text(
        "max_faults: 2\nextra: 1.0\n"
        "bases: [{scenario: 20_data_lights_on.yaml, truth: present}]\n"
        "faults:\n"
        "  - {id: dim, cause: environmental_change, precondition: light_intensity,\n"
        "     implicates: [bw_camera], rate: 0.5, injector: camera:dim_lights,\n"
        "     params: {compressions: 2, factor: {uniform: [0.72, 0.78]},"
        " auto_gain: [color_camera]}}\n"
        "  - {id: stuck, cause: sensor_malfunction, sensor: ultrasonics, rate: 0.5,\n"
        "     injector: ultrasonics:stuck_transducer, params: {transducer: 11}}\n")
    ours, theirs = CaseRunner(KB, faults), CaseRunner(KB, faults, "paper")
    change = {"type": "environmental_change", "sensors": ["bw_camera"],
              "precondition": "light_intensity"}
    malfunction = {"type": "sensor_malfunction", "sensors": ["ultrasonics"], "precondition": None}
    for index in range(3):
        a, b = ours.run(5, index), theirs.run(5, index)
        assert [f["id"] for f in a["faults"]] in (["dim", "stuck"], ["stuck", "dim"])
        assert a["faults"] == b["faults"] and a["masked"] == b["masked"] == []
        assert a["failure"] == ["high_conflict"]
        assert a["causes_by_round"] == [[change, malfunction]]
        assert b["causes_by_round"] == [[change], [malfunction]]
        assert a["correct_side"] is b["correct_side"] is True
        for record, schemes in ((a, ["prune"]), (b, ["prune", "prune"])):  # one per round
            assert record["recovery"] == {"scheme": "prune", "schemes": schemes,
                                          "sensors": ["bw_camera", "ultrasonics"], "added": []}


def test_closed_loop_cases_of_the_shipped_model(runner):
    """What the shipped fault model's faults do on the real data, as the records say."""
    by_fault: dict[str, list[dict]] = {}
    for index in range(60):
        record = runner.run(3, index)
        assert record["error"] is None
        if len(record["faults"]) == 1:
            by_fault.setdefault(record["faults"][0]["id"], []).append(record)
    for record in by_fault.get("dim_lights", []):
        if record["base"] == "20_data_lights_on":
            assert record["causes"] == [{"type": "environmental_change", "sensors": ["bw_camera"],
                                         "precondition": "light_intensity"}]
            assert record["faults"][0]["cause"] == record["causes"][0]
            assert record["correct_side"] is True
    for record in by_fault.get("bw_blank", []):
        assert {"type": "sensor_malfunction", "sensors": ["bw_camera"],
                "precondition": None} in record["causes"]
    for record in by_fault.get("sonar_selftest", []):  # the ring still sees the corner
        if record["base"] == "20_data_lights_on":
            assert record["failed"] is False and record["masked"] == ["sonar_selftest"]
    assert {"dim_lights", "bw_blank"} <= set(by_fault)


# -- misbehaving injectors --------------------------------------------------------------------

BAD = '''
import time

import numpy as np

from sfxeh.sensing import Injection


def raises(query):
    raise RuntimeError("the lens cap is stuck")


def hangs(query):
    time.sleep(20)
    return Injection()


def garbage(query):
    return "not an injection"


def wrong_shape(query):
    return Injection(frames={"bw_camera": [np.zeros((10, 10), np.uint8)]})


def float_frames(query):
    return Injection(frames={"bw_camera": [np.zeros((480, 640), np.float32)]})


def other_sensor(query):
    return Injection(frames={"color_camera": list(query.frames["bw_camera"])})


def negative_scans(query):
    return Injection(scans={"bw_camera": np.full((6, 24), -1.0)})
'''


@pytest.fixture(scope="module")
def bad_kb(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("bad") / "door"
    shutil.copytree(KB, root)
    (root / "sensors").mkdir()
    (root / "sensors" / "bad.py").write_text(BAD)
    return root


@pytest.mark.parametrize("function, reason", [
    ("raises", "fault 'bad': injector bad:raises failed: RuntimeError: the lens cap is stuck"),
    ("hangs", "fault 'bad': injector bad:hangs gave no answer within its budget of 0.3 s"),
    ("garbage", "fault 'bad': injector bad:garbage failed: returned str, not an Injection"),
    ("wrong_shape", "fault 'bad': injector bad:wrong_shape returned frames['bw_camera'][0] of "
                    "shape (10, 10), not the camera's (480, 640)"),
    ("float_frames", "fault 'bad': injector bad:float_frames failed: frames['bw_camera'][0] is "
                     "float32, not a uint8 or uint16 image array"),
    ("other_sensor", "fault 'bad': injector bad:other_sensor returned data for 'color_camera', "
                     "which it was not asked about (asked: bw_camera)"),
    ("negative_scans", "fault 'bad': injector bad:negative_scans failed: scans['bw_camera'] "
                       "holds negative ranges (a driver's failures are NaN, +inf or -inf)"),
])
def test_a_misbehaving_injector_is_an_injection_error(bad_kb, tmp_path, function, reason):
    faults = tmp_path / "faults.yaml"
    faults.write_text(
        "bases: [{scenario: 20_data_lights_on.yaml, truth: present}]\n"
        f"faults: [{{id: bad, cause: sensor_malfunction, sensor: bw_camera, rate: 1,\n"
        f"          injector: 'bad:{function}', budget: 0.3}}]\n")
    runner = CaseRunner(bad_kb, faults)
    started = time.monotonic()
    for index in range(2):  # and the next case runs as well
        record = runner.run(1, index)
        assert tuple(record) == RECORD_KEYS
        assert record["error"] == {"kind": "injection", "reason": reason}
        assert record["faults"][0]["id"] == "bad" and record["failed"] is None
        assert record["handling_ms"] is None and record["causes"] is None
        assert record["overruns"] == ({"injector": ["bad"]} if function == "hangs" else {})
    assert time.monotonic() - started < 5  # a hung injector is abandoned at its budget


# -- time budgets that run out: from structure, not words -----------------------------------

DIM = ("bases: [{scenario: 20_data_lights_on.yaml, truth: present}]\n"
       "faults:\n"
       "  - {id: dim, cause: environmental_change, precondition: light_intensity,\n"
       "     implicates: [bw_camera], rate: 1, injector: camera:dim_lights,\n"
       "     params: {compressions: 2, factor: 0.75, auto_gain: [color_camera]}}\n")


SLOW = '''
import time

from sfxeh.sensing import Extraction, Finding


def edges(query):
    time.sleep(3)
    return Extraction(belief=(0.5, 0.0, 0.5))


def challenge(query):
    time.sleep(3)
    return Finding("denied", "took its time")
'''


def kb_with(tmp_path: Path, file: str, old: str, new: str) -> tuple[Path, Path]:
    """A copy of hallway_door with one line of ``file`` changed and a sensor module ``slow``
    whose functions sleep far past any budget below, and the dim-lights model."""
    root = tmp_path / "door"
    shutil.copytree(KB, root)
    (root / "sensors").mkdir()
    (root / "sensors" / "slow.py").write_text(SLOW)
    text = (root / file).read_text()
    assert old in text
    (root / file).write_text(text.replace(old, new, 1))
    faults = tmp_path / "faults.yaml"
    faults.write_text(DIM)
    return root, faults


def test_an_extractor_that_overran_is_named_in_the_records_overruns(tmp_path):
    """The belief it gave (total ignorance) depends on the load: the record says so, and the
    base world's healthy beliefs, overrun too, are not kept for the next case."""
    kb, faults = kb_with(tmp_path, "sensors.yaml", "    extractor: {function: camera:vertical_edges}",
                         "    budget: 0.05\n    extractor: {function: slow:edges}")
    runner = CaseRunner(kb, faults)
    records = [runner.run(2, index) for index in range(2)]
    for record in records:
        assert record["error"] is None
        assert record["overruns"]["extractor"] == ["bw_camera"]
    assert runner._healthy == {}


def test_a_challenge_that_overran_is_named_in_the_records_overruns(tmp_path):
    kb, faults = kb_with(tmp_path, "preconditions.yaml",
                         "    challenge: camera:intensity_challenge\n",
                         "    challenge: slow:challenge\n    budget: 0.05\n")
    record = CaseRunner(kb, faults).run(2, 0)
    assert record["failed"] is True and record["error"] is None
    assert "challenge:light_intensity" in record["overruns"]["tests"]
    assert "extractor" not in record["overruns"] and "injector" not in record["overruns"]


def test_the_handling_deadline_reached_is_an_overrun_of_the_record(tmp_path):
    kb, faults = kb_with(tmp_path, "recovery.yaml", "deadline: 2.0", "deadline: 0.000001")
    record = CaseRunner(kb, faults).run(2, 0)
    assert record["failed"] is True and record["error"] is None
    assert record["overruns"]["deadline"] is True
    same = CaseRunner(KB, faults).run(2, 0)  # the shipped deadline: nothing ran out
    assert same["overruns"] == {} and same["tests"] > record["tests"] == 0


def test_a_recovery_check_that_timed_out_is_an_overrun_of_the_record():
    """Recovery checks a backup or a new plan's sensor outside classification: its check
    records say which timed out (the outcome code, not the reason's words) and whether the
    handling deadline had passed when one ended; a check reused from classification or that
    could not run is no overrun."""
    from types import SimpleNamespace

    from sfxeh.handling.recovery import CheckRecord
    from sfxeh.running.injection import _overruns

    def handled(*checks: CheckRecord) -> SimpleNamespace:
        classification = SimpleNamespace(deadline_reached=False, tests=())
        recovery = SimpleNamespace(check_records=checks)
        return SimpleNamespace(rounds=(SimpleNamespace(classification=classification,
                                                       recovery=recovery),))

    fine = CheckRecord("diagnostic:ultrasonics", "ultrasonics", "backup", "denied", "fine")
    assert _overruns([], handled(fine)) == {}
    laser = CheckRecord("diagnostic:laser", "laser", "backup", "timeout", "whatever words")
    assert _overruns([], handled(fine, laser)) == {"tests": ["diagnostic:laser"]}
    reused = CheckRecord("diagnostic:laser", "laser", "backup", "timeout", "", ran=False)
    assert _overruns([], handled(reused)) == {}
    late = CheckRecord("challenge:light_intensity", "ir_camera", "backup", "timeout", "",
                       after_deadline=True)
    assert _overruns(["bw_camera"], handled(laser, late)) == {
        "extractor": ["bw_camera"], "tests": ["challenge:light_intensity", "diagnostic:laser"],
        "deadline": True}  # past the deadline when it gave no answer: the deadline cut it


def test_recovery_records_a_backups_check_that_timed_out():
    """The records come from recovery itself: a backup whose diagnostic times out is a check
    record with the outcome ``timeout``."""
    from sfxeh.handling.handler import ExceptionHandler
    from sfxeh.io.scenario import load_scenario

    scenario = load_scenario(scenarios_root() / "11_replace_bw_with_ir.yaml")
    handler = ExceptionHandler(scenario.kb)
    real = handler.classifier.diagnose

    def diagnose(sensor, world, deadline_at=None):
        if sensor == "ir_camera":
            return "timeout", "the diagnostic overran its budget"
        return real(sensor, world, deadline_at)

    handler.classifier.diagnose = diagnose  # type: ignore[method-assign]
    result = handler.handle(scenario.plan, scenario.beliefs, scenario.world)
    checks = [c for r in result.rounds for c in r.recovery.check_records]
    assert any(c.test == "diagnostic:ir_camera" and c.outcome == "timeout" and c.ran
               and not c.after_deadline for c in checks), checks


# -- beliefs for sensors without an extractor -----------------------------------------------


def test_a_sensor_without_an_extractor_takes_the_fault_models_belief(tmp_path):
    root = tmp_path / "door"
    shutil.copytree(KB, root)
    sensors = root / "sensors.yaml"
    text = sensors.read_text()
    line = "    extractor: {function: camera:red_region}        # the camcorder's auto-gain runs first\n"
    assert line in text
    sensors.write_text(text.replace(line, ""))
    (root / "lit.yaml").write_text(
        "knowledge: .\nplan: door\nbeliefs: {color_camera: [0.9, 0.0, 0.1]}\n"
        f"world:\n  images: {{bw_camera: {DATA / 'hallway_bw.png'},"
        f" color_camera: {DATA / 'hallway_color.png'}}}\n"
        f"  ranges: {{ultrasonics: {DATA / 'ring_corner.csv'}}}\n"
        "expect: {status: no_failure}\n")
    (root / "faults.yaml").write_text(
        "bases: [{scenario: lit.yaml, truth: present}]\n"
        "faults:\n"
        "  - {id: healthy, cause: none, rate: 0.5}\n"
        "  - id: red_gone\n"
        "    cause: sensor_malfunction\n"
        "    sensor: color_camera\n"
        "    rate: 0.5\n"
        "    beliefs: {color_camera: {support: 0.0, against: {uniform: [0.85, 0.95]}}}\n")
    runner = CaseRunner(root)
    records = [runner.run(2, i) for i in range(12)]
    faulty = [r for r in records if r["faults"]]
    healthy = [r for r in records if not r["faults"]]
    assert faulty and healthy
    assert all(r["failed"] is False for r in healthy)
    for record in faulty:  # the colour camera's drawn belief conflicts with the others
        assert record["failed"] is True and record["failure"] == ["high_conflict"]
        case = runner.case(2, record["index"])
        support, against, dontknow = case.faults[0].beliefs["color_camera"]
        assert support == 0.0 and 0.85 <= against <= 0.95
        assert dontknow == pytest.approx(1.0 - against)


def test_max_faults_overrides_the_fault_models(runner):
    one = CaseRunner(KB, max_faults=1)
    assert one.model.max_faults == 1 and runner.model.max_faults == 2
    assert all(len(one.case(1993, i).faults) <= 1 for i in range(100))
    assert any(len(runner.case(1993, i).faults) == 2 for i in range(100))
    assert pickle.loads(pickle.dumps(one)).model.max_faults == 1
    with pytest.raises(InputError, match="max_faults must be an integer in"):
        CaseRunner(KB, max_faults=0)


def test_seed_and_index_must_be_non_negative_integers(runner):
    for seed, index in ((-1, 0), (0, -2), (1.5, 0), (True, 0)):
        with pytest.raises(InputError):
            runner.run(seed, index)


def test_unknown_method_is_refused():
    with pytest.raises(InputError, match="method must be one of sfxeh, paper"):
        CaseRunner(KB, method="clips")


# -- property: any (seed, index) gives a valid case -------------------------------------------

_KB = load_knowledge(KB)
_MODEL = load_faults(_KB)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**63), index=st.integers(0, 2**40))
def test_property_any_case_respects_the_maximum_and_the_combination_rules(seed, index):
    case = draw_case(_KB, _MODEL, seed, index)
    assert case == draw_case(_KB, _MODEL, seed, index)
    assert case.base in _MODEL.bases
    assert len(case.faults) <= _MODEL.max_faults
    ids = [f.spec.id for f in case.faults]
    assert len(set(ids)) == len(ids) and "healthy" not in ids
    plan = _KB.strategy.plan(case.base.plan)
    for i, a in enumerate(case.faults):
        assert a.sensors and set(a.sensors) <= set(plan.sensors)
        for draw, (key, value) in zip(a.spec.params.values(), a.params.items()):
            if draw.draw in ("uniform", "integer"):
                assert draw.value[0] <= value <= draw.value[1], key
        for b in case.faults[i + 1:]:
            pair = frozenset((a.spec.id, b.spec.id))
            assert pair not in _MODEL.exclusive
            if set(a.sensors) & set(b.sensors):
                assert pair in _MODEL.together


def test_independent_combinations_occur():
    """An environmental change with an unrelated malfunction, and two malfunctions of one sensor
    listed as together, both turn up among a few hundred cases."""
    pairs = set()
    for index in range(400):
        case = draw_case(_KB, _MODEL, 1993, index)
        if len(case.faults) == 2:
            pairs.add(tuple(sorted(f.spec.cause for f in case.faults)))
    assert ("environmental_change", "sensor_malfunction") in pairs
    assert ("sensor_malfunction", "sensor_malfunction") in pairs


def test_the_readme_example_prints_what_the_readme_says():
    root = Path(__file__).resolve().parents[3]
    page = root / "docs" / "howto" / "run-a-campaign.md"
    if not page.is_file():
        pytest.skip("an installed sfxeh: the documentation is not beside the tests")
    text = page.read_text(encoding="utf-8")
    code, printed = re.search(r"```python\n(.*?)```\n\n```console\n\$ python one_case.py\n(.*?)```",
                              text, re.S).groups()
    out = io.StringIO()
    here = os.getcwd()
    try:
        os.chdir(root)
        with contextlib.redirect_stdout(out):
            exec(compile(code, str(page), "exec"), {})
    finally:
        os.chdir(here)
    assert out.getvalue() == printed


_RUNNER: list[CaseRunner] = []


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32), index=st.integers(0, 2**32))
def test_property_any_case_runs_to_a_consistent_record(seed, index):
    if not _RUNNER:
        _RUNNER.append(CaseRunner(KB))
    record = _RUNNER[0].run(seed, index)
    assert tuple(record) == RECORD_KEYS and record["error"] is None
    ids = [f["id"] for f in record["faults"]]
    assert set(record["masked"]) <= set(ids)
    if not record["failed"]:
        assert record["masked"] == ids and record["causes"] == [] and record["tests"] == 0
        assert record["correct_side"] is not None
    else:
        assert record["failure"] and record["causes_by_round"]
    if record["resumed"] is not None:
        assert record["resumed"]["support"] + record["resumed"]["against"] <= 1 + 1e-9
    json.dumps(record, allow_nan=False)


# -- REP 117 readings and histories injected ---------------------------------------------------

OVER_TIME = '''
import numpy as np

from sfxeh.sensing import History, Injection


def dead_arc_over_time(query):
    """The right half dead (NaN) in the current scans and in every earlier reading."""
    (sensor,) = query.sensors
    scans = np.array(query.scans[sensor], dtype=np.float64)
    scans[:, :12] = np.nan
    past = query.history[sensor]
    earlier = np.array(past.scans)
    earlier[:, :12] = np.nan
    return Injection(scans={sensor: scans},
                     history={sensor: History(past.ages, scans=earlier,
                                              validity=np.where(np.isnan(earlier), 1, 0))})


def short_history(query):
    (sensor,) = query.sensors
    past = query.history[sensor]
    return Injection(history={sensor: History(past.ages[:1], scans=past.scans[:1],
                                              validity=past.validity[:1])})
'''


def _fault(root: Path, function: str) -> Any:
    from sfxeh.knowledge.model import FaultSpec
    from sfxeh.running.injection import InjectedFault
    from sfxeh.sensing import resolve, sensor_roots

    spec = FaultSpec("arc", "sensor_malfunction", 1.0, ("ultrasonics",),
                     injector=f"overtime:{function}",
                     injector_function=resolve(f"overtime:{function}", sensor_roots(root)))
    return InjectedFault(spec, ("ultrasonics",), {}, {})


def test_an_injector_reports_failures_as_drivers_do_and_over_time(tmp_path: Path) -> None:
    from probe_kb import probe_kb
    from sfxeh.fusion.history import History
    from sfxeh.fusion.validity import validity_of
    from sfxeh.fusion.world import World
    from sfxeh.knowledge import load_knowledge
    from sfxeh.running.injection import InjectionError, inject
    from sfxeh.sensing import Runner

    root = probe_kb(tmp_path, {"ultrasonics": 3})
    (root / "sensors" / "overtime.py").write_text(OVER_TIME)
    kb = load_knowledge(root)
    rings = np.loadtxt(scenarios_root() / "data" / "ring_corner.csv", delimiter=",", ndmin=2)
    world = World(scans={"ultrasonics": rings[3:]},
                  history={"ultrasonics": History((0.3, 0.2, 0.1), scans=rings[:3],
                                                  validity=validity_of(rings[:3]))})
    runner = Runner()
    injected = inject(kb, world, _fault(root, "dead_arc_over_time"), runner)
    assert (injected.validity["ultrasonics"][:, :12] == 1).all()       # NaN: erroneous
    assert (injected.validity["ultrasonics"][:, 12:] == 0).all()
    past = injected.history["ultrasonics"]
    assert np.isnan(past.scans[:, :12]).all() and (past.validity[:, :12] == 1).all()
    assert world.history["ultrasonics"].scans[0, 0] == rings[0, 0]    # the base world as it was
    with pytest.raises(InjectionError, match=r"history\['ultrasonics'\] of 1 readings, not the 3"):
        inject(kb, world, _fault(root, "short_history"), runner)
    runner.close()


def test_the_loading_dock_s_scalar_faults_are_injected_into_the_plate_s_readings():
    """A fault model of a scalar sensor (the loading dock's weight plate): each case's injector
    changes the readings the extractor and the diagnostic then see; a stuck plate and one whose
    driver sends NaN are both found, by (seed, index) alone."""
    dock = CaseRunner(Path(__file__).resolve().parents[3] / "scenarios" / "data" /
                      "loading_dock_kb")
    found: dict[str, list[dict]] = {}
    for index in range(40):
        record = dock.run(0, index)
        assert record["error"] is None, record
        if record["faults"]:
            found.setdefault(record["faults"][0]["id"], []).append(record)
    assert {"plate_stuck", "plate_dropout"} <= set(found)
    for fault in ("plate_stuck", "plate_dropout"):
        for record in found[fault]:
            assert [(c["type"], c["sensors"]) for c in record["causes"]] == [
                ("sensor_malfunction", ["weight_plate"])], (fault, record)
            assert record["recovery"]["added"] == ["spare_plate"]

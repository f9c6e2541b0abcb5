"""The boundary to sensor modules: no module can harm the handler or another test.

Each misbehaviour is a sensor module written into a copy of the hallway_door knowledge base, as
the light-intensity challenge of the paper's dim-lights case (scenario 01); the three diagnostics
that run after it on the same frames and scans must still give their right answers (all three
sensors are healthy: the b&w camera's frame is dark, not broken), and the shipped scenario run
next in the same process must still match its ``expect:``.  Misbehaviours that thread isolation
cannot contain (a busy loop, a C call holding the GIL, ``os._exit``) run in process isolation
only.  Budgets are generous and nothing asserts a duration: outcomes are asserted.
"""

from __future__ import annotations

import gc
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pytest

from sfxeh import sensing as sensormodule
from sfxeh.handling.handler import ExceptionHandler
from sfxeh.io.expectation import compare
from sfxeh.io.scenario import load_scenario
from sfxeh.sensing.calling import Runner, call
from sfxeh.sensing.checking import MAX_VALUES, checked
from sfxeh.sensing.contract import Extraction, Finding, SensorQuery
from sfxeh.sensing.runners import new_runner
from sfxeh.fusion.world import World

REPO = Path(__file__).resolve().parents[3]
HALLWAY = REPO / "knowledge" / "hallway_door"
SCENARIOS = REPO / "scenarios"
DIAGNOSTICS = ("diagnostic:ultrasonics", "diagnostic:bw_camera", "diagnostic:color_camera")


@pytest.fixture(params=["thread", "process"])
def isolation(request: pytest.FixtureRequest) -> Iterator[str]:
    sensormodule.set_isolation(request.param)
    yield request.param
    sensormodule.set_isolation(None)


@pytest.fixture
def process() -> Iterator[str]:
    sensormodule.set_isolation("process")
    yield "process"
    sensormodule.set_isolation(None)


def _hostile_kb(tmp_path: Path, body: str, budget: float = 20.0) -> Path:
    """hallway_door with the light-intensity challenge replaced by ``challenge`` in ``body``; a
    long handling deadline, so that only the test's own budget can cut it short."""
    kb = tmp_path / "kb"
    shutil.copytree(HALLWAY, kb)
    (kb / "sensors").mkdir()
    (kb / "sensors" / "hostile.py").write_text(
        "from sfxeh.sensing import Finding, SensorQuery\n" + textwrap.dedent(body))
    pre = (kb / "preconditions.yaml").read_text()
    pre = pre.replace("challenge: camera:intensity_challenge",
                      f"challenge: hostile:challenge\n    budget: {budget}")
    (kb / "preconditions.yaml").write_text(pre)
    recovery = (kb / "recovery.yaml").read_text().replace("deadline: 2.0", "deadline: 120.0")
    (kb / "recovery.yaml").write_text(recovery)
    scenario = (SCENARIOS / "01_dim_lights.yaml").read_text().split("expect:")[0]
    scenario = scenario.replace("knowledge: hallway_door", "knowledge: kb")
    scenario = scenario.replace("data/", str(SCENARIOS / "data") + "/")
    (tmp_path / "case.yaml").write_text(scenario)
    return tmp_path / "case.yaml"


def _tests(path: Path) -> dict[str, Any]:
    scenario = load_scenario(path)
    result = scenario.run(ExceptionHandler(scenario.kb))
    return {t.name: t for t in result.rounds[0].classification.tests}


def _handled_and_the_rest_right(path: Path, outcome: str, reason: str) -> dict[str, Any]:
    """The hostile challenge's outcome and reason; the diagnostics after it and a shipped
    scenario after that still right."""
    tests = _tests(path)
    challenge = tests["challenge:light_intensity"]
    assert challenge.outcome == outcome, challenge.reason
    assert reason in challenge.reason
    assert [tests[name].outcome for name in DIAGNOSTICS] == ["denied"] * 3
    shipped = load_scenario(SCENARIOS / "01_dim_lights.yaml")
    data = shipped.run(ExceptionHandler(shipped.kb)).to_json()
    assert compare(shipped.expect, data) == []
    return tests


# -- read-only world data ----------------------------------------------------------------------


def test_world_arrays_are_read_only_views_and_the_callers_arrays_are_left_alone() -> None:
    frame, scans = np.zeros((4, 4), np.uint8), np.ones((3, 16))
    world = World().with_frames("cam", [frame], "f.png").with_scans("sonar", scans, "r.csv")
    assert not world.frames["cam"][0].flags.writeable
    assert not world.scans["sonar"].flags.writeable
    assert frame.flags.writeable and scans.flags.writeable
    again = world.with_selftest("sonar", "pass")
    assert again.frames["cam"][0] is world.frames["cam"][0]  # made read-only once


SCRIBBLE = """
def challenge(query: SensorQuery) -> Finding:
    for camera in query.sensors:
        query.frames[camera][-1][...] = 0
    return Finding("denied")
"""


def test_regression_a_challenge_writing_into_its_frames_gets_an_error_and_the_diagnostic_the_original(
        tmp_path: Path, isolation: str) -> None:
    """Before, the zeroed frame made the b&w camera's diagnostic confirm a "constant" frame."""
    tests = _handled_and_the_rest_right(_hostile_kb(tmp_path, SCRIBBLE), "error", "read-only")
    assert tests["diagnostic:bw_camera"].evidence["std"] > 2.0


def test_in_a_worker_process_not_even_setting_the_write_flag_reaches_the_handler(
        tmp_path: Path, process: str) -> None:
    body = SCRIBBLE.replace("query.frames[camera][-1][...] = 0",
                            "frame = query.frames[camera][-1]\n"
                            "        frame.flags.writeable = True\n"
                            "        frame[...] = 0")
    _handled_and_the_rest_right(_hostile_kb(tmp_path, body), "error", "WRITEABLE")


def test_regression_a_scribble_does_not_persist_into_the_shells_next_run(tmp_path: Path) -> None:
    from sfxeh.shell import Session

    session = Session.open(scenario=_hostile_kb(tmp_path, SCRIBBLE))
    before = [f.copy() for f in session.world.frames["bw_camera"]]
    first, second = session.run(), session.run()
    for record in (first, second):
        tests = {t.name: t for t in record.result.rounds[0].classification.tests}
        assert tests["challenge:light_intensity"].outcome == "error"
        assert tests["diagnostic:bw_camera"].outcome == "denied"
    assert all(np.array_equal(a, b) for a, b in zip(before, session.world.frames["bw_camera"]))


# -- what a function returns -------------------------------------------------------------------


def _cyclic() -> dict[str, Any]:
    loop: list[Any] = []
    loop.append(loop)
    return {"loop": loop}


def _with(**fields: Any) -> Finding:
    """A Finding whose fields were set past its constructor (as a careless module could)."""
    finding = Finding("denied")
    for name, value in fields.items():
        object.__setattr__(finding, name, value)
    return finding


@pytest.mark.parametrize("result, reason", [
    (_with(evidence=[1, 2]), "evidence is list, not a mapping"),
    (_with(evidence=None), "evidence is NoneType, not a mapping"),
    (_with(evidence=_cyclic()), "refers to itself"),
    (_with(outcome="maybe"), "outcome 'maybe' is not one of"),
    (_with(reason=42), "reason is int, not a string"),
    (_with(sensors="bw_camera"), "sensors is str, not a tuple"),
    (_with(sensors=(1,)), "sensors[0] is int"),
    (_with(evidence={"mean": np.zeros(3)}), "numpy array"),
    (_with(evidence={"seen": {1, 2}}), "set"),
    (_with(evidence={"mean": math.nan}), "not a finite number"),
    (_with(evidence={"mean": [1.0, -math.inf]}), "not a finite number"),
    (_with(evidence={"mean": np.float32("inf")}), "not a finite number"),
    (_with(evidence={1: "x"}), "not a string"),
    (_with(evidence={"ranges": list(range(MAX_VALUES + 1))}), f"at most {MAX_VALUES}"),
    (_with(evidence={"text": "x" * 1_000_000}), "characters"),
    (_with(evidence={f"part{i}": "x" * 9_000 for i in range(12)}), "100000 in all"),
    (_with(evidence={f"k{i}": i for i in range(MAX_VALUES // 2 + 1)} | {
        "more": list(range(MAX_VALUES // 2))}), "values in all"),
    ("confirmed", "returned str, not a Finding"),
    (Extraction((1.0, 0.0, 0.0)), "returned Extraction, not a Finding"),
])
def test_a_malformed_finding_becomes_an_error_outcome_with_the_reason(result: Any, reason: str
                                                                      ) -> None:
    finding = call(lambda q: result, SensorQuery(sensors=("bw_camera",)))
    assert finding.outcome == "error"
    assert reason in finding.reason


def test_numpy_scalars_become_plain_numbers_and_tuples_lists() -> None:
    finding = call(lambda q: Finding("confirmed", ["cam"], (), {
        "mean": np.float64(71.5), "n": np.int64(3), "ok": np.bool_(True), "pair": (1, 2)}),
        SensorQuery(sensors=("cam",)))
    assert finding == Finding("confirmed", ("cam",), (), {"mean": 71.5, "n": 3, "ok": True,
                                                          "pair": [1, 2]})
    assert type(finding.evidence["mean"]) is float and type(finding.evidence["n"]) is int


@pytest.mark.parametrize("result, reason", [
    (Extraction((math.nan, 0.0, 1.0)), "belief[0] is nan"),
    (Extraction((0.5, 0.5)), "not (support, against, dontknow)"),  # type: ignore[arg-type]
    (Extraction((0.2, 0.0, 0.8), {"edges": math.inf}), "feature['edges'] is inf"),
    (Extraction((0.2, 0.0, 0.8), [1]), "feature is list"),  # type: ignore[arg-type]
    (Extraction((0.2, 0.0, 0.8), {}, None), "mapping is NoneType"),  # type: ignore[arg-type]
])
def test_a_malformed_extraction_becomes_an_error_with_the_reason(result: Any, reason: str) -> None:
    outcome = call(lambda q: result, SensorQuery(sensors=("cam",)), Extraction)
    assert isinstance(outcome, Finding) and outcome.outcome == "error"
    assert reason in outcome.reason
    assert checked(Extraction((np.float64(0.25), 0, 0.75)), Extraction).belief == (0.25, 0.0, 0.75)


def test_a_malformed_extraction_gives_total_ignorance_with_the_reason() -> None:
    from sfxeh.io.extraction import extracted_belief

    outcome = call(lambda q: Extraction((0.2, 0.0, 0.8), {"edges": math.nan}),
                   SensorQuery(sensors=("cam",)), Extraction)
    extracted = extracted_belief("cam", "m:f", outcome, False, 1.0)
    assert extracted.belief.as_tuple() == (0.0, 0.0, 1.0)
    assert "feature['edges'] is nan" in extracted.error


CYCLIC = """
def challenge(query: SensorQuery) -> Finding:
    loop = []
    loop.append(loop)
    return Finding("denied", evidence={"loop": loop})
"""


def test_regression_cyclic_evidence_is_an_error_and_handling_goes_on(tmp_path: Path,
                                                                     isolation: str) -> None:
    _handled_and_the_rest_right(_hostile_kb(tmp_path, CYCLIC), "error", "refers to itself")


# -- exceptions that are not Exceptions ------------------------------------------------------


@pytest.mark.parametrize("raised, reason", [
    ("raise KeyboardInterrupt", "KeyboardInterrupt"),
    ("raise SystemExit(3)", "SystemExit: 3"),
    ("raise GeneratorExit('odd')", "GeneratorExit: odd"),
])
def test_regression_a_base_exception_is_an_error_at_once_not_a_timeout(
        tmp_path: Path, isolation: str, raised: str, reason: str) -> None:
    """The budget is 20 s: a timeout would show as outcome "timeout"."""
    body = f"def challenge(query: SensorQuery) -> Finding:\n    {raised}\n"
    _handled_and_the_rest_right(_hostile_kb(tmp_path, body), "error", reason)


def test_the_users_ctrl_c_while_a_test_runs_still_stops_the_command(tmp_path: Path,
                                                                    isolation: str) -> None:
    """SIGINT arrives on the handler's (main) thread while it waits for the test."""
    root = tmp_path / "sensors"
    root.mkdir()
    (root / "slow.py").write_text("import time\n\ndef test(query):\n    time.sleep(30)\n")
    function = sensormodule.resolve("slow:test", [root])
    runner = new_runner()
    previous = signal.signal(signal.SIGALRM, lambda *_: signal.raise_signal(signal.SIGINT))
    signal.setitimer(signal.ITIMER_REAL, 0.3)
    try:
        with pytest.raises(KeyboardInterrupt):
            runner.run(function, SensorQuery(sensors=("x",)), 60.0)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    runner.close()


# -- stdout and the working directory ----------------------------------------------------------


def test_what_a_module_prints_in_a_thread_goes_to_stderr(capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    def noisy(query: SensorQuery) -> Finding:
        print("module chatter")
        return Finding("denied")

    runner = Runner()
    assert runner.run(noisy, SensorQuery(sensors=("x",)), 20.0)[0].outcome == "denied"
    print("the handler's own line")
    captured = capsys.readouterr()
    assert captured.out == "the handler's own line\n"
    assert "module chatter" in captured.err
    runner.close()


CHDIR = """
import os, tempfile

def challenge(query: SensorQuery) -> Finding:
    os.chdir(tempfile.gettempdir())
    return Finding("denied")
"""


def test_regression_a_module_changing_directory_does_not_move_later_relative_paths(
        tmp_path: Path, isolation: str, monkeypatch: pytest.MonkeyPatch) -> None:
    _hostile_kb(tmp_path, CHDIR)
    monkeypatch.chdir(tmp_path)
    _handled_and_the_rest_right(Path("case.yaml"), "denied", "")
    assert Path.cwd() == tmp_path
    assert load_scenario(Path("case.yaml")).kb.root == tmp_path / "kb"  # still found from here


# -- several calls in one hand-off (Runner.run_many) -------------------------------------------


BATCH = """
from sfxeh.sensing import Extraction, Finding, SensorQuery

def denied(query: SensorQuery) -> Finding:
    return Finding("denied", reason="a")

def raising(query: SensorQuery) -> Finding:
    raise SystemExit(4)

def confirmed(query: SensorQuery) -> Finding:
    return Finding("confirmed", reason="b")

def extractor(query: SensorQuery) -> Extraction:
    import numpy
    return Extraction((0.5, 0.0, 0.5), {"n": numpy.int64(3)})

def inconclusive(query: SensorQuery) -> Finding:
    return Finding("inconclusive", reason="c")
"""


def test_run_many_gives_what_run_gives_call_by_call(tmp_path: Path, isolation: str) -> None:
    """Results in order, inline calls (no budget) among them, a raising call an error at once."""
    (tmp_path / "batch.py").write_text(BATCH)
    f = {name: sensormodule.resolve(f"batch:{name}", [tmp_path])
         for name in ("denied", "raising", "confirmed", "extractor", "inconclusive")}
    query = SensorQuery(sensors=("x",))
    calls = [(f["denied"], query, 20.0, Finding), (f["raising"], query, 20.0, Finding),
             (f["confirmed"], query, None, Finding), (f["extractor"], query, 20.0, Extraction),
             (f["inconclusive"], query, 20.0, Finding)]
    runner = new_runner()
    got = runner.run_many(calls)
    one_by_one = [runner.run(*c) for c in calls]
    runner.close()
    assert [(r.outcome if isinstance(r, Finding) else r.belief, t) for r, t in got] == [
        ("denied", False), ("error", False), ("confirmed", False), ((0.5, 0.0, 0.5), False),
        ("inconclusive", False)]
    assert got[1][0].reason == "SystemExit: 4"
    assert got[3][0].feature == {"n": 3} and type(got[3][0].feature["n"]) is int
    assert got == one_by_one


def test_regression_a_batched_call_that_overruns_is_abandoned_and_the_calls_after_it_still_run(
        ) -> None:
    """The hung call times out at its own budget; its thread runs none of the calls after it
    when it comes back (they ran once, on a fresh thread); the calls before it keep their
    results."""
    import threading
    import time

    seen: list[tuple[str, str]] = []
    release = threading.Event()

    def mark(name: str) -> Any:
        def function(query: SensorQuery) -> Finding:
            seen.append((name, threading.current_thread().name + str(threading.get_ident())))
            return Finding("denied", reason=name)
        return function

    def hung(query: SensorQuery) -> Finding:
        seen.append(("hung", threading.current_thread().name + str(threading.get_ident())))
        release.wait(30)
        return Finding("confirmed")

    query = SensorQuery(sensors=("x",))
    runner = Runner()
    got = runner.run_many([(mark("before"), query, 20.0, Finding), (hung, query, 0.2, Finding),
                           (mark("after"), query, 20.0, Finding),
                           (mark("last"), query, 20.0, Finding)])
    assert [(getattr(r, "reason", None), t) for r, t in got] == [
        ("before", False), (None, True), ("after", False), ("last", False)]
    release.set()  # the abandoned call returns now
    time.sleep(0.3)
    assert [name for name, _ in seen] == ["before", "hung", "after", "last"]
    threads = dict(seen)
    assert threads["before"] == threads["hung"] != threads["after"] == threads["last"]
    assert runner.run(mark("next"), query, 20.0)[0].reason == "next"  # the runner goes on
    runner.close()


def test_regression_a_batched_call_with_a_shorter_budget_than_the_call_before_it_times_out(
        ) -> None:
    """The caller woke only at the end of the budget of the call it waited for, so a quick
    call with a long budget followed by a slow one with a short budget let the slow one run to
    its end and count: it is a timeout, as run() makes it, and the call after it still runs."""
    import time

    def quick(query: SensorQuery) -> Finding:
        return Finding("denied", reason="quick")

    def slow(query: SensorQuery) -> Finding:
        time.sleep(0.3)
        return Finding("confirmed", reason="slow")

    query = SensorQuery(sensors=("x",))
    runner = Runner()
    seconds: list[float] = []
    got = runner.run_many([(quick, query, 20.0, Finding), (slow, query, 0.05, Finding),
                           (quick, query, 20.0, Finding)], elapsed=seconds)
    runner.close()
    assert [(getattr(r, "reason", None), t) for r, t in got] == [
        ("quick", False), (None, True), ("quick", False)]
    assert len(seconds) == 3


def test_run_many_starts_no_call_once_the_deadline_has_passed() -> None:
    import threading
    import time

    ran: list[str] = []
    release = threading.Event()

    def hung(query: SensorQuery) -> Finding:
        ran.append("hung")
        release.wait(30)
        return Finding("denied")

    def after(query: SensorQuery) -> Finding:
        ran.append("after")
        return Finding("denied")

    query = SensorQuery(sensors=("x",))
    runner = Runner()
    assert runner.run_many([(after, query, 20.0, Finding)] * 2, deadline=time.monotonic()) == []
    got = runner.run_many([(hung, query, 20.0, Finding), (after, query, 20.0, Finding)],
                          deadline=time.monotonic() + 0.2)
    release.set()
    runner.close()
    assert got == [(None, True)]  # cut at the deadline, not at its budget of 20 s
    assert ran == ["hung"]


def test_regression_a_batched_call_that_changes_directory_does_not_move_the_next_one(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    where: list[str] = []

    def wander(query: SensorQuery) -> Finding:
        os.chdir(os.path.dirname(str(tmp_path)))
        return Finding("denied")

    def look(query: SensorQuery) -> Finding:
        where.append(os.getcwd())
        return Finding("denied")

    query = SensorQuery(sensors=("x",))
    runner = Runner()
    runner.run_many([(wander, query, 20.0, Finding), (look, query, 20.0, Finding),
                     (wander, query, 20.0, Finding)])
    runner.close()
    assert where == [str(tmp_path)]
    assert Path.cwd() == tmp_path


def test_a_cycles_extractors_go_to_the_runner_in_one_hand_off(monkeypatch: pytest.MonkeyPatch
                                                               ) -> None:
    """The perceptual process hands a cycle's extractors over together, and gets the beliefs
    one by one would give."""
    from sfxeh import load_knowledge
    from sfxeh.io.extraction import extract_beliefs
    from sfxeh.io.scenario import load_scenario as load

    scenario = load(SCENARIOS / "01_dim_lights.yaml")
    world = scenario.world
    kb = load_knowledge(HALLWAY)
    sensors = ["bw_camera", "color_camera", "ultrasonics"]
    one_by_one = {s: extract_beliefs(kb, world, [s])[s] for s in sensors}
    runner = Runner()
    hand_offs: list[int] = []
    real = Runner._hand_over
    monkeypatch.setattr(Runner, "_hand_over",
                        lambda self, batch, *rest: hand_offs.append(len(batch))
                        or real(self, batch, *rest))
    together = extract_beliefs(kb, world, sensors, runner)
    runner.close()
    assert hand_offs == [3]
    assert together == one_by_one


# -- what only a worker process contains -------------------------------------------------------


@pytest.mark.parametrize("body, outcome, reason", [
    ("while True:\n        pass\n", "timeout", "budget"),
    ("sum(range(10 ** 13))  # one C call that holds the GIL\n", "timeout", "budget"),
    ("import os\n    os._exit(3)\n", "error", "exit code 3"),
    ("import os, signal\n    os.kill(os.getpid(), signal.SIGSEGV)\n", "error", "SIGSEGV"),
], ids=["busy_loop", "gil_held", "os_exit", "crash"])
def test_regression_a_test_that_overruns_or_dies_is_ended_with_its_worker(
        tmp_path: Path, process: str, body: str, outcome: str, reason: str) -> None:
    code = f"def challenge(query: SensorQuery) -> Finding:\n    {body}"
    _handled_and_the_rest_right(_hostile_kb(tmp_path, code, budget=0.5), outcome, reason)


THREADS = """
import threading, time

def _spin():
    while True:
        time.sleep(0.001)

def challenge(query: SensorQuery) -> Finding:
    threading.Thread(target=_spin).start()  # not a daemon: would keep a process from exiting
    return Finding("denied")
"""


def test_regression_a_worker_left_with_a_modules_thread_is_not_reused(
        tmp_path: Path, process: str) -> None:
    from sfxeh.sensing.worker import _pool

    started = _pool.started
    _handled_and_the_rest_right(_hostile_kb(tmp_path, THREADS), "denied", "")
    assert _pool.started > started  # the diagnostics after it ran in a fresh worker


def test_frames_reach_the_worker_through_shared_memory_once(process: str) -> None:
    from sfxeh.sensing.worker import ProcessRunner, _pool

    frame = np.arange(256 * 256, dtype=np.uint8).reshape(256, 256)
    world = World().with_frames("cam", [frame], "f.png")
    query = SensorQuery(sensors=("cam",), frames=world.frames)
    function = sensormodule.resolve("camera:diagnostic", [sensormodule.builtin_sensor_root()])
    runner = ProcessRunner()
    for _ in range(3):
        finding, timed_out = runner.run(function, query, 20.0)
        assert not timed_out and finding.outcome == "denied", finding.reason
    names = [name for ref, name in _pool.segments._by_id.values()
             if ref() is world.frames["cam"][0]]
    assert len(names) == 1 and names[0] in _pool.segments._segments
    del world, query
    gc.collect()
    assert names[0] not in _pool.segments._segments  # freed with the world's array
    assert runner.run(function, SensorQuery(sensors=("cam",), frames={"cam": (frame,)}),
                      20.0)[0].outcome == "denied"  # and the worker has let go of it


NOISY = '''
import os, sys, threading

def challenge(query: SensorQuery) -> Finding:
    print("module chatter")
    sys.stdout.write("more chatter\\n")
    if os.environ.get("SFXEH_ISOLATION") == "process":
        os.write(1, b"written to the file descriptor, as C code would\\n")
        thread = threading.Thread(target=print, args=("from a thread of its own",))
        thread.start()
        thread.join()
    return Finding("denied")
'''


def test_regression_run_json_stays_json_lines_when_a_module_prints(tmp_path: Path,
                                                                   isolation: str) -> None:
    path = _hostile_kb(tmp_path, NOISY)
    env = dict(os.environ, SFXEH_ISOLATION=isolation)
    done = subprocess.run([sys.executable, "-m", "sfxeh.cli", "run", "--json", str(path),
                           str(SCENARIOS / "01_dim_lights.yaml")],
                          capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    results = [json.loads(line) for line in done.stdout.splitlines()]
    assert [r["name"] for r in results] == [load_scenario(path).name,
                                            load_scenario(SCENARIOS / "01_dim_lights.yaml").name]
    assert results[1]["status"] == "recovered"
    assert "module chatter" in done.stderr and "more chatter" in done.stderr
    if isolation == "process":
        assert "as C code would" in done.stderr and "a thread of its own" in done.stderr


def test_every_shipped_scenario_matches_its_expect_in_process_isolation(process: str) -> None:
    """Extractors, timeouts and the handling deadline included: the isolation changes where
    calls run, never what they conclude."""
    for path in sorted(SCENARIOS.glob("*.yaml")):
        scenario = load_scenario(path)
        assert type(ExceptionHandler(scenario.kb).classifier.engine._runner).__name__ == \
            "ProcessRunner"
        data = scenario.run().to_json()
        data["beliefs"] = scenario.beliefs_json()  # as `sfxeh run` reports them
        assert compare(scenario.expect, data) == [], path.name


def test_a_worker_answer_of_the_wrong_kind_or_shape_is_refused() -> None:
    from sfxeh.sensing.checking import InvalidResult, fields_of, from_fields

    finding = Finding("confirmed", ("cam",), (), {"mean": 71.5}, "dark")
    assert from_fields(fields_of(finding)) == finding
    extraction = Extraction((0.5, 0.0, 0.5), {"edges": 3}, "ramp")
    assert from_fields(fields_of(extraction), Extraction) == extraction
    with pytest.raises(InvalidResult, match="sent Extraction, not a Finding"):
        from_fields(fields_of(extraction))
    with pytest.raises(InvalidResult, match="sent list, not a Finding"):
        from_fields([1, 2])
    with pytest.raises(InvalidResult, match="outcome"):
        from_fields(dict(fields_of(finding), outcome="certain"))


def test_an_unknown_isolation_is_refused_naming_where_it_was_set(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from sfxeh.common.errors import InputError

    monkeypatch.setenv("SFXEH_ISOLATION", "fork")
    with pytest.raises(InputError, match="SFXEH_ISOLATION='fork' is not one of auto, thread, process"):
        new_runner()
    with pytest.raises(InputError, match="isolation 'fork' is not one of auto, thread, process"):
        sensormodule.set_isolation("fork")
    monkeypatch.setenv("SFXEH_ISOLATION", "process")
    assert sensormodule.isolation() == "process"
    monkeypatch.delenv("SFXEH_ISOLATION")
    assert sensormodule.isolation() == sensormodule.DEFAULT_ISOLATION == "auto"


def test_regression_workers_import_the_handlers_own_sfxeh(tmp_path: Path) -> None:
    """The fork server imports sfxeh once for all workers; started from another folder it found
    the installed sfxeh, not the one the handler runs (CI runs the clone's with a wheel
    installed), so the shipped sensor modules were other files.  Checked in a fresh process
    whose fork server starts from a temporary folder."""
    import subprocess
    import sys
    import textwrap

    import sfxeh

    code = textwrap.dedent("""
        import os, sys
        sys.path.insert(0, sys.argv[2])  # as pytest puts the clone first, not by PYTHONPATH
        os.chdir(sys.argv[1])
        import sfxeh
        from sfxeh.sensing import worker
        context = worker._context()
        queue = context.Queue()
        process = context.Process(target=worker.where, args=(queue,))
        worker._start(process)  # without running this script again in the child
        print(sfxeh.__file__)
        print(queue.get(timeout=60))
        process.join()
    """)
    script = tmp_path / "where.py"
    script.write_text(code)
    folder = tmp_path / "elsewhere"
    folder.mkdir()
    parent = str(Path(sfxeh.__file__).resolve().parents[1])
    completed = subprocess.run([sys.executable, str(script), str(folder), parent], cwd=parent,
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    handler, worker_side = completed.stdout.split()
    assert worker_side == handler


def test_regression_a_worker_is_ready_before_the_first_exception_is_timed(process: str) -> None:
    """Starting the fork server and a worker took part of the first exception's handling
    deadline (on a loaded machine the tests after them were skipped for the deadline); a
    handler built under process isolation has a worker waiting before it handles anything."""
    from sfxeh import ExceptionHandler, load_knowledge
    from sfxeh.sensing.worker import _pool

    while _pool._idle:  # no worker left over from an earlier test
        _pool._idle.pop().kill()
    started = _pool.started
    ExceptionHandler(load_knowledge(REPO / "knowledge" / "hallway_door"))
    assert _pool.started == started + 1 and len(_pool._idle) == 1

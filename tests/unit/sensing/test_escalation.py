"""isolation auto: thread isolation until a sensor module misbehaves once (overruns its budget,
leaves a thread running, calls os._exit), then worker processes for the rest of the run; a
well-behaved run never starts a worker.  What could end the test process runs in a child."""

from __future__ import annotations

import os
import sys
import textwrap
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bounded import run_bounded  # noqa: E402
from test_sensormodule import THREADS, _hostile_kb, _tests  # noqa: E402

from sfxeh.sensing import new_runner, set_isolation  # noqa: E402
from sfxeh.sensing.escalation import EscalatingRunner, escalation  # noqa: E402
from sfxeh.sensing.worker import _pool  # noqa: E402

OVERRUNS_ONCE = """
import os, time

def challenge(query: SensorQuery) -> Finding:
    if not os.path.exists(MARK):  # the first call, in whichever process
        open(MARK, "w").close()
        time.sleep(3)
    return Finding("denied", evidence={"pid": os.getpid()})
"""
BEHAVES = """
def challenge(query: SensorQuery) -> Finding:
    return Finding("denied")
"""


@pytest.fixture
def auto() -> object:
    set_isolation("auto")
    yield
    set_isolation(None)


def test_the_default_is_auto_and_makes_an_escalating_runner() -> None:
    runner = new_runner()
    try:
        assert isinstance(runner, EscalatingRunner) and not runner.escalated
    finally:
        runner.close()


def test_a_well_behaved_run_stays_on_threads_and_starts_no_worker(tmp_path: Path,
                                                                   auto: object) -> None:
    started = _pool.started
    tests = _tests(_hostile_kb(tmp_path, BEHAVES))
    assert tests["challenge:light_intensity"].outcome == "denied"
    assert escalation.reason is None and _pool.started == started


def test_an_overrun_moves_the_rest_of_the_run_to_worker_processes(tmp_path: Path,
                                                                  auto: object) -> None:
    case = _hostile_kb(tmp_path, f"MARK = {str(tmp_path / 'mark')!r}\n" + OVERRUNS_ONCE,
                       budget=0.3)
    first = _tests(case)
    assert first["challenge:light_intensity"].outcome == "timeout"
    assert "overran its budget" in (escalation.reason or "")
    again = _tests(case)  # a new handler of the same run: its calls go to a worker
    assert again["challenge:light_intensity"].outcome == "denied"
    assert again["challenge:light_intensity"].evidence["pid"] != os.getpid()


def test_a_thread_left_running_moves_the_rest_of_the_run_to_worker_processes(
        tmp_path: Path, auto: object) -> None:
    tests = _tests(_hostile_kb(tmp_path, THREADS.replace("threading.Thread(target=_spin)",
                                                         "threading.Thread(target=_spin, "
                                                         "daemon=True)")))
    assert tests["challenge:light_intensity"].outcome == "denied"
    assert "left a thread running" in (escalation.reason or "")


def test_os_exit_in_a_module_is_an_error_outcome_and_the_command_goes_on(tmp_path: Path) -> None:
    case = _hostile_kb(tmp_path, "import os\n\n\ndef challenge(query: SensorQuery) -> Finding:\n"
                                 "    os._exit(3)\n")
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})
        from sfxeh.sensing import set_isolation
        from sfxeh.sensing.escalation import escalation
        set_isolation("auto")
        from test_sensormodule import _tests
        tests = _tests(__import__("pathlib").Path({str(case)!r}))
        challenge = tests["challenge:light_intensity"]
        print("outcome", challenge.outcome, "|", challenge.reason)
        print("escalated", escalation.reason)
        again = _tests(__import__("pathlib").Path({str(case)!r}))
        print("again", again["challenge:light_intensity"].reason)
        """)
    done = run_bounded(["-c", code], timeout=120)
    assert done.code == 0, done.stdout + done.stderr
    assert "outcome error | ModuleExit: os._exit(3)" in done.stdout
    assert "escalated a sensor-module function called os._exit(3)" in done.stdout
    assert "its worker process ended with exit code 3" in done.stdout.split("again")[-1]


def test_a_forked_child_of_a_module_still_exits_for_real(tmp_path: Path) -> None:
    """The guard is the handler process's only: a child a module forks exits as it asks."""
    code = textwrap.dedent("""
        import os
        from sfxeh.sensing.escalation import EscalatingRunner
        from sfxeh.sensing.contract import Finding, SensorQuery
        runner = EscalatingRunner()
        def forks(query):
            pid = os.fork()
            if pid == 0:
                os._exit(7)
            return Finding("denied", evidence={"status": os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])})
        result, _ = runner.run(forks, SensorQuery(sensors=("x",)), 5.0, Finding)
        print("child", result.evidence["status"])
        """)
    done = run_bounded(["-c", code], timeout=60)
    assert done.code == 0, done.stderr
    assert "child 7" in done.stdout


HANGS_THEN_PID = """
import os, threading

from sfxeh.sensing import Finding, SensorQuery

_never = threading.Event()

def hangs(query: SensorQuery) -> Finding:
    _never.wait(60)
    return Finding("denied")

def pid(query: SensorQuery) -> Finding:
    return Finding("denied", evidence={"pid": os.getpid()})
"""


def test_regression_the_calls_after_an_overrun_in_one_hand_off_go_to_worker_processes(
        tmp_path: Path) -> None:
    """A round's diagnostics went to the thread together, and after one overran (escalating)
    the ones after it still ran on threads of the handler's process: they go to a worker now,
    as calls one by one would."""
    from sfxeh.sensing import Finding, SensorQuery, resolve

    (tmp_path / "hangs.py").write_text(HANGS_THEN_PID)
    hangs, pid = (resolve(f"hangs:{name}", [tmp_path]) for name in ("hangs", "pid"))
    query = SensorQuery(sensors=("x",))
    runner = EscalatingRunner()
    try:
        got = runner.run_many([(pid, query, 20.0, Finding), (hangs, query, 0.2, Finding),
                               (pid, query, 20.0, Finding)])
    finally:
        runner.close()
    assert [t for _, t in got] == [False, True, False]
    assert got[0][0].evidence["pid"] == os.getpid() != got[2][0].evidence["pid"]
    assert runner.escalated

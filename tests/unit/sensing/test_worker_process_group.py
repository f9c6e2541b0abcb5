"""Process isolation: whatever a sensor module starts in its worker process ends with the worker.

A module that forks a child leaves that child holding the command's stderr; before, the child
(and the fork server and resource tracker waiting on it) kept ``sfxeh ... 2>&1 | wc -l`` from
ending until the child did."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bounded import cli  # noqa: E402
from test_sensormodule import _hostile_kb  # noqa: E402

FORKS = """
import os, time

def challenge(query: SensorQuery) -> Finding:
    child = os.fork()
    if child == 0:  # a child that keeps the worker's stderr for a minute
        time.sleep(60)
        os._exit(0)
    with open(PIDS, "a") as pids:
        pids.write(f"{child}\\n")
    return Finding("denied")
"""


@pytest.mark.parametrize("budget", [20.0, 0.5])
def test_a_child_a_module_forked_ends_with_its_worker_and_stderr_is_released(
        tmp_path: Path, budget: float) -> None:
    pids = tmp_path / "children"
    body = FORKS if budget > 1 else FORKS.replace('return Finding("denied")',
                                                  "time.sleep(30)\n    return Finding('denied')")
    case = _hostile_kb(tmp_path, f"PIDS = {str(pids)!r}\n" + body, budget=budget)
    process = subprocess.Popen([sys.executable, *cli("--isolation", "process", "run", str(case))],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               cwd=tmp_path, start_new_session=True)
    try:  # EOF only once every writer is gone: before, the forked child's minute
        output, _ = process.communicate(timeout=50)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode in (0, 1), output.decode()
    children = [int(p) for p in pids.read_text().split()] if pids.exists() else []
    assert children or budget < 1  # an overrun may be killed before it writes its child down
    for child in children:  # the module's children ended with their worker
        assert not os.path.exists(f"/proc/{child}") or _zombie(child)
    assert left_in_session(process.pid, grace=5.0) == []


def _zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[-1].startswith("Z")
    except OSError:
        return True


def left_in_session(session: int, grace: float) -> list[str]:
    """The processes of ``session`` still running after ``grace`` seconds (worker groups
    included: a worker leads a group of its own within the command's session)."""
    import psutil

    deadline = time.monotonic() + grace
    while True:
        left = []
        for proc in psutil.process_iter(["pid", "cmdline", "status"]):
            try:
                if os.getsid(proc.pid) == session and proc.info["status"] != psutil.STATUS_ZOMBIE:
                    left.append(" ".join(proc.info["cmdline"] or [])[:120])
            except (ProcessLookupError, PermissionError):
                continue
        if not left or time.monotonic() > deadline:
            for proc in psutil.process_iter(["pid"]):  # leave nothing behind either way
                try:
                    if os.getsid(proc.pid) == session:
                        proc.kill()
                except (ProcessLookupError, PermissionError, psutil.Error):
                    continue
            return left
        time.sleep(0.2)

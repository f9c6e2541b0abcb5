"""Every sfxeh command keeps freed memory for reuse (sfxeh.common.allocator): the thread
runner's test thread has a malloc arena of its own, which otherwise hands each test's buffers
back and the next test faults them in again.  A library object never sets it (a program that
embeds sfxeh decides for its own process).  Checked in fresh interpreters (the test process
keeps its allocator, tests/conftest.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
glibc = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")

#: A fresh interpreter that keeps freed memory as a command does (or, with "bare", leaves the
#: allocator alone), makes a thread runner and runs forty calls that each allocate, write and free 4 MiB buffers, as a
#: camera diagnostic does with a frame's float copies; it prints whether the setting is applied
#: and the minor page faults of those calls.
_SCRIPT = """
import json, resource, sys
import numpy as np
from sfxeh.common import allocator
from sfxeh.sensing import calling
from sfxeh.sensing.contract import Finding, SensorQuery
if sys.argv[1] == "set":
    allocator.keep_freed_memory()
runner = calling.Runner()

def diagnostic(query):
    held = [np.ones(1 << n) for n in (19, 18, 17, 19, 16)]  # 4 MiB to 512 KiB, all written
    sum(float(a.sum()) for a in held)
    return Finding("denied", reason="ok")

query = SensorQuery(sensors=("s",))
runner.run(diagnostic, query, 30.0)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(40):
    finding, timed_out = runner.run(diagnostic, query, 30.0)
    assert finding.outcome == "denied" and not timed_out
print(json.dumps([allocator.applied(),
                  resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before]))
"""


def _run(setting: str) -> tuple[bool, int]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")}
    # numpy asks for transparent huge pages for arrays of 4 MiB and more (madvise): when the
    # kernel has one free, a buffer faults in as two pages, whatever the allocator does
    env.update(PYTHONPATH=str(REPO), NUMPY_MADVISE_HUGEPAGE="0")
    done = subprocess.run([sys.executable, "-c", _SCRIPT, setting], env=env, check=True,
                          capture_output=True, text=True, timeout=120)
    applied, faults = json.loads(done.stdout)
    return bool(applied), int(faults)


@glibc
def test_regression_with_the_commands_setting_a_test_thread_reuses_its_freed_buffers() -> None:
    """Forty calls on the test thread, each holding five buffers of 512 KiB to 4 MiB (11.5 MiB):
    with the setting the freed buffers are reused (a few faults in all), without it
    they are faulted in again call after call (2,900 faults a call here)."""
    applied, faults = _run("set")
    assert applied
    assert faults < 40 * 16
    bare_applied, bare_faults = _run("bare")
    assert not bare_applied
    assert bare_faults > 40 * 1024 > faults


_COMMAND = """
import sys
from sfxeh.common import allocator
from sfxeh.handling.handler import ExceptionHandler
from sfxeh import load_knowledge
ExceptionHandler(load_knowledge(sys.argv[1]))  # a library object: the allocator stays as it is
print("applied", allocator.applied())
from sfxeh.cli.app import main
try:
    main(["check", sys.argv[1]], standalone_mode=False)
finally:
    print("applied", allocator.applied())
"""


@glibc
def test_a_command_keeps_freed_memory_and_a_library_object_leaves_the_allocator_alone() -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")}
    env.update(PYTHONPATH=str(REPO))
    done = subprocess.run([sys.executable, "-c", _COMMAND, str(REPO / "knowledge" / "hallway_door")],
                          env=env, check=True, capture_output=True, text=True, timeout=120)
    said = [line.split()[1] for line in done.stdout.splitlines() if line.startswith("applied ")]
    assert said == ["False", "True"], done.stdout

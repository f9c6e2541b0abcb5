"""sfxeh.common.allocator: freed buffers kept for reuse in every process that runs cases."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest


REPO = Path(__file__).resolve().parents[3]
glibc = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")

#: A fresh interpreter that allocates and frees a 4 MiB buffer a hundred times (as a case does a
#: frame's float copies) and prints the minor page faults of those allocations.
_FAULTS = """
import json, resource, sys
import numpy as np
if sys.argv[1] == "set":
    from sfxeh.common.allocator import keep_freed_memory
    assert keep_freed_memory()
np.ones(1 << 19).sum()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(100):
    np.ones(1 << 19).sum()  # 4 MiB, every page written
print(json.dumps(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before))
"""


def _faults(setting: str, environment: dict[str, str]) -> int:
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
    # numpy asks for transparent huge pages for arrays of 4 MiB and more (madvise): when the
    # kernel has one free, a buffer faults in as two pages, whatever the allocator does
    env.update(environment, PYTHONPATH=str(REPO), NUMPY_MADVISE_HUGEPAGE="0")
    done = subprocess.run([sys.executable, "-c", _FAULTS, setting], env=env, check=True,
                          capture_output=True, text=True, timeout=120)
    return int(json.loads(done.stdout))


@glibc
def test_regression_freed_buffers_are_reused_under_dasks_trim_threshold() -> None:
    """Dask's nanny starts its workers with MALLOC_TRIM_THRESHOLD_=65536: without the setting
    each 4 MiB buffer is page-faulted in again (1,024 pages), with it the freed one is reused."""
    dask = {"MALLOC_TRIM_THRESHOLD_": "65536"}
    assert _faults("none", dask) > 100 * 512
    assert _faults("set", dask) < 100 * 16


@glibc
def test_keep_freed_memory_answers_once_per_process() -> None:
    """In a fresh interpreter: the test process keeps its allocator (tests/unit/running)."""
    script = ("from sfxeh.common import allocator as a\n"
              "print(a.applied(), a.keep_freed_memory(), a.applied(), a.keep_freed_memory())")
    done = subprocess.run([sys.executable, "-c", script], check=True, capture_output=True,
                          text=True, timeout=120, env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert done.stdout.split() == ["False", "True", "True", "True"]

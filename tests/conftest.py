"""Shared paths for the test suite."""

from __future__ import annotations

import gc
import importlib.util
import signal
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if importlib.util.find_spec("sfxeh") is None:  # a clone run without installing the package
    sys.path.insert(0, str(REPO))

# tests/unit mirrors the package, one folder per layer; a test module shares its helpers by
# module name (``from test_knowledge import copy_kb``), and campaign worker processes import
# ``campaign_fakes`` by name, so every folder of tests/unit is importable from any of them.
for _folder in sorted((REPO / "tests" / "unit").iterdir()):
    if _folder.is_dir() and not _folder.name.startswith((".", "_")) and str(_folder) not in sys.path:
        sys.path.append(str(_folder))

import pytest  # noqa: E402

# A suite started in the background of a non-interactive shell (``cmd &`` in a script, nohup)
# inherits SIGINT ignored, and so does every process it starts: the tests of what Ctrl-C does
# would then see nothing happen.  They need it delivered as at a terminal.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# Every sfxeh command sets the allocator to keep freed memory (sfxeh.common.allocator); the
# commands the tests run in this process leave it as it was, since its resident memory is what
# the bounded children of later tests inherit (tests/unit/running's conftest says the same of
# campaigns).  tests/unit/sensing/test_calling_allocator.py checks the setting in fresh
# interpreters.
from sfxeh.common import allocator as _allocator  # noqa: E402

_allocator.keep_freed_memory = lambda: True  # type: ignore[assignment]


@pytest.fixture(autouse=True)
def _thread_isolation_until_a_module_misbehaves() -> object:
    """Each test starts unescalated: under the default isolation (auto) a module that
    misbehaved in one test moves the process's calls to worker processes, which must not carry
    over into the next test."""
    from sfxeh.sensing.escalation import escalation

    escalation.reset()
    yield
    escalation.reset()


def pytest_runtest_teardown(item: pytest.Item, nextitem: pytest.Item | None) -> None:
    """Between test modules, collect the garbage and freeze what is left (``gc.freeze``), so a
    full collection walks only the objects of the module running, not the hundreds of
    thousands that outlive their tests (fixtures of session scope, imported modules, caches).
    A collection's pause inside a test lands inside whatever the test times, a sensor-module
    call's 0.5 s budget included: on tests/unit/cli to render in one process at load 4 to 5,
    the collections inside tests took 11.6 s with this against 15.6 s without, the longest
    0.67 s against 0.81 s (the rest is the tests' own garbage and its finalizers)."""
    if nextitem is None or nextitem.module is not item.module:
        gc.collect()
        gc.freeze()

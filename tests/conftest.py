"""Shared paths for the test suite."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if importlib.util.find_spec("sfxeh") is None:  # a clone run without installing the package
    sys.path.insert(0, str(REPO))

import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _thread_isolation_until_a_module_misbehaves() -> object:
    """Each test starts unescalated: under the default isolation (auto) a module that
    misbehaved in one test moves the process's calls to worker processes, which must not carry
    over into the next test."""
    from sfxeh.sensing.escalation import escalation

    escalation.reset()
    yield
    escalation.reset()

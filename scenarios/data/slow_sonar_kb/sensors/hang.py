"""A sonar diagnostic that never answers, to show test budgets and the handling deadline."""

from __future__ import annotations

import threading

from sfxeh.sensing import Finding, SensorQuery

_never = threading.Event()


def diagnostic(query: SensorQuery) -> Finding:
    """Blocks far beyond any budget (an hour), like a sensor bus that stopped responding."""
    _never.wait(3600)
    return Finding("denied", reason="answered after an hour")

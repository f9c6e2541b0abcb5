"""The runners sensor-module calls run in, chosen by the one setting :func:`isolation`.

``thread``: :class:`sfxeh.sensing.calling.Runner`, the default, chosen by measurement;
``process``: :class:`sfxeh.sensing.worker.ProcessRunner`.  :func:`new_runner` makes the runner the
setting says.
"""

from __future__ import annotations

import os
from typing import Any


from ..common.errors import InputError
from .calling import Runner

# -- isolation: where sensor-module calls run ------------------------------------------------------

#: The ways to run sensor-module calls: on a thread of the handler's process, or in a worker process.
ISOLATIONS = ("thread", "process")
#: The environment variable that chooses among them (the CLI's ``--isolation`` sets the same).
ISOLATION_VARIABLE = "SFXEH_ISOLATION"
#: Chosen from measurement (benchmarks/bench_isolation.py, README "Isolation of sensor modules").
DEFAULT_ISOLATION = "thread"

_isolation: str | None = None


def set_isolation(isolation: str | None) -> None:
    """Choose how handlers built from now on run sensor-module calls (None: from the environment)."""
    global _isolation
    if isolation is not None and isolation not in ISOLATIONS:
        raise InputError(f"isolation {isolation!r} is not one of {', '.join(ISOLATIONS)}")
    _isolation = isolation


def isolation() -> str:
    """The isolation in force: :func:`set_isolation`'s, else ``$SFXEH_ISOLATION``'s, else the default."""
    if _isolation is not None:
        return _isolation
    chosen = os.environ.get(ISOLATION_VARIABLE, "").strip() or DEFAULT_ISOLATION
    if chosen not in ISOLATIONS:
        raise InputError(f"environment variable {ISOLATION_VARIABLE}={chosen!r} is not one of "
                         f"{', '.join(ISOLATIONS)}")
    return chosen


def new_runner(isolation_: str | None = None) -> Any:
    """A runner for sensor-module calls: a :class:`Runner` (thread) or a
    :class:`sfxeh.sensing.worker.ProcessRunner`, as ``isolation_`` or :func:`isolation` says."""
    chosen = isolation_ or isolation()
    if chosen == "process":
        from .worker import ProcessRunner

        return ProcessRunner()
    if chosen != "thread":
        raise InputError(f"isolation {chosen!r} is not one of {', '.join(ISOLATIONS)}")
    return Runner()

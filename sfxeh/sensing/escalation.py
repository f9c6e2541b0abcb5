"""Escalation (``isolation: auto``): thread isolation until a sensor module misbehaves once, then
process isolation for the rest of the run.

A run pays a worker process's hand-off on every call only once a module has shown it needs one.
A module *misbehaves* when a call

- overruns its budget (under thread isolation the abandoned call keeps running, and may hold
  the GIL),
- leaves a thread of its own running after it returned (it competes with every later call, and a
  non-daemon one delays the command's exit), or
- calls ``os._exit`` (which would end the whole command: on a module-call thread of this
  process it is made an ``error`` outcome instead, see :func:`_guarded_exit`).

The first misbehaviour is contained as thread isolation contains it; from then on every
:class:`EscalatingRunner` of the process (every handler's, the perceptual process's) hands its
calls to worker processes (:class:`sfxeh.sensing.worker.ProcessRunner`), and the switch is
logged once with the module and what it did.  The choice and its measurements:
docs/reference/security.md, "Why auto is the default".
"""

from __future__ import annotations

import logging
import os
import threading
import time
from typing import Any, Callable, Sequence

from .calling import Call, Runner, _local, _name_of
from .contract import Finding, SensorQuery

_log = logging.getLogger(__name__)


class ModuleExit(BaseException):
    """A sensor-module function called ``os._exit`` on a module-call thread of the handler."""

    def __init__(self, status: int) -> None:
        super().__init__(f"os._exit({status}) called by a sensor-module function: the command "
                         "goes on, and the rest of the run isolates sensor modules in worker "
                         "processes")
        self.status = status


class Escalation:
    """Whether (and why) this process's sensor-module calls moved to worker processes."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.reason: str | None = None

    def escalate(self, reason: str) -> None:
        with self._lock:
            if self.reason is not None:
                return
            self.reason = reason
        _log.warning("%s: the rest of this run runs sensor-module calls in worker processes "
                     "(isolation auto)", reason)

    def reset(self) -> None:
        """Back to thread isolation (for tests and benchmarks)."""
        with self._lock:
            self.reason = None


escalation = Escalation()

_real_exit = os._exit
_guard_lock = threading.Lock()
_guarded_pid: int | None = None


def _guarded_exit(status: int) -> None:
    """``os._exit`` while escalation is armed: on a module-call thread of the process that armed
    it, :class:`ModuleExit` (an ``error`` outcome of that call); anywhere else (a forked child,
    sfxeh's own threads) the real exit."""
    if os.getpid() == _guarded_pid and getattr(_local, "module_call", False):
        escalation.escalate(f"a sensor-module function called os._exit({status})")
        raise ModuleExit(status)
    _real_exit(status)


def _arm() -> None:
    """Put :func:`_guarded_exit` in ``os._exit``'s place, once per process."""
    global _guarded_pid
    with _guard_lock:
        if _guarded_pid != os.getpid():
            _guarded_pid = os.getpid()
            os._exit = _guarded_exit  # type: ignore[assignment]


def _threads() -> set[int]:
    return {t.ident for t in threading.enumerate() if t.ident is not None}


def _stray(before: set[int]) -> list[threading.Thread]:
    """Threads started since ``before`` that are not sfxeh's own and still run."""
    return [t for t in threading.enumerate()
            if t.ident not in before and t.is_alive() and not t.name.startswith("sfxeh-")]


class EscalatingRunner:
    """A runner that is a thread :class:`~sfxeh.sensing.calling.Runner` until the process's
    :data:`escalation`, then a worker-process runner (made when first needed)."""

    isolation = "auto"

    def __init__(self) -> None:
        _arm()
        self._thread = Runner()
        self._process: Any = None
        self._lock = threading.Lock()

    def _runner(self) -> Any:
        if escalation.reason is None:
            return self._thread
        with self._lock:
            if self._process is None:
                from .worker import ProcessRunner

                self._process = ProcessRunner()
            return self._process

    @property
    def escalated(self) -> bool:
        return escalation.reason is not None

    def warm(self) -> None:
        self._runner().warm()

    def close(self) -> None:
        self._thread.close()
        if self._process is not None:
            self._process.close()

    def run(self, function: Callable[[SensorQuery], Any], query: SensorQuery,
            budget: float | None, expected: type = Finding) -> tuple[Any, bool]:
        runner = self._runner()
        if runner is not self._thread:
            return runner.run(function, query, budget, expected)  # type: ignore[no-any-return]
        before = _threads()
        result, timed_out = runner.run(function, query, budget, expected)
        self._watch([function], [timed_out], before)
        return result, timed_out

    def run_many(self, calls: Sequence[Call], deadline: float | None = None,
                 elapsed: list[float] | None = None) -> list[tuple[Any, bool]]:
        """The calls on the thread while no module misbehaved; a call abandoned at its budget
        escalates, and the calls after it go to worker processes, as :meth:`run` one by one
        would send them."""
        runner = self._runner()
        if runner is not self._thread:
            return runner.run_many(calls, deadline, elapsed)  # type: ignore[no-any-return]
        before = _threads()
        out = runner.run_many(calls, deadline, elapsed, stop_at_overrun=True)
        self._watch([c[0] for c in calls], [timed_out for _, timed_out in out], before)
        rest = calls[len(out):]
        if rest and out and out[-1][1] and (deadline is None or time.monotonic() < deadline):
            out += self.run_many(rest, deadline, elapsed)
        return out

    @staticmethod
    def _watch(functions: Sequence[Callable[..., Any]], timed_out: Sequence[bool],
               before: set[int]) -> None:
        """Escalate on an overrun or a thread a call left running."""
        for function, overran in zip(functions, timed_out):
            if overran:
                escalation.escalate(f"sensor-module function {_name_of(function)} overran its "
                                    "budget")
                return
        stray = _stray(before)
        if stray:
            names = ", ".join(_name_of(f) for f in functions)
            escalation.escalate(f"sensor-module function {names} left a thread running "
                                f"({stray[0].name})")


__all__ = ["Escalation", "EscalatingRunner", "ModuleExit", "escalation"]

"""Calling sensor-module functions within their budgets (the thread runner).

Whatever a function raises, ``BaseException`` included, is an ``error`` outcome; its prints go to
stderr and a working directory it changes is set back; and budgets are enforced from outside the
call: a call that overruns is abandoned, its result discarded.
"""

from __future__ import annotations

import logging
import os
import queue
import sys
import threading
import time
from typing import Any, Callable, Sequence


from .checking import InvalidResult, checked, describe
from .contract import Finding, SensorQuery
from .loading import MODULE_PREFIX

_log = logging.getLogger(__name__)

# -- calling a function --------------------------------------------------------------------------

_local = threading.local()


class _ModuleStdout:
    """Stands in for ``sys.stdout``: what a sensor-module call prints on its test thread goes to
    stderr, everything else to the stream it replaced, so ``sfxeh run --json`` stays JSON."""

    def __init__(self, wrapped: Any) -> None:
        self.wrapped = wrapped

    def _target(self) -> Any:
        if getattr(_local, "module_call", False):
            return sys.stderr if not isinstance(sys.stderr, _ModuleStdout) else self.wrapped
        return self.wrapped

    def write(self, text: str) -> int:
        return self._target().write(text)

    def flush(self) -> None:
        self._target().flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._target(), name)


def guard_stdout() -> None:
    """Put :class:`_ModuleStdout` in front of ``sys.stdout`` unless it already is."""
    current = sys.stdout
    if current is not None and not isinstance(current, _ModuleStdout):
        sys.stdout = _ModuleStdout(current)  # type: ignore[assignment]


def call(function: Callable[[SensorQuery], Any], query: SensorQuery,
         expected: type = Finding, interrupts: bool = False) -> Any:
    """Run a sensor-module function; anything it does wrong becomes an ``error`` finding.

    ``expected`` is what the function must return (a Finding for tests, an Extraction for
    feature extractors); what it returns is :func:`checked`.  ``interrupts``: the call runs on a
    thread or in a process of its own, where a ``KeyboardInterrupt`` or any other
    ``BaseException`` can only be the function's own doing (Python delivers the user's Ctrl-C to
    the main thread), so it is an ``error`` outcome too; on the caller's own thread it passes.
    """
    caught: tuple[type[BaseException], ...] = (
        (BaseException,) if interrupts else (Exception, SystemExit))
    try:
        result = function(query)
    except caught as exc:  # a sensor module must never crash the handler
        return Finding("error", reason=describe(exc))
    try:
        return checked(result, expected)
    except InvalidResult as exc:
        return Finding("error", reason=str(exc))
    except Exception as exc:  # a hostile attribute or __eq__ on what it returned
        return Finding("error", reason=f"its result cannot be read: {describe(exc)}")


#: One sensor-module call for :meth:`Runner.run_many`: (function, query, budget, expected).
Call = tuple[Callable[[SensorQuery], Any], SensorQuery, "float | None", type]


class _Batch:
    """Calls handed to a runner's thread in one hand-off, and how far it got with them.

    The thread appends ``(result, ended)`` to ``done`` after each call (``ended``: its monotonic
    clock), sets ``reply`` when it has finished them all, and runs no further call once the
    caller has set ``abandoned`` (it gave up on a call that overran) or once ``deadline`` (a
    monotonic time) has passed when the next call would start (then ``cut`` is set)."""

    __slots__ = ("calls", "done", "reply", "abandoned", "lock", "deadline", "cut")

    def __init__(self, calls: list[tuple[Callable[[SensorQuery], Any], SensorQuery, type]],
                 deadline: float | None = None) -> None:
        self.calls = calls
        self.done: list[tuple[Any, float]] = []
        self.reply: queue.SimpleQueue[None] = queue.SimpleQueue()
        self.abandoned = False
        self.lock = threading.Lock()  # the thread's "done, next" against the caller's "give up"
        self.deadline = deadline
        self.cut = False


class Runner:
    """Runs sensor-module functions off the handler's thread so a budget can be enforced
    (``isolation: thread``).

    A daemon thread takes jobs from a queue.  A function that overruns is abandoned (Python threads
    cannot be killed) together with its thread, and a fresh thread takes the next tests, so one
    hung test can neither starve the others nor hang the handler.  Daemon threads are not joined
    at interpreter exit (``concurrent.futures`` workers are), so a hung test cannot hang the
    process's exit either.  What the call prints goes to stderr; a working directory it changes
    is set back after the call.  What this cannot stop (an abandoned test still spinning, a C
    call holding the GIL, ``os._exit``) is what :class:`sfxeh.sensing.worker.ProcessRunner` is for.

    Each hand-off to the thread costs two thread wake-ups (tens of microseconds, milliseconds on
    a loaded core: benchmarks/README.md, "Replay throughput"), so :meth:`run_many` hands several
    calls over at once (a cycle's feature extractors), each still held to its own budget.
    """

    isolation = "thread"

    def warm(self) -> None:
        """Nothing to start ahead: the thread starts with the first call (the process runner
        starts its worker here)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._inbox: queue.SimpleQueue[Any] = self._start()

    @staticmethod
    def _start() -> "queue.SimpleQueue[Any]":
        inbox: queue.SimpleQueue[Any] = queue.SimpleQueue()

        def loop() -> None:
            _local.module_call = True
            while True:
                job = inbox.get()
                if job is None:
                    return
                if type(job) is _Batch:
                    _run_batch(job)
                    del job
                    continue
                function, query, expected, reply = job
                reply.put(call(function, query, expected, interrupts=True))
                del job, function, query, reply

        threading.Thread(target=loop, name="sfxeh-test", daemon=True).start()
        return inbox

    def close(self) -> None:
        """Let the runner's thread end once it is idle."""
        with self._lock:
            self._inbox.put(None)

    def _abandon(self, inbox: "queue.SimpleQueue[Any]") -> None:
        """Leave ``inbox``'s thread to its overrunning call; a fresh thread takes the next."""
        with self._lock:
            if self._inbox is inbox:
                inbox.put(None)  # the stuck thread exits if it ever returns
                self._inbox = self._start()

    def run(self, function: Callable[[SensorQuery], Any], query: SensorQuery,
            budget: float | None, expected: type = Finding) -> tuple[Any, bool]:
        """Run a test within ``budget`` seconds: (finding, timed_out); no budget runs it inline."""
        cwd = _cwd()
        guard_stdout()
        try:
            if budget is None:
                return call(function, query, expected), False
            reply: queue.SimpleQueue[Any] = queue.SimpleQueue()
            with self._lock:
                inbox = self._inbox
            inbox.put((function, query, expected, reply))
            try:
                return reply.get(timeout=max(budget, 0.0)), False
            except queue.Empty:
                self._abandon(inbox)
                return None, True
        finally:
            _restore_cwd(cwd, function)

    def run_many(self, calls: Sequence[Call], deadline: float | None = None,
                 elapsed: list[float] | None = None, stop_at_overrun: bool = False
                 ) -> list[tuple[Any, bool]]:
        """Run several calls, in order, as :meth:`run` would one by one ((result, timed_out)
        each), in one hand-off to the thread.

        Each call is held to its own budget, counted from the end of the call before it (the
        first from the hand-off): one that has not ended when the caller's wait for it runs out
        is abandoned with its thread, which runs none of the calls after it, and a fresh thread
        takes those (as :meth:`run` times out a call whose answer has not come when its wait
        runs out).  The working directory is set back after each call, before the next one
        starts.

        ``deadline`` (a ``time.monotonic()`` time): no call starts once it has passed, and none
        is waited for beyond it (its budget is cut to what is left, as a caller that calls
        :meth:`run` one by one would cut it); the list then ends with the last call that
        started, shorter than ``calls``.  ``elapsed``: each call's seconds are appended to it
        (from the end of the call before it; the first from the hand-off, the last until the
        caller has the thread's reply), so that they add up to the caller's wait, as the times
        of calls one by one do.
        ``stop_at_overrun``: the list ends with the first call abandoned at its budget (the
        caller runs the rest elsewhere: :class:`sfxeh.sensing.escalation.EscalatingRunner`)."""
        out: list[tuple[Any, bool]] = []
        rest = list(calls)
        while rest:
            if deadline is not None and time.monotonic() >= deadline:
                break
            if rest[0][2] is None:  # no budget: inline, as run() does
                function, query, _, expected = rest.pop(0)
                out.append(self._timed(function, query, None, expected, elapsed))
                continue
            size = next((i for i, c in enumerate(rest) if c[2] is None), len(rest))
            if size == 1:
                function, query, budget, expected = rest.pop(0)
                if deadline is not None:
                    budget = min(float(budget), max(deadline - time.monotonic(), 0.0))
                out.append(self._timed(function, query, budget, expected, elapsed))
                if stop_at_overrun and out[-1][1]:
                    break
                continue
            batch, rest = rest[:size], rest[size:]
            finished, cut = self._hand_over(batch, deadline, elapsed)
            out += finished
            if cut or stop_at_overrun and len(finished) < len(batch):
                break
            rest = batch[len(finished):] + rest  # after an overrun: the calls it left
        return out

    def _timed(self, function: Callable[[SensorQuery], Any], query: SensorQuery,
               budget: float | None, expected: type, elapsed: list[float] | None
               ) -> tuple[Any, bool]:
        started = time.perf_counter()
        answer = self.run(function, query, budget, expected)
        if elapsed is not None:
            elapsed.append(time.perf_counter() - started)
        return answer

    def _hand_over(self, batch: Sequence[Call], deadline: float | None = None,
                   elapsed: list[float] | None = None) -> tuple[list[tuple[Any, bool]], bool]:
        """Hand ``batch`` (calls with budgets) to the thread: the outcomes of the calls it ran
        (one that ended after its budget is a timeout, as :meth:`run` would make it), up to and
        including one that had not ended when its budget ran out (abandoned with the thread: the
        ones after it did not run), and whether the deadline kept the thread from starting the
        next one.

        The caller wakes at the end of the call it waits for, or sooner, when a later call could
        start and run out of its (shorter) budget before that: so no call keeps the caller
        waiting longer than its own budget, though the thread tells it of no call's end but the
        last (a batch of quick calls costs two wake-ups in all)."""
        budgets = [max(float(c[2]), 0.0) for c in batch]  # type: ignore[arg-type]
        # shortest[i]: the shortest budget among the calls from i on (inf past the end)
        shortest = [float("inf")] * (len(budgets) + 1)
        for i in range(len(budgets) - 1, -1, -1):
            shortest[i] = min(budgets[i], shortest[i + 1])
        job = _Batch([(function, query, expected) for function, query, _, expected in batch],
                     deadline)
        cwd = _cwd()
        guard_stdout()
        with self._lock:
            inbox = self._inbox
        sent = time.monotonic()
        inbox.put(job)
        overran = None
        try:
            while True:
                ended = len(job.done)
                if ended == len(budgets):
                    break  # all done; the reply is on its way
                began = job.done[ended - 1][1] if ended else sent
                own = began + budgets[ended]
                if deadline is not None:
                    if began >= deadline:  # the thread sees it too and starts no more calls
                        job.reply.get()
                        break
                    own = min(own, deadline)
                now = time.monotonic()
                until = min(own, now + shortest[ended + 1])
                try:
                    job.reply.get(timeout=max(until - now, 0.0))
                    break
                except queue.Empty:
                    with job.lock:
                        if len(job.done) == ended and time.monotonic() >= own:
                            job.abandoned = True
                    if not job.abandoned:
                        continue  # that call ended meanwhile, or a later one may yet overrun
                    overran = ended
                    self._abandon(inbox)
                    break
        except BaseException:  # the user's Ctrl-C while waiting: the thread starts no more
            with job.lock:
                job.abandoned = True
            raise
        finally:
            last = batch[min(len(job.done), len(batch) - 1)][0]
            _restore_cwd(cwd, last)
        returned = time.monotonic()
        done = job.done[:overran] if overran is not None else job.done[:]
        out: list[tuple[Any, bool]] = []
        previous = sent
        for number, (result, end) in enumerate(done):
            limit = previous + budgets[number]
            if deadline is not None:
                limit = min(limit, max(deadline, previous))
            late = end > limit  # it ended, but after its budget: what run() makes a timeout
            out.append((None, True) if late else (result, False))
            if elapsed is not None:  # the last one's until the caller had the reply: the sum
                last = number == len(done) - 1 and overran is None  # is the caller's wait
                elapsed.append((returned if last else end) - previous)
            previous = end
        if overran is not None:
            out.append((None, True))
            if elapsed is not None:
                elapsed.append(time.monotonic() - previous)
        return out, job.cut and overran is None and len(done) < len(batch)


def _run_batch(job: _Batch) -> None:
    """A runner thread's side of :meth:`Runner.run_many`."""
    for function, query, expected in job.calls:
        if job.deadline is not None and time.monotonic() >= job.deadline:
            with job.lock:
                if not job.abandoned:
                    job.cut = True
            break
        cwd = _cwd()
        result = call(function, query, expected, interrupts=True)
        with job.lock:
            if job.abandoned:  # the caller gave up on this call, and the directory is its to set
                return  # back: the calls after it run elsewhere
            _restore_cwd(cwd, function)
            job.done.append((result, time.monotonic()))
    job.reply.put(None)


def _cwd() -> str | None:
    try:
        return os.getcwd()
    except OSError:
        return None


def _restore_cwd(cwd: str | None, function: Callable[..., Any]) -> None:
    """Set the working directory back if a sensor-module call changed it."""
    if cwd is None or _cwd() == cwd:
        return
    try:
        os.chdir(cwd)
    except OSError as exc:
        _log.warning("sensor-module function %s changed the working directory and %s cannot be "
                     "restored: %s", _name_of(function), cwd, exc)
        return
    _log.warning("sensor-module function %s changed the working directory; restored %s",
                 _name_of(function), cwd)


def _name_of(function: Callable[..., Any]) -> str:
    module = getattr(function, "__module__", "?") or "?"
    module = module.rsplit(".", 1)[-1] if module.startswith(MODULE_PREFIX) else module
    return f"{module}:{getattr(function, '__name__', '?')}"

"""Worker processes for sensor-module calls (``isolation: process``).

A :class:`ProcessRunner` sends each call to a worker process of a pool shared by every handler
of the process.  Workers are reused across tests and exceptions; a test that overruns its budget
is killed together with its worker, whatever it is doing (a busy loop, a C call holding the GIL),
and a fresh worker takes the next test.  A worker that dies during a call (``os._exit``, a crash
in C) gives that test an ``error`` outcome with its exit status, and handling goes on.

Workers start from a fork server (``multiprocessing``'s ``forkserver``, where the platform has
it, else ``spawn``): forking the handler's process itself is not safe while it runs threads (a
lock held by another thread at the fork stays locked for ever in the child).  In a worker the
file descriptor 1 points at stderr (a module's prints, from Python or C, never reach the
command's stdout), SIGINT is ignored (the user's Ctrl-C stops the handler, which then ends its
workers; a ``KeyboardInterrupt`` a function raises itself is only its outcome), and the working
directory is set back after each call.  A worker in which a call left threads running is
retired once it has answered, so nothing a module left behind competes with the next test.
Each worker leads a process group of its own, and the whole group is killed with it (and when
the handler's end of its pipe closes): a child process a module forked, which holds the
command's stderr, cannot outlive the worker and keep ``sfxeh ... 2>&1 | wc -l`` waiting.

Frames and scans reach a worker without a copy per test where the platform has POSIX shared
memory: each array of at least :data:`SHARED_MIN_BYTES` is copied once into a
``multiprocessing.shared_memory`` segment, reused by every test and exception that hands the
same array on, and freed when the array is.  The worker maps the segment read-only, so a
function cannot write into what the handler and the other tests see even by setting the array's
write flag.  Smaller arrays (a range scan) travel in the request.  Results come back as JSON,
never as pickles, so nothing a module does in its worker can run code in the handler; the
handler checks them again (:func:`sfxeh.sensing.from_fields`).
"""

from __future__ import annotations

import atexit
import importlib
import json
import logging
import mmap
import multiprocessing
import os
import signal
import sys
import threading
import time
import types
import weakref
from multiprocessing.connection import Connection
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .calling import Call, call
from .checking import RESULTS, InvalidResult, fields_of, describe, from_fields
from .contract import Finding, History, SensorQuery
from .loading import MODULE_PREFIX, UnresolvedReference, load_module, module_stamp

try:  # POSIX shared memory opened read-only in the worker
    import _posixshmem
    from multiprocessing import shared_memory
except ImportError:  # pragma: no cover - Windows: arrays travel in the request
    _posixshmem = None

_log = logging.getLogger(__name__)

#: Arrays at least this large go through shared memory; smaller ones are pickled into the request.
SHARED_MIN_BYTES = 64 * 1024
#: How long a worker may take to start or to import a module before it is given up (seconds);
#: not part of any test's budget.
START_TIMEOUT = 60.0
#: The longest answer a worker may send (a checked result is far shorter).
MAX_ANSWER_BYTES = 16 * 1024 * 1024
#: Idle workers kept for reuse.
IDLE_WORKERS = 2


def _context() -> Any:
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    if context.get_start_method() == "forkserver":
        context.set_forkserver_preload(["sfxeh.sensing.worker"])
        _start_fork_server()
    return context


def _start_fork_server() -> None:
    """Start the fork server so that it imports this very sfxeh.

    It imports ``sfxeh.sensing.worker`` once for all workers, and Python 3.11's does so with its own
    ``sys.path`` (its working directory first), before it takes the handler's: from another
    folder it would find another installed sfxeh, whose shipped sensor modules are other files.
    The folder holding this sfxeh goes first on its ``PYTHONPATH`` while it starts."""
    from multiprocessing import forkserver

    here = str(Path(__file__).resolve().parents[2])  # the folder holding sfxeh/
    with _main_lock:
        before = os.environ.get("PYTHONPATH")
        os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (here, before) if p)
        try:
            forkserver.ensure_running()
        finally:
            if before is None:
                del os.environ["PYTHONPATH"]
            else:
                os.environ["PYTHONPATH"] = before


def where(queue: Any) -> None:
    """Put where this process's sfxeh is (a check that workers run the handler's own): the
    package's ``__init__.py`` beside this subpackage, found without importing the package."""
    queue.put(str(Path(__file__).resolve().parents[1] / "__init__.py"))


# -- the handler's side -----------------------------------------------------------------------


class _Segments:
    """Shared-memory copies of the arrays handed to workers, one per array while it lives."""

    def __init__(self, released: Callable[[str], None]) -> None:
        # Re-entrant: the release callback of a collected array may run inside the lock.
        self._lock = threading.RLock()
        self._by_id: dict[int, tuple[weakref.ref[np.ndarray], str]] = {}
        self._segments: dict[str, Any] = {}
        self._released = released  # tells the workers to unmap a freed segment

    def descriptor(self, array: np.ndarray) -> Any:
        if _posixshmem is None or array.nbytes < SHARED_MIN_BYTES or array.dtype.hasobject:
            return ("inline", np.ascontiguousarray(array))
        key = id(array)
        with self._lock:
            known = self._by_id.get(key)
            if known is not None and known[0]() is array:
                return ("shared", known[1], array.shape, array.dtype.str)
            try:
                segment = shared_memory.SharedMemory(create=True, size=array.nbytes)
            except OSError as exc:  # /dev/shm full or missing: a copy in the request
                _log.warning("no shared memory for a %d-byte array (%s); it is copied to the "
                             "worker for each test", array.nbytes, exc)
                return ("inline", np.ascontiguousarray(array))
            np.ndarray(array.shape, array.dtype, buffer=segment.buf)[...] = array
            self._segments[segment.name] = segment
            self._by_id[key] = (weakref.ref(array, lambda _, k=key, n=segment.name:
                                            self._release(k, n)), segment.name)
            return ("shared", segment.name, array.shape, array.dtype.str)

    def _release(self, key: int, name: str) -> None:
        with self._lock:
            if self._by_id.get(key, (None, ""))[1] == name:
                del self._by_id[key]
            segment = self._segments.pop(name, None)
        self._released(name)
        if segment is not None:
            segment.close()
            segment.unlink()

    def close(self) -> None:
        with self._lock:
            segments, self._segments = self._segments, {}
            self._by_id.clear()
        for segment in segments.values():
            segment.close()
            segment.unlink()


_main_lock = threading.Lock()


def _start(process: Any) -> None:
    """Start a worker without it running the program's ``__main__`` first: ``spawn`` and
    ``forkserver`` children import the parent's main script or module, which in a script without
    an ``if __name__ == "__main__"`` guard would run the script again in the worker."""
    with _main_lock:
        main = sys.modules.get("__main__")
        sys.modules["__main__"] = types.ModuleType("__main__")  # no __file__, no __spec__
        try:
            process.start()
        finally:
            if main is not None:
                sys.modules["__main__"] = main


def _kill_group(pid: int | None) -> None:
    """SIGKILL to the process group a worker leads (each worker is its own group's leader)."""
    if pid is None or not hasattr(os, "killpg"):
        return
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):  # the group is gone, or never was
        pass


class _Worker:
    def __init__(self, context: Any) -> None:
        mine, theirs = context.Pipe()
        self.process = context.Process(target=_serve, args=(theirs,), name="sfxeh-worker",
                                       daemon=True)
        _start(self.process)
        theirs.close()
        self.conn: Connection = mine
        self.loaded: set[Any] = set()
        self.pending: set[str] = set()  # freed segments this worker is still to unmap
        self.keep = False  # whether the last call left it fit for the next
        try:
            ready = self.conn.poll(START_TIMEOUT) and self.conn.recv_bytes() == b"ready"
        except EOFError:  # it died as it started
            ready = False
        except BaseException:  # the user's Ctrl-C while it starts
            self.kill()
            raise
        if not ready:
            self.kill()
            raise OSError(f"the sensor-module worker process did not start within "
                          f"{START_TIMEOUT:g} s")

    def kill(self) -> None:
        """End the worker and its whole process group: whatever a module started in it (a
        forked child holding the command's stderr) ends with it."""
        _kill_group(self.process.pid)
        if self.process.is_alive():
            self.process.kill()
        self.process.join(5)
        _kill_group(self.process.pid)  # a child forked as the worker died
        self.conn.close()

    def ended(self) -> str:
        """Why the worker's process ended, in words (what it left in its group is ended)."""
        self.process.join(5)
        _kill_group(self.process.pid)
        code = self.process.exitcode
        if code is None:
            return "its worker process stopped answering"
        if code < 0:
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = f"signal {-code}"
            return f"its worker process was killed by {name}"
        return f"its worker process ended with exit code {code}"


class _Pool:
    """The workers of this process, shared by every ProcessRunner."""

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._context: Any = None
        self._idle: list[_Worker] = []
        self._live: weakref.WeakSet[_Worker] = weakref.WeakSet()
        self.segments = _Segments(self._released)
        self.started = 0  # workers started so far (the benchmark and tests read it)

    def _released(self, name: str) -> None:
        with self._lock:
            for worker in self._live:
                worker.pending.add(name)

    def freed(self, worker: _Worker) -> list[str]:
        """The segments ``worker`` is to unmap, taken off its list."""
        with self._lock:
            names, worker.pending = list(worker.pending), set()
        return names

    def take(self) -> _Worker:
        with self._lock:
            while self._idle:
                worker = self._idle.pop()
                if worker.process.is_alive():
                    return worker
                worker.kill()  # died while idle (a thread a module left behind, a signal)
            if self._context is None:
                self._context = _context()
            context = self._context
        worker = _Worker(context)
        with self._lock:
            self.started += 1
            self._live.add(worker)
        return worker

    def give(self, worker: _Worker) -> None:
        with self._lock:
            if len(self._idle) < IDLE_WORKERS:
                self._idle.append(worker)
                return
        worker.kill()

    def close(self) -> None:
        with self._lock:
            idle, self._idle = self._idle, []
        for worker in idle:
            worker.kill()
        self.segments.close()


_pool = _Pool()
atexit.register(_pool.close)


def _plain(value: Any) -> Any:
    """Read-only mappings (a knowledge base's params) as dicts, for the request's pickle."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return tuple(_plain(v) for v in value)
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def _reference(function: Callable[..., Any]) -> tuple[Any, ...]:
    """How a worker finds ``function``: a sensor module's file (with the stamp of its folder's
    modules, so a worker loads it again once it or a sibling changed), or an importable module."""
    module = sys.modules.get(getattr(function, "__module__", "") or "")
    name = getattr(function, "__qualname__", "")
    if module is not None and module.__name__.startswith(MODULE_PREFIX) and module.__file__:
        return ("file", module.__file__, name, module_stamp(module))
    return ("import", getattr(function, "__module__", "") or "", name, None)


class ProcessRunner:
    """Runs sensor-module functions in worker processes (``isolation: process``); the same
    ``run()`` as :class:`sfxeh.sensing.Runner`."""

    isolation = "process"

    def __init__(self) -> None:
        self._pool = _pool
        #: The last call's time in its worker (query rebuilt, function, result checked), in ms.
        self.last_worker_ms = 0.0

    def close(self) -> None:
        """Nothing to do: the workers belong to the process's pool."""

    def warm(self) -> None:
        """Have a worker ready now (the fork server started before it), so that the first
        exception's handling deadline does not pay for starting them: building a handler is not
        timed, handling an exception is.  A worker that cannot start is reported by the first
        call, as before."""
        try:
            worker = self._pool.take()
        except OSError:
            return
        self._pool.give(worker)

    def run(self, function: Callable[[SensorQuery], Any], query: SensorQuery,
            budget: float | None, expected: type = Finding) -> tuple[Any, bool]:
        """Run a test within ``budget`` seconds: (finding, timed_out)."""
        reference = _reference(function)
        try:
            request = ("call", reference, self._query(query), expected.__name__)
        except Exception as exc:  # data that cannot be pickled
            return Finding("error", reason=f"the query cannot be sent to a worker process: "
                                           f"{describe(exc)}"), False
        try:
            worker = self._pool.take()
        except OSError as exc:
            return Finding("error", reason=str(exc)), False
        try:
            return self._call(worker, reference, request, budget, expected)
        except OSError as exc:  # the pipe broke: the worker died as the request went out
            return Finding("error", reason=f"no answer: {worker.ended()} ({exc})"), False
        finally:  # on a timeout, a death, or the user's Ctrl-C while waiting: never reused
            if worker.keep:
                self._pool.give(worker)
            else:
                worker.kill()

    def run_many(self, calls: Sequence[Call], deadline: float | None = None,
                 elapsed: list[float] | None = None) -> list[tuple[Any, bool]]:
        """:meth:`run` for each call in turn (each call is a request to a worker already), with
        :meth:`sfxeh.sensing.Runner.run_many`'s ``deadline`` and ``elapsed``."""
        out: list[tuple[Any, bool]] = []
        for function, query, budget, expected in calls:
            now = time.monotonic()
            if deadline is not None:
                if now >= deadline:
                    break
                if budget is not None:
                    budget = min(float(budget), deadline - now)
            started = time.perf_counter()
            out.append(self.run(function, query, budget, expected))
            if elapsed is not None:
                elapsed.append(time.perf_counter() - started)
        return out

    def _call(self, worker: _Worker, reference: Any, request: tuple[Any, ...],
              budget: float | None, expected: type) -> tuple[Any, bool]:
        worker.keep = False
        if reference not in worker.loaded:
            worker.conn.send(("load", reference, self._pool.freed(worker)))
            answer = self._answer(worker, START_TIMEOUT)
            if answer is None or answer.get("died"):
                return Finding("error", reason=f"loading {reference[2]} in a worker process: "
                                               f"{worker.ended()}"), False
            if answer.get("error"):
                worker.keep = True
                return Finding("error", reason=str(answer["error"])), False
            worker.loaded.add(reference)
        worker.conn.send(request + (self._pool.freed(worker),))
        answer = self._answer(worker, budget)
        if answer is None:
            return None, True  # overran: killed below with its worker
        if answer.get("died"):
            return Finding("error", reason=f"no answer: {worker.ended()} during the call"), False
        worker.keep = not answer.get("retire")
        worker_ms = answer.get("ms")
        self.last_worker_ms = float(worker_ms) if isinstance(worker_ms, (int, float)) else 0.0
        try:
            return from_fields(answer.get("result"), expected), False
        except InvalidResult as exc:
            return Finding("error", reason=str(exc)), False

    @staticmethod
    def _answer(worker: _Worker, timeout: float | None) -> dict[str, Any] | None:
        """The worker's answer; None if it overran ``timeout``; ``{"died": True}`` if it ended."""
        try:
            if not worker.conn.poll(None if timeout is None else max(timeout, 0.0)):
                return None
            raw = worker.conn.recv_bytes(MAX_ANSWER_BYTES)
        except EOFError:
            return {"died": True}
        except OSError:  # longer than any checked result: a module wrote into the pipe
            return {"result": None, "retire": True}
        try:
            data = json.loads(raw)
        except ValueError:  # not what the worker's loop writes: a module wrote into the pipe
            data = None
        return data if isinstance(data, dict) else {"result": data, "retire": True}

    def _query(self, query: SensorQuery) -> dict[str, Any]:
        segments = self._pool.segments
        return {
            "sensors": tuple(query.sensors), "params": _plain(query.params),
            "frames": {s: [segments.descriptor(f) if isinstance(f, np.ndarray) else ("object", f)
                           for f in frames] for s, frames in query.frames.items()},
            "scans": {s: segments.descriptor(a) if isinstance(a, np.ndarray) else ("object", a)
                      for s, a in query.scans.items()},
            "validity": {s: segments.descriptor(a) for s, a in query.validity.items()
                         if isinstance(a, np.ndarray)},
            "history": {s: {"ages": tuple(h.ages),
                            "frames": [segments.descriptor(f) for f in h.frames],
                            "scans": None if h.scans is None else segments.descriptor(h.scans),
                            "validity": None if h.validity is None
                            else segments.descriptor(h.validity),
                            "values": None if h.values is None
                            else segments.descriptor(h.values)}
                        for s, h in query.history.items()},
            "values": {s: segments.descriptor(a) if isinstance(a, np.ndarray) else ("object", a)
                       for s, a in query.values.items()},
            "selftest": dict(query.selftest), "bits": dict(query.bits),
            "types": dict(query.types), "uses": tuple(query.uses),
        }


# -- the worker's side ------------------------------------------------------------------------


def _frozen(value: Any) -> Any:
    if isinstance(value, dict):
        return MappingProxyType({k: _frozen(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value


class _Mapped:
    """The worker's read-only views of shared-memory segments, by name."""

    def __init__(self) -> None:
        self._maps: dict[str, mmap.mmap] = {}

    def array(self, descriptor: Any) -> Any:
        kind = descriptor[0]
        if kind == "object":
            return descriptor[1]
        if kind == "inline":
            array = descriptor[1]
            array.flags.writeable = False
            return array
        _, name, shape, dtype = descriptor
        mapped = self._maps.get(name)
        if mapped is None:
            size = int(np.prod(shape)) * np.dtype(dtype).itemsize
            fd = _posixshmem.shm_open("/" + name, os.O_RDONLY, mode=0o600)
            try:
                mapped = self._maps[name] = mmap.mmap(fd, size, prot=mmap.PROT_READ)
            finally:
                os.close(fd)
        return np.frombuffer(mapped, dtype=dtype, count=int(np.prod(shape))).reshape(shape)

    def forget(self, names: list[str]) -> None:
        for name in names:
            mapped = self._maps.pop(name, None)
            if mapped is not None:
                try:
                    mapped.close()
                except BufferError:  # an array of it still lives (a module kept it): left mapped
                    self._maps[name] = mapped

    def query(self, data: dict[str, Any]) -> SensorQuery:
        return SensorQuery(
            sensors=data["sensors"], params=_frozen(data["params"]),
            frames=MappingProxyType({s: tuple(self.array(d) for d in frames)
                                     for s, frames in data["frames"].items()}),
            scans=MappingProxyType({s: self.array(d) for s, d in data["scans"].items()}),
            validity=MappingProxyType({s: self.array(d) for s, d in data["validity"].items()}),
            history=MappingProxyType({s: self.history(h) for s, h in data["history"].items()}),
            values=MappingProxyType({s: self.array(d) for s, d in data["values"].items()}),
            selftest=MappingProxyType(data["selftest"]), bits=MappingProxyType(data["bits"]),
            types=MappingProxyType(data["types"]), uses=data["uses"])

    def history(self, data: dict[str, Any]) -> History:
        return History(data["ages"], frames=tuple(self.array(d) for d in data["frames"]),
                       scans=None if data["scans"] is None else self.array(data["scans"]),
                       validity=None if data["validity"] is None else self.array(data["validity"]),
                       values=None if data["values"] is None else self.array(data["values"]))


def _function(reference: tuple[Any, ...]) -> Callable[..., Any]:
    how, where, name = reference[:3]
    if how == "file":
        target: Any = load_module(Path(where))
    else:
        if "<locals>" in name or not where:
            raise UnresolvedReference(f"{where}.{name} is not a module-level function, so a "
                                      "worker process cannot find it")
        target = importlib.import_module(where)
    for part in name.split("."):
        target = getattr(target, part)
    return target  # type: ignore[no-any-return]


def _serve(conn: Connection) -> None:
    """A worker's loop: requests in, JSON answers out, until the handler's end of the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(os, "setpgid"):  # its own process group, which ends with it (see _kill_group)
        os.setpgid(0, 0)
    os.dup2(2, 1)  # what a module prints, from Python or C, goes to stderr
    sys.stdout = sys.stderr
    home = os.getcwd()
    threads = threading.active_count()
    mapped = _Mapped()
    functions: dict[Any, Callable[..., Any]] = {}  # loaded on "load", by reference
    conn.send_bytes(b"ready")
    while True:
        try:
            request = conn.recv()
        except (EOFError, OSError):  # the handler is gone: so is everything of this worker
            if hasattr(os, "killpg"):
                os.killpg(0, signal.SIGKILL)  # not joining threads a module left behind
            os._exit(0)
        kind, reference, *rest = request
        mapped.forget(rest[-1])
        answer: dict[str, Any] = {}
        if kind == "load":
            try:
                functions[reference] = _function(reference)
            except BaseException as exc:
                answer["error"] = describe(exc) if not isinstance(exc, UnresolvedReference) \
                    else str(exc)
        else:
            data, expected = rest[0], rest[1]
            function = query = None
            started = time.perf_counter()
            try:
                function = functions.get(reference) or _function(reference)
                query = mapped.query(data)
                result = call(function, query, RESULTS.get(expected, Finding), interrupts=True)
            except BaseException as exc:
                result = Finding("error", reason=describe(exc))
            answer["ms"] = (time.perf_counter() - started) * 1000.0
            answer["result"] = fields_of(result)
            del function, query, result  # the views of shared memory go before it is unmapped
        try:
            if os.getcwd() != home:
                os.chdir(home)
        except OSError:
            os.chdir(home)
        answer["retire"] = threading.active_count() > threads
        try:
            payload = json.dumps(answer, allow_nan=False).encode()
        except (TypeError, ValueError) as exc:  # cannot happen for a checked result
            payload = json.dumps({"result": {"kind": "Finding", "outcome": "error",
                                             "reason": f"unsendable result: {exc}",
                                             "sensors": [], "inconclusive": [],
                                             "evidence": {}}, "retire": True}).encode()
        conn.send_bytes(payload)


__all__ = ["IDLE_WORKERS", "ProcessRunner", "SHARED_MIN_BYTES", "START_TIMEOUT"]

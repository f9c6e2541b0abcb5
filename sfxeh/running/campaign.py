"""A fault-injection campaign: many independent closed-loop cases over one knowledge base.

A campaign is fixed by its :class:`CampaignSpec` (knowledge base, fault model, seed, number of
cases, most simultaneous faults, methods, batch size); case ``i`` is reproducible from
``(seed, i)`` alone, so the cases can run anywhere, in any order.  They go out in batches of
``batch_size`` consecutive indices (every method of a case in the same batch) to one of three
executors: serially in this process, on local worker processes (all cores by default), or on an
existing Dask distributed cluster (``pip install 'sfxeh[cluster]'``).  Each worker process
builds one case runner per (knowledge base, method) and reuses it for every case it is given.

The out folder holds ``campaign.json`` (the spec and a fingerprint of the knowledge base's and
fault model's files) and one results file per finished batch, ``batches/NNNNNN.json``, written
atomically by this process as each batch comes back.  An interrupted campaign (Ctrl-C, a
crash, a lost cluster) is continued with ``resume``: the batches on disk are kept and only the
others run, so nothing done is lost and nothing is counted twice; a resume with other
parameters is refused.  A worker process that dies mid-batch takes the batches it was running
with it: each of them is run again, alone, and one that kills its worker alone is charged an
attempt; after ``retries`` retries it is given up (the campaign goes on without it, reported
incomplete, and a later resume tries it again).

A time budget is wall-clock time: on a loaded machine an injector, an extractor, a test or the
handling deadline can run out and change a case's record.  A case whose record says so (its
``overruns``, which the case runner fills from structure) is run again, at most
``overrun_retries`` times, and the first record without overruns is kept; one that overruns
every time is kept as it is, and the report counts it under ``overruns`` (per kind), so that a
reader knows which numbers depend on the load.

The report is built from the batch files alone (:class:`sfxeh.running.tally.Tally`), so it is the same
whichever executor ran them and in whatever order they finished; only its ``timings`` differ.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import logging
import os
import signal
import time
from collections import deque
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

from ..common.atomic import write_text_atomic
from ..common.errors import InputError, SfxehError
from ..common.files import describe, is_directory
from ..fusion.vocabulary import Method
from .tally import Tally

_log = logging.getLogger(__name__)

#: The case runner a campaign uses unless told otherwise: ``module:Class`` whose instances,
#: built as ``Class(knowledge, faults=..., method=...)``, answer ``run(seed, index) -> dict``.
RUNNER = "sfxeh.running.injection:CaseRunner"
SPEC_FILE = "campaign.json"
BATCHES = "batches"
FORMAT = 1
#: Cases per batch at most, by default: a batch of hallway_door's closed loop takes about a
#: second on one core, so scheduling (milliseconds a batch on Dask) costs under 1 %.
MAX_BATCH = 200
#: Retries of a batch whose worker process died while it ran alone.
RETRIES = 2
#: Runs more of a case whose record says a time budget ran out, before it is kept as it is.
OVERRUN_RETRIES = 2
#: The methods a campaign compares, in the order every report shows them: the paper's first.
METHODS = (Method.PAPER, Method.SFXEH)


class CampaignError(SfxehError):
    """The campaign could not go on (a batch failed outside any case, the cluster is lost)."""


def default_batch_size(cases: int) -> int:
    """About 64 batches or more, at most MAX_BATCH cases each; independent of the executor, so
    that a campaign resumed with other workers keeps its batches."""
    return max(1, min(MAX_BATCH, -(-cases // 64)))


def fingerprint(knowledge: Path, faults: Path | None) -> str:
    """What the cases depend on: every file of the knowledge base folder, the sensor modules
    it can name (its own and the project's: the injectors, extractors and tests) and the fault
    model, by content."""
    from ..sensing import sensor_roots

    digest = hashlib.sha256()
    files = sorted(p for p in knowledge.rglob("*")
                   if p.is_file() and "__pycache__" not in p.parts)
    for path in files:
        digest.update(str(path.relative_to(knowledge)).encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    for root in sensor_roots(knowledge):
        if _inside(root, knowledge):
            continue
        for module in sorted(root.glob("*.py")):
            digest.update(module.name.encode() + b"\0" + hashlib.sha256(module.read_bytes()).digest())
    if faults is not None and not _inside(faults, knowledge):
        digest.update(b"faults\0" + hashlib.sha256(faults.read_bytes()).digest())
    return digest.hexdigest()[:16]


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
        return True
    except ValueError:
        return False


@dataclass(frozen=True)
class Batch:
    number: int
    start: int
    stop: int


@dataclass(frozen=True)
class CampaignSpec:
    """Everything a campaign's results depend on; stored in the out folder's campaign.json."""

    #: The knowledge base: a shipped name as given, or an absolute folder (which every worker
    #: of a cluster must see at the same path).
    knowledge: str
    #: The fault model file (absolute), or None for the knowledge base's faults.yaml.
    faults: str | None
    seed: int
    cases: int
    #: The most simultaneous faults of a case; None: the fault model's ``max_faults``.
    max_faults: int | None
    methods: tuple[str, ...]
    batch_size: int
    fingerprint: str = ""
    runner: str = RUNNER
    #: A threshold sweep, ``KEY=V1,V2,...`` (sfxeh.running.sweep), or None.
    sweep: str | None = None

    def __post_init__(self) -> None:
        if self.cases < 1:
            raise InputError(f"--cases {self.cases}: a campaign needs at least one case")
        if self.max_faults is not None and self.max_faults < 0:
            raise InputError(f"--max-faults {self.max_faults}: give 0 or more")
        if self.batch_size < 1:
            raise InputError(f"--batch-size {self.batch_size}: give 1 or more")
        unknown = [m for m in self.methods if m not in tuple(Method)]
        if unknown or not self.methods:
            raise InputError(f"method {', '.join(unknown) or 'none'}: give paper, sfxeh or both")

    def stored(self) -> dict[str, Any]:
        data = asdict(self)
        data["methods"] = list(self.methods)
        return {"format": FORMAT, **data}

    @classmethod
    def from_stored(cls, data: Mapping[str, Any], where: str) -> "CampaignSpec":
        try:
            fields = {k: data[k] for k in ("knowledge", "faults", "seed", "cases", "max_faults",
                                           "batch_size", "fingerprint", "runner")}
            fields["sweep"] = data.get("sweep")
            return cls(methods=tuple(data["methods"]), **fields)
        except (KeyError, TypeError) as exc:
            raise InputError(f"{where}: not a campaign file of this sfxeh ({exc})") from None

    def batches(self) -> list[Batch]:
        size = self.batch_size
        return [Batch(n, start, min(start + size, self.cases))
                for n, start in enumerate(range(0, self.cases, size))]

    def differences(self, other: "CampaignSpec") -> list[str]:
        mine, theirs = self.stored(), other.stored()
        words = {"fingerprint": "fingerprint of the knowledge base, sensor modules and fault "
                                "model (a file changed)"}
        return [f"{words.get(key, key)} {theirs[key]!r} (now {mine[key]!r})" for key in mine
                if mine[key] != theirs[key]
                and not (key == "runner" and same_runner(mine[key], theirs[key]))]


def same_runner(one: str, other: str) -> bool:
    """Do two ``module:Class`` references name the same class?  A campaign folder written
    before the package's layout names ``sfxeh.injection:CaseRunner``, the same class as
    ``sfxeh.running.injection:CaseRunner`` (``sfxeh.MOVED``)."""
    if one == other:
        return True
    try:
        return _runner_class(one) is _runner_class(other)
    except (ImportError, AttributeError, ValueError):
        return False


# -- the worker's side -------------------------------------------------------------------------

_RUNNERS: dict[tuple[Any, ...], Any] = {}


def _runner_class(reference: str) -> Any:
    import importlib

    module, _, name = reference.partition(":")
    return getattr(importlib.import_module(module), name)


def build_runner(spec: CampaignSpec, method: str) -> Any:
    """A new case runner for ``spec`` and ``method``.

    ``max_faults`` (None: the fault model's own) goes to the runner's class when it takes it,
    else onto the fault model the runner loaded (``runner.model.max_faults``)."""
    from ..knowledge import resolve_knowledge_path

    cls = _runner_class(spec.runner)
    knowledge = str(resolve_knowledge_path(spec.knowledge))  # a shipped name: this install's
    try:
        accepted = inspect.signature(cls).parameters
        takes = "max_faults" in accepted or any(p.kind is p.VAR_KEYWORD
                                                for p in accepted.values())
    except (TypeError, ValueError):  # pragma: no cover - a builtin or C class
        takes = False
    if takes:
        return cls(knowledge, faults=spec.faults, method=method, max_faults=spec.max_faults)
    runner = cls(knowledge, faults=spec.faults, method=method)
    if spec.max_faults is not None:
        model = getattr(runner, "model", None)
        if model is None or not hasattr(model, "max_faults"):
            raise InputError(f"--max-faults: the case runner {spec.runner} cannot be told the "
                             "most simultaneous faults")
        runner.model = replace(model, max_faults=spec.max_faults)
    return runner


def runner_for(spec: CampaignSpec, method: str) -> Any:
    """This process's case runner for (knowledge base, fault model, method): built once."""
    key = (spec.runner, spec.knowledge, spec.faults, spec.max_faults, spec.fingerprint, method)
    runner = _RUNNERS.get(key)
    if runner is None:
        first = not _RUNNERS
        if first:
            _release_malloc_trim()
        runner = build_runner(spec, method)
        if first:  # the sensor modules' functions are this process's, whichever the runner
            warm_up(runner, spec.seed)
        _RUNNERS[key] = runner
    return runner


def _release_malloc_trim() -> None:
    """Undo a ``MALLOC_TRIM_THRESHOLD_`` of the environment in this process (Dask's nanny sets
    it to 64 KiB for its workers): with it glibc hands every freed image buffer back to the
    system and page-faults it in again on the next allocation, which made hallway_door's
    camera injectors five times slower on Dask workers than on local processes, past their
    budgets.  glibc only; elsewhere nothing is done."""
    if "MALLOC_TRIM_THRESHOLD_" not in os.environ:
        return
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        m_trim_threshold, m_mmap_threshold = -1, -3
        libc.mallopt(m_trim_threshold, 256 * 1024 * 1024)
        libc.mallopt(m_mmap_threshold, 32 * 1024 * 1024)
    except (OSError, AttributeError):  # pragma: no cover - not glibc
        _log.debug("MALLOC_TRIM_THRESHOLD_ is set and could not be undone")


#: Cases drawn (not run) at most to find one with each fault of the fault model for warm_up.
WARM_UP_DRAWS = 500


def warm_up(runner: Any, seed: int) -> int:
    """Run, and discard, one case with each fault of the fault model (as far as the first
    WARM_UP_DRAWS cases show them): the first call of an injector, extractor or test in a fresh
    process pays for imports and library start-up (OpenCV's is a tenth of a second), which
    must not overrun that call's budget in a case that counts, or the report would depend on
    which process ran the case first.  The number of cases run."""
    draw = getattr(runner, "case", None)
    if draw is None:
        return 0
    seen: set[str] = set()
    chosen = []
    for index in range(WARM_UP_DRAWS):
        ids = {getattr(f.spec, "id", "") for f in getattr(draw(seed, index), "faults", ())}
        if not ids <= seen or not chosen:
            chosen.append(index)
            seen |= ids
    for index in chosen:
        try:
            runner.run(seed, index)
        except Exception:  # the case itself will say what is wrong when it counts
            _log.debug("warm-up case %d raised", index, exc_info=True)
    return len(chosen)


def run_batch(spec: CampaignSpec, batch: Batch, overrun_retries: int | None = None
              ) -> dict[str, Any]:
    """Run one batch (every method of each case) and return its results file's content.

    A case that raises is recorded with ``error: {kind: "internal", reason}`` and the batch
    goes on; a case that ran out of time is run again up to ``overrun_retries`` times (None:
    OVERRUN_RETRIES); a runner that cannot be built fails the batch (the campaign stops)."""
    retries = OVERRUN_RETRIES if overrun_retries is None else overrun_retries
    started = time.perf_counter()
    runners = {method: runner_for(spec, method) for method in spec.methods}
    records = []
    for index in range(batch.start, batch.stop):
        for method, runner in runners.items():
            record = _run_case(runner, spec.seed, index, method, retries)
            record["method"] = method
            records.append(record)
    return {"format": FORMAT, "fingerprint": spec.fingerprint, "batch": batch.number,
            "start": batch.start, "stop": batch.stop, "records": records,
            "worker": {"pid": os.getpid(), "seconds": round(time.perf_counter() - started, 4)}}


def _overran(record: Mapping[str, Any]) -> bool:
    """Whether a time budget ran out in the case: its record's ``overruns`` (from structure,
    see sfxeh.running.injection.CaseRunner) is not empty."""
    return bool(record.get("overruns"))


def _run_case(runner: Any, seed: int, index: int, method: str,
              retries: int = OVERRUN_RETRIES) -> dict[str, Any]:
    """One case's record.  A case is the same wherever it runs, but a budget is wall-clock
    time: a case in which one ran out on a loaded machine (an injector, an extractor, a test,
    the handling deadline: the record's ``overruns``) is run again (at most ``retries``
    times), so that how busy a worker was does not change the report; one that overruns every
    time is kept with its ``overruns``, which the report counts.  A case that raises is
    recorded with ``error: {kind: "internal", reason}``."""
    for attempt in range(retries + 1):
        try:
            record = dict(runner.run(seed, index))
        except Exception as exc:  # a bug below the runner: recorded, the campaign goes on
            _log.exception("case %d (%s) raised", index, method)
            return {"index": index, "seed": seed, "method": method,
                    "error": {"kind": "internal", "reason": f"{type(exc).__name__}: {exc}"}}
        if not _overran(record):
            break
        _log.info("case %d (%s): time budgets ran out (%s), attempt %d of %d", index, method,
                  ", ".join(sorted(record["overruns"])), attempt + 1, retries + 1)
    return record


def _quiet_worker() -> None:
    """Worker processes leave Ctrl-C to the campaign, which stops them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


# -- the out folder ----------------------------------------------------------------------------


class Store:
    """The out folder: campaign.json and the batch files."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.batches = self.out / BATCHES

    def open(self, spec: CampaignSpec, resume: bool) -> None:
        """Start a new campaign in the out folder, or check that ``resume`` continues the one
        there with the same parameters; InputError (nothing written) otherwise."""
        spec_file = self.out / SPEC_FILE
        if os.path.lexists(self.out) and not is_directory(self.out):
            raise InputError(f"--out {self.out}: it is {describe(self.out)}, not a folder")
        if os.path.isfile(spec_file):
            try:
                stored = CampaignSpec.from_stored(json.loads(spec_file.read_text("utf-8")),
                                                  str(spec_file))
            except (OSError, ValueError) as exc:
                raise InputError(f"{spec_file}: cannot be read as a campaign file: {exc}") from None
            if not resume:
                raise InputError(f"--out {self.out} already holds a campaign ({spec_file}): "
                                 "give --resume to continue it, or another --out")
            changed = spec.differences(stored)
            if changed:
                raise InputError(f"--resume: the campaign in {self.out} was started with other "
                                 f"parameters: {'; '.join(changed)}; resume it with the same "
                                 "ones, or start a new one in another --out")
            return
        if resume:
            raise InputError(f"--resume: {self.out} holds no campaign to resume "
                             f"(no {SPEC_FILE})")
        if is_directory(self.out) and any(self.out.iterdir()):
            raise InputError(f"--out {self.out} is not empty and holds no campaign: give a new "
                             "or empty folder")
        self.batches.mkdir(parents=True, exist_ok=True)
        write_text_atomic(spec_file, json.dumps(spec.stored(), indent=2) + "\n")

    def path(self, number: int) -> Path:
        return self.batches / f"{number:06d}.json"

    def write(self, content: Mapping[str, Any]) -> None:
        from ..common.jsonsafe import finite

        clean, _ = finite(dict(content))
        self.batches.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self.path(int(content["batch"])),
                          json.dumps(clean, allow_nan=False, sort_keys=True) + "\n")

    def read(self, spec: CampaignSpec, batch: Batch) -> dict[str, Any] | None:
        """A finished batch's content, or None when it is not on disk (or not this campaign's:
        then it is run again)."""
        path = self.path(batch.number)
        if not os.path.isfile(path):
            return None
        try:
            content = json.loads(path.read_text("utf-8"))
            complete = (content["fingerprint"] == spec.fingerprint
                        and (content["start"], content["stop"]) == (batch.start, batch.stop)
                        and len(content["records"]) == (batch.stop - batch.start)
                        * len(spec.methods))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            _log.warning("%s is unreadable (%s): the batch runs again", path, exc)
            return None
        if not complete:
            _log.warning("%s is not batch %d of this campaign: it runs again", path, batch.number)
            return None
        return dict(content)


# -- executors ---------------------------------------------------------------------------------


Deliver = Callable[[Batch, Mapping[str, Any]], None]


def _serial(spec: CampaignSpec, batches: Sequence[Batch], deliver: Deliver,
            overrun_retries: int) -> list[Batch]:
    for batch in batches:
        deliver(batch, run_batch(spec, batch, overrun_retries))
    return []


def _terminate(pool: Any) -> None:
    """Stop a process pool now: its running batches are abandoned (they run again on resume)."""
    processes = list(getattr(pool, "_processes", {}).values())  # no public way to kill them
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(5)


def _processes(spec: CampaignSpec, batches: Sequence[Batch], deliver: Deliver, workers: int,
               retries: int, overrun_retries: int) -> list[Batch]:
    """Run on ``workers`` local processes; a batch whose worker died runs again alone (see
    the module).  Returns the batches given up."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    context = multiprocessing.get_context("spawn")

    def new_pool() -> Any:
        return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                   initializer=_quiet_worker)

    pending: deque[Batch] = deque(batches)
    suspects: deque[Batch] = deque()
    attempts: dict[int, int] = {}
    given_up: list[Batch] = []
    inflight: dict[Any, Batch] = {}
    pool = new_pool()
    try:
        while pending or suspects or inflight:
            alone = bool(suspects)
            unsent: Batch | None = None
            try:  # a pool can break between two submissions: then the batch was not sent
                if alone:
                    if not inflight:
                        unsent = suspects.popleft()
                        inflight[pool.submit(run_batch, spec, unsent, overrun_retries)] = unsent
                        unsent = None
                else:
                    while pending and len(inflight) < workers:
                        unsent = pending.popleft()
                        inflight[pool.submit(run_batch, spec, unsent, overrun_retries)] = unsent
                        unsent = None
            except BrokenProcessPool:
                (suspects if alone else pending).appendleft(unsent)  # type: ignore[arg-type]
            broken: list[Batch] = []
            if unsent is None:
                done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                for future in done:
                    batch = inflight.pop(future)
                    try:
                        content = future.result()
                    except BrokenProcessPool:
                        broken.append(batch)
                        continue
                    deliver(batch, content)
                if not broken:
                    continue
            # the pool is unusable: whatever else was in flight died with it or ends now
            for future, batch in list(inflight.items()):
                try:
                    deliver(batch, future.result())
                except BrokenProcessPool:
                    broken.append(batch)
            inflight.clear()
            _terminate(pool)
            pool = new_pool()
            if alone and broken:
                batch = broken[0]
                attempts[batch.number] = attempts.get(batch.number, 0) + 1
                if attempts[batch.number] > retries:
                    _log.error("batch %d: its worker process died %d times: given up",
                               batch.number, attempts[batch.number])
                    given_up.append(batch)
                else:
                    _log.warning("batch %d: its worker process died: retry %d of %d",
                                 batch.number, attempts[batch.number], retries)
                    suspects.appendleft(batch)
            elif broken:
                _log.warning("a worker process died: batches %s run again, one at a time",
                             ", ".join(str(b.number) for b in broken))
                suspects.extend(sorted(broken, key=lambda b: b.number))
    except BaseException:
        _terminate(pool)
        raise
    pool.shutdown(wait=True)
    return given_up


def _distributed(scheduler: str | Any) -> Any:
    """The ``distributed`` module, an optional extra: a clear error naming it when missing."""
    try:
        import distributed
    except ImportError:
        where = f"--scheduler {scheduler}" if isinstance(scheduler, str) else "a Dask client"
        raise InputError(f"{where}: running on a Dask cluster needs the optional extra "
                         "'cluster' (pip install 'sfxeh[cluster]')") from None
    return distributed


def _dask_client(scheduler: str) -> Any:
    Client = _distributed(scheduler).Client
    try:
        return Client(scheduler, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"--scheduler {scheduler}: no Dask scheduler answers there "
                         f"({type(exc).__name__}: {exc})") from None


def _dask(spec: CampaignSpec, batches: Sequence[Batch], deliver: Deliver, scheduler: str | Any,
          retries: int, overrun_retries: int) -> list[Batch]:
    """Run on a Dask distributed cluster (``scheduler`` an address or a ``Client``).  Dask
    itself moves the tasks of a lost worker to the others; a batch that kills workers until
    Dask gives up (KilledWorker) is resubmitted at most ``retries`` times."""
    own = isinstance(scheduler, str)
    distributed = _distributed(scheduler)
    client = _dask_client(scheduler) if own else scheduler

    attempts: dict[int, int] = {}
    given_up: list[Batch] = []
    tag = f"{spec.fingerprint}-{spec.seed}-{time.time_ns()}"

    def submit(batch: Batch) -> Any:
        key = f"sfxeh-batch-{tag}-{batch.number}-{attempts.get(batch.number, 0)}"
        future = client.submit(run_batch, spec, batch, overrun_retries, key=key, pure=False, retries=0)
        future.batch = batch
        return future

    futures = [submit(b) for b in batches]
    queue = distributed.as_completed(futures)
    try:
        for future in queue:
            batch = future.batch
            try:
                content = future.result()
            except Exception as exc:
                if not isinstance(exc, distributed.KilledWorker):
                    raise CampaignError(f"batch {batch.number} failed on the cluster: "
                                        f"{type(exc).__name__}: {exc}") from exc
                attempts[batch.number] = attempts.get(batch.number, 0) + 1
                if attempts[batch.number] > retries:
                    given_up.append(batch)
                else:
                    queue.add(submit(batch))
                continue
            deliver(batch, content)
            future.release()
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        if own:
            client.close()
    return given_up


# -- the campaign ------------------------------------------------------------------------------


@dataclass
class Outcome:
    """What a run of a campaign did: the report's data and how it ran."""

    report: dict[str, Any]
    given_up: list[int] = field(default_factory=list)
    ran: int = 0
    reused: int = 0


Progress = Callable[[int, int], None]


@dataclass
class Campaign:
    """One campaign in its out folder (see the module)."""

    spec: CampaignSpec
    out: Path
    #: "serial", "processes" or "dask".
    executor: str = "processes"
    workers: int = 0
    scheduler: Any = None
    retries: int = RETRIES
    #: Runs more of a case in which a time budget ran out (see the module).
    overrun_retries: int = OVERRUN_RETRIES
    _store: Store = field(init=False)

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        self._store = Store(self.out)
        if self.workers <= 0:
            self.workers = os.cpu_count() or 1

    def check(self) -> None:
        """Build a case runner of each method here: a fault model or knowledge base that
        cannot be used stops the campaign before anything runs."""
        for method in self.spec.methods:
            build_runner(self.spec, method)

    def run(self, resume: bool = False, progress: Progress | None = None) -> Outcome:
        """Run the batches not yet on disk and return the report of all of them."""
        self._store.open(self.spec, resume)
        batches = self.spec.batches()
        total = self.spec.cases
        done_cases = 0
        todo = []
        for batch in batches:
            if self._store.read(self.spec, batch) is None:
                todo.append(batch)
            else:
                done_cases += batch.stop - batch.start
        reused = done_cases
        if progress:
            progress(done_cases, total)
        started = time.perf_counter()

        def deliver(batch: Batch, content: Mapping[str, Any]) -> None:
            nonlocal done_cases
            self._store.write(content)
            done_cases += batch.stop - batch.start
            if progress:
                progress(done_cases, total)

        if self.executor == "serial":
            given_up = _serial(self.spec, todo, deliver, self.overrun_retries)
        elif self.executor == "processes":
            given_up = _processes(self.spec, todo, deliver, self.workers, self.retries,
                                  self.overrun_retries)
        elif self.executor == "dask":
            given_up = _dask(self.spec, todo, deliver, self.scheduler, self.retries,
                             self.overrun_retries)
        else:
            raise ValueError(f"unknown executor {self.executor!r}")
        seconds = time.perf_counter() - started
        report = self.report()
        ran = total - reused - sum(b.stop - b.start for b in given_up)
        report["timings"]["run"] = {
            "executor": self.executor, "workers": self.workers if self.executor == "processes"
            else None, "seconds": round(seconds, 3), "cases_run": ran,
            "cases_per_second": round(ran / seconds, 3) if seconds > 0 and ran else None}
        return Outcome(report, [b.number for b in given_up], ran, reused)

    def tally(self) -> tuple[Tally, list[int]]:
        """The tally of the batches on disk, and the numbers of those missing."""
        tally = Tally()
        missing = []
        worker_seconds = 0.0
        for batch in self.spec.batches():
            content = self._store.read(self.spec, batch)
            if content is None:
                missing.append(batch.number)
                continue
            tally.add_batch(content["records"])
            worker_seconds += float((content.get("worker") or {}).get("seconds") or 0.0)
        tally.worker_seconds = worker_seconds  # type: ignore[attr-defined]
        return tally, missing

    def report(self) -> dict[str, Any]:
        tally, missing = self.tally()
        stored = self.spec.stored()
        stored.pop("runner")
        data: dict[str, Any] = {
            "campaign": stored,
            "complete": not missing,
            "batches": {"total": len(self.spec.batches()), "missing": missing},
        }
        data.update(tally.report())
        data["timings"]["batches_seconds"] = round(tally.worker_seconds, 3)  # type: ignore[attr-defined]
        return data


def spec_for(knowledge: str, faults: str | None = None, *, seed: int = 0, cases: int = 1000,
             max_faults: int | None = None, methods: Iterable[str] = METHODS,
             batch_size: int | None = None, runner: str = RUNNER,
             sweep: str | None = None) -> CampaignSpec:
    """The spec of a campaign over ``knowledge`` (a shipped name or a folder): the folder and
    fault model checked and fingerprinted."""
    from ..knowledge import knowledge_folder_problem, resolve_knowledge_path

    path = resolve_knowledge_path(knowledge)
    problem = knowledge_folder_problem(knowledge, path)
    if problem is not None:
        raise InputError(problem)
    shipped = "/" not in knowledge and "\\" not in knowledge and not os.path.isdir(knowledge)
    faults_path = None
    if faults is not None:
        faults_path = Path(faults)
        if not os.path.isfile(faults_path):
            raise InputError(f"--faults {faults}: it is {describe(faults_path)}, not a fault "
                             "model file")
        faults_path = faults_path.resolve()
    return CampaignSpec(
        knowledge=knowledge if shipped else str(path.resolve()),
        faults=str(faults_path) if faults_path else None, seed=seed, cases=cases,
        max_faults=max_faults, methods=tuple(sorted(set(methods))),
        batch_size=batch_size or default_batch_size(cases),
        fingerprint=fingerprint(path.resolve(), faults_path), runner=runner,
        sweep=_sweep_text(sweep, path.resolve()))


def _sweep_text(text: str | None, root: Path) -> str | None:
    """The sweep normalised (``KEY=V1,V2``), its key checked against the knowledge base."""
    if text is None:
        return None
    from . import sweep

    parsed = sweep.parse(text)
    sweep.current(root, parsed.key)
    return parsed.text


def with_knowledge(spec: CampaignSpec, knowledge: Path) -> CampaignSpec:
    """The same campaign over another knowledge-base folder (a sweep's variant)."""
    faults = Path(spec.faults) if spec.faults else None
    return replace(spec, knowledge=str(knowledge.resolve()),
                   fingerprint=fingerprint(knowledge.resolve(), faults))


SWEEP_FOLDER = "sweep"


def _sweep_point(report: Mapping[str, Any], value: str) -> dict[str, Any]:
    return {"value": value, "complete": report["complete"], "methods": {
        m: {key: section[key] for key in ("exact", "controls", "missed", "spurious")}
        for m, section in report["methods"].items()}}


def execute(spec: CampaignSpec, out: Path, *, executor: str = "processes", workers: int = 0,
            scheduler: str | None = None, retries: int = RETRIES, resume: bool = False,
            progress: Progress | None = None, overrun_retries: int = OVERRUN_RETRIES
            ) -> Outcome:
    """Run a campaign (and its sweep, if the spec has one) in ``out`` and write the report
    files there: report.json, report.md, confusion.png, accuracy.png (and sweep.png)."""
    from . import sweep as sweeping

    out = Path(out)
    plan: list[tuple[CampaignSpec, Path, str | None]] = [(spec, out, None)]
    if spec.sweep:
        from ..knowledge import resolve_knowledge_path

        swept = sweeping.parse(spec.sweep)
        root = resolve_knowledge_path(spec.knowledge).resolve()
        sweeping.current(root, swept.key)  # the key exists before anything runs
        faults = spec.faults
        if faults is None and (root / "faults.yaml").is_file():
            faults = str(root / "faults.yaml")
        for n, value in enumerate(swept.values):
            folder = out / SWEEP_FOLDER / f"{n:02d}_{value}"
            plan.append((replace(spec, faults=faults, sweep=None), folder, value))
    main = Campaign(spec, out, executor, workers, None, retries, overrun_retries)
    main.check()
    if spec.sweep:  # every variant valid before anything is written
        import tempfile

        with tempfile.TemporaryDirectory() as trial:
            for value in swept.values:
                sweeping.variant(root, swept, value, Path(trial) / value)
    main._store.open(spec, resume)  # refuse a bad --out or --resume before any work
    if executor == "dask":
        client = _dask_client(scheduler) if isinstance(scheduler, str) else scheduler
    else:
        client = None
    total = spec.cases * len(plan)
    outcomes: list[Outcome] = []
    try:
        for number, (sub, folder, value) in enumerate(plan):
            if value is not None:
                knowledge = sweeping.variant(
                    resolve_knowledge_path(spec.knowledge).resolve(), swept, value,
                    out / SWEEP_FOLDER / "knowledge" / folder.name)
                sub = with_knowledge(sub, knowledge)
            campaign = Campaign(sub, folder, executor, workers, client, retries, overrun_retries)
            campaign.check()
            offset = number * spec.cases
            step = (lambda done, _, offset=offset: progress(offset + done, total)) \
                if progress else None
            # the main campaign's folder is open already; a sweep value's is resumed when an
            # earlier run got to it
            outcomes.append(campaign.run(resume=folder == out or (folder / SPEC_FILE).is_file(),
                                         progress=step))
    finally:
        if client is not None and isinstance(scheduler, str):
            client.close()
    outcome = outcomes[0]
    report = outcome.report
    if spec.sweep:
        now = sweeping.current(resolve_knowledge_path(spec.knowledge).resolve(), swept.key)
        points = [_sweep_point(o.report, value)
                  for o, (_, _, value) in zip(outcomes[1:], plan[1:])]
        if all(float(p["value"]) != float(now) for p in points):  # the main campaign's value
            points.append({**_sweep_point(report, now), "current": True})
        points.sort(key=lambda p: float(p["value"]))
        report["sweep"] = {"key": swept.key, "current": now, "values": points}
        report["complete"] = all(o.report["complete"] for o in outcomes)
    write_report(out, report)
    return outcome


def write_report(out: Path, report: Mapping[str, Any]) -> list[Path]:
    """The report files of a campaign, each written atomically; the paths."""
    from ..render import scorecard
    from ..common.jsonsafe import finite

    clean, _ = finite(dict(report))
    written = [
        write_text_atomic(out / "report.json",
                          json.dumps(clean, indent=2, sort_keys=True, allow_nan=False) + "\n"),
        write_text_atomic(out / "report.md", scorecard.markdown(clean) + "\n")]
    from ..common.atomic import write_atomic

    written.append(write_atomic(out / "confusion.png", scorecard.confusion_picture(clean)))
    written.append(write_atomic(out / "accuracy.png", scorecard.accuracy_picture(clean)))
    if clean.get("sweep"):
        written.append(write_atomic(out / "sweep.png", scorecard.sweep_picture(clean["sweep"])))
    return written


def records(out: Path) -> Iterator[dict[str, Any]]:
    """Every case record of a campaign's out folder, batch by batch (for a user's own
    analysis)."""
    for path in sorted((Path(out) / BATCHES).glob("*.json")):
        yield from json.loads(path.read_text("utf-8"))["records"]


__all__ = ["Batch", "Campaign", "CampaignError", "CampaignSpec", "Outcome", "RUNNER",
           "Store", "build_runner", "default_batch_size", "execute", "records", "run_batch",
           "runner_for", "spec_for", "with_knowledge", "write_report"]

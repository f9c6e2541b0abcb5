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
import itertools
import json
import logging
import os
import signal
import time
from collections import deque
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping

from ..common.allocator import keep_freed_memory
from ..common.atomic import write_text_atomic
from ..common.errors import InputError, PathError, SfxehError, Terminated
from ..common.files import describe, is_directory, owned_path, read_input
from ..fusion.vocabulary import Method
from .tally import Tally

_log = logging.getLogger(__name__)

#: The case runner a campaign uses unless told otherwise: ``module:Class`` whose instances,
#: built as ``Class(knowledge, faults=..., method=...)``, answer ``run(seed, index) -> dict``.
RUNNER = "sfxeh.running.injection:CaseRunner"
SPEC_FILE = "campaign.json"
BATCHES = "batches"
#: The report files written into the out folder.
REPORT_FILES = ("report.json", "report.md", "confusion.png", "accuracy.png", "sweep.png")
SWEEP_FOLDER = "sweep"
FORMAT = 1
#: Cases per batch at most, by default: a batch of hallway_door's closed loop takes about a
#: second on one core, so scheduling (milliseconds a batch on Dask) costs under 1 %.
MAX_BATCH = 200
#: Batches submitted to a Dask cluster and not yet back, at most.
DASK_IN_FLIGHT = 1000
#: Retries of a batch whose worker process died while it ran alone.
RETRIES = 2
#: Runs more of a case whose record says a time budget ran out, before it is kept as it is.
OVERRUN_RETRIES = 2
#: The methods a campaign compares, in the order every report shows them: the paper's first.
METHODS = (Method.PAPER.value, Method.SFXEH.value)
#: The most cases a campaign may have: at a hundred cases a second, four months of one core.
MAX_CASES = 10**9
#: The largest campaign.json read (a spec is a few hundred bytes).
MAX_SPEC_BYTES = 1 << 20
#: What a batch file may hold per record, at most (a record is about 2 KB), above 1 MiB.
RECORD_BYTES = 256 * 1024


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
        if self.cases > MAX_CASES:
            raise InputError(f"--cases {self.cases}: a campaign has at most {MAX_CASES:,} cases "
                             "(run several with other --seed values)")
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
            numbers = ("seed", "cases", "batch_size")
            if any(isinstance(fields[k], bool) or not isinstance(fields[k], int) for k in numbers) \
                    or not isinstance(data["methods"], list):
                raise TypeError("seed, cases and batch_size must be integers, methods a list")
            return cls(methods=tuple(map(str, data["methods"])), **fields)
        except (KeyError, TypeError, AttributeError) as exc:
            raise InputError(f"{where}: not a campaign file of this sfxeh ({exc})") from None

    def batches(self) -> Iterator[Batch]:
        """The batches in order, one at a time (a campaign may have millions)."""
        size = self.batch_size
        for n, start in enumerate(range(0, self.cases, size)):
            yield Batch(n, start, min(start + size, self.cases))

    def batch_count(self) -> int:
        return -(-self.cases // self.batch_size)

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
        if first:  # serial, local worker or Dask worker: the same allocator for every case
            keep_freed_memory()
        runner = build_runner(spec, method)
        if first:  # the sensor modules' functions are this process's, whichever the runner
            warm_up(runner, spec.seed)
        _RUNNERS[key] = runner
    return runner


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
    cpu = time.process_time()  # after a new worker's runners are built and warmed up
    records = []
    for index in range(batch.start, batch.stop):
        for method, runner in runners.items():
            record = _run_case(runner, spec.seed, index, method, retries)
            record["method"] = method
            records.append(record)
    return {"format": FORMAT, "fingerprint": spec.fingerprint, "seed": spec.seed,
            "batch": batch.number, "start": batch.start, "stop": batch.stop, "records": records,
            "worker": {"pid": os.getpid(), "seconds": round(time.perf_counter() - started, 4),
                       # this process's CPU time in the cases (all its threads): what a
                       # loaded machine disturbs less than the wall clock
                       "cpu_seconds": round(time.process_time() - cpu, 4)}}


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


#: Seconds between a worker's looks at whether its campaign is still there.
ORPHAN_CHECK = 0.5


def _quiet_worker(parent: int | None = None) -> None:
    """Worker processes leave Ctrl-C to the campaign, which stops them, and end by themselves
    once the campaign's process is gone (SIGKILL leaves it no chance to stop them): a thread
    looks every ORPHAN_CHECK seconds whether the worker's parent is still the campaign.  Each
    computes on one thread (:func:`_one_thread_per_library`)."""
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _one_thread_per_library()
    owner = os.getppid() if parent is None else parent

    def watch() -> None:
        while os.getppid() == owner:
            time.sleep(ORPHAN_CHECK)
        os._exit(1)

    threading.Thread(target=watch, name="sfxeh-orphan-watch", daemon=True).start()


class _TerminateAsInterrupt:
    """SIGTERM raises :class:`Terminated` in the main thread while the campaign runs, so its
    workers are stopped and the batches done kept, as on Ctrl-C (elsewhere: nothing)."""

    def __enter__(self) -> "_TerminateAsInterrupt":
        import threading

        self._before: Any = None
        if threading.current_thread() is threading.main_thread():
            self._before = signal.signal(signal.SIGTERM, self._raise)
        return self

    @staticmethod
    def _raise(number: int, frame: Any) -> None:
        raise Terminated()

    def __exit__(self, *exc: Any) -> None:
        if self._before is not None:
            signal.signal(signal.SIGTERM, self._before)


#: Local worker processes per core, at most (more only add memory and wall-clock overruns).
WORKERS_PER_CORE = 2


def worker_count(requested: int, batches: int) -> int:
    """The worker processes a campaign starts: ``requested`` (0: one per core), at most one
    per batch and WORKERS_PER_CORE per core, with a warning when that is fewer."""
    cores = os.cpu_count() or 1
    wanted = requested if requested > 0 else cores
    count = max(1, min(wanted, batches, WORKERS_PER_CORE * cores))
    if requested > count:
        _log.warning("--workers %d: %d worker processes (%s)", requested, count,
                     f"{batches} batches" if count == batches else
                     f"at most {WORKERS_PER_CORE} per core on {cores} cores")
    return count


def _one_thread_per_library() -> None:
    """A worker process is one of as many as the machine has cores (or one of a cluster's, a
    thread slot each): OpenCV's own pool of a thread per core (its pthreads backend, which
    Dask's ``OMP_NUM_THREADS=1`` does not reach) would have every worker's image operations
    compete with the other workers for the same cores, for more CPU time per case and no gain
    (benchmarks/README.md, "Campaign scaling").  So a worker's OpenCV computes on its own
    thread; the serial executor, which has the machine to itself, keeps OpenCV's default."""
    try:
        import cv2
    except ImportError:  # no OpenCV: no pool to size
        return
    cv2.setNumThreads(1)


def batch_text(content: Mapping[str, Any]) -> str:
    """A batch's results file: strict JSON (non-finite numbers as null), keys sorted, with the
    digest of its content (:func:`batch_digest`) that proves it when it is read."""
    from ..common.jsonsafe import finite

    clean, _ = finite(dict(content))
    clean["digest"] = batch_digest(clean)
    return json.dumps(clean, allow_nan=False, sort_keys=True) + "\n"


def run_batch_text(spec: CampaignSpec, batch: Batch, overrun_retries: int | None = None
                   ) -> str:
    """:func:`run_batch` as its results file's text, made where the batch ran: a worker sends
    the campaign process a string to write, not records for it to unpickle, clean and encode
    (which made it the bottleneck of a campaign of many workers: benchmarks/README.md,
    "Campaign scaling")."""
    return batch_text(run_batch(spec, batch, overrun_retries))


def run_worker_batch(spec: CampaignSpec, batch: Batch, overrun_retries: int | None = None
                     ) -> str:
    """:func:`run_batch_text` on a cluster's worker: OpenCV on one thread first (Dask starts
    its workers itself, so no initializer of ours runs there)."""
    _one_thread_per_library()
    return run_batch_text(spec, batch, overrun_retries)


# -- the out folder ----------------------------------------------------------------------------


class Store:
    """The out folder: campaign.json and the batch files.

    The folder is sfxeh's: nothing is read or written through a symbolic link inside it (a
    link planted as a batch file, ``report.md`` or ``batches/`` would lead writes outside
    ``--out``), files are read only when they are regular and within their size (a FIFO
    would hang the read, a huge file take the memory), and a batch file is used only when it
    proves to be the batch its name says (see :meth:`read`)."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.batches = self.out / BATCHES

    def owned(self, path: Path) -> Path:
        """``path`` (inside the out folder), InputError if it or a folder on the way below the
        out folder is a symbolic link."""
        try:
            return owned_path(self.out, path)
        except PathError as exc:
            raise InputError(f"--out {self.out}: {exc}") from None

    def open(self, spec: CampaignSpec, resume: bool) -> None:
        """Start a new campaign in the out folder, or check that ``resume`` continues the one
        there with the same parameters; InputError (nothing written) otherwise."""
        spec_file = self.out / SPEC_FILE
        if os.path.lexists(self.out) and not is_directory(self.out):
            raise InputError(f"--out {self.out}: it is {describe(self.out)}, not a folder")
        for name in (SPEC_FILE, BATCHES, *REPORT_FILES, SWEEP_FOLDER):
            self.owned(self.out / name)
        if os.path.lexists(spec_file):
            stored = CampaignSpec.from_stored(_read_json(spec_file, MAX_SPEC_BYTES),
                                              str(spec_file))
            if not resume:
                raise InputError(f"--out {self.out} already holds a campaign ({spec_file}): "
                                 "give --resume to continue it, or another --out")
            changed = spec.differences(stored)
            if changed:
                raise InputError(f"--resume: the campaign in {self.out} was started with other "
                                 f"parameters: {'; '.join(changed)}; resume it with the same "
                                 "ones, or start a new one in another --out")
            if is_directory(self.batches):
                for entry in os.scandir(self.batches):
                    self.owned(Path(entry.path))
            return
        if resume:
            raise InputError(f"--resume: {self.out} holds no campaign to resume "
                             f"(no {SPEC_FILE})")
        try:
            if is_directory(self.out) and any(self.out.iterdir()):
                raise InputError(f"--out {self.out} is not empty and holds no campaign: give a "
                                 "new or empty folder")
            self.batches.mkdir(parents=True, exist_ok=True)
            write_text_atomic(spec_file, json.dumps(spec.stored(), indent=2) + "\n")
        except OSError as exc:
            raise InputError(f"--out {self.out}: cannot be written ({exc.strerror or exc})") \
                from None

    def path(self, number: int) -> Path:
        return self.batches / f"{number:06d}.json"

    def write(self, content: Mapping[str, Any] | str, number: int | None = None) -> None:
        """Write a batch's results file atomically: its content, or the text
        :func:`batch_text` made of it where the batch ran (then ``number`` is the batch's).
        What is written counts only once it proves to be the batch (:meth:`read`)."""
        if isinstance(content, str):
            if number is None:
                raise ValueError("a batch's text is written under its number")
            text = content
        else:
            text, number = batch_text(content), int(content["batch"])
        self.owned(self.batches)
        self.batches.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self.owned(self.path(number)), text)

    def read(self, spec: CampaignSpec, batch: Batch) -> dict[str, Any] | None:
        """A finished batch's content, or None when it is not on disk or does not prove to be
        this batch of this campaign (then it runs again, with a warning): its fingerprint,
        seed, number and index range are the campaign's and its name's, it holds one record of
        each method for each case of the range, each of the shape a record has, and its digest
        matches its content (a file copied under another name, edited, or truncated is
        caught)."""
        path = self.owned(self.path(batch.number))
        if not os.path.lexists(path):
            return None
        limit = (1 << 20) + RECORD_BYTES * (batch.stop - batch.start) * len(spec.methods)
        try:
            content = _read_json(path, limit)
        except InputError as exc:
            _log.warning("%s: the batch runs again", exc)
            return None
        problem = batch_problem(content, spec, batch)
        if problem is not None:
            _log.warning("%s is not batch %d of this campaign (%s): it runs again", path,
                         batch.number, problem)
            return None
        return dict(content)


def _read_json(path: Path, limit: int) -> Any:
    """A campaign file's JSON: a regular file within ``limit`` bytes, of sane nesting; else
    InputError naming the file."""
    try:
        return json.loads(read_input(path, limit).decode("utf-8"))
    except PathError as exc:
        raise InputError(f"{path}: cannot be read as a campaign file: it {exc.problem}") from None
    except RecursionError:
        raise InputError(f"{path}: cannot be read as a campaign file: nested too deeply") \
            from None
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: cannot be read as a campaign file: {exc}") from None


def batch_digest(content: Mapping[str, Any]) -> str:
    """The SHA-256 of a batch file's content (all but the digest), canonical JSON."""
    body = {k: v for k, v in content.items() if k != "digest"}
    text = json.dumps(body, allow_nan=False, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def batch_problem(content: Any, spec: CampaignSpec, batch: Batch) -> str | None:
    """Why ``content`` is not batch ``batch`` of ``spec``, or None."""
    if not isinstance(content, dict):
        return "not a JSON object"
    expected = {"fingerprint": spec.fingerprint, "batch": batch.number, "start": batch.start,
                "stop": batch.stop}
    for key, value in expected.items():
        if content.get(key) != value:
            return f"its {key} is {content.get(key)!r}, not {value!r}"
    if "seed" in content and content["seed"] != spec.seed:
        return f"its seed is {content['seed']!r}, not {spec.seed!r}"
    records = content.get("records")
    if not isinstance(records, list):
        return "its records are not a list"
    for number, record in enumerate(records):
        problem = record_problem(record, spec)
        if problem is not None:
            return f"record {number}: {problem}"
    found = sorted((r["index"], r["method"]) for r in records)
    wanted = sorted((i, m) for i in range(batch.start, batch.stop) for m in spec.methods)
    if found != wanted:
        return (f"its records are not the cases {batch.start} to {batch.stop - 1}, once per "
                "method")
    if "digest" in content and content["digest"] != batch_digest(content):
        return "its digest does not match its content (edited or damaged)"
    return None


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _list_of_dicts(value: Any) -> bool:
    return value is None or isinstance(value, list) and all(isinstance(v, dict) for v in value)


def record_problem(record: Any, spec: CampaignSpec) -> str | None:
    """Why a case record is not of the shape the report reads (sfxeh.running.tally), or None."""
    if not isinstance(record, dict):
        return f"a {type(record).__name__}, not an object"
    if not _is_int(record.get("index")):
        return f"index {record.get('index')!r} is not an integer"
    if record.get("seed", spec.seed) != spec.seed:
        return f"seed {record.get('seed')!r} is not the campaign's {spec.seed}"
    if record.get("method") not in spec.methods:
        return f"method {record.get('method')!r} is not one of {', '.join(spec.methods)}"
    if record.get("error") is not None and not isinstance(record["error"], dict):
        return "error is not an object"
    for key in ("faults", "causes"):
        if not _list_of_dicts(record.get(key)):
            return f"{key} is not a list of objects"
    for fault in record.get("faults") or ():
        if fault.get("cause") is not None and not isinstance(fault["cause"], dict):
            return "a fault's cause is not an object"
    for cause in [*(record.get("causes") or ()), *(f["cause"] for f in record.get("faults") or ()
                                                    if f.get("cause"))]:
        if cause.get("sensors") is not None and not isinstance(cause["sensors"], list):
            return "a cause's sensors are not a list"
    if record.get("overruns") is not None and not isinstance(record["overruns"], dict):
        return "overruns is not an object"
    if not isinstance(record.get("masked"), (type(None), bool, list)):
        return "masked is not a flag or a list"
    for key in ("tests", "handling_ms"):
        value = record.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            return f"{key} is not a number"
    return None


# -- executors ---------------------------------------------------------------------------------


#: Takes a finished batch: its content, or its results file's text (from a worker process).
Deliver = Callable[[Batch, "Mapping[str, Any] | str"], None]


def _serial(spec: CampaignSpec, batches: Iterable[Batch], deliver: Deliver,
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


class _Pending:
    """Batches still to send: those put back first, then the rest drawn as needed (a campaign
    of a billion cases has five million batches, never all in memory)."""

    def __init__(self, batches: Iterable[Batch]) -> None:
        self._back: deque[Batch] = deque()
        self._rest = iter(batches)

    def __bool__(self) -> bool:
        if not self._back:
            following = next(self._rest, None)
            if following is None:
                return False
            self._back.append(following)
        return True

    def popleft(self) -> Batch:
        if not self:
            raise IndexError("no batch left")
        return self._back.popleft()

    def appendleft(self, batch: Batch) -> None:
        self._back.appendleft(batch)


def _processes(spec: CampaignSpec, batches: Iterable[Batch], deliver: Deliver, workers: int,
               retries: int, overrun_retries: int) -> list[Batch]:
    """Run on ``workers`` local processes; a batch whose worker died runs again alone (see
    the module).  Returns the batches given up."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    context = multiprocessing.get_context("spawn")

    def new_pool() -> Any:
        return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                   initializer=_quiet_worker, initargs=(os.getpid(),))

    pending = _Pending(batches)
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
                        inflight[pool.submit(run_batch_text, spec, unsent,
                                             overrun_retries)] = unsent
                        unsent = None
                else:
                    while pending and len(inflight) < workers:
                        unsent = pending.popleft()
                        inflight[pool.submit(run_batch_text, spec, unsent,
                                             overrun_retries)] = unsent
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


#: Seconds a Dask scheduler has to accept the connection and finish the handshake.
CONNECT_TIMEOUT = 20.0
#: The largest first message a scheduler may send (its handshake is a few hundred bytes).
MAX_HANDSHAKE_BYTES = 1 << 20


def _probe(scheduler: str) -> None:
    """Check a ``tcp://`` scheduler speaks first the way Dask does (a Dask server sends its
    handshake on accepting: an 8-byte length, then that many bytes), before Dask's own reader
    meets it: a server that accepts and says nothing, an HTTP server (which waits for a
    request) and one that sends bytes that do not begin a small message are refused within
    CONNECT_TIMEOUT, and no length read from the wire is allocated."""
    import socket
    import struct

    scheme, _, rest = scheduler.rpartition("://")
    if scheme not in ("", "tcp"):
        return
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    if not host or not port.isdigit():
        raise InputError(f"--scheduler {scheduler}: give tcp://HOST:PORT")
    where = f"--scheduler {scheduler}"
    try:
        with socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT) as sock:
            sock.settimeout(CONNECT_TIMEOUT)
            head = b""
            while len(head) < 8:
                piece = sock.recv(8 - len(head))
                if not piece:
                    raise InputError(f"{where}: the server closed the connection without a "
                                     "Dask handshake: not a Dask scheduler")
                head += piece
    except TimeoutError:
        raise InputError(f"{where}: the server sent no Dask handshake within "
                         f"{CONNECT_TIMEOUT:g} s (not a Dask scheduler, or it is stuck)") from None
    except OSError as exc:
        raise InputError(f"{where}: no Dask scheduler answers there "
                         f"({exc.strerror or exc})") from None
    (size,) = struct.unpack("<Q", head)
    if not 0 < size <= MAX_HANDSHAKE_BYTES:
        raise InputError(f"{where}: the server's first message claims {size:,} bytes, not a "
                         "Dask handshake: not a Dask scheduler")


def _dask_client(scheduler: str) -> Any:
    """A client of the scheduler at ``scheduler``, within CONNECT_TIMEOUT (the handshake
    included) or InputError: nothing the server sends makes this hang or allocate what it
    claims."""
    import threading

    Client = _distributed(scheduler).Client
    _probe(scheduler)
    made: dict[str, Any] = {}

    def connect() -> None:
        try:
            made["client"] = Client(scheduler, timeout=f"{CONNECT_TIMEOUT:g}s")
        except BaseException as exc:  # reported below, in the caller's thread
            made["error"] = exc

    thread = threading.Thread(target=connect, name="sfxeh-dask-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_TIMEOUT + 5.0)
    if thread.is_alive():
        raise InputError(f"--scheduler {scheduler}: the Dask handshake did not finish within "
                         f"{CONNECT_TIMEOUT + 5.0:g} s (not a Dask scheduler, or it is stuck)")
    error = made.get("error")
    if isinstance(error, Exception):
        raise InputError(f"--scheduler {scheduler}: no Dask scheduler answers there "
                         f"({type(error).__name__}: {str(error)[:300]})") from None
    if error is not None:
        raise error
    return made["client"]


def _dask(spec: CampaignSpec, batches: Iterable[Batch], deliver: Deliver, scheduler: str | Any,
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
        future = client.submit(run_worker_batch, spec, batch, overrun_retries, key=key,
                               pure=False, retries=0)
        future.batch = batch
        return future

    source = iter(batches)
    futures = [submit(b) for b in itertools.islice(source, DASK_IN_FLIGHT)]
    queue = distributed.as_completed(futures)
    try:
        for future in queue:
            following = next(source, None)  # one in for one out: at most DASK_IN_FLIGHT queued
            if following is not None:
                futures.append(submit(following))
                queue.add(futures[-1])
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
            futures.remove(future)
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
        if self.executor == "processes":
            self.workers = worker_count(self.workers, self.spec.batch_count())
        elif self.workers <= 0:
            self.workers = os.cpu_count() or 1

    def check(self) -> None:
        """Build a case runner of each method here: a fault model or knowledge base that
        cannot be used stops the campaign before anything runs."""
        for method in self.spec.methods:
            build_runner(self.spec, method)

    def run(self, resume: bool = False, progress: Progress | None = None) -> Outcome:
        """Run the batches not yet on disk and return the report of all of them."""
        self._store.open(self.spec, resume)
        total = self.spec.cases
        done = self._done()
        done_cases = sum(b.stop - b.start for b in self.spec.batches() if b.number in done)
        todo = (b for b in self.spec.batches() if b.number not in done)
        reused = done_cases
        if progress:
            progress(done_cases, total)
        started = time.perf_counter()

        def deliver(batch: Batch, content: Mapping[str, Any] | str) -> None:
            nonlocal done_cases
            self._store.write(content, batch.number)
            done_cases += batch.stop - batch.start
            if progress:
                progress(done_cases, total)

        with _TerminateAsInterrupt():
            given_up = self._execute(todo, deliver)
        seconds = time.perf_counter() - started
        report = self.report()
        ran = total - reused - sum(b.stop - b.start for b in given_up)
        report["timings"]["run"] = {
            "executor": self.executor, "workers": self.workers if self.executor == "processes"
            else None, "seconds": round(seconds, 3), "cases_run": ran,
            "cases_per_second": round(ran / seconds, 3) if seconds > 0 and ran else None}
        return Outcome(report, [b.number for b in given_up], ran, reused)

    def _execute(self, todo: Iterable[Batch], deliver: Deliver) -> list[Batch]:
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
        return given_up

    def _done(self) -> set[int]:
        """The numbers of the batches on disk that prove to be this campaign's."""
        done: set[int] = set()
        if not is_directory(self._store.batches):
            return done
        count = self.spec.batch_count()
        for entry in os.scandir(self._store.batches):
            stem, dot, suffix = entry.name.partition(".")
            if suffix != "json" or not stem.isdigit() or int(stem) >= count:
                continue
            number = int(stem)
            start = number * self.spec.batch_size
            batch = Batch(number, start, min(start + self.spec.batch_size, self.spec.cases))
            if self._store.read(self.spec, batch) is not None:
                done.add(number)
        return done

    def tally(self) -> tuple[Tally, list[int]]:
        """The tally of the batches on disk, and the numbers of those missing."""
        tally = Tally()
        missing = []
        worker_seconds = worker_cpu = 0.0
        for batch in self.spec.batches():
            content = self._store.read(self.spec, batch)
            if content is None:
                missing.append(batch.number)
                continue
            tally.add_batch(content["records"])
            worker = content.get("worker") or {}
            worker_seconds += float(worker.get("seconds") or 0.0)
            worker_cpu += float(worker.get("cpu_seconds") or 0.0)
        tally.worker_seconds = worker_seconds  # type: ignore[attr-defined]
        tally.worker_cpu_seconds = worker_cpu  # type: ignore[attr-defined]
        return tally, missing

    def report(self) -> dict[str, Any]:
        tally, missing = self.tally()
        stored = self.spec.stored()
        stored.pop("runner")
        data: dict[str, Any] = {
            "campaign": stored,
            "complete": not missing,
            "batches": {"total": self.spec.batch_count(), "missing": missing},
        }
        data.update(tally.report())
        data["timings"]["batches_seconds"] = round(tally.worker_seconds, 3)  # type: ignore[attr-defined]
        data["timings"]["batches_cpu_seconds"] = round(tally.worker_cpu_seconds, 3)  # type: ignore[attr-defined]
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
    if executor == "processes":  # decided (and warned about) once for every sweep value
        workers = worker_count(workers, spec.batch_count())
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
    """The report files of a campaign, each written atomically; the paths.

    The pictures are rendered and written first, then report.md, and report.json, which says
    whether the campaign is complete, last: an interruption on the way (a SIGINT, a full disk)
    never leaves a report that says complete beside pictures of an earlier run or none, and a
    resume writes them all again."""
    from ..render import scorecard
    from ..common.atomic import write_atomic
    from ..common.jsonsafe import finite

    store = Store(out)
    for name in REPORT_FILES:
        store.owned(out / name)

    clean, _ = finite(dict(report))
    pictures = [("confusion.png", scorecard.confusion_picture(clean)),
                ("accuracy.png", scorecard.accuracy_picture(clean))]
    if clean.get("sweep"):
        pictures.append(("sweep.png", scorecard.sweep_picture(clean["sweep"])))
    written = [write_atomic(out / name, data) for name, data in pictures]
    written.append(write_text_atomic(out / "report.md", scorecard.markdown(clean) + "\n"))
    written.append(write_text_atomic(out / "report.json", json.dumps(
        clean, indent=2, sort_keys=True, allow_nan=False) + "\n"))
    return written


def records(out: Path) -> Iterator[dict[str, Any]]:
    """Every case record of a campaign's out folder, batch by batch (for a user's own
    analysis)."""
    for path in sorted((Path(out) / BATCHES).glob("*.json")):
        yield from json.loads(path.read_text("utf-8"))["records"]


__all__ = ["Batch", "Campaign", "CampaignError", "CampaignSpec", "Outcome", "RUNNER", "Terminated",
           "batch_digest", "batch_problem", "batch_text", "record_problem", "worker_count",
           "Store", "build_runner", "default_batch_size", "execute", "records", "run_batch",
           "run_batch_text", "runner_for", "spec_for", "with_knowledge", "write_report"]

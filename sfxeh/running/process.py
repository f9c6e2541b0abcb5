"""The perceptual process: SFX running over time on sensor streams, with SFX-EH on each failure.

A driver above the exception handler (ARCHITECTURE.md: "a handler never knows its driver").  It
is fed samples (``feed``, from any thread, or ``run`` over a source) and runs a cycle at its rate
(strategy.yaml ``rate``, or the caller's), cycle *k* at log time ``start + k / rate``:

1. the world as the sensors last saw it: per sensor the newest ``history`` frames, scans or
   scalar readings up to the cycle's stamp (strategy.yaml ``history``; a diagnostic such as the
   sonar's stuck test looks at several), each scan with its validity (REP 117,
   :mod:`sfxeh.fusion.validity`), the newest self-test outcome, the newest entered belief; and for a sensor that declares a
   ``history`` in sensors.yaml, its readings at earlier cycles (:mod:`sfxeh.fusion.history`);
2. staleness: a sensor whose newest data is older than its ``stale_after`` (sensors.yaml, per
   sensor or type) is left out of the world and, if the plan in force uses it, contributes total
   ignorance with the reason "stale" (SFX's missing data); one that never reported is stale
   from the start;
3. beliefs: an entered belief, else the sensor's extractor on its data (re-run only when the data
   changed: sensor modules are functions of their data); a test (the handler's, a restore
   test) of a function its author marked ``@inputs_only`` is answered from its last answer when
   it is given the very same data again (``findings_cache``, on by default: sfxeh.sensing.cache;
   the records are the same with and without it, but for the time a cycle took);
4. restoring repairs: a sensor removed or replaced because of a cause is re-tested on fresh data
   every ``restore.interval`` seconds (the challenge of the violated pre-condition on its own
   data, or its diagnostic for a malfunction); after ``restore.passes`` passes in a row, and if
   the plan it returns to fuses on the evidence at hand without failure, it returns to the plan
   it was removed from (recovery.yaml).  A test that fails resets the count, so a sensor whose
   test alternates never returns, and a failing one is not tested more often than the interval;
5. SFX execution on the plan in force, the exception handler on failure (one handler per process,
   reused); a repaired plan stays in force for the next cycles;
6. learning: with a case library, each handled exception's case is settled after
   ``proven_after`` cycles: a success if the repaired plan fused without failure meanwhile (or
   until it was restored), else a failure (``CaseLibrary.settle``).

Each cycle gives a :class:`CycleRecord`.  Fed the same samples, the pushed and the pulled process
give the same records (but ``elapsed_ms``): a cycle sees exactly the samples stamped at or before
it, whatever order threads fed them in (of one sensor's samples with the same stamp, the one fed
last is the newest).  Frames and scans are kept until a cycle passes them by ``history``, so a
process fed without cycling holds everything it was fed.

A sensor's history (sensors.yaml ``history: N``) holds its newest frame, or its newest scan and
that scan's validity, from each of the last ``N`` earlier cycles in which it had new data: a
cycle that reused the reading before it (the sensor reports more slowly than the process
cycles) adds nothing, so a slow sensor does not look frozen.  Nothing is kept for a sensor that
declares none, and never more than ``N`` readings for one that does.
"""

from __future__ import annotations

import bisect
import itertools
from collections import deque
import logging
import math
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from ..fusion.belief import Belief
from ..handling.caselibrary import CaseLibrary
from ..common.errors import CaseLibraryError, InputError, PlanError
from ..fusion.execution import execute
from ..io.extraction import ExtractedBelief, extract_beliefs
from ..handling.handler import ExceptionHandler, with_method
from ..knowledge import METHODS, KnowledgeBase
from ..knowledge.model import MAX_RATE
from ..fusion.plan import SensingPlan, prune_sensor, replace_sensor
from ..common.jsonsafe import finite
from ..handling.record import beliefs_json, failure_json, fused_json, result_json
from ..handling.result import Result
from ..sensing.cache import FindingsCache
from ..sensing import new_runner
from ..io.stream import READINGS, Sample, Scans, Source, checked
from ..fusion.history import History
from ..fusion.world import World
from ..fusion.vocabulary import CauseType, Outcome, TestName

log = logging.getLogger(__name__)

#: Per-sample bookkeeping: (stamp, feed order, data).
_Item = tuple[float, int, Any]


@dataclass(frozen=True)
class CycleRecord:
    """What one cycle did.  ``to_json`` gives strict-JSON-ready data with these keys."""

    stamp: float
    plan: str                                   # the plan SFX ran on in this cycle
    sensors: tuple[str, ...]                    # its sensors
    beliefs: Mapping[str, Mapping[str, Any]]    # per sensor: belief, source, stamp, error
    fused: Mapping[str, Any] | None
    status: str                                 # no_failure, recovered, replanned, planner_alerted
    failure: Mapping[str, Any] | None
    causes: tuple[Mapping[str, Any], ...]
    recovery: Mapping[str, Any] | None          # None without a failure
    restored: tuple[Mapping[str, Any], ...]     # sensors returned to the plan before SFX ran
    stale: tuple[str, ...]                      # the plan's sensors that were stale
    elapsed_ms: float
    plan_after: str = ""                        # the plan in force for the next cycle
    sensors_after: tuple[str, ...] = ()
    retests: tuple[Mapping[str, Any], ...] = ()  # restore tests run in this cycle
    settled: tuple[Mapping[str, Any], ...] = ()  # case-library cases settled in this cycle
    alert: str | None = None
    #: A failure another detector reported for this cycle ({kind: sensors}), if any.
    reported: Mapping[str, Sequence[str]] | None = None
    result: Result | None = field(default=None, compare=False, repr=False)

    def to_json(self) -> dict[str, Any]:
        data = {
            "stamp": self.stamp, "plan": {"id": self.plan, "sensors": list(self.sensors)},
            "beliefs": beliefs_json(self.beliefs), "fused": self.fused, "status": self.status,
            "failure": self.failure, "causes": list(self.causes), "recovery": self.recovery,
            "alert": self.alert, "restored": list(self.restored), "retests": list(self.retests),
            "stale": list(self.stale), "settled": list(self.settled),
            "plan_after": {"id": self.plan_after, "sensors": list(self.sensors_after)},
            "elapsed_ms": self.elapsed_ms,
        }
        if self.reported is not None:
            data["reported"] = {k: list(v) for k, v in self.reported.items()}
        return finite(data)[0]


@dataclass
class _Removal:
    """A sensor out of the plan because of a cause, and how it is re-tested."""

    sensor: str
    cause: str
    precondition: str | None
    before: SensingPlan                 # the plan it was removed from
    backup: str | None                  # the sensor that took its place (replace)
    since: float
    last_test: float
    tested: tuple[int, ...] = ()        # the data the last test saw (feed order numbers)
    passes: int = 0

    @property
    def test_name(self) -> TestName:
        """The test that retests it: its pre-condition's challenge, or its own diagnostic."""
        if self.cause == CauseType.ENVIRONMENTAL_CHANGE and self.precondition:
            return TestName.challenge(self.precondition)
        return TestName.diagnostic(self.sensor)

    @property
    def test(self) -> str:
        return str(self.test_name)


@dataclass
class _Trial:
    case: int
    plan: SensingPlan
    left: int


class PerceptualProcess:
    """One percept's SFX over time, with SFX-EH (one knowledge base, one handler)."""

    def __init__(self, kb: KnowledgeBase, plan: SensingPlan | str | None = None, *,
                 rate: float | None = None, method: str | None = None,
                 cases: CaseLibrary | None = None, start: float | None = None,
                 history: int | None = None, findings_cache: bool = True) -> None:
        if method is not None:
            if method not in METHODS:
                raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
            kb = with_method(kb, method)
        self.kb = kb
        if isinstance(plan, str):
            if not kb.strategy.has_plan(plan):
                raise InputError(f"plan {plan!r} is not in the sensing strategy of {kb.name!r} "
                                 f"({', '.join(kb.strategy.plan_ids)})")
            plan = kb.strategy.plan(plan)
        self.plan: SensingPlan = plan or kb.strategy.initial_plan
        self.rate = _positive(rate, "rate") if rate is not None else kb.rate
        if self.rate > MAX_RATE:
            raise InputError(f"rate {self.rate:g}: at most {MAX_RATE:g} cycles per second of "
                             "log time")
        self.history = int(_positive(history, "history")) if history is not None else kb.history
        if start is not None and (isinstance(start, bool) or not isinstance(start, (int, float))
                                  or not math.isfinite(start)):
            raise InputError(f"start must be a finite number of seconds, got {start!r}")
        self.start = float(start) if start is not None else None
        self.handler = ExceptionHandler(kb, cases)
        #: Repeated tests of functions marked ``@inputs_only`` on unchanged data answered from
        #: their last answer (sfxeh.sensing.cache); None when turned off.
        self.findings: FindingsCache | None = None
        if findings_cache:
            self.findings = self.handler.wrap_runner(FindingsCache)
        self.cases = cases
        self._runner = new_runner()
        self._lock = threading.Lock()
        self._cycling = threading.Lock()
        self._order = itertools.count()
        self._items: dict[tuple[str, str], list[_Item]] = {}
        self._widths: dict[str, int] = {}
        self._extracted: dict[str, tuple[tuple[int, ...], ExtractedBelief]] = {}
        #: Per range sensor: its window's feed order numbers and those scans (and their validity)
        #: stacked.
        self._stacked: dict[str, tuple[tuple[int, ...], np.ndarray, np.ndarray]] = {}
        #: Per sensor that declares a history: its readings at earlier cycles, (feed order
        #: number, stamp, data) oldest first, at most as many as it declares.
        self._past: dict[str, deque[_Item]] = {
            sid: deque(maxlen=spec.history) for sid, spec in kb.sensors.items() if spec.history}
        self._removals: list[_Removal] = []
        #: The plan in force before the first repair still outstanding.
        self._base: SensingPlan | None = None
        self._trials: list[_Trial] = []
        #: The latest stamp a cycle ran at: samples no later cycle can use are dropped.
        self._cycled = -math.inf
        #: The gaps in the log over which cycles were skipped (see :meth:`run`).
        self.gaps: list[Gap] = []

    # -- being fed -----------------------------------------------------------------------------

    def feed(self, sample: Sample) -> None:
        """Take one sample (thread-safe; any stamp order).  InputError names what is wrong."""
        data = checked(self.kb, sample)
        stamp = float(sample.stamp)
        with self._lock:
            if isinstance(data, Scans):
                width = self._widths.setdefault(sample.sensor, data.ranges.shape[1])
                if data.ranges.shape[1] != width:
                    raise InputError(f"sample of sensor {sample.sensor!r} at {stamp:.6f} s: "
                                     f"{data.ranges.shape[1]} transducers, earlier scans had "
                                     f"{width}")
                rows = [(stamp, next(self._order), pair)
                        for pair in zip(data.ranges, data.validity)]
            elif sample.kind == "scalar":
                rows = [(stamp, next(self._order), float(v)) for v in data]
            else:
                rows = [(stamp, next(self._order), data)]
            items = self._items.setdefault((sample.sensor, sample.kind), [])
            for row in rows:
                bisect.insort(items, row, key=lambda item: (item[0], item[1]))
            keep = self.history if sample.kind in READINGS else 1
            if len(items) > keep:
                self._prune(items, stamp, keep)

    def _prune(self, items: list[_Item], stamp: float, keep: int) -> None:
        """Drop the items no later cycle can use, so that what is kept is bounded by what a
        cycle reads (the newest ``keep``), not by how many samples share a stamp: of the items
        at or before the last cycle, the newest ``keep``; of those stamped ``stamp``, later than
        it, the newest ``keep`` (any cycle that sees one sees those)."""
        if stamp <= self._cycled:
            end = bisect.bisect_right(items, self._cycled, key=lambda item: item[0])
            if end > keep:
                del items[: end - keep]
            return
        low = bisect.bisect_left(items, stamp, key=lambda item: item[0])
        high = bisect.bisect_right(items, stamp, key=lambda item: item[0])
        if high - low > keep:
            del items[low: high - keep]

    def _window(self, stamp: float) -> dict[tuple[str, str], list[_Item]]:
        """Per (sensor, kind) the newest items at or before ``stamp`` (``history`` of frames
        and scans, one of the rest); older ones are dropped for good."""
        out = {}
        with self._lock:
            self._cycled = max(self._cycled, stamp)
            for key, items in self._items.items():
                end = bisect.bisect_right(items, stamp, key=lambda item: item[0])
                keep = self.history if key[1] in READINGS else 1
                begin = max(0, end - keep)
                if begin:
                    del items[:begin]
                    end -= begin
                if end:
                    out[key] = items[:end]
        return out

    # -- one cycle -----------------------------------------------------------------------------

    def cycle(self, stamp: float, reported: Mapping[str, Sequence[str]] | None = None
              ) -> CycleRecord:
        """Run one cycle at log time ``stamp`` on the data fed so far.

        ``reported``: a failure another detector reported, {failure kind: the plan's sensors it
        involves} (:meth:`ExceptionHandler.handle_failure`): this cycle classifies and recovers
        it on the data at hand instead of running SFX's own failure detection first, and runs no
        restore test (so the plan it names stays the plan in force); an InputError, raised
        before anything changes, names what does not fit that plan."""
        if isinstance(stamp, bool) or not isinstance(stamp, (int, float)) \
                or not math.isfinite(stamp):
            raise InputError(f"a cycle's stamp must be a finite number of seconds, got {stamp!r}")
        stamp = float(stamp)
        with self._cycling:
            started = time.monotonic()
            window = self._window(stamp)
            world, keys, newest = self._world(window, stamp)
            beliefs, entries = self._beliefs(world, window, keys, newest, stamp)
            if reported is None:
                retests, restored = self._restore(stamp, world, keys, beliefs)
            else:
                retests, restored = (), ()
            plan = self.plan
            stale = tuple(s for s in plan.sensors if s not in newest)
            if reported is None:
                result = self.handler.handle(plan, beliefs, world)
            else:
                result = self.handler.handle_failure(plan, beliefs, world, reported)
            self._adopt(result, stamp)
            settled = self._settle(result)
            record = self._record(stamp, plan, entries, result, restored, retests, stale,
                                  settled, started)
            return record if reported is None else replace(
                record, reported={k: list(v) for k, v in reported.items()})

    def _world(self, window: Mapping[tuple[str, str], list[_Item]], stamp: float
               ) -> tuple[World, dict[str, tuple[int, ...]], dict[str, float]]:
        """The world of fresh data, each sensor's data key (its items' feed order numbers) and
        the stamp of each fresh sensor's newest data."""
        frames: dict[str, tuple[np.ndarray, ...]] = {}
        scans: dict[str, np.ndarray] = {}
        validity: dict[str, np.ndarray] = {}
        history: dict[str, History] = {}
        values: dict[str, np.ndarray] = {}
        selftest: dict[str, str] = {}
        keys: dict[str, tuple[int, ...]] = {}
        newest: dict[str, float] = {}
        for (sensor, kind), items in window.items():
            if kind == "selftest":
                selftest[sensor] = items[-1][2]
                continue
            last = items[-1][0]
            if stamp - last > self.kb.stale_after_of(sensor):
                continue
            newest[sensor] = max(newest.get(sensor, last), last)
            if kind == "image":
                frames[sensor] = tuple(item[2] for item in items)
            order = tuple(item[1] for item in items)
            if kind == "ranges":
                scans[sensor], validity[sensor] = self._stack(sensor, order, items)
            if kind == "scalar":
                values[sensor] = np.array([item[2] for item in items], dtype=np.float64)
                values[sensor].flags.writeable = False
            if kind in READINGS and sensor in self._past:
                past = self._history(sensor, kind, items[-1], stamp)
                if past is not None:
                    history[sensor] = past
            keys[sensor] = keys.get(sensor, ()) + order
        violated = {r.precondition: "violated" for r in self._removals if r.precondition}
        return (World(frames=frames, scans=scans, selftest=selftest, environment=violated,
                      validity=validity, history=history, values=values), keys, newest)

    def _history(self, sensor: str, kind: str, current: _Item, stamp: float) -> History | None:
        """The sensor's readings at earlier cycles (None: none yet), then its current reading
        noted for the cycles after this one (once: a reading reused is not noted again)."""
        past = self._past[sensor]
        earlier = [item for item in past if item[1] != current[1]]
        if not past or past[-1][1] != current[1]:
            past.append(current)
        if not earlier:
            return None
        ages = [max(0.0, stamp - item[0]) for item in earlier]
        if kind == "image":
            return History.of_frames([item[2] for item in earlier], ages)
        if kind == "scalar":
            return History.of_values([item[2] for item in earlier], ages)
        return History.of_scans([item[2][0] for item in earlier],
                                [item[2][1] for item in earlier], ages)

    def _stack(self, sensor: str, order: tuple[int, ...], items: Sequence[_Item]
               ) -> tuple[np.ndarray, np.ndarray]:
        """The sensor's scans and their validity as read-only arrays, stacked again only when
        they changed."""
        cached = self._stacked.get(sensor)
        if cached is not None and cached[0] == order:
            return cached[1], cached[2]
        stacked = np.vstack([item[2][0] for item in items])
        stacked.flags.writeable = False
        codes = np.vstack([item[2][1] for item in items])
        codes.flags.writeable = False
        self._stacked[sensor] = (order, stacked, codes)
        return stacked, codes

    def _beliefs(self, world: World, window: Mapping[tuple[str, str], list[_Item]],
                 keys: Mapping[str, tuple[int, ...]], newest: Mapping[str, float], stamp: float
                 ) -> tuple[dict[str, Belief], dict[str, dict[str, Any]]]:
        beliefs: dict[str, Belief] = {}
        entries: dict[str, dict[str, Any]] = {}
        to_extract = []
        for sensor in self.kb.sensors:
            if sensor not in newest:
                continue
            entered = window.get((sensor, "belief"))
            if entered and stamp - entered[-1][0] <= self.kb.stale_after_of(sensor):
                beliefs[sensor] = entered[-1][2]
                entries[sensor] = {"belief": list(entered[-1][2].as_tuple()), "source": "entered",
                                   "stamp": entered[-1][0], "error": None}
                continue
            cached = self._extracted.get(sensor)
            if cached is not None and cached[0] == keys[sensor]:
                continue
            to_extract.append(sensor)
        extracted = extract_beliefs(self.kb, world, to_extract, self._runner)
        for sensor, fresh in extracted.items():
            self._extracted[sensor] = (keys[sensor], fresh)
        for sensor in self.kb.sensors:
            if sensor in beliefs or sensor not in newest:
                continue
            found: ExtractedBelief | None = extracted.get(sensor)
            cached = self._extracted.get(sensor)
            if found is None and cached is not None and cached[0] == keys[sensor]:
                found = cached[1]
            if found is not None:
                beliefs[sensor] = found.belief
                entries[sensor] = {**found.as_dict(), "stamp": newest[sensor]}
        for sensor in self.plan.sensors:
            if sensor in beliefs:
                continue
            if sensor not in newest:
                reason = self._stale_reason(window, sensor, stamp)
                source = "stale"
            else:
                reason = "no belief: the sensor has no extractor and none was entered"
                source = "none"
            beliefs[sensor] = Belief.vacuous()
            entries[sensor] = {"belief": [0.0, 0.0, 1.0], "source": source, "stamp": None,
                               "error": reason}
        return beliefs, entries

    def _stale_reason(self, window: Mapping[tuple[str, str], list[_Item]], sensor: str,
                      stamp: float) -> str:
        limit = self.kb.stale_after_of(sensor)
        stamps = [items[-1][0] for (s, kind), items in window.items()
                  if s == sensor and kind != "selftest"]
        if not stamps:
            return "stale: no data yet"
        return (f"stale: newest data {stamp - max(stamps):.3f} s old, more than its stale_after "
                f"{limit:g} s")

    # -- restoring repairs ---------------------------------------------------------------------

    def _restore(self, stamp: float, world: World, keys: Mapping[str, tuple[int, ...]],
                 beliefs: Mapping[str, Belief]
                 ) -> tuple[tuple[dict[str, Any], ...], tuple[dict[str, Any], ...]]:
        retests, restored = [], []
        interval, needed = self.kb.restore_interval, self.kb.restore_passes
        for removal in list(self._removals):
            key = keys.get(removal.sensor)
            if key is None or key == removal.tested or stamp - removal.last_test < interval - 1e-9:
                continue  # no fresh data, or tested less than an interval ago
            deadline_at = time.monotonic() + self.kb.deadline
            if removal.test_name.is_challenge:
                outcome, reason = self.handler.classifier.challenge(
                    removal.precondition or "", (removal.sensor,), world, deadline_at)
            else:
                outcome, reason = self.handler.classifier.diagnose(removal.sensor, world,
                                                                   deadline_at)
            removal.last_test, removal.tested = stamp, key
            removal.passes = removal.passes + 1 if outcome == Outcome.DENIED else 0
            entry = {"sensor": removal.sensor, "test": removal.test, "outcome": outcome,
                     "reason": reason, "passes": removal.passes, "needed": needed}
            if removal.passes >= needed:
                plan, why = self._returned(removal, beliefs)
                if plan is None:
                    removal.passes = 0
                    entry["refused"] = why
                else:
                    self._removals.remove(removal)
                    if not self._removals:
                        self._base = None
                    restored.append({"sensor": removal.sensor, "plan": plan.id,
                                     "removed_at": removal.since, "test": removal.test,
                                     "passes": needed, "replaced_by": removal.backup})
                    log.info("%s restored to plan %s after %d passes of %s", removal.sensor,
                             plan.id, needed, removal.test)
                    self._finish_trials(plan)
                    self.plan = plan
            retests.append(entry)
        return tuple(retests), tuple(restored)

    def _returned(self, removal: _Removal, beliefs: Mapping[str, Belief]
                  ) -> tuple[SensingPlan | None, str]:
        """The plan with ``removal``'s sensor back (None and why when it cannot return yet):
        the plan in force before the first repair still outstanding, with the repairs of the
        other sensors still out applied again (exactly that plan when none is)."""
        base = self._base or removal.before
        remaining = [r for r in self._removals if r is not removal]
        plan = base
        if remaining and self.plan.id != base.id:
            return None, (f"the plan in force ({self.plan.id}) is not the one it was removed from "
                          f"({base.id}) and other sensors are still out")
        try:
            for other in remaining:
                plan = self._without(plan, other)
        except PlanError as exc:
            return None, f"cannot put it back: {exc}"
        if not plan.bodies:
            return None, "the other repairs still out would leave no body of evidence"
        lacking = [s for s in plan.sensors if s not in beliefs]
        if lacking:
            return None, f"no evidence at hand for {', '.join(lacking)}"
        outcome = execute(plan, {s: beliefs[s] for s in plan.sensors})
        if outcome.failure is not None:
            return None, (f"plan {plan.id} would fail on the evidence at hand "
                          f"({', '.join(outcome.failure.kinds)})")
        return plan, ""

    def _without(self, plan: SensingPlan, removal: _Removal) -> SensingPlan:
        """``plan`` with ``removal``'s repair applied again: its backup in its place, or pruned."""
        if removal.sensor not in plan.sensors:
            return plan
        if removal.backup is not None and removal.backup not in plan.sensors:
            return replace_sensor(plan, removal.sensor, removal.backup,
                                  self.kb.sensors[removal.backup].observes)
        return prune_sensor(plan, removal.sensor)

    def _adopt(self, result: Result, stamp: float) -> None:
        """Put a repaired plan in force and note the sensors it removed because of a cause."""
        if result.status == "no_failure" or result.final_plan is self.plan:
            return
        if result.status == "planner_alerted" and result.final_plan == result.plan:
            return
        out = {r.sensor for r in self._removals}
        if not self._removals:
            self._base = result.plan
        for rnd in result.rounds:
            recovery = rnd.recovery
            for cause in rnd.classification.causes:
                if cause.type not in ("environmental_change", "sensor_malfunction"):
                    continue
                for sensor in cause.sensors:
                    if sensor not in recovery.removed or sensor in out \
                            or sensor in result.final_plan.sensors:
                        continue
                    backups = [b for b in self.kb.sensors[sensor].backups if b in recovery.added]
                    self._removals.append(_Removal(
                        sensor, cause.type, cause.precondition, result.plan,
                        backups[0] if backups else None, stamp, stamp))
                    out.add(sensor)
        self.plan = result.final_plan

    # -- learning ------------------------------------------------------------------------------

    def _settle(self, result: Result) -> tuple[dict[str, Any], ...]:
        settled: list[dict[str, Any]] = []
        for trial in list(self._trials):
            if result.plan is not trial.plan:
                continue
            if result.status != "no_failure":
                settled.append(self._settled(trial, False))
                continue
            trial.left -= 1
            if trial.left <= 0:
                settled.append(self._settled(trial, True))
        for rnd in result.rounds:
            if rnd.case is not None and rnd.resumed is not None and rnd.resumed.failure is None:
                self._trials.append(_Trial(rnd.case, result.final_plan, self.kb.proven_after))
        return tuple(settled)

    def _finish_trials(self, plan: SensingPlan) -> None:
        """A repaired plan replaced by a restoration before its trial ended never failed."""
        for trial in list(self._trials):
            if trial.plan is self.plan and plan is not self.plan:
                self._settled(trial, True)

    def _settled(self, trial: _Trial, success: bool) -> dict[str, Any]:
        self._trials.remove(trial)
        if self.cases is not None:
            try:
                self.cases.settle(trial.case, success)
            except CaseLibraryError as exc:
                log.warning("%s; case %d keeps its first outcome", exc, trial.case)
        return {"case": trial.case, "success": success}

    # -- records -------------------------------------------------------------------------------

    def _record(self, stamp: float, plan: SensingPlan, entries: Mapping[str, Mapping[str, Any]],
                result: Result, restored: Sequence[Mapping[str, Any]],
                retests: Sequence[Mapping[str, Any]], stale: tuple[str, ...],
                settled: Sequence[Mapping[str, Any]], started: float) -> CycleRecord:
        failure = result.execution.failure
        causes: tuple[Mapping[str, Any], ...] = ()
        recovery = None
        if failure is not None:
            data = result_json(result)
            causes = tuple({k: c[k] for k in ("type", "sensors", "precondition", "scheme")}
                           for c in data["causes"])
            recovery = {**data["recovery"],
                        "cases": [r.case for r in result.rounds if r.case is not None]}
        return CycleRecord(
            stamp=stamp, plan=plan.id, sensors=plan.sensors, beliefs=dict(entries),
            fused=fused_json(result.fused), status=result.status,
            failure=failure_json(failure), causes=causes, recovery=recovery,
            restored=tuple(restored), stale=stale,
            elapsed_ms=round((time.monotonic() - started) * 1000.0, 3),
            plan_after=self.plan.id, sensors_after=self.plan.sensors, retests=tuple(retests),
            settled=tuple(settled), alert=result.alert, result=result)

    # -- pulling -------------------------------------------------------------------------------

    def quiet_after(self) -> float:
        """Seconds of log without a sample after which cycles are skipped (:meth:`run`): the
        longest ``stale_after`` of the knowledge base's sensors, by when every sensor is stale,
        and GAP_SECONDS more for the handling of that to settle."""
        longest = max((self.kb.stale_after_of(s) for s in self.kb.sensors), default=0.0)
        return longest + GAP_SECONDS

    def run(self, source: Source) -> Iterator[CycleRecord]:
        """Feed ``source`` (in stamp order) and yield a record per cycle: cycle *k* at
        ``start + k / rate`` (``start`` by default the first sample's stamp), run once every
        sample stamped at or before it is fed, up to the last sample's stamp.

        Cycles are bounded by the log's real span: where the log has no sample for longer than
        :meth:`quiet_after` (a recorder paused; a log time 146 years on), the cycles of the
        rest of that gap are skipped, up to the next sample, and the gap is logged and kept in
        :attr:`gaps`; so the number of cycles grows with the samples, never with the stamps."""
        first: float | None = self.start
        last: float | None = None
        quiet = self.quiet_after()
        k = 0
        for index, sample in enumerate(source):
            stamp = getattr(sample, "stamp", None)
            if isinstance(stamp, (int, float)) and last is not None and stamp < last:
                raise InputError(f"sample {index} (sensor {getattr(sample, 'sensor', '?')!r}) at "
                                 f"{stamp:.6f} s is older than the one before it ({last:.6f} s): "
                                 "a source must be in stamp order")
            self.feed(sample)
            if first is None:
                first = float(sample.stamp)
            now = float(sample.stamp)
            heard = first if last is None else last
            while first + k / self.rate < now:
                # every sample stamped up to this tick is fed; this one is later, so unseen
                tick = first + k / self.rate
                if tick > heard + quiet:
                    k = self._skip(first, k, tick, now)
                    continue
                yield self.cycle(tick)
                k += 1
            last = now
        if first is None or last is None:
            return
        while first + k / self.rate <= last:
            yield self.cycle(first + k / self.rate)
            k += 1

    def _skip(self, first: float, k: int, tick: float, until: float) -> int:
        """The cycle after a gap: the first at or after ``until``; the gap recorded."""
        after = max(k + 1, math.ceil((until - first) * self.rate))
        gap = Gap(tick, until, after - k)
        if self.gaps and self.gaps[-1].end == tick:  # float rounding: one gap, not two
            gap = Gap(self.gaps[-1].start, until, self.gaps[-1].cycles + gap.cycles)
            self.gaps[-1] = gap
        else:
            self.gaps.append(gap)
        log.warning("%s", gap)
        return after


#: Seconds after every sensor went stale for which cycles go on in a gap of the log.
GAP_SECONDS = 10.0


@dataclass(frozen=True)
class Gap:
    """Log time without a sample over which cycles were skipped."""

    start: float
    end: float
    cycles: int

    def __str__(self) -> str:
        return (f"no sample from {self.start:.3f} s to {self.end:.3f} s of log time "
                f"({self.end - self.start:.3g} s): {self.cycles:,} cycles skipped")


def _positive(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value <= 0:
        raise InputError(f"{what} must be a finite number above 0, got {value!r}")
    return float(value)


__all__ = ["CycleRecord", "GAP_SECONDS", "Gap", "PerceptualProcess"]

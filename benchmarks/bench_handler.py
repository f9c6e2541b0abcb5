"""Handler latency: sfxeh's ExceptionHandler.handle against a plain-Python and a CLIPS reference.

A plain script, not a test:  python benchmarks/bench_handler.py [--quick] [--out DIR] [...]
(``benchmarks/run_all.py`` runs it with the Dempster benchmark and draws the plot).

What it does, in this order (every section is in the JSON it writes, ``DIR/handler.json``):

1. agreement: sfxeh, ``baseline.py`` and ``clips_baseline.py`` handle every shipped scenario,
   the timed cases and random cases on generated knowledge bases (also under the paper's
   termination rule, ``choose: first``, the paper's method and a partial causal model that
   differs by failure kind); it stops with an AssertionError unless
   all three give the same statuses, suspects, tests (order, sensors, outcomes, implicated
   sensors, findings on non-suspects), causes, recovery actions and removed/added sensors, round
   by round;
2. latency: median and p99 of whole handlings (SFX execution, classification, recovery, resumed
   fusion) per knowledge-base size and failure kind, for sfxeh, sfxeh with its tests run inline
   (its per-test thread pool bypassed by a monkeypatch, to price the pool), the baseline and CLIPS;
   and the same per call with that call's own sensor-module time subtracted ("excl. sensor": for
   sfxeh the trace's ``elapsed_ms`` of its tests, for the references the time spent in the
   sensor-module caller they are given), which is what the performance targets are about;
3. engine build (``Classifier(kb)``) and ``reset()`` times per size;
4. experta's known costs: the ``DepthStrategy.get_key`` lru_cache that ``sfxeh.handling.adapter and sfxeh.handling.fastrete`` removes,
   ``watch()``, equal-salience order under three PYTHONHASHSEED values (subprocesses; the traces
   must be identical), and the Rete network's join work per rule;
5. profiles (cProfile, and pyinstrument when installed) of the 3-sensor and 100-body cases;
6. memory: RSS after 1,000 and up to 100,000 handled exceptions with one reused handler, in a
   subprocess (``--soak``, ``--soak-seconds`` caps it).

``--sfxeh PATH`` imports sfxeh from PATH (a patched copy) instead of this checkout.
"""

from __future__ import annotations

import sys
from pathlib import Path


def _early_sfxeh_path(argv: list[str]) -> None:
    """``--sfxeh PATH`` must take effect before sfxeh is first imported."""
    here = Path(__file__).resolve().parent
    sys.path.insert(0, str(here))
    if "--sfxeh" in argv:
        sys.path.insert(0, str(Path(argv[argv.index("--sfxeh") + 1]).resolve()))
    else:
        sys.path.insert(1, str(here.parent))


_early_sfxeh_path(sys.argv)

import argparse  # noqa: E402
import contextlib  # noqa: E402
import cProfile  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import logging  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import platform  # noqa: E402
import pstats  # noqa: E402
import random  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from typing import Any, Callable  # noqa: E402

import baseline  # noqa: E402
import kbgen  # noqa: E402
import sfxeh  # noqa: E402
import sfxeh.handling.engine as sfx_engine  # noqa: E402
from sfxeh.fusion.execution import execute  # noqa: E402
from sfxeh.handling.handler import ExceptionHandler, with_termination  # noqa: E402

try:
    from sfxeh.handling.handler import with_choice
except ImportError:  # an sfxeh from before ``choose:`` in recovery.yaml
    with_choice = None  # type: ignore[assignment]
try:
    from sfxeh.handling.handler import with_method
except ImportError:  # an sfxeh from before the method setting
    with_method = None  # type: ignore[assignment]
from sfxeh.knowledge import KnowledgeBase, load_knowledge  # noqa: E402
from sfxeh.common.resources import builtin_root  # noqa: E402
from sfxeh.io.scenario import load_scenario  # noqa: E402
from sfxeh.sensing import call as inline_sensor_call

try:
    from clips_baseline import ClipsClassifier
except ImportError:  # clipspy missing: the CLIPS column is left out
    ClipsClassifier = None  # type: ignore[assignment,misc]

SIZES = (10, 30, 100, 300)
KINDS = ("missing_data", "high_uncertainty", "high_conflict")
PAPER_SCENARIOS = {"missing_data": "04_missing_data.yaml",
                   "high_uncertainty": "05_high_uncertainty.yaml",
                   "high_conflict": "01_dim_lights.yaml"}
IMPLS = ("sfxeh", "sfxeh_inline", "baseline", "clips")

# ---------------------------------------------------------------------------------------------
# Cases


class Suite:
    """A knowledge base with its timed cases (one per failure kind)."""

    def __init__(self, label: str, bodies: int, kb: KnowledgeBase, cases: dict[str, Any]) -> None:
        self.label, self.bodies, self.kb, self.cases = label, bodies, kb, cases


def paper_suite() -> tuple[Suite, list[Any]]:
    """The paper's plan ``door`` (hallway_door) with its shipped scenarios; all scenarios too."""
    root = builtin_root() / "scenarios"
    cases = {}
    for kind, name in PAPER_SCENARIOS.items():
        sc = load_scenario(root / name)
        cases[kind] = kbgen.Case(f"paper/{kind}", kind, sc.plan, sc.beliefs, sc.world)
    kb = load_scenario(root / PAPER_SCENARIOS["high_conflict"]).kb
    scenarios = [load_scenario(p) for p in sorted(root.glob("*.yaml"))]
    return Suite("paper (hallway_door/door)", 3, kb, cases), scenarios


def generated_suite(n: int, parent: Path) -> Suite:
    kb = load_knowledge(kbgen.generate(n, parent))
    return Suite(f"generated {n}", n, kb, kbgen.timed_cases(kb))


# ---------------------------------------------------------------------------------------------
# Implementations and their results in one comparable form


class _InlineRunner:
    """Stands in for the engine's test runner: sensor functions run on the engine's thread."""

    @staticmethod
    def run(function: Any, query: Any, budget: float | None) -> tuple[Any, bool]:
        return baseline.inline_call(function, query, budget)

    @classmethod
    def run_many(cls, calls: Any, deadline: float | None = None,
                 elapsed: list[float] | None = None) -> list[tuple[Any, bool]]:
        """Each call inline in turn (a round's diagnostics, as the engine hands them over)."""
        out = []
        for function, query, budget, _ in calls:
            if deadline is not None and time.monotonic() >= deadline:
                break
            started = time.perf_counter()
            out.append(cls.run(function, query, budget))
            if elapsed is not None:
                elapsed.append(time.perf_counter() - started)
        return out


def inline_handler(kb: KnowledgeBase) -> ExceptionHandler:
    """A handler whose tests bypass sfxeh's per-test thread hand-off (to price that hand-off)."""
    handler = ExceptionHandler(kb)
    engine = handler.classifier.engine
    if hasattr(engine, "_runner"):
        engine._runner = _InlineRunner()
    else:  # an sfxeh whose engine calls sensormodule.call_with_budget directly
        handler.handle = _patched_module_call(handler.handle)  # type: ignore[method-assign]
    return handler


def _patched_module_call(handle: Callable[..., Any]) -> Callable[..., Any]:
    def wrapped(*args: Any) -> Any:
        original = sfx_engine.call_with_budget  # type: ignore[attr-defined]
        sfx_engine.call_with_budget = _InlineRunner.run  # type: ignore[attr-defined]
        try:
            return handle(*args)
        finally:
            sfx_engine.call_with_budget = original  # type: ignore[attr-defined]
    return wrapped


class TimedCaller:
    """A sensor-module caller for the references (``baseline.inline_call`` by default) that adds
    up the time spent in it, so that each handling's own sensor-module time can be subtracted
    from it; ``take()`` returns the sum since the last ``take()`` and starts a new one."""

    def __init__(self, call: Any = baseline.inline_call) -> None:
        self.call, self.ms = call, 0.0

    def __call__(self, function: Any, query: Any, budget: float | None) -> tuple[Any, bool]:
        started = time.perf_counter()
        try:
            return self.call(function, query, budget)
        finally:
            self.ms += (time.perf_counter() - started) * 1000.0

    def take(self) -> float:
        ms, self.ms = self.ms, 0.0
        return ms


class Runner:
    """The four implementations for one knowledge base, each reused across exceptions."""

    def __init__(self, kb: KnowledgeBase, call: Any = baseline.inline_call) -> None:
        self.kb = kb
        self.call = call  # how the references run sensor-module functions
        self.handler = ExceptionHandler(kb)
        self.inline = inline_handler(kb)
        self.clips = ClipsClassifier(kb) if ClipsClassifier is not None else None

    def sfxeh(self, case: Any) -> Any:
        return self.handler.handle(case.plan, case.beliefs, case.world)

    def sfxeh_inline(self, case: Any) -> Any:
        return self.inline.handle(case.plan, case.beliefs, case.world)

    def baseline(self, case: Any) -> Any:
        return baseline.handle(self.kb, case.plan, case.beliefs, case.world, call_=self.call)

    def clips_(self, case: Any) -> Any:
        assert self.clips is not None
        return baseline.handle(self.kb, case.plan, case.beliefs, case.world, classify_=self.clips,
                               call_=self.call)

    def between(self) -> None:
        """Untimed upkeep between rounds: a fresh CLIPS environment when its leak is due."""
        if self.clips is not None:
            self.clips.renew_if_due()

    def impl(self, name: str) -> Callable[[Any], Any] | None:
        if name == "clips":
            return self.clips_ if self.clips is not None else None
        return getattr(self, name)


def _round_summary(plan_id: str, c: Any, r: Any) -> tuple:
    return (plan_id, tuple(c.suspects), tuple(tuple(x) for x in c.suspect_rounds),
            tuple((t.index, t.name, t.kind, t.target, tuple(t.sensors), t.outcome,
                   tuple(t.implicated), tuple(t.inconclusive), t.round,
                   tuple(getattr(t, "found", ()))) for t in c.tests),
            tuple((k.key, k.type, tuple(k.sensors), k.precondition, tuple(k.schemes))
                  for k in c.causes),
            r.action, tuple(r.removed), tuple(r.added),
            r.plan_after.id if r.plan_after is not None else None)


def summary(result: Any) -> tuple:
    """Status, final plan and, per round, what the agreement check compares."""
    return (result.status, result.final_plan.id,
            tuple(_round_summary(rd.plan.id, rd.classification, rd.recovery)
                  for rd in result.rounds))


def sensor_ms(result: Any) -> float:
    return sum(t.elapsed_ms for rd in result.rounds for t in rd.classification.tests)


def test_count(result: Any) -> int:
    return sum(len(rd.classification.tests) for rd in result.rounds)


def agree(runner: Runner, case: Any, where: str, inline_too: bool = False) -> tuple:
    expected = summary(runner.sfxeh(case))
    for name in (("sfxeh_inline",) if inline_too else ()) + ("baseline", "clips"):
        impl = runner.impl(name)
        if impl is None:
            continue
        got = summary(impl(case))
        assert got == expected, (f"{name} disagrees with sfxeh on {where} {case.name}:\n"
                                 f"  sfxeh: {expected}\n  {name}: {got}")
    return expected


def agreement(paper: Suite, scenarios: list[Any], suites: list[Suite], random_per_size: dict[int, int],
              seed: int) -> dict[str, Any]:
    checked: dict[str, int] = {}
    statuses: dict[str, int] = {}
    features = {"rounds>1": 0, "classification round 2": 0, "new_plan": 0, "alert_planner": 0,
                "prune": 0, "skipped": 0, "inconclusive": 0, "error": 0, "timeout": 0,
                "confirmed": 0, "denied": 0, "finding": 0, "cause from a finding": 0}

    def note(s: tuple) -> None:
        statuses[s[0]] = statuses.get(s[0], 0) + 1
        features["rounds>1"] += len(s[2]) > 1
        for rd in s[2]:
            features["classification round 2"] += len(rd[2]) > 1
            features[rd[5]] = features.get(rd[5], 0) + 1
            implicated = {x for t in rd[3] for x in t[6]}
            for t in rd[3]:
                if t[5] in features:
                    features[t[5]] += 1
                features["finding"] += bool(t[9])
            # a cause on a sensor no test of this classification implicated: a finding reused
            features["cause from a finding"] += sum(
                1 for c in rd[4] if any(x not in implicated for x in c[2]))

    for sc in scenarios:  # some scenarios have a test that hangs: give up on it at its budget
        runner = Runner(sc.kb, baseline.threaded_call)
        note(agree(runner, kbgen.Case(sc.name, "scenario", sc.plan, sc.beliefs, sc.world),
                   "scenario"))
        checked["shipped scenarios"] = checked.get("shipped scenarios", 0) + 1
    rng = random.Random(seed)
    variants: list[tuple[str, Callable[[KnowledgeBase], KnowledgeBase]]] = [
        ("explain_suspects", lambda kb: with_termination(kb, "explain_suspects")),
        ("paper", lambda kb: with_termination(kb, "paper"))]
    if with_choice is not None:
        variants.append(("explain_suspects, choose first", lambda kb: with_choice(kb, "first")))
    if with_method is not None:
        variants.append(("method paper", lambda kb: with_method(kb, "paper")))
    variants.append(("hypotheses per kind", kbgen.with_per_kind_hypotheses))
    for suite in suites:
        for number, (label, variant) in enumerate(variants):
            kb = variant(suite.kb)
            runner = Runner(kb)
            count = random_per_size.get(suite.bodies, 0)
            count = count if number == 0 else count // 4
            timed = list(suite.cases.values())
            cases = timed + kbgen.random_cases(kb, rng, count)
            for case in cases:
                note(agree(runner, case, f"{suite.label} ({label})", case in timed))
            checked[f"{suite.label}, {label}"] = len(cases)
    runner = Runner(paper.kb)
    for case in paper.cases.values():
        note(agree(runner, case, "paper", True))
    checked["paper timed cases"] = len(paper.cases)
    return {"cases": checked, "total": sum(checked.values()), "statuses": statuses,
            "features": features, "implementations": [i for i in IMPLS
                                                      if i != "clips" or ClipsClassifier]}


# ---------------------------------------------------------------------------------------------
# Timing


def percentile(samples: list[float], q: float) -> float:
    ordered = sorted(samples)
    return ordered[max(0, math.ceil(q * len(ordered)) - 1)]


def time_calls(fn: Callable[[], Any], seconds: float, min_reps: int, max_reps: int) -> list[float]:
    """Milliseconds per call; garbage collection stays on (it is part of a real handling)."""
    fn()  # warm-up, not counted
    gc.collect()
    samples: list[float] = []
    clock = time.perf_counter
    end = clock() + seconds
    while len(samples) < max_reps and (len(samples) < min_reps or clock() < end):
        started = clock()
        fn()
        samples.append((clock() - started) * 1000.0)
    return samples


def cell(samples: list[float]) -> dict[str, Any]:
    return {"median_ms": round(statistics.median(samples), 4),
            "p99_ms": round(percentile(samples, 0.99), 4), "n": len(samples)}


def time_round_robin(fns: dict[str, Callable[[], Any]], seconds: float, min_reps: int,
                     max_reps: int, sensor: dict[str, Callable[[Any], float]] | None = None,
                     between: Callable[[], None] | None = None
                     ) -> dict[str, dict[str, list[float]]]:
    """Milliseconds per call of each function, wall clock and the process's CPU time (all its
    threads), called in turn (one call each per round, in an order shuffled each round) so that
    a burst of load on the machine falls on all of them alike; GC stays on.  ``sensor[name](result)``, called after the clock
    has stopped, gives the sensor-module milliseconds of that very call: per name the result has
    "wall", "cpu" and, where ``sensor`` has the name, "sensor" (the same length as "wall").
    ``between()`` runs after each round, untimed (upkeep of an implementation)."""
    sensor = sensor or {}
    for name, fn in fns.items():
        result = fn()  # warm-up, not counted
        if name in sensor:
            sensor[name](result)  # and its sensor time is dropped with it
    gc.collect()
    samples: dict[str, dict[str, list[float]]] = {
        name: {"wall": [], "cpu": [], **({"sensor": []} if name in sensor else {})}
        for name in fns}
    clock, cpu_clock = time.perf_counter, time.process_time
    end = clock() + seconds * len(fns)
    rounds = 0
    # The order is shuffled each round (seeded): in a fixed order the first implementation
    # always ran right after the CLIPS reference's call, which left it about 10 % slower on the
    # paper's plan (benchmarks/README.md, "Handler levers side by side").
    order = list(fns.items())
    shuffle = random.Random(1995).shuffle
    while rounds < max_reps and (rounds < min_reps or clock() < end):
        shuffle(order)
        for name, fn in order:
            cpu_started = cpu_clock()
            started = clock()
            result = fn()
            wall = (clock() - started) * 1000.0
            cpu = (cpu_clock() - cpu_started) * 1000.0
            out = samples[name]
            out["wall"].append(wall)
            out["cpu"].append(cpu)
            if name in sensor:
                out["sensor"].append(sensor[name](result))
        rounds += 1
        if between is not None:
            between()
    return samples


def latency(suites: list[Suite], seconds: float, min_reps: int, max_reps: int, log: Callable
            ) -> list[dict[str, Any]]:
    """Per suite and failure kind, per implementation: the whole call ("median_ms", "p99_ms",
    "cpu_median_ms") and, each sample less that call's own sensor-module time, "excl_sensor"
    (median, p99) with the subtracted time itself under "sensor" (median, p99, where from)."""
    rows = []
    for suite in suites:
        caller = TimedCaller()
        runner = Runner(suite.kb, caller)
        # Where each implementation's sensor-module time of one call comes from: sfxeh's trace
        # (it times each test around its runner, thread hand-off included) or the references'
        # caller.  The references share one caller, but they are called one after the other and
        # each takes its sum right after its own call.
        sensor: dict[str, Callable[[Any], float]] = {
            "sfxeh": sensor_ms, "sfxeh_inline": sensor_ms,
            "baseline": lambda _result: caller.take(), "clips": lambda _result: caller.take()}
        sensor_source = {"sfxeh": "trace elapsed_ms", "sfxeh_inline": "trace elapsed_ms",
                         "baseline": "timed caller", "clips": "timed caller"}
        for kind, case in suite.cases.items():
            row: dict[str, Any] = {"suite": suite.label, "bodies": suite.bodies, "kind": kind}
            result = runner.sfxeh(case)
            row["status"] = result.status
            row["tests"] = test_count(result)
            row["rules_fired"] = sum(len(rd.classification.fired) for rd in result.rounds)
            fns = {}
            for name in IMPLS:
                impl = runner.impl(name)
                if impl is not None:
                    fns[name] = (lambda impl=impl: impl(case))
            timed = time_round_robin(fns, seconds, min_reps, max_reps, sensor,
                                     runner.between)
            for name, got in timed.items():
                row[name] = cell(got["wall"])
                row[name]["cpu_median_ms"] = round(statistics.median(got["cpu"]), 4)
                own = got["sensor"]
                row[name]["sensor"] = {"median_ms": round(statistics.median(own), 4),
                                       "p99_ms": round(percentile(own, 0.99), 4),
                                       "source": sensor_source[name]}
                row[name]["excl_sensor"] = cell([w - s for w, s in zip(got["wall"], own)])
            # Sensor-module time: the trace's elapsed_ms (sfxeh measures around its thread-pool
            # hand-off) and the baseline's (the same functions called inline), of five more calls.
            traces = [sensor_ms(runner.sfxeh(case)) for _ in range(5)]
            inline = []
            for _ in range(5):
                caller.take()
                inline.append(sensor_ms(runner.baseline(case)))
            caller.take()
            row["sensor_ms_sfxeh_trace"] = round(statistics.median(traces), 4)
            row["sensor_ms_inline"] = round(statistics.median(inline), 4)
            # One SFX execution of the plan in force (every implementation runs sfxeh's, at
            # least twice per handling: the failing run and the resumed one).
            sfx = time_calls(lambda: execute(case.plan, case.beliefs), 0.1, 20, 1000)
            row["sfx_execute_ms"] = round(statistics.median(sfx), 4)
            for name in ("baseline", "clips"):
                if name in row:
                    row[f"ratio_sfxeh_{name}"] = round(row["sfxeh"]["median_ms"]
                                                       / row[name]["median_ms"], 1)
                    row[f"ratio_excl_sensor_sfxeh_{name}"] = round(
                        row["sfxeh"]["excl_sensor"]["median_ms"]
                        / row[name]["excl_sensor"]["median_ms"], 1)
            rows.append(row)

            def both(name: str) -> str:
                return (f"{row[name]['excl_sensor']['median_ms']:8.3f}"
                        f" ({row[name]['median_ms']:.3f})") if name in row else ""

            log(f"  {suite.label:28s} {kind:17s} excl. sensor (whole): sfxeh {both('sfxeh')}"
                f"  inline {both('sfxeh_inline')}  baseline {both('baseline')}"
                + (f"  clips {both('clips')}" if "clips" in row else "")
                + f"  ms ({row['sfxeh']['n']} runs, {row['tests']} tests)")
    return rows


def slopes(rows: list[dict[str, Any]], excl_sensor: bool = False) -> dict[str, dict[str, float]]:
    """Log-log growth exponent of the median between 30 and the largest size (1 = linear): of
    the whole call, or with ``excl_sensor`` of the handling less its sensor-module time."""
    def median(row: dict[str, Any], name: str) -> float:
        return row[name]["excl_sensor"]["median_ms"] if excl_sensor else row[name]["median_ms"]

    out: dict[str, dict[str, float]] = {}
    for kind in KINDS:
        by = {r["bodies"]: r for r in rows if r["kind"] == kind}
        lo, hi = 30, max(by) if by else 0
        if lo not in by or hi <= lo:
            continue
        out[kind] = {}
        for name in IMPLS:
            if name in by[lo] and name in by[hi]:
                out[kind][name] = round(math.log(median(by[hi], name) / median(by[lo], name))
                                        / math.log(hi / lo), 2)
    return out


#: Growth counted as "about linear" by ``targets()``: a log-log slope up to this.
LINEAR_SLOPE = 1.2


def targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    """The performance issue's targets against sfxeh's handling time less its sensor modules."""
    rows = results["latency"]
    out: list[dict[str, Any]] = []

    def span(values: list[float], digits: int = 3) -> str:
        lo, hi = min(values), max(values)
        return f"{lo:.{digits}f}" if lo == hi else f"{lo:.{digits}f} to {hi:.{digits}f}"

    paper = [r for r in rows if r["bodies"] == 3]
    if paper:
        med = [r["sfxeh"]["excl_sensor"]["median_ms"] for r in paper]
        p99 = [r["sfxeh"]["excl_sensor"]["p99_ms"] for r in paper]
        out.append({"target": "paper's plan: median < 1 ms", "measured": f"{span(med)} ms",
                    "met": max(med) < 1.0})
        out.append({"target": "paper's plan: p99 < 3 ms", "measured": f"{span(p99)} ms",
                    "met": max(p99) < 3.0})
    hundred = [r for r in rows if r["bodies"] == 100]
    if hundred:
        med = [r["sfxeh"]["excl_sensor"]["median_ms"] for r in hundred]
        out.append({"target": "100 bodies: median < 20 ms",
                    "measured": ", ".join(f"{r['kind']} {r['sfxeh']['excl_sensor']['median_ms']:.1f}"
                                          for r in hundred) + " ms",
                    "met": max(med) < 20.0})
    with_clips = [r for r in rows if "ratio_excl_sensor_sfxeh_clips" in r]
    if with_clips:
        by_size: dict[int, list[float]] = {}
        for r in with_clips:
            by_size.setdefault(r["bodies"], []).append(r["ratio_excl_sensor_sfxeh_clips"])
        out.append({"target": "within 5 times of CLIPS at every size",
                    "measured": "; ".join(f"{n} bodies: {span(v, 1)}"
                                          for n, v in sorted(by_size.items())) + " times",
                    "met": all(x <= 5.0 for v in by_size.values() for x in v)})
    growth = results.get("growth_exponent_30_to_max_excl_sensor") or {}
    if growth:
        top = max(r["bodies"] for r in rows)
        sfx = {k: v["sfxeh"] for k, v in growth.items() if "sfxeh" in v}
        refs = "; ".join(f"{label} " + ", ".join(f"{growth[k][name]:.2f}" for k in growth
                                                 if name in growth[k])
                         for name, label in (("baseline", "baseline"), ("clips", "CLIPS"))
                         if any(name in v for v in growth.values()))
        out.append({"target": "growth about linear in bodies",
                    "measured": f"log-log slope of the median from 30 to {top} bodies: sfxeh "
                                + ", ".join(f"{v:.2f}" for v in sfx.values())
                                + f" ({', '.join(sfx)}); {refs}",
                    "met": bool(sfx) and max(sfx.values()) <= LINEAR_SLOPE})
    return out


def build_reset(suites: list[Suite], reps: int) -> list[dict[str, Any]]:
    rows = []
    for suite in suites:
        kb = suite.kb
        n = max(3, reps if suite.bodies <= 30 else reps // 4)
        build = []
        for _ in range(n):
            started = time.perf_counter()
            classifier = sfx_engine.Classifier(kb)
            build.append((time.perf_counter() - started) * 1000.0)
        klass = []
        for _ in range(n):
            started = time.perf_counter()
            sfx_engine.build_engine_class(kb)
            klass.append((time.perf_counter() - started) * 1000.0)
        engine = classifier.engine
        reset = time_calls(engine.reset, 0.3, 20, 2000)
        nodes = _count_nodes(engine)
        rows.append({"suite": suite.label, "bodies": suite.bodies,
                     "build_ms": round(statistics.median(build), 3),
                     "class_ms": round(statistics.median(klass), 3),
                     "reset_ms": round(statistics.median(reset), 4),
                     "rules": len(engine.get_rules()), "rete_nodes": nodes})
    return rows


def _count_nodes(engine: Any) -> int:
    seen: set[int] = set()

    def visit(node: Any) -> None:
        if id(node) in seen:
            return
        seen.add(id(node))
        for child in node.children:
            visit(child.node)

    visit(engine.matcher.root_node)
    return len(seen)


# ---------------------------------------------------------------------------------------------
# experta's known costs


def strategy_cost(suites: list[Suite], seconds: float, min_reps: int, max_reps: int
                  ) -> list[dict[str, Any]]:
    """PlainDepthStrategy (sfxeh.handling.adapter and sfxeh.handling.fastrete) against experta's DepthStrategy with its lru_cache."""
    from experta.strategies import DepthStrategy

    rows = []
    for suite in suites:
        case = suite.cases["high_conflict"]
        plain = ExceptionHandler(suite.kb)
        lru = ExceptionHandler(suite.kb)
        engine_class = type(lru.classifier.engine)
        lru.classifier.engine = type(f"{engine_class.__name__}_lru", (engine_class,),
                                     {"__strategy__": DepthStrategy})()
        DepthStrategy.get_key.cache_clear()
        a = time_calls(lambda: plain.handle(case.plan, case.beliefs, case.world), seconds,
                       min_reps, max_reps)
        b = time_calls(lambda: lru.handle(case.plan, case.beliefs, case.world), seconds,
                       min_reps, max_reps)
        info = DepthStrategy.get_key.cache_info()
        assert summary(plain.handle(case.plan, case.beliefs, case.world)) == \
            summary(lru.handle(case.plan, case.beliefs, case.world))
        rows.append({"suite": suite.label, "kind": "high_conflict",
                     "plain": cell(a), "lru_cache": cell(b),
                     "lru_hits": info.hits, "lru_misses": info.misses,
                     "lru_currsize": info.currsize, "lru_maxsize": info.maxsize})
    return rows


def watch_cost(suite: Suite, seconds: float, min_reps: int, max_reps: int) -> dict[str, Any]:
    """experta's watchers: off (the default) against watch() with a handler that drops records."""
    from experta import watchers

    case = suite.cases["high_conflict"]
    handler = ExceptionHandler(suite.kb)
    off = time_calls(lambda: handler.handle(case.plan, case.beliefs, case.world), seconds,
                     min_reps, max_reps)
    logger = logging.getLogger("experta.watchers")
    sink = logging.NullHandler()
    levels = {name: getattr(watchers, name).level for name in watchers.ALL}
    propagate = logger.propagate
    logger.addHandler(sink)
    logger.propagate = False
    watchers.watch()
    try:
        on = time_calls(lambda: handler.handle(case.plan, case.beliefs, case.world), seconds,
                        min_reps, max_reps)
    finally:
        for name, level in levels.items():
            getattr(watchers, name).setLevel(level)
        logger.removeHandler(sink)
        logger.propagate = propagate
    return {"suite": suite.label, "kind": "high_conflict", "off": cell(off), "watch": cell(on),
            "ratio": round(statistics.median(on) / statistics.median(off), 1)}


def trace_json(result: Any) -> dict[str, Any]:
    """A result's JSON report without the times (they differ between runs)."""
    data = result.to_json()

    def strip(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items() if k not in ("elapsed_ms",)}
        if isinstance(value, list):
            return [strip(v) for v in value]
        return value

    return strip(data)


def traces_for_seed() -> dict[str, Any]:
    """Run in a subprocess: the traces and fired-rule sequences of the paper's cases."""
    paper, scenarios = paper_suite()
    out: dict[str, Any] = {"traces": {}, "fired": {}}
    runner = Runner(paper.kb)
    for kind, case in paper.cases.items():
        result = runner.sfxeh(case)
        out["traces"][f"paper/{kind}"] = trace_json(result)
        out["fired"][f"paper/{kind}"] = [list(rd.classification.fired) for rd in result.rounds]
    out["time_dependent"] = []
    for sc in scenarios:
        handler = ExceptionHandler(sc.kb)
        result = handler.handle(sc.plan, sc.beliefs, sc.world)
        again = handler.handle(sc.plan, sc.beliefs, sc.world)
        clocked = any(rd.classification.deadline_reached
                      or any(t.outcome == "timeout" for t in rd.classification.tests)
                      for rd in result.rounds)
        if clocked or trace_json(again) != trace_json(result):
            # A test that times out or a handling deadline: the trace depends on the clock (the
            # budget left is in the reason), so it cannot be compared across seeds.
            out["time_dependent"].append(sc.path.name)
            continue
        out["traces"][sc.path.name] = trace_json(result)
        out["fired"][sc.path.name] = [list(rd.classification.fired) for rd in result.rounds]
    return out


def hash_seeds(seeds: tuple[str, ...], extra: list[str]) -> dict[str, Any]:
    runs = {}
    for seed in seeds:
        env = dict(os.environ, PYTHONHASHSEED=seed)
        proc = subprocess.run([sys.executable, __file__, "--traces-only", *extra], env=env,
                              capture_output=True, text=True, check=True)
        runs[seed] = json.loads(proc.stdout)
    first = runs[seeds[0]]
    skipped = sorted({k for r in runs.values() for k in r["time_dependent"]})
    for seed in seeds[1:]:
        for key, trace in first["traces"].items():
            if key in skipped:
                continue
            assert runs[seed]["traces"][key] == trace, (
                f"trace of {key} differs between PYTHONHASHSEED={seeds[0]} and {seed}")
    fired_same = {key: all(runs[s]["fired"][key] == first["fired"][key] for s in seeds)
                  for key in first["fired"] if key not in skipped}
    return {"seeds": list(seeds), "cases": len(fired_same), "traces_identical": True,
            "fired_order_identical": fired_same, "time_dependent_not_compared": skipped}


# ---------------------------------------------------------------------------------------------
# Rete join work per rule


def rete_census(suite: Suite, kind: str, reps: int) -> dict[str, Any]:
    """Count token arrivals and join tests per beta node and attribute them to the rules."""
    from experta.matchers.rete.mixins import ChildNode
    from experta.matchers.rete.nodes import ConflictSetNode, FeatureTesterNode

    from experta.rule import Rule

    handler = ExceptionHandler(suite.kb)
    engine = handler.classifier.engine
    root = engine.matcher.root_node
    rule_names = {}
    for name in dir(type(engine)):
        value = getattr(type(engine), name, None)
        if isinstance(value, Rule):
            rule_names[value._wrapped] = name
    nodes: dict[int, Any] = {}
    rules_below: dict[int, frozenset[str]] = {}
    alpha_label: dict[int, str] = {}

    def check_label(check: Any) -> str:
        if hasattr(check, "fact_type"):
            return check.fact_type.__name__
        if hasattr(check, "what"):
            return f"{check.what}={check.expected!r}"
        return ""

    def visit(node: Any, label: str) -> frozenset[str]:
        key = id(node)
        if key in rules_below:
            return rules_below[key]
        nodes[key] = node
        if isinstance(node, FeatureTesterNode):
            part = check_label(node.matcher)
            label = f"{label} {part}".strip() if part else label
            alpha_label[key] = label
        found: set[str] = set()
        if isinstance(node, ConflictSetNode):
            found.add(rule_names.get(node.rule._wrapped, node.rule.__name__))
        for child in node.children:
            found |= visit(child.node, label if isinstance(node, FeatureTesterNode) else "")
        rules_below[key] = frozenset(found)
        return rules_below[key]

    visit(root, "")
    counts: dict[tuple[int, str], int] = {}
    tests: dict[int, int] = {}
    feeds: dict[tuple[int, str], str] = {}

    def counting_callback(callback: Any, key: tuple[int, str]) -> Any:
        def wrapped(token: Any) -> Any:
            counts[key] = counts.get(key, 0) + 1
            return callback(token)
        return wrapped

    def counting_matcher(matcher: Any, key: int) -> Any:
        def wrapped(*args: Any) -> Any:
            tests[key] = tests.get(key, 0) + 1
            return matcher(*args)
        return wrapped

    for key, node in nodes.items():
        for i, child in enumerate(node.children):
            side = child.callback.__name__.replace("activate_", "").replace("activate", "in")
            target = (id(child.node), side)
            feeds[target] = alpha_label.get(key, type(node).__name__)
            node.children[i] = ChildNode(child.node, counting_callback(child.callback, target))
        if hasattr(node, "left_memory"):
            node.matcher = counting_matcher(node.matcher, key)

    case = suite.cases[kind]
    for _ in range(reps):
        handler.handle(case.plan, case.beliefs, case.world)
    rows = []
    for key, node in nodes.items():
        if not hasattr(node, "left_memory"):
            continue
        rows.append({
            "node": type(node).__name__,
            "rules": sorted(rules_below[key]),
            "right_input": feeds.get((key, "right"), "?"),
            "left_tokens": round(counts.get((key, "left"), 0) / reps, 1),
            "right_tokens": round(counts.get((key, "right"), 0) / reps, 1),
            "join_tests": round(tests.get(key, 0) / reps, 1),
        })
    rows.sort(key=lambda r: -r["join_tests"])
    per_rule: dict[str, float] = {}
    for r in rows:
        for rule in r["rules"]:
            per_rule[rule] = per_rule.get(rule, 0.0) + r["join_tests"] / len(r["rules"])
    alpha_tokens = sum(v for (k, side), v in counts.items()
                       if isinstance(nodes.get(k), FeatureTesterNode)) / reps
    return {"suite": suite.label, "kind": kind,
            "join_tests_per_handle": round(sum(r["join_tests"] for r in rows), 1),
            "alpha_tokens_per_handle": round(alpha_tokens, 1),
            "beta_nodes": len(rows), "top_nodes": rows[:12],
            "join_tests_by_rule": dict(sorted(((k, round(v, 1)) for k, v in per_rule.items()),
                                              key=lambda kv: -kv[1])[:12])}


# ---------------------------------------------------------------------------------------------
# Profiles

CATEGORIES = (
    ("experta Rete: alpha feature tests", ("rete/nodes.py:101", "rete/check.py:27",
                                           "rete/check.py:53", "rete/check.py:85")),
    ("experta Rete: joins (ordinary, NOT, FORALL)", ("rete/nodes.py:160", "rete/nodes.py:218",
                                                     "rete/nodes.py:225", "rete/nodes.py:323",
                                                     "rete/nodes.py:369", "rete/check.py:235")),
    ("experta Rete: conflict-set nodes", ("rete/nodes.py:262", "rete/nodes.py:290",
                                          "rete/__init__.py:49")),
    ("experta Rete: token copies", ("rete/token.py", "rete/abstract.py:39", "rete/abstract.py:57",
                                    "rete/abstract.py:68")),
    ("experta Rete: other", ("rete/",)),
    ("sfxeh.handling.fastrete: Rete activations, declare, strategy (quiet wiring)", ("sfxeh/handling/adapter.py",)),
    ("experta agenda, activations, strategy", ("experta/agenda.py", "experta/activation.py",
                                               "experta/strategies.py")),
    ("experta facts, fact list, validation", ("experta/fact.py", "experta/factlist.py",
                                             "experta/utils.py", "schema", "frozendict")),
    ("experta engine (run, declare, reset)", ("experta/engine.py", "experta/rule.py",
                                              "experta/deffacts.py")),
    ("logging calls (watchers off)", ("logging/__init__.py", "experta/watchers.py")),
    ("per-test thread pool", ("concurrent/futures", "threading.py", "_thread",
                              "sfxeh/sensing/sensormodule.py")),
    ("sensor modules", ("sensors/", "cv2", "numpy")),
    ("sfxeh rule bodies and engine helpers", ("sfxeh/handling/engine.py",)),
    ("sfxeh plan (bodies/sensors recomputed)", ("sfxeh/fusion/plan.py",)),
    ("sfxeh EHKS, SFX, recovery, handler", ("sfxeh/handling/ehks.py", "sfxeh/fusion/execution.py",
                                            "sfxeh/fusion/belief.py", "sfxeh/handling/recovery.py",
                                            "sfxeh/handling/handler.py", "sfxeh/fusion/strategy.py",
                                            "sfxeh/fusion/world.py", "sfxeh/knowledge.py")),
    ("inspect (experta reset: getmembers)", ("inspect.py",)),
)


def _category(filename: str, line: int, function: str) -> str:
    where = f"{filename}:{line}"
    for name, needles in CATEGORIES:
        if any(n in where for n in needles):
            return name
    if filename == "~":
        return "builtins"
    return "other"


def profile(suite: Suite, kind: str, reps: int, pyinstrument_too: bool) -> dict[str, Any]:
    case = suite.cases[kind]
    handler = ExceptionHandler(suite.kb)
    handler.handle(case.plan, case.beliefs, case.world)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(reps):
        handler.handle(case.plan, case.beliefs, case.world)
    prof.disable()
    stats = pstats.Stats(prof)
    total = stats.total_tt
    by_cat: dict[str, float] = {}
    rows = []
    for (filename, line, function), (cc, nc, tt, ct, _) in stats.stats.items():  # type: ignore[attr-defined]
        cat = _category(filename, line, function)
        by_cat[cat] = by_cat.get(cat, 0.0) + tt
        rows.append((tt, ct, nc, f"{_short(filename)}:{line}({function})"))
    rows.sort(reverse=True)
    cum = sorted(((ct, f"{_short(f)}:{ln}({fn})") for (f, ln, fn), (_, _, _, ct, _)
                  in stats.stats.items() if "sfxeh/handling/engine.py" in f),  # type: ignore[attr-defined]
                 reverse=True)
    out: dict[str, Any] = {
        "suite": suite.label, "kind": kind, "reps": reps,
        "profiled_ms_per_handle": round(total / reps * 1000, 3),
        "calls_per_handle": round(stats.total_calls / reps),  # type: ignore[attr-defined]
        "share_by_category": {k: round(100 * v / total, 1)
                              for k, v in sorted(by_cat.items(), key=lambda kv: -kv[1])},
        "top_tottime": [{"function": f, "tottime_ms_per_handle": round(tt / reps * 1000, 3),
                         "calls_per_handle": round(nc / reps, 1)} for tt, ct, nc, f in rows[:15]],
        "sfxeh_engine_cumtime": [{"function": f, "cumtime_ms_per_handle":
                                  round(ct / reps * 1000, 3)} for ct, f in cum[:12]],
    }
    if pyinstrument_too:
        try:
            from pyinstrument import Profiler
        except ImportError:
            pass
        else:
            prof2 = Profiler(interval=0.0002)
            prof2.start()
            for _ in range(reps):
                handler.handle(case.plan, case.beliefs, case.world)
            prof2.stop()
            out["pyinstrument"] = prof2.output_text(unicode=False, color=False, show_all=False)
    return out


def _short(filename: str) -> str:
    for marker in ("site-packages/", "/lib/python3."):
        if marker in filename:
            return filename.split(marker, 1)[1]
    return filename.replace(str(Path(__file__).resolve().parents[1]) + "/", "")


def pool_overhead(reps: int) -> dict[str, Any]:
    """One trivial sensor-module call inline against through sfxeh's budgeted hand-off."""
    from sfxeh import sensing as sensormodule
    from sfxeh.sensing import Finding, SensorQuery

    def trivial(query: SensorQuery) -> Finding:
        return Finding("denied")

    if hasattr(sensormodule, "Runner"):
        budgeted = sensormodule.Runner().run
    else:
        budgeted = sensormodule.call_with_budget  # type: ignore[attr-defined]
    query = SensorQuery(sensors=("x",))
    inline = time_calls(lambda: inline_sensor_call(trivial, query), 0.3, 200, reps)
    pooled = time_calls(lambda: budgeted(trivial, query, 0.5), 0.3, 200, reps)
    return {"inline_us": round(statistics.median(inline) * 1000, 2),
            "pool_us": round(statistics.median(pooled) * 1000, 2),
            "pool_p99_us": round(percentile(pooled, 0.99) * 1000, 2)}


# ---------------------------------------------------------------------------------------------
# Memory


def _rss_kib() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


def soak(count: int, seconds: float) -> dict[str, Any]:
    """Run in a subprocess: one reused handler, the paper's three cases in turn."""
    paper, _ = paper_suite()
    handler = ExceptionHandler(paper.kb)
    cases = list(paper.cases.values())
    marks = [m for m in (1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000, 200_000)
             if m <= count] or [count]
    if marks[-1] != count:
        marks.append(count)
    points = []
    started = time.perf_counter()
    done = 0
    stopped_early = False
    for mark in marks:
        while done < mark:
            case = cases[done % len(cases)]
            handler.handle(case.plan, case.beliefs, case.world)
            done += 1
            if seconds and done % 100 == 0 and time.perf_counter() - started > seconds \
                    and done >= 1_000:
                stopped_early = True
                break
        gc.collect()
        points.append({"handled": done, "rss_kib": _rss_kib(), "gc_objects": len(gc.get_objects()),
                       "threads": threading.active_count(),
                       "engine_facts": len(handler.classifier.engine.facts),
                       "seconds": round(time.perf_counter() - started, 1)})
        if stopped_early:
            break
    # Where any growth comes from: tracemalloc (one frame per allocation, it is slow) over two
    # short stretches, 100 handles then 300 more.
    import tracemalloc

    tracemalloc.start(1)
    for i in range(100):
        handler.handle(cases[i % 3].plan, cases[i % 3].beliefs, cases[i % 3].world)
    gc.collect()
    first = tracemalloc.take_snapshot()
    for i in range(300):
        handler.handle(cases[i % 3].plan, cases[i % 3].beliefs, cases[i % 3].world)
    gc.collect()
    second = tracemalloc.take_snapshot()
    tracemalloc.stop()
    diff = second.compare_to(first, "lineno")
    top = [{"where": str(d.traceback[0]), "size_diff_kib": round(d.size_diff / 1024, 1),
            "count_diff": d.count_diff} for d in diff[:5]]
    base = points[0]
    last = points[-1]
    growth = last["rss_kib"] - base["rss_kib"]
    per_1000 = growth / max(1, (last["handled"] - base["handled"]) / 1000)
    return {"requested": count, "handled": last["handled"], "stopped_early": stopped_early,
            "points": points, "rss_growth_kib": growth,
            "rss_growth_kib_per_1000": round(per_1000, 2),
            "tracemalloc_top_growth_over_300_handles": top}


def soak_subprocess(count: int, seconds: float, extra: list[str]) -> dict[str, Any]:
    proc = subprocess.run([sys.executable, __file__, "--soak-only", "--soak", str(count),
                           "--soak-seconds", str(seconds), *extra],
                          capture_output=True, text=True, check=True)
    return json.loads(proc.stdout)


# ---------------------------------------------------------------------------------------------
# Report


def machine() -> dict[str, Any]:
    model = "?"
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    versions = {}
    for name in ("experta", "clips", "numpy"):
        with contextlib.suppress(Exception):
            from importlib.metadata import version

            versions[name] = version("clipspy" if name == "clips" else name)
    root = Path(sfxeh.__file__).resolve().parents[1]
    git = {}
    with contextlib.suppress(Exception):
        git["head"] = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                                     capture_output=True, text=True).stdout.strip()
        git["sfxeh_uncommitted"] = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "sfxeh"], capture_output=True,
            text=True).stdout.split()[1::2]
    return {"nproc": os.cpu_count(), "cpu": model, "git": git, "python": platform.python_version(),
            "implementation": platform.python_implementation(), "load_average_1min": load,
            "date": time.strftime("%Y-%m-%d"), "sfxeh": str(Path(sfxeh.__file__).parent),
            "versions": versions}


def markdown(results: dict[str, Any]) -> str:
    m = results["machine"]
    head = m.get("git", {}).get("head") or "?"
    lines = [f"Run on {m['date']} (sfxeh at {head}): nproc {m['nproc']}, CPU \"{m['cpu']}\", "
             f"Python {m['python']}, "
             f"experta {m['versions'].get('experta', '?')}, clipspy "
             f"{m['versions'].get('clips', '?')}; load average {m['load_average_1min']:.1f} "
             f"at the start, {m.get('load_average_1min_end', float('nan')):.1f} at the end; "
             f"mode {results['mode']}.", ""]
    rows = results["latency"]

    def ms(r: dict[str, Any], name: str, key: str = "median_ms", part: str | None = None) -> str:
        if name not in r:
            return "–"
        value = r[name][part] if part else r[name]
        return f"{value[key]:.3f}"

    def plan(r: dict[str, Any]) -> str:
        return f"| {r['suite'].split()[0]} | {r['bodies']} | {r['kind']} |"

    lines.append("Handling excluding sensor modules (each call's own sensor-module time "
                 "subtracted from it: sfxeh's trace `elapsed_ms`, the references' timed "
                 "caller); milliseconds:")
    lines.append("")
    lines.append("| plan | bodies | failure | tests | sfxeh median | sfxeh p99 | "
                 "sfxeh, tests inline median | baseline median / p99 | CLIPS median / p99 | "
                 "sfxeh / baseline | sfxeh / CLIPS |")
    lines.append("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        x = "excl_sensor"
        lines.append(
            f"{plan(r)} {r['tests']} | {ms(r, 'sfxeh', part=x)} | "
            f"{ms(r, 'sfxeh', 'p99_ms', x)} | {ms(r, 'sfxeh_inline', part=x)} | "
            f"{ms(r, 'baseline', part=x)} / {ms(r, 'baseline', 'p99_ms', x)} | "
            f"{ms(r, 'clips', part=x)} / {ms(r, 'clips', 'p99_ms', x)} | "
            f"{r.get('ratio_excl_sensor_sfxeh_baseline', '–')} | "
            f"{r.get('ratio_excl_sensor_sfxeh_clips', '–')} |")
    lines.append("")
    lines.append("With sensor modules (the whole call); milliseconds:")
    lines.append("")
    lines.append("| plan | bodies | failure | sfxeh median | sfxeh p99 | "
                 "sfxeh, tests inline | baseline | CLIPS | sfxeh / baseline | sfxeh / CLIPS | "
                 "sfxeh CPU |")
    lines.append("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        lines.append(
            f"{plan(r)} {ms(r, 'sfxeh')} | {ms(r, 'sfxeh', 'p99_ms')} | "
            f"{ms(r, 'sfxeh_inline')} | {ms(r, 'baseline')} | {ms(r, 'clips')} | "
            f"{r.get('ratio_sfxeh_baseline', '–')} | {r.get('ratio_sfxeh_clips', '–')} | "
            f"{ms(r, 'sfxeh', 'cpu_median_ms')} |")
    lines.append("")
    lines.append("The sensor-module time subtracted (median / p99 per call of the timed calls; "
                 "sfxeh's includes its per-test thread hand-off) and one SFX run; milliseconds:")
    lines.append("")
    lines.append("| plan | bodies | failure | sensor ms, sfxeh (trace) | "
                 "sensor ms, sfxeh tests inline (trace) | sensor ms, baseline (inline) | "
                 "sensor ms, CLIPS (inline) | one SFX run |")
    lines.append("|---|---:|---|---:|---:|---:|---:|---:|")
    for r in rows:
        cells = " | ".join(f"{ms(r, name, part='sensor')} / {ms(r, name, 'p99_ms', 'sensor')}"
                           if name in r else "–"
                           for name in ("sfxeh", "sfxeh_inline", "baseline", "clips"))
        lines.append(f"{plan(r)} {cells} | {r['sfx_execute_ms']:.3f} |")
    if results.get("targets"):
        lines.append("")
        lines.append("Against the targets (sfxeh's handling excluding sensor modules):")
        lines.append("")
        lines.append("| target | measured | met? |")
        lines.append("|---|---|---|")
        for t in results["targets"]:
            lines.append(f"| {t['target']} | {t['measured']} | {'yes' if t['met'] else 'no'} |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> dict[str, Any]:
    from sfxeh.common.allocator import keep_freed_memory

    keep_freed_memory()  # as every sfxeh command does (sfxeh.cli.app)
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer sizes, runs and cases (a few minutes)")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    parser.add_argument("--sfxeh", type=Path, help="import sfxeh from this folder (a patched copy)")
    parser.add_argument("--seconds", type=float, help="time budget per latency cell")
    parser.add_argument("--soak", type=int, help="exceptions handled in the memory soak")
    parser.add_argument("--soak-seconds", type=float, help="cap on the soak's time (0: none)")
    parser.add_argument("--seed", type=int, default=1995)
    parser.add_argument("--sizes", type=int, nargs="*",
                        help=f"generated knowledge-base sizes (default {' '.join(map(str, SIZES))})")
    parser.add_argument("--skip", nargs="*", default=(),
                        choices=("agreement", "latency", "build", "experta", "profile", "soak"),
                        help="sections to leave out")
    parser.add_argument("--revision", help="the git revision --sfxeh was exported from (run_all)")
    parser.add_argument("--traces-only", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--soak-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    extra = ["--sfxeh", str(args.sfxeh)] if args.sfxeh else []

    if args.traces_only:
        print(json.dumps(traces_for_seed()))
        return {}
    quick = args.quick
    soak_count = args.soak if args.soak is not None else (2_000 if quick else 100_000)
    soak_seconds = args.soak_seconds if args.soak_seconds is not None else (20 if quick else 150)
    if args.soak_only:
        print(json.dumps(soak(soak_count, soak_seconds)))
        return {}

    def log(text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    def save() -> None:  # after every section, so a failure later keeps what was measured
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "handler.json").write_text(json.dumps(results, indent=1))

    sizes = tuple(args.sizes) if args.sizes is not None else (10, 30, 100) if quick else SIZES
    seconds = args.seconds if args.seconds is not None else (0.15 if quick else 1.0)
    min_reps, max_reps = (3, 200) if quick else (5, 3000)
    started = time.perf_counter()
    results: dict[str, Any] = {"mode": "quick" if quick else "full", "machine": machine()}
    if args.revision:
        results["machine"]["git"] = {"head": args.revision, "exported": True}
    log(f"machine: {results['machine']}")
    tmp = Path(tempfile.mkdtemp(prefix="sfxeh-bench-"))
    paper, scenarios = paper_suite()
    suites = [paper] + [generated_suite(n, tmp) for n in sizes]
    generated = suites[1:]

    if "agreement" not in args.skip:
        log("agreement: sfxeh, baseline, CLIPS ...")
        per_size = {10: 60, 30: 40, 100: 12, 300: 4} if quick else \
            {10: 300, 30: 200, 100: 40, 300: 8}
        results["agreement"] = agreement(paper, scenarios, generated, per_size, args.seed)
        log(f"  {results['agreement']['total']} cases agree: {results['agreement']['cases']}"
            f" ({time.perf_counter() - started:.0f} s)")
        save()
    if "latency" not in args.skip:
        log("latency ...")
        results["latency"] = latency(suites, seconds, min_reps, max_reps, log)
        results["growth_exponent_30_to_max"] = slopes(results["latency"])
        results["growth_exponent_30_to_max_excl_sensor"] = slopes(results["latency"], True)
        results["targets"] = targets(results)
        results["pool_overhead"] = pool_overhead(5000)
        save()
    if "build" not in args.skip:
        log(f"engine build and reset ... ({time.perf_counter() - started:.0f} s)")
        results["build_reset"] = build_reset(suites, 6 if quick else 20)
        save()
    if "experta" not in args.skip:
        log(f"experta costs: strategy, watch, hash seeds, Rete census ... "
            f"({time.perf_counter() - started:.0f} s)")
        chosen = [paper] + [s for s in generated if s.bodies in (10, 100)]
        results["strategy"] = strategy_cost(chosen, seconds, min_reps, max_reps)
        results["watch"] = watch_cost(paper, seconds, min_reps, max_reps)
        save()
        results["hash_seeds"] = hash_seeds(("0", "1", "4242"), extra)
        hundred = next((s for s in generated if s.bodies == 100), generated[-1])
        results["rete"] = [rete_census(paper, "high_conflict", 20),
                           rete_census(paper, "missing_data", 20),
                           rete_census(hundred, "high_conflict", 2),
                           rete_census(hundred, "missing_data", 3)]
        save()
    if "profile" not in args.skip:
        log(f"profiles ... ({time.perf_counter() - started:.0f} s)")
        hundred = next((s for s in generated if s.bodies == 100), generated[-1])
        results["profiles"] = [profile(paper, "high_conflict", 60 if quick else 300, True),
                               profile(hundred, "high_conflict", 2 if quick else 5, True),
                               profile(hundred, "missing_data", 5 if quick else 20, False)]
        save()
    if "soak" not in args.skip:
        log(f"memory soak: up to {soak_count} exceptions, at most {soak_seconds} s ... "
            f"({time.perf_counter() - started:.0f} s)")
        results["soak"] = soak_subprocess(soak_count, soak_seconds, extra)
        log(f"  {results['soak']['handled']} handled, RSS growth "
            f"{results['soak']['rss_growth_kib']} KiB")
    results["seconds"] = round(time.perf_counter() - started, 1)
    results["machine"]["load_average_1min_end"] = os.getloadavg()[0]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "handler.json").write_text(json.dumps(results, indent=1))
    if "latency" in results:
        print(markdown(results))
    log(f"done in {results['seconds']} s; results in {args.out / 'handler.json'}")
    return results


if __name__ == "__main__":
    main()

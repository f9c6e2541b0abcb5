"""What isolating sensor-module calls costs: per-test hand-off and the whole handling, per mode.

    python benchmarks/bench_isolation.py [--seconds 3] [--starts 5] [--after-work 200] [--out DIR]

Four sections, on the paper's plan (hallway_door, plan ``door``) and its shipped scenarios:

* **Hand-off per test.** The tests the dim-lights case (scenario 01, high conflict) runs, with
  their real queries on the shipped photographs and scan, and a trivial function (the mechanism
  alone), each called round-robin in three ways: ``inline`` (``sensormodule.call`` on this thread:
  the function's own time), ``thread`` (``sensormodule.Runner``: a test thread, the default) and
  ``process`` (``sfxeh.sensing.worker.ProcessRunner``: a reused worker process, frames in shared memory).
  Median and 99th percentile of each; hand-off = median less the inline median; ratio = median
  over the inline median; and, for the worker, the median time the call took inside it (query
  rebuilt from shared memory, function, result checked), to tell the pipe's cost from the
  function's own in another process.
* **Whole handling.** The paper's three cases (missing data, high uncertainty, high conflict)
  handled round-robin by a thread-isolated handler, a process-isolated handler and the CLIPS
  reference of ``benchmarks/bench_handler.py`` (the same classification as a CLIPS program,
  sensor functions inline): median and p99 of the whole call, and each mode over CLIPS (the
  issue's bound is 2 times CLIPS).
* **After other work.** The time per test in the trace when the handler's thread is busy for 0,
  2 or 10 ms between handlings of the missing-data case (a handler rarely calls tests back to
  back: a sleeping worker or test thread has to be woken).
* **Worker start.** Starting a worker (forkserver fork, ready handshake) and its first call of a
  camera function (importing the module, OpenCV included): what a killed worker's successor pays
  once, outside the next test's budget.

Results go to ``--out``/isolation.json.  Asserts nothing but that every mode gives the same
findings.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_handler  # noqa: E402  (puts the checkout's sfxeh on sys.path)
from bench_handler import baseline, machine, paper_suite, percentile  # noqa: E402

from sfxeh import sensing as sensormodule  # noqa: E402
from sfxeh.handling.engine import build_query  # noqa: E402
from sfxeh.handling.handler import ExceptionHandler  # noqa: E402
from sfxeh.sensing import Finding, Runner, SensorQuery
from sfxeh.sensing.worker import ProcessRunner, _pool  # noqa: E402

MODES = ("inline", "thread", "process")


def _round_robin(calls: dict[str, Callable[[], Any]], seconds: float, minimum: int
                 ) -> dict[str, list[float]]:
    """Each call once per round, in turn, for about ``seconds``: times in milliseconds."""
    times: dict[str, list[float]] = {name: [] for name in calls}
    for call in calls.values():  # warm up: worker started, modules loaded, segments made
        for _ in range(3):
            call()
    deadline = time.perf_counter() + seconds
    rounds = 0
    while rounds < minimum or time.perf_counter() < deadline:
        for name, call in calls.items():
            started = time.perf_counter()
            call()
            times[name].append((time.perf_counter() - started) * 1000.0)
        rounds += 1
    return times


def _stats(values: list[float]) -> dict[str, float]:
    return {"median_ms": round(statistics.median(values), 4),
            "p99_ms": round(percentile(values, 0.99), 4), "n": len(values)}


def _trivial() -> Callable[[SensorQuery], Finding]:
    """A sensor module whose one function does nothing (in a temporary sensor-module root: a
    worker finds functions by their module's file)."""
    root = Path(tempfile.mkdtemp(prefix="sfxeh-bench-isolation-"))
    (root / "trivial.py").write_text("from sfxeh.sensing import Finding\n\n"
                                     "def test(query):\n    return Finding('denied')\n")
    return sensormodule.resolve("trivial:test", [root])


def hand_off(seconds: float) -> dict[str, Any]:
    paper, _ = paper_suite()
    case = paper.cases["high_conflict"]
    first = ExceptionHandler(paper.kb).handle(case.plan, case.beliefs, case.world)
    ran = [(t.kind, t.target) for t in first.rounds[0].classification.tests
           if t.outcome != "skipped"]
    runners = {"thread": Runner(), "process": ProcessRunner()}
    rows: dict[str, Any] = {}
    plan_sensors = set(case.plan.sensors)
    for kind, target in [("trivial", "")] + ran:
        if kind == "trivial":
            function, query, name = _trivial(), SensorQuery(sensors=("x",)), "trivial function"
        else:
            function, query, _ = build_query(paper.kb, case.world, kind, target, plan_sensors)
            name = f"{'challenge' if kind == 'environment' else 'diagnostic'}:{target}"
        findings = {mode: runner.run(function, query, 30.0)[0] for mode, runner in runners.items()}
        findings["inline"] = sensormodule.call(function, query)
        assert len({repr(f) for f in findings.values()}) == 1, (name, findings)
        calls: dict[str, Callable[[], Any]] = {
            "inline": lambda f=function, q=query: sensormodule.call(f, q),
            "thread": lambda f=function, q=query: runners["thread"].run(f, q, 30.0),
            "process": lambda f=function, q=query: runners["process"].run(f, q, 30.0)}
        in_worker: list[float] = []

        def process_call(f: Any = function, q: Any = query) -> Any:
            found = runners["process"].run(f, q, 30.0)
            in_worker.append(runners["process"].last_worker_ms)
            return found

        calls["process"] = process_call
        times = _round_robin(calls, seconds, 50)
        row = {mode: _stats(times[mode]) for mode in MODES}
        row["process"]["in_worker_median_ms"] = round(statistics.median(in_worker), 4)
        inline = row["inline"]["median_ms"]
        for mode in ("thread", "process"):
            row[mode]["hand_off_ms"] = round(row[mode]["median_ms"] - inline, 4)
            row[mode]["ratio"] = round(row[mode]["median_ms"] / inline, 2) if inline else None
        rows[name] = row
    return {"case": "scenarios/01_dim_lights.yaml (high conflict)", "tests": rows}


def whole(seconds: float) -> dict[str, Any]:
    paper, _ = paper_suite()
    thread = ExceptionHandler(paper.kb)
    sensormodule.set_isolation("process")
    try:
        process = ExceptionHandler(paper.kb)
    finally:
        sensormodule.set_isolation(None)
    assert type(process.classifier.engine._runner) is ProcessRunner
    clips = bench_handler.ClipsClassifier(paper.kb) if bench_handler.ClipsClassifier else None
    out: dict[str, Any] = {}
    for kind, case in paper.cases.items():
        calls: dict[str, Callable[[], Any]] = {
            "thread": lambda c=case: thread.handle(c.plan, c.beliefs, c.world),
            "process": lambda c=case: process.handle(c.plan, c.beliefs, c.world)}
        if clips is not None:
            calls["CLIPS"] = lambda c=case: baseline.handle(
                paper.kb, c.plan, c.beliefs, c.world, classify_=clips, call_=baseline.inline_call)
        assert bench_handler.summary(calls["thread"]()) == bench_handler.summary(calls["process"]())
        times = _round_robin(calls, seconds, 20)
        row = {name: _stats(values) for name, values in times.items()}
        if clips is not None:
            for mode in ("thread", "process"):
                row[mode]["over_clips"] = round(row[mode]["median_ms"] / row["CLIPS"]["median_ms"], 2)
            clips.renew_if_due()
        row["tests"] = bench_handler.test_count(calls["thread"]())
        out[kind] = row
    return out


def after_work(reps: int) -> dict[str, Any]:
    """Per-test time in the trace when the handler's thread is busy between handlings.

    The calls above follow each other closely, so the worker (or the test thread) has just run;
    a handler that does other work between exceptions wakes a sleeping one.  Busy gaps of 0, 2
    and 10 ms between handlings of the paper's missing-data case, per isolation.
    """
    paper, _ = paper_suite()
    case = paper.cases["missing_data"]
    out: dict[str, Any] = {}
    for mode in ("thread", "process"):
        sensormodule.set_isolation(mode)
        try:
            handler = ExceptionHandler(paper.kb)
        finally:
            sensormodule.set_isolation(None)
        for _ in range(20):  # warm-up: worker started, module loaded, frames shared
            handler.handle(case.plan, case.beliefs, case.world)
        row = {}
        for gap_ms in (0, 2, 10):
            per_test = []
            for _ in range(reps):
                result = handler.handle(case.plan, case.beliefs, case.world)
                tests = [t for rd in result.rounds for t in rd.classification.tests]
                per_test.append(sum(t.elapsed_ms for t in tests) / max(len(tests), 1))
                until = time.perf_counter() + gap_ms / 1000.0
                while time.perf_counter() < until:  # busy, as a handler doing other work
                    pass
            row[f"gap_{gap_ms}_ms"] = _stats(per_test)
        out[mode] = row
    return {"case": "missing_data", "per_test_ms": out}


def start(reps: int) -> dict[str, Any]:
    from sfxeh.sensing.worker import _context, _Worker

    paper, _ = paper_suite()
    case = paper.cases["high_conflict"]
    function, query, _ = build_query(paper.kb, case.world, "diagnostic", "bw_camera",
                                     set(case.plan.sensors))
    context = _context()
    starts, firsts = [], []
    for _ in range(reps):
        started = time.perf_counter()
        worker = _Worker(context)
        starts.append((time.perf_counter() - started) * 1000.0)
        worker.kill()
        _pool.close()  # no idle worker: the next call starts one
        runner = ProcessRunner()
        started = time.perf_counter()
        runner.run(function, query, 30.0)
        firsts.append((time.perf_counter() - started) * 1000.0)
    return {"start_ms": round(statistics.median(starts), 1),
            "first_camera_call_ms": round(statistics.median(firsts), 1), "reps": reps}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="time per timed cell")
    parser.add_argument("--starts", type=int, default=5, help="worker starts to time")
    parser.add_argument("--after-work", type=int, default=200,
                        help="handlings per busy gap in the after-work section")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args(argv)
    gc.collect()
    results: dict[str, Any] = {"machine": machine(), "start_method": _context_name()}
    results["hand_off"] = hand_off(args.seconds)
    results["whole"] = whole(args.seconds)
    results["after_work"] = after_work(args.after_work)
    results["start"] = start(args.starts)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "isolation.json").write_text(json.dumps(results, indent=1))

    print("Hand-off per test (01_dim_lights), milliseconds: median / p99; hand-off and ratio "
          "against inline")
    print("| test | inline | thread | process | process: in the worker | thread hand-off "
          "| process hand-off | thread / inline | process / inline |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, row in results["hand_off"]["tests"].items():
        cells = [f"{row[m]['median_ms']:.3f} / {row[m]['p99_ms']:.3f}" for m in MODES]
        print(f"| {name} | {' | '.join(cells)} | {row['process']['in_worker_median_ms']:.3f} | "
              f"{row['thread']['hand_off_ms']:.3f} | "
              f"{row['process']['hand_off_ms']:.3f} | {row['thread']['ratio']} | "
              f"{row['process']['ratio']} |")
    print("\nWhole handling of the paper's plan, milliseconds: median / p99")
    print("| failure | tests | thread | process | CLIPS | thread / CLIPS | process / CLIPS |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for kind, row in results["whole"].items():
        clips = row.get("CLIPS")
        print(f"| {kind} | {row['tests']} | "
              + " | ".join(f"{row[m]['median_ms']:.3f} / {row[m]['p99_ms']:.3f}"
                           for m in ("thread", "process"))
              + (f" | {clips['median_ms']:.3f} / {clips['p99_ms']:.3f} | "
                 f"{row['thread']['over_clips']} | {row['process']['over_clips']} |"
                 if clips else " | (no clipspy) | | |"))
    print("\nPer test (trace) after the handler's thread was busy between handlings "
          "(missing_data), milliseconds: median / p99")
    print("| isolation | no gap | 2 ms busy | 10 ms busy |")
    print("|---|---:|---:|---:|")
    for mode, row in results["after_work"]["per_test_ms"].items():
        print(f"| {mode} | " + " | ".join(f"{row[k]['median_ms']:.3f} / {row[k]['p99_ms']:.3f}"
                                          for k in ("gap_0_ms", "gap_2_ms", "gap_10_ms")) + " |")
    s = results["start"]
    print(f"\nWorker start ({results['start_method']}): {s['start_ms']} ms; first camera call in "
          f"a fresh worker (module import included): {s['first_camera_call_ms']} ms "
          f"(medians of {s['reps']})")
    return 0


def _context_name() -> str:
    from sfxeh.sensing.worker import _context

    return str(_context().get_start_method())


if __name__ == "__main__":
    sys.exit(main())

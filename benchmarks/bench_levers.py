"""The handler's speed levers side by side: each one turned off in turn, in one run, interleaved.

Per knowledge base (the paper's plan and generated ones of ``--sizes`` bodies) and failure kind,
these handle the same exception in turn, one call each per round, in an order shuffled each
round (so a burst of load on the shared machine falls on all of them alike, and none always
follows the same one), for about ``--seconds`` each:

* ``sfxeh``: the handler as shipped (isolation ``auto``: a thread until a module misbehaves; a
  round's remaining diagnostics in one hand-off; only the EHKS facts some rule reads declared);
* ``per-test hand-off``: the same with one hand-off to the test thread per test;
* ``all facts``: the same declaring every fact of the EHKS frame (errors and pre-conditions too,
  which no rule matches);
* ``process``: the same with process isolation (a worker-process request per test);
* ``tests inline``: sensor functions on the handler's own thread (no isolation: the floor);
* ``baseline`` and ``CLIPS``: the plain-Python and CLIPS references of bench_handler.py.

Before timing, every sfxeh variant must give the same rounds, tests (order, outcomes, implicated
and found sensors), causes and recovery as ``sfxeh`` on every timed case (an AssertionError
otherwise); the references' agreement is bench_handler.py's (its agreement section, at every
size).  For each call: the wall clock, and the same less the call's own sensor-module time (the
trace's ``elapsed_ms`` for sfxeh, measured around the hand-off, so the hand-off is subtracted
too; the references' timed caller).  Medians and 99th percentiles, the load average before and
after, the commit; results in ``results/levers.json``.

    python benchmarks/bench_levers.py [--sizes 10 30 100 300] [--seconds 2]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import bench_handler as bh  # noqa: E402

from sfxeh.handling.handler import ExceptionHandler  # noqa: E402
from sfxeh.sensing.escalation import escalation  # noqa: E402
from sfxeh.sensing.worker import ProcessRunner  # noqa: E402

VARIANTS = ("sfxeh", "per-test hand-off", "all facts", "process", "tests inline", "baseline",
            "clips")


def _variant(kb: Any, **engine: Any) -> ExceptionHandler:
    handler = ExceptionHandler(kb)
    for name, value in engine.items():
        setattr(handler.classifier.engine, name, value)
    return handler


def handlers(kb: Any) -> dict[str, ExceptionHandler]:
    """The sfxeh variants for one knowledge base."""
    process = ExceptionHandler(kb)
    process.classifier.engine._runner = ProcessRunner()
    process.classifier.engine._runner.warm()
    return {"sfxeh": ExceptionHandler(kb),
            "per-test hand-off": _variant(kb, _round_hand_off=False),
            "all facts": _variant(kb, _only_matched=False),
            "process": process,
            "tests inline": bh.inline_handler(kb)}


def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE.parent,
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=HERE.parent, capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+" if dirty else "")


def rotating_round_robin(fns: dict[str, Callable[[], Any]], seconds: float, min_rounds: int,
                         sensor: dict[str, Callable[[Any], float]],
                         between: Callable[[], None] | None = None) -> dict[str, dict[str, list]]:
    """bench_handler's ``time_round_robin`` (one call of each per round, GC on, each call's
    wall clock and sensor-module time), with the order shuffled each round (seeded): in a fixed
    order, or one turned by one place a round (which keeps who follows whom), the call after
    the CLIPS reference's was measurably slower (about 10 % on the paper's plan), whichever
    variant it was."""
    for name, fn in fns.items():
        sensor[name](fn())  # warm-up, not counted (its sensor time dropped with it)
    gc.collect()
    names = list(fns)
    samples: dict[str, dict[str, list]] = {n: {"wall": [], "sensor": []} for n in names}
    clock = time.perf_counter
    end = clock() + seconds * len(names)
    rounds = 0
    shuffle = random.Random(24).shuffle
    order = list(names)
    while rounds < min_rounds or clock() < end:
        shuffle(order)
        for name in order:
            started = clock()
            result = fns[name]()
            samples[name]["wall"].append((clock() - started) * 1000.0)
            samples[name]["sensor"].append(sensor[name](result))
        rounds += 1
        if between is not None:
            between()
    return samples


def measure(suite: Any, seconds: float, log: Callable[[str], None]) -> list[dict[str, Any]]:
    caller = bh.TimedCaller()
    refs = bh.Runner(suite.kb, caller)
    variants = handlers(suite.kb)
    rows = []
    for kind, case in suite.cases.items():
        expected = bh.summary(variants["sfxeh"].handle(case.plan, case.beliefs, case.world))
        for name, handler in variants.items():
            got = bh.summary(handler.handle(case.plan, case.beliefs, case.world))
            assert got == expected, f"{suite.label}/{kind}: {name} concludes otherwise"
        fns: dict[str, Callable[[], Any]] = {
            name: (lambda h=handler: h.handle(case.plan, case.beliefs, case.world))
            for name, handler in variants.items()}
        fns["baseline"] = lambda: refs.baseline(case)
        if refs.clips is not None:
            fns["clips"] = lambda: refs.clips_(case)
        sensor: dict[str, Callable[[Any], float]] = {name: bh.sensor_ms for name in variants}
        sensor["baseline"] = sensor["clips"] = lambda _result: caller.take()
        before = load()
        timed = rotating_round_robin(fns, seconds, 2 * len(fns), sensor, refs.between)
        row: dict[str, Any] = {"suite": suite.label, "bodies": suite.bodies, "kind": kind,
                               "tests": bh.test_count(variants["sfxeh"].handle(
                                   case.plan, case.beliefs, case.world)),
                               "load": [before, load()]}
        for name, got in timed.items():
            row[name] = bh.cell(got["wall"])
            row[name]["excl_sensor"] = bh.cell([w - s for w, s in zip(got["wall"],
                                                                      got["sensor"])])
        rows.append(row)
        log(f"  {suite.label:28s} {kind:17s} excl. sensor median ms: "
            + "  ".join(f"{n} {row[n]['excl_sensor']['median_ms']:.3f}" for n in VARIANTS
                        if n in row) + f"  (load {row['load'][0][0]} -> {row['load'][1][0]})")
    for handler in variants.values():
        close = getattr(handler.classifier.engine._runner, "close", None)
        if close is not None:
            close()
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    names = [n for n in VARIANTS if any(n in r for r in rows)]
    head = ("| plan | bodies | failure | tests | " + " | ".join(f"{n} median / p99" for n in names)
            + " | load |\n|---|---:|---|---:|" + "---:|" * len(names) + "---|\n")
    out = ["Handling less its sensor-module time, ms:\n", head]
    for which in ("excl_sensor", None):
        if which is None:
            out += ["\nThe whole call (sensor modules included), ms:\n", head]
        for r in rows:
            cells = []
            for n in names:
                c = r[n][which] if which else r[n]
                cells.append(f"{c['median_ms']:.3f} / {c['p99_ms']:.3f}" if n in r else "")
            plan = "paper" if r["bodies"] == 3 and "paper" in r["suite"] else "generated"
            out.append(f"| {plan} | {r['bodies']} | {r['kind']} | {r['tests']} | "
                       + " | ".join(cells)
                       + f" | {r['load'][0][0]} to {r['load'][1][0]} |\n")
    out.append("\nRatios of the medians (handling less sensor-module time; whole call in "
               "brackets):\n\n| plan | bodies | failure | per-test hand-off / sfxeh | all facts "
               "/ sfxeh | process / sfxeh | sfxeh / baseline | sfxeh / CLIPS |\n"
               "|---|---:|---|---:|---:|---:|---:|---:|\n")
    for r in rows:
        def ratio(a: str, b: str) -> str:
            if a not in r or b not in r:
                return ""
            return (f"{r[a]['excl_sensor']['median_ms'] / r[b]['excl_sensor']['median_ms']:.2f}"
                    f" ({r[a]['median_ms'] / r[b]['median_ms']:.2f})")
        plan = "paper" if r["bodies"] == 3 and "paper" in r["suite"] else "generated"
        out.append(f"| {plan} | {r['bodies']} | {r['kind']} | "
                   f"{ratio('per-test hand-off', 'sfxeh')} | {ratio('all facts', 'sfxeh')} | "
                   f"{ratio('process', 'sfxeh')} | {ratio('sfxeh', 'baseline')} | "
                   f"{ratio('sfxeh', 'clips')} |\n")
    return "".join(out)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    from sfxeh.common.allocator import keep_freed_memory

    keep_freed_memory()  # as every sfxeh command does (sfxeh.cli.app)
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=list(bh.SIZES))
    parser.add_argument("--seconds", type=float, default=2.0, help="per variant and cell")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    results: dict[str, Any] = {"commit": commit(), "load_start": load(), "rows": []}
    print(f"sfxeh at {results['commit']}, load average {results['load_start']}", flush=True)
    paper, _ = bh.paper_suite()
    with tempfile.TemporaryDirectory() as tmp:
        suites = [paper] + [bh.generated_suite(n, Path(tmp)) for n in args.sizes]
        for suite in suites:
            escalation.reset()  # each suite starts on threads, as a fresh process would
            results["rows"] += measure(suite, args.seconds, lambda s: print(s, flush=True))
    results["load_end"] = load()
    results["seconds"] = round(time.perf_counter() - started, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "levers.json").write_text(json.dumps(results, indent=1) + "\n")
    print(markdown(results["rows"]))
    print(f"load average {results['load_start']} at the start, {results['load_end']} at the end; "
          f"{results['seconds']} s; results in {args.out / 'levers.json'}")
    return results


if __name__ == "__main__":
    main()

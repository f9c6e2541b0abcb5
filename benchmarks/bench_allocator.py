"""The allocator setting (sfxeh.common.allocator) on the handler alone and on campaign cases.

    python benchmarks/bench_allocator.py [--rounds 4] [--handlings 300] [--cases 150] [--out DIR]

Each measurement is a fresh interpreter (``--worker``), and the four settings take turns round
after round, so that a load that comes and goes on a shared machine falls on all of them alike:

* ``default``: glibc's own thresholds (what the serial executor and local workers had);
* ``set``: :func:`sfxeh.common.allocator.keep_freed_memory` before the first handling;
* ``dask``: ``MALLOC_TRIM_THRESHOLD_=65536`` in the environment, as Dask's nanny starts workers;
* ``dask+set``: both (what a Dask worker gets now).

In each: **handler** -- ``ExceptionHandler.handle`` on the shipped scenarios that carry real
photographs and range scans (``scenarios/2*.yaml``: the tests read the images), one after the
other, ``--handlings`` in all after a warm-up round: median and p99 microseconds per handling, CPU
microseconds per handling, minor page faults per handling; **cases** -- hallway_door's closed-loop
campaign cases (``--cases``, both methods, after the runner's warm-up), serially: cases per CPU
second and page faults per case.  Medians over the rounds; ratios against ``default`` from the
same rounds.  The load average is printed at the start and the end.  Writes ``DIR/allocator.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SETTINGS = {"default": ({}, False), "set": ({}, True),
            "dask": ({"MALLOC_TRIM_THRESHOLD_": "65536"}, False),
            "dask+set": ({"MALLOC_TRIM_THRESHOLD_": "65536"}, True)}


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"{one:.2f} (5 min {five:.2f})"


def _faults() -> int:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def _p99(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(0.99 * (len(ordered) - 1))))]


def worker(apply: bool, handlings: int, cases: int) -> dict[str, Any]:
    sys.path.insert(0, str(REPO))
    from sfxeh.common.allocator import keep_freed_memory

    applied = keep_freed_memory() if apply else False
    from sfxeh.handling.handler import ExceptionHandler
    from sfxeh.io.scenario import load_scenario

    scenarios = [load_scenario(p) for p in sorted((REPO / "scenarios").glob("2*.yaml"))]
    handlers = {id(sc): ExceptionHandler(sc.kb) for sc in scenarios}
    for sc in scenarios:  # warm-up: imports, OpenCV, the first call of each sensor module
        handlers[id(sc)].handle(sc.plan, sc.beliefs, sc.world)
    wall: list[float] = []
    cpu_started, faults = time.process_time(), _faults()
    for n in range(handlings):
        sc = scenarios[n % len(scenarios)]
        started = time.perf_counter()
        handlers[id(sc)].handle(sc.plan, sc.beliefs, sc.world)
        wall.append((time.perf_counter() - started) * 1e6)
    handler = {"median_us": statistics.median(wall), "p99_us": _p99(wall),
               "cpu_us": (time.process_time() - cpu_started) * 1e6 / handlings,
               "faults": (_faults() - faults) / handlings}

    from sfxeh.running.campaign import runner_for, spec_for

    spec = spec_for("hallway_door", seed=3, cases=cases, batch_size=cases)
    runners = [runner_for(spec, m) for m in spec.methods]  # built and warmed up here
    cpu_started, faults, started = time.process_time(), _faults(), time.perf_counter()
    for index in range(cases):
        for runner in runners:
            runner.run(spec.seed, index)
    cpu = time.process_time() - cpu_started
    runs = cases * len(runners)
    return {"applied": applied, "handler": handler,
            "cases": {"per_cpu_s": runs / cpu, "per_s": runs / (time.perf_counter() - started),
                      "faults": (_faults() - faults) / runs}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--handlings", type=int, default=300)
    parser.add_argument("--cases", type=int, default=150)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker == "1", args.handlings, args.cases)))
        return
    print(f"load average at the start: {load()}", flush=True)
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in SETTINGS}
    for round_ in range(args.rounds):
        for name, (environment, apply) in SETTINGS.items():
            env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
            env.update(environment)
            done = subprocess.run(
                [sys.executable, __file__, "--worker", "1" if apply else "0", "--handlings",
                 str(args.handlings), "--cases", str(args.cases)],
                env=env, check=True, capture_output=True, text=True)
            runs[name].append(json.loads(done.stdout.strip().splitlines()[-1]))
            print(f"round {round_ + 1} {name}: load {load()}", flush=True)
    summary: dict[str, Any] = {}
    for name, results in runs.items():
        summary[name] = {
            "applied": all(r["applied"] for r in results) if SETTINGS[name][1] else False,
            **{f"handler_{k}": statistics.median(r["handler"][k] for r in results)
               for k in ("median_us", "p99_us", "cpu_us", "faults")},
            **{f"cases_{k}": statistics.median(r["cases"][k] for r in results)
               for k in ("per_cpu_s", "per_s", "faults")}}
    base = summary["default"]
    print(f"\n{'setting':10} {'handling µs med':>15} {'p99':>8} {'CPU µs':>8} {'faults':>7}"
          f" {'cases/CPU s':>11} {'faults/case':>11}  ratios vs default (handling CPU, cases/CPU s)")
    for name, row in summary.items():
        print(f"{name:10} {row['handler_median_us']:15.0f} {row['handler_p99_us']:8.0f} "
              f"{row['handler_cpu_us']:8.0f} {row['handler_faults']:7.1f} "
              f"{row['cases_per_cpu_s']:11.1f} {row['cases_faults']:11.1f}  "
              f"{row['handler_cpu_us'] / base['handler_cpu_us']:.3f}, "
              f"{row['cases_per_cpu_s'] / base['cases_per_cpu_s']:.3f}")
    print(f"\nload average at the end: {load()}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "allocator.json").write_text(json.dumps(
        {"summary": summary, "runs": runs, "load_end": load(), "args": vars(args)}, indent=2,
        default=str) + "\n")


if __name__ == "__main__":
    main()

"""Soak test: many random exceptions through ONE reused ExceptionHandler; no crash, no growth.

    python benchmarks/soak.py [--count 1000000] [--seed 1993] [--samples 20] [--tracemalloc]
                              [--json FILE]

A plain script, not a test (the default suite stays fast).  The knowledge base is the shipped
hallway_door, the world is the paper's demonstration (``scenarios/01_dim_lights.yaml``: the dim
b&w and colour frames, the sonar ring, its self-test), and the plan is the demonstration's; each
exception gets fresh random beliefs (seeded) for every declared sensor, so the fusion failure,
the suspects, the tests run and the recovery chosen all vary.  About a fifth of the beliefs are
corners ((1,0,0), (0,1,0), (0,0,1)); the others are uniform on the simplex.

Every ``count / samples`` exceptions it records the resident set size (``/proc/self/statm``), the
number of objects the garbage collector tracks, live threads, the facts in the engine (the last
exception's: the engine is reset at the start of each classification, so this stays bounded but
is not zero), and (with ``--tracemalloc``, which slows everything about threefold) the memory
Python has allocated.  The first sample comes after a warm-up of 1,000 exceptions, so imports,
caches and the engine's first Rete network are not counted as growth.

At the end: the count of each status, exceptions raised by the handler (by type; there should be
none), elapsed time and exceptions per second, the median and 99th percentile of one handling
(every 100th is timed), and the growth of each measure from the first sample to the last.
Exit status 1 if the handler raised or memory grew by more than ``--max-growth-mib`` (default 16).
"""

from __future__ import annotations

import argparse
import gc
import importlib.util
import json
import os
import random
import sys
import threading
import time
import tracemalloc
from collections import Counter
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
if importlib.util.find_spec("sfxeh") is None:
    sys.path.insert(0, str(ROOT))

from sfxeh.fusion.belief import Belief  # noqa: E402
from sfxeh.handling.handler import STATUSES, ExceptionHandler  # noqa: E402
from sfxeh.common.resources import scenarios_root  # noqa: E402
from sfxeh.io.scenario import load_scenario  # noqa: E402

WARM_UP = 1_000
PAGE = os.sysconf("SC_PAGE_SIZE")


def resident_mib() -> float:
    """The resident set size now (not the high-water mark getrusage reports)."""
    with open("/proc/self/statm") as stream:
        return int(stream.read().split()[1]) * PAGE / 2**20


def random_belief(rng: random.Random) -> Belief:
    pick = rng.random()
    if pick < 0.2:
        return Belief(*((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))[int(pick * 15) % 3])
    low, high = sorted((rng.random(), rng.random()))
    return Belief(low, high - low, 1.0 - high)


def sample(handler: ExceptionHandler, done: int, started: float) -> dict[str, Any]:
    gc.collect()
    point = {"handled": done, "seconds": round(time.perf_counter() - started, 1),
             "rss_mib": round(resident_mib(), 2), "gc_objects": len(gc.get_objects()),
             "threads": threading.active_count(),
             "engine_facts": len(handler.classifier.engine.facts)}
    if tracemalloc.is_tracing():
        point["traced_mib"] = round(tracemalloc.get_traced_memory()[0] / 2**20, 3)
    return point


def percentile(values: list[float], fraction: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(fraction * len(ordered)))]


def soak(count: int, seed: int, samples: int, trace_memory: bool) -> dict[str, Any]:
    scenario = load_scenario(scenarios_root() / "01_dim_lights.yaml")
    plan, world, kb = scenario.plan, scenario.world, scenario.kb
    sensors = list(kb.sensors)
    handler = ExceptionHandler(kb)
    rng = random.Random(seed)
    statuses: Counter[str] = Counter()
    raised: Counter[str] = Counter()
    first_error = ""
    latencies: list[float] = []
    every = max(1, count // max(1, samples))
    points: list[dict[str, Any]] = []

    def one(index: int) -> None:
        nonlocal first_error
        beliefs = {s: random_belief(rng) for s in sensors}
        timed = index % 100 == 0
        begun = time.perf_counter() if timed else 0.0
        try:
            status = handler.handle(plan, beliefs, world).status
        except Exception as error:  # counted, reported, and the soak goes on
            raised[type(error).__name__] += 1
            first_error = first_error or f"{type(error).__name__}: {error} (beliefs {beliefs})"
            return
        if timed:
            latencies.append(time.perf_counter() - begun)
        statuses[status] += 1

    for index in range(WARM_UP):
        one(index)
    statuses.clear()
    latencies.clear()
    if trace_memory:
        tracemalloc.start(1)
    started = time.perf_counter()
    points.append(sample(handler, 0, started))
    for index in range(count):
        one(index)
        if (index + 1) % every == 0 or index + 1 == count:
            points.append(sample(handler, index + 1, started))
            print(json.dumps(points[-1]), file=sys.stderr, flush=True)
    elapsed = time.perf_counter() - started
    if trace_memory:
        tracemalloc.stop()
    first, last = points[0], points[-1]
    growth = {key: round(last[key] - first[key], 3) for key in first
              if key not in ("handled", "seconds", "engine_facts")}
    return {
        "count": count, "seed": seed, "warm_up": WARM_UP, "tracemalloc": trace_memory,
        "statuses": {s: statuses[s] for s in STATUSES}, "raised": dict(raised),
        "first_error": first_error, "elapsed_s": round(elapsed, 1),
        "per_second": round(count / elapsed, 1) if elapsed else None,
        "median_ms": round(percentile(latencies, 0.5) * 1000, 3) if latencies else None,
        "p99_ms": round(percentile(latencies, 0.99) * 1000, 3) if latencies else None,
        "growth": growth,
        "max_rss_mib_over_run": round(max(p["rss_mib"] for p in points), 2),
        "points": points,
        "python": sys.version.split()[0], "cpus": os.cpu_count(),
    }


def summary(result: dict[str, Any]) -> str:
    lines = [f"soak: {result['count']:,} random exceptions through one reused ExceptionHandler "
             f"(hallway_door, the demonstration's world; seed {result['seed']}; after a warm-up "
             f"of {result['warm_up']:,})"]
    total = sum(result["statuses"].values())
    for status, number in result["statuses"].items():
        lines.append(f"  {status:16} {number:>10,}  {100 * number / max(1, total):5.1f} %")
    raised = sum(result["raised"].values())
    lines.append(f"  raised           {raised:>10,}  {result['raised'] or ''}")
    if result["first_error"]:
        lines.append(f"  first error: {result['first_error']}")
    lines.append(f"  elapsed {result['elapsed_s']:,} s, {result['per_second']:,} exceptions/s; one "
                 f"handling: median {result['median_ms']} ms, p99 {result['p99_ms']} ms")
    lines.append("  " + "  ".join(f"{key} {'+' if value >= 0 else ''}{value}"
                                  for key, value in result["growth"].items())
                 + "  (growth, first sample to last)")
    lines.append(f"  {'handled':>10} {'seconds':>8} {'rss MiB':>8} {'gc objects':>11} "
                 f"{'threads':>7} {'facts':>5}" + (f" {'traced MiB':>10}" if result["tracemalloc"]
                                                  else ""))
    for p in result["points"]:
        lines.append(f"  {p['handled']:>10,} {p['seconds']:>8} {p['rss_mib']:>8} "
                     f"{p['gc_objects']:>11,} {p['threads']:>7} {p['engine_facts']:>5}"
                     + (f" {p['traced_mib']:>10}" if "traced_mib" in p else ""))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=1_000_000, help="exceptions to handle")
    parser.add_argument("--seed", type=int, default=1993)
    parser.add_argument("--samples", type=int, default=20, help="memory samples over the run")
    parser.add_argument("--tracemalloc", action="store_true",
                        help="also trace Python allocations (about three times slower)")
    parser.add_argument("--max-growth-mib", type=float, default=16.0,
                        help="RSS growth that fails the soak (exit 1)")
    parser.add_argument("--json", type=Path, help="also write the result as JSON here")
    args = parser.parse_args(argv)
    result = soak(args.count, args.seed, args.samples, args.tracemalloc)
    print(summary(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    failed = bool(result["raised"]) or result["growth"]["rss_mib"] > args.max_growth_mib
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

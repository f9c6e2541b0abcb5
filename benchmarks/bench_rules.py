"""The cost per rule: sfxeh's engine against the CLIPS reference as the rule count grows.

At a fixed plan (``--bodies``, 30 by default) the generated knowledge base gets more recovery
cases (``kbgen.generate(..., extra_cases=k)``: one rule each in sfxeh's engine, and the same
rule in the CLIPS reference's program, ``clips_baseline.kb_rules``), from the 23 rules of the
plain generated base to 324.  For each failure kind, every (implementation, rule count) pair
handles that kind's timed case in turn, one call each per round, in an order shuffled each round
(``bench_levers.rotating_round_robin``: a burst of load falls on every size and implementation
alike), for about ``--seconds`` each.  Implementations: ``sfxeh`` (the handler as shipped),
``clips`` (clips_baseline.py through baseline.handle) and ``baseline`` (the plain-Python one).

Before timing, at every rule count, sfxeh, the baseline and CLIPS must conclude the same on
every timed case (bench_handler's ``agree``: statuses, suspects, tests, causes, recovery, round
by round; an AssertionError otherwise).  Each call is timed less its own sensor-module time (as
bench_handler.py and bench_levers.py do).  Reported: medians and 99th percentiles per cell, and
per kind the least-squares slope of the median against the rule count, in microseconds per rule;
the load average before and after each kind, the commit; and, machine-independent, sfxeh's
Python calls per handling at each rule count (cProfile, the handler's thread); results in
``results/rules.json``.

    python benchmarks/bench_rules.py [--bodies 30] [--extra 0 50 100 200 301] [--seconds 2]
                                     [--sfxeh PATH]   (another checkout's sfxeh, to compare)
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import bench_handler as bh  # noqa: E402
import kbgen  # noqa: E402
from bench_levers import commit, load, rotating_round_robin  # noqa: E402

from sfxeh.handling.engine import rule_names, rule_sets  # noqa: E402
from sfxeh.knowledge import load_knowledge  # noqa: E402
from sfxeh.sensing.escalation import escalation  # noqa: E402

IMPLS = ("sfxeh", "clips", "baseline")
EXTRA = (0, 50, 100, 200, 301)


class Size:
    """One knowledge base of the series: its rule count, timed cases and implementations."""

    def __init__(self, bodies: int, extra: int, parent: Path) -> None:
        self.kb = load_knowledge(kbgen.generate(bodies, parent, extra))
        self.rules = len(rule_names(rule_sets(self.kb)))
        self.cases = kbgen.timed_cases(self.kb)
        self.caller = bh.TimedCaller()
        self.runner = bh.Runner(self.kb, self.caller)


def slope(points: list[tuple[float, float]]) -> float:
    """Least-squares slope of y against x."""
    mean_x = statistics.fmean(x for x, _ in points)
    mean_y = statistics.fmean(y for _, y in points)
    num = sum((x - mean_x) * (y - mean_y) for x, y in points)
    den = sum((x - mean_x) ** 2 for x, _ in points)
    return num / den


def python_calls(fn: Callable[[], Any]) -> int:
    """Python function calls (builtins included) ``fn()`` makes on this thread, by cProfile."""
    fn()  # as warm as the timed calls
    profiler = cProfile.Profile()
    profiler.enable()
    fn()
    profiler.disable()
    return sum(stat[1] for stat in pstats.Stats(profiler).stats.values())  # type: ignore[attr-defined]


def measure(sizes: list[Size], seconds: float, log: Callable[[str], None]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for kind in bh.KINDS:
        calls: dict[int, int] = {}
        for size in sizes:  # agreement on the case about to be timed, at every size
            bh.agree(size.runner, size.cases[kind], f"{size.rules} rules")
            calls[size.rules] = python_calls(lambda size=size: size.runner.sfxeh(size.cases[kind]))
        fns: dict[str, Callable[[], Any]] = {}
        sensor: dict[str, Callable[[Any], float]] = {}
        for size in sizes:
            case, runner = size.cases[kind], size.runner
            for impl in IMPLS:
                fn = runner.impl(impl)
                if fn is None:
                    continue
                name = f"{impl}@{size.rules}"
                fns[name] = lambda fn=fn, case=case: fn(case)
                sensor[name] = (bh.sensor_ms if impl == "sfxeh"
                                else lambda _r, caller=size.caller: caller.take())

        def between() -> None:
            for size in sizes:
                size.runner.between()

        before = load()
        timed = rotating_round_robin(fns, seconds, 20, sensor, between)
        after = load()
        row: dict[str, Any] = {"kind": kind, "load": [before, after], "cells": {}, "slopes": {},
                               "sfxeh_calls": calls,
                               "sfxeh_calls_per_rule": round(slope(list(calls.items())), 3)
                               if len(calls) >= 2 else None}
        for name, got in timed.items():
            excl = [w - s for w, s in zip(got["wall"], got["sensor"])]
            row["cells"][name] = {"excl_sensor": bh.cell(excl), "whole": bh.cell(got["wall"])}
        for impl in IMPLS:
            points = [(size.rules, row["cells"][f"{impl}@{size.rules}"]["excl_sensor"]["median_ms"])
                      for size in sizes if f"{impl}@{size.rules}" in row["cells"]]
            if len(points) >= 2:
                row["slopes"][impl] = round(slope(points) * 1000.0, 2)  # ms per rule -> us
        rows.append(row)
        log(f"  {kind:17s} us per rule: "
            + "  ".join(f"{i} {row['slopes'][i]:.2f}" for i in IMPLS if i in row["slopes"])
            + f"  (load {before} -> {after})")
    return rows


def markdown(results: dict[str, Any]) -> str:
    rows, rules = results["rows"], results["rules"]
    impls = [i for i in IMPLS if any(i in r["slopes"] for r in rows)]
    out = [f"Cost per rule at {results['bodies']} bodies, us per rule (least-squares slope of the "
           f"median handling less its sensor-module time against the rule count, "
           f"{rules[0]} to {rules[-1]} rules), at commit {results['commit']}:\n\n",
           "| failure | " + " | ".join(impls) + " | sfxeh / CLIPS | load |\n|---|"
           + "---:|" * (len(impls) + 1) + "---|\n"]
    for r in rows:
        s = r["slopes"]
        ratio = f"{s['sfxeh'] / s['clips']:.2f}" if "clips" in s and s["clips"] else ""
        out.append(f"| {r['kind']} | " + " | ".join(f"{s[i]:.2f}" for i in impls)
                   + f" | {ratio} | {r['load'][0][0]} to {r['load'][1][0]} |\n")
    out.append("\nMedian / p99 of the handling less its sensor-module time, ms:\n\n"
               "| failure | rules | " + " | ".join(impls) + " |\n|---|---:|"
               + "---:|" * len(impls) + "\n")
    for r in rows:
        for n in rules:
            cells = []
            for i in impls:
                c = r["cells"].get(f"{i}@{n}")
                excl = c["excl_sensor"] if c else None
                cells.append(f"{excl['median_ms']:.3f} / {excl['p99_ms']:.3f}" if excl else "")
            out.append(f"| {r['kind']} | {n} | " + " | ".join(cells) + " |\n")
    out.append("\nsfxeh's Python calls per handling on the handler's thread (cProfile, one "
               "handling; the slope in calls per rule):\n\n| failure | " + " | ".join(
                   f"{n} rules" for n in rules) + " | calls per rule |\n|---|"
               + "---:|" * (len(rules) + 1) + "\n")
    for r in rows:
        out.append(f"| {r['kind']} | " + " | ".join(str(r["sfxeh_calls"][n]) for n in rules)
                   + f" | {r['sfxeh_calls_per_rule']} |\n")
    return "".join(out)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bodies", type=int, default=30)
    parser.add_argument("--extra", type=int, nargs="*", default=list(EXTRA),
                        help="extra recovery cases per knowledge base of the series")
    parser.add_argument("--seconds", type=float, default=2.0, help="per cell")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--sfxeh", type=Path, default=None,
                        help="import sfxeh from this checkout (bench_handler.py's option)")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    results: dict[str, Any] = {"commit": commit(), "bodies": args.bodies,
                               "sfxeh": str(Path(sys.modules["sfxeh"].__file__).parent.parent),
                               "load_start": load(), "rows": []}
    print(f"benchmarks at {results['commit']}, sfxeh from {results['sfxeh']}, load average "
          f"{results['load_start']}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        sizes = [Size(args.bodies, extra, Path(tmp)) for extra in args.extra]
        results["rules"] = [s.rules for s in sizes]
        escalation.reset()  # the handlers start on threads, as a fresh process would
        results["rows"] = measure(sizes, args.seconds, lambda s: print(s, flush=True))
    results["load_end"] = load()
    results["seconds"] = round(time.perf_counter() - started, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "rules.json").write_text(json.dumps(results, indent=1) + "\n")
    print(markdown(results))
    print(f"load average {results['load_start']} at the start, {results['load_end']} at the end; "
          f"{results['seconds']} s; results in {args.out / 'rules.json'}")
    return results


if __name__ == "__main__":
    main()

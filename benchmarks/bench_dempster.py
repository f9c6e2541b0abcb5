"""Time sfxeh.fusion.belief.combine against a naive sequential pairwise Dempster's rule.

A plain script, not a test:  python benchmarks/bench_dempster.py [--seconds S] [--seed N]

For each number of bodies it builds random valid mass functions from a fixed seed, times single
calls of both implementations (and of ``combine_array`` on a ready-made array, to show how much
of ``combine`` is building that array), and prints the median and 99th percentile per call in microseconds
as a Markdown table.  Before timing, it checks on many random cases that both give the same belief,
conflict and weight of conflict within 1e-9; it stops with an AssertionError if they do not.
"""

from __future__ import annotations

import argparse
import gc
import math
import random
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from sfxeh.fusion.belief import Belief, Combination, combine, combine_array  # noqa: E402

SIZES = (3, 10, 30, 100, 300, 1000)
TOLERANCE = 1e-9


def random_belief(rng: random.Random) -> Belief:
    lo, hi = sorted((rng.random(), rng.random()))
    return Belief(lo, hi - lo, 1.0 - hi)


def naive_combine(beliefs: list[Belief]) -> Combination:
    """Dempster's rule applied pair by pair in pure Python.

    Each step normalises by the sum of the non-conflicting products (that is 1 - K without the
    cancellation of computing 1 - K), and the weight of conflict is accumulated as a sum of logs,
    since the product of the 1 - K_i underflows after a few hundred bodies.
    """
    if not beliefs:
        return Combination(Belief.vacuous(), 0.0, 0.0)
    s, a, d = beliefs[0].support, beliefs[0].against, beliefs[0].dontknow
    weight = 0.0
    for b in beliefs[1:]:
        s2, a2, d2 = b.support, b.against, b.dontknow
        support = s * s2 + s * d2 + d * s2
        against = a * a2 + a * d2 + d * a2
        dontknow = d * d2
        norm = support + against + dontknow
        if norm <= 0.0:
            return Combination(None, 1.0, math.inf)
        weight -= math.log(norm)
        s, a, d = support / norm, against / norm, dontknow / norm
    weight = max(weight, 0.0)
    return Combination(Belief(s, a, d), -math.expm1(-weight), weight)


def check_agree(fast: Combination, slow: Combination, where: str) -> None:
    assert fast.total_conflict == slow.total_conflict, where
    if fast.belief is None:
        return
    for x, y in zip(fast.belief.as_tuple(), slow.belief.as_tuple()):
        assert abs(x - y) <= TOLERANCE, f"{where}: belief {fast.belief} vs {slow.belief}"
    assert abs(fast.conflict - slow.conflict) <= TOLERANCE, f"{where}: conflict"
    w1, w2 = fast.weight_of_conflict, slow.weight_of_conflict
    assert abs(w1 - w2) <= TOLERANCE * max(1.0, abs(w2)), f"{where}: weight {w1} vs {w2}"


def time_calls(fn, bodies, seconds: float) -> list[float]:
    """Per-call times in microseconds, for about ``seconds`` of calls (at least 200)."""
    for _ in range(20):  # warm up
        fn(bodies)
    start = time.perf_counter()
    fn(bodies)
    once = max(time.perf_counter() - start, 1e-7)
    reps = int(min(max(seconds / once, 200), 200_000))
    out = []
    clock = time.perf_counter_ns
    gc.disable()
    try:
        for _ in range(reps):
            t0 = clock()
            fn(bodies)
            out.append((clock() - t0) / 1000.0)
    finally:
        gc.enable()
    return out


def p99(samples: list[float]) -> float:
    return statistics.quantiles(samples, n=100, method="inclusive")[98]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="time per size and method")
    parser.add_argument("--seed", type=int, default=1995)
    parser.add_argument("--checks", type=int, default=50, help="random cases checked per size")
    args = parser.parse_args(argv)

    rng = random.Random(args.seed)
    cases = {n: [[random_belief(rng) for _ in range(n)] for _ in range(args.checks)] for n in SIZES}
    checked = 0
    for n, sets in cases.items():
        for i, bodies in enumerate(sets):
            check_agree(combine(bodies), naive_combine(bodies), f"{n} bodies, case {i}")
            array = np.asarray([b.as_tuple() for b in bodies], dtype=float)
            check_agree(combine_array(array), naive_combine(bodies), f"{n} bodies, case {i} (array)")
            checked += 1

    print(f"# combine vs naive pairwise Dempster (seed {args.seed}; "
          f"{checked} cases agree within {TOLERANCE:g})")
    print("| bodies | combine median µs | combine p99 µs | pairwise median µs | pairwise p99 µs "
          "| pairwise / combine | combine_array median µs |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for n in SIZES:
        bodies = cases[n][0]
        fast = time_calls(combine, bodies, args.seconds)
        slow = time_calls(naive_combine, bodies, args.seconds)
        array = np.asarray([b.as_tuple() for b in bodies], dtype=float)
        core = time_calls(combine_array, array, args.seconds)
        fm, sm = statistics.median(fast), statistics.median(slow)
        print(f"| {n} | {fm:.1f} | {p99(fast):.1f} | {sm:.1f} | {p99(slow):.1f} | {sm / fm:.2f} "
              f"| {statistics.median(core):.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

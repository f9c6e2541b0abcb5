"""Recall from a large case library: time per recall and the memory one recall takes.

    python benchmarks/bench_caselibrary.py [--sizes 20000 300000] [--repeat 5] [--keep DIR]

For each size N the script writes a case library of N cases (in one transaction, straight into
the schema ``CaseLibrary`` creates), all of the knowledge base ``hallway_door`` and all with the
failure signature that is then recalled: the worst case, every stored case matches.  70 % are
successes with one of five repaired plans, 30 % failures; each case has two causes and two
schemes, like a handled round of scenario 09b.

Then, in a fresh interpreter per size (so one size's memory does not count for the next):

* time: the median (and min, max) of ``--repeat`` calls of ``CaseLibrary.recall`` after one
  warm-up call (``time.perf_counter``);
* memory: the peak of Python allocations during one recall (``tracemalloc``), and the growth of
  the process's peak resident set size over one recall (``ru_maxrss`` after, minus the resident
  set before), which also counts SQLite's own memory.

The handler recalls once per handling round, within the handling deadline (2 s in hallway_door).
Prints a table; asserts nothing.  Run it with ``PYTHONPATH=<another checkout>`` to measure that
checkout's case library.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import random
import resource
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if importlib.util.find_spec("sfxeh") is None:
    sys.path.insert(0, str(ROOT))

from sfxeh.handling.caselibrary import CaseLibrary, Signature  # noqa: E402

KNOWLEDGE = "hallway_door"
SIGNATURE = Signature("door", ("high_conflict",), ("bw_camera", "color_camera", "ultrasonics"),
                      (("light_intensity", "ok"),))
CAUSES = [{"type": "environmental_change", "sensors": ["bw_camera"], "precondition": "light_intensity"},
          {"type": "sensor_malfunction", "sensors": ["ultrasonics"], "precondition": None}]
SCHEMES = [["environmental_change:light_intensity", "prune"], ["sensor_malfunction:ultrasonics", "prune"]]


def _plan(variant: int) -> dict[str, object]:
    sensors = ["color_camera", "ir_camera", "bw_camera", "ultrasonics", "thermal"][: 2 + variant % 4]
    return {"id": "door", "percept": "door",
            "bodies": [{"description": f"d{i}", "sensors": [s]} for i, s in enumerate(sensors)],
            "variant": variant}


def build(path: Path, count: int, seed: int = 1993) -> None:
    """A case library of ``count`` cases with the recalled signature."""
    CaseLibrary(path).close()
    rng = random.Random(seed)
    signature_json = json.dumps(SIGNATURE.as_dict())
    plans = [json.dumps(_plan(v)) for v in range(5)]
    belief = json.dumps({"support": 1.0, "against": 0.0, "dontknow": 0.0, "conflict": 0.0})
    rows = []
    for index in range(count):
        success = rng.random() < 0.7
        rows.append((1.7e9 + index, KNOWLEDGE, "door", SIGNATURE.key(), signature_json,
                     json.dumps(CAUSES), json.dumps(SCHEMES), "prune",
                     rng.choice(plans) if success else None, belief if success else None,
                     int(success)))
    with sqlite3.connect(path) as connection:
        connection.executemany(
            "INSERT INTO cases (created, knowledge, percept, signature, signature_json, "
            "causes_json, schemes_json, action, plan_json, belief_json, success) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)
    connection.close()


def _resident_kib() -> int:
    with open("/proc/self/statm") as statm:
        pages = int(statm.read().split()[1])
    return pages * resource.getpagesize() // 1024


def child(path: Path, repeat: int) -> dict[str, float]:
    """Measure recall on ``path`` in this (fresh) interpreter."""
    library = CaseLibrary(path)
    before = _resident_kib()
    memory = library.recall(KNOWLEDGE, SIGNATURE)  # warm-up, and the resident-set measurement
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        library.recall(KNOWLEDGE, SIGNATURE)
        times.append(time.perf_counter() - started)
    tracemalloc.start()
    library.recall(KNOWLEDGE, SIGNATURE)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"median_ms": statistics.median(times) * 1000, "min_ms": min(times) * 1000,
            "max_ms": max(times) * 1000, "python_peak_mib": peak / 2**20,
            "rss_growth_mib": max(peak_rss, 0) / 1024, "cases": memory.cases,
            "plans": len(memory.plans)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[20000, 300000])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--keep", type=Path, help="build the libraries here and keep them")
    parser.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.repeat)))
        return
    folder = args.keep or Path(tempfile.mkdtemp(prefix="sfxeh-bench-cases-"))
    folder.mkdir(parents=True, exist_ok=True)
    print(f"{'cases':>8} {'median ms':>10} {'min ms':>8} {'max ms':>8} {'py peak MiB':>12} "
          f"{'RSS +MiB':>9} {'recalled':>9} {'plans':>6}")
    for size in args.sizes:
        path = folder / f"cases-{size}.sqlite"
        if not path.exists():
            build(path, size)
        out = subprocess.run([sys.executable, __file__, "--child", str(path), "--repeat",
                              str(args.repeat)], check=True, capture_output=True, text=True)
        result = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"{size:>8} {result['median_ms']:>10.1f} {result['min_ms']:>8.1f} "
              f"{result['max_ms']:>8.1f} {result['python_peak_mib']:>12.2f} "
              f"{result['rss_growth_mib']:>9.2f} {result['cases']:>9} {result['plans']:>6}")
        if args.keep is None:
            for leftover in folder.glob(f"cases-{size}.sqlite*"):
                leftover.unlink()
    if args.keep is None:
        folder.rmdir()


if __name__ == "__main__":
    main()

"""Fault-injection campaigns (sfxeh.running.campaign) on hallway_door's closed loop: throughput per core,
scaling from 1 to 2 local worker processes, and the Dask path's cost per batch.

1. **Per core**: ``--cases`` cases run serially in this process (each method, after the
   workers' warm-up), from the case records' own timings: the median milliseconds per case in
   injection, extraction and handling, and the cases per second of the whole loop (wall clock
   over the cases, record writing included).
2. **Scaling**: the same cases on the local-process executor with 1 worker and with 2, timed
   from the first finished batch to the last (so the workers' start-up is left out) and with
   the start-up; efficiency = (rate with 2 / rate with 1) / 2.  The target is at least 80 %.
3. **Dask**: on a LocalCluster of one worker process, ``--batches`` empty batches submitted one
   after another (the batch function with no case: the round trip alone) against the same
   call inline, and a batch result's size and the time the campaign's own process spends to
   write it (JSON, atomic rename); with those, a projection of the scheduling share for 100
   workers -- stated as a projection, not measured.

    python benchmarks/bench_campaign.py [--cases 60] [--batch-size 10] [--batches 30]

Writes ``benchmarks/results/campaign.json``.  Medians and ratios; the load average is printed
at the start and the end, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sfxeh.running.campaign import (Batch, Campaign, Store, run_batch, runner_for,  # noqa: E402
                            spec_for)


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"{one:.2f} (5 min {five:.2f})"


def per_core(cases: int, method: str) -> dict[str, Any]:
    spec = spec_for("hallway_door", seed=11, cases=cases, methods=(method,), batch_size=cases)
    runner = runner_for(spec, method)  # built and warmed up outside the timing
    records = []
    started = time.perf_counter()
    for index in range(cases):
        records.append(runner.run(spec.seed, index))
    seconds = time.perf_counter() - started
    ok = [r for r in records if not r.get("error")]

    def median(key: str) -> float:
        values = [float(r[key]) for r in ok if r.get(key) is not None]
        return round(statistics.median(values), 3) if values else float("nan")

    def mean(key: str) -> float:
        return sum(float(r.get(key) or 0.0) for r in ok) / max(1, len(ok))

    handled = [float(r["handling_ms"]) for r in ok if r.get("failed")]
    per_case = 1000 * seconds / cases
    split = {key: round(mean(key), 3) for key in ("injection_ms", "extraction_ms", "handling_ms")}
    return {"method": method, "cases": cases, "errors": len(records) - len(ok),
            "cases_per_second": round(cases / seconds, 2),
            "ms_per_case": round(per_case, 3),
            "mean_ms": {**split, "rest": round(per_case - sum(split.values()), 3)},
            "injection_ms_median": median("injection_ms"),
            "extraction_ms_median": median("extraction_ms"),
            "handling_ms_median_all": median("handling_ms"),
            "handling_ms_median_failed": round(statistics.median(handled), 3) if handled else None}


def scaling(cases: int, batch_size: int, workers: int) -> dict[str, Any]:
    spec = spec_for("hallway_door", seed=12, cases=cases, methods=("sfxeh",),
                    batch_size=batch_size)
    stamps: list[tuple[float, int]] = []
    with tempfile.TemporaryDirectory() as folder:
        campaign = Campaign(spec, Path(folder) / "out", executor="processes", workers=workers)
        started = time.perf_counter()
        campaign.run(progress=lambda done, total: stamps.append((time.perf_counter(), done)))
        whole = time.perf_counter() - started
    (first_t, first_done), (last_t, last_done) = stamps[1], stamps[-1]
    steady = (last_done - first_done) / (last_t - first_t) if last_t > first_t else float("nan")
    return {"workers": workers, "cases": cases, "seconds": round(whole, 3),
            "cases_per_second_with_startup": round(cases / whole, 2),
            "cases_per_second_steady": round(steady, 2)}


def dask_overhead(batches: int, batch_size: int) -> dict[str, Any]:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        return {"skipped": "distributed is not installed (pip install 'sfxeh[cluster]')"}
    spec = spec_for("hallway_door", seed=13, cases=batch_size, methods=("sfxeh",),
                    batch_size=batch_size)
    empty = Batch(0, 0, 0)
    inline = []
    run_batch(spec, empty)
    for _ in range(batches):
        started = time.perf_counter()
        run_batch(spec, empty)
        inline.append(time.perf_counter() - started)
    trips = []
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.submit(run_batch, spec, empty, pure=False).result()  # the worker's runner built
        for _ in range(batches):
            started = time.perf_counter()
            client.submit(run_batch, spec, empty, pure=False).result()
            trips.append(time.perf_counter() - started)
    full = run_batch(spec, Batch(0, 0, batch_size))
    records = full["records"]
    full = {**full, "records": [records[i % len(records)] for i in range(200)], "stop": 200}
    writes = []
    with tempfile.TemporaryDirectory() as folder:
        store = Store(Path(folder))
        for _ in range(5):
            started = time.perf_counter()
            store.write(full)
            writes.append(time.perf_counter() - started)
    per_case = float(full["worker"]["seconds"]) / batch_size  # from the real batch
    overhead = statistics.median(trips) - statistics.median(inline)
    write = statistics.median(writes)
    batch_seconds = per_case * 200  # a batch of the default maximum size
    workers = 100
    return {
        "round_trip_ms_median": round(1000 * statistics.median(trips), 3),
        "inline_ms_median": round(1000 * statistics.median(inline), 3),
        "overhead_ms_per_batch": round(1000 * overhead, 3),
        "batch_result_bytes_200_cases": len(json.dumps(full)),
        "write_ms_per_batch": round(1000 * write, 3),
        "seconds_per_case_in_worker": round(per_case, 4),
        "projection_100_workers": {
            "note": "a projection from the measured numbers, not a measurement",
            "batch_size": 200, "batch_seconds": round(batch_seconds, 2),
            "batches_per_second": round(workers / batch_seconds, 2),
            "client_busy_share": round(workers / batch_seconds * (overhead + write), 4),
            "efficiency_per_worker": round(batch_seconds / (batch_seconds + overhead), 4)},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=60)
    parser.add_argument("--batch-size", type=int, default=10)
    parser.add_argument("--batches", type=int, default=30)
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results")
    args = parser.parse_args()
    result: dict[str, Any] = {"load_start": load(), "cpus": os.cpu_count()}
    print(f"load average at the start: {result['load_start']}, {os.cpu_count()} CPUs")
    result["per_core"] = [per_core(args.cases, m) for m in ("paper", "sfxeh")]
    print("| method | cases/s (one core) | ms/case | injection ms mean / median | extraction "
          "ms mean / median | handling ms mean / median | rest ms (draw, masking, record) | "
          "handling ms median (failed) | errors |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for row in result["per_core"]:
        means = row["mean_ms"]
        print(f"| {row['method']} | {row['cases_per_second']} | {row['ms_per_case']} | "
              f"{means['injection_ms']} / {row['injection_ms_median']} | "
              f"{means['extraction_ms']} / {row['extraction_ms_median']} | "
              f"{means['handling_ms']} / {row['handling_ms_median_all']} | {means['rest']} | "
              f"{row['handling_ms_median_failed']} | {row['errors']} |")
    runs = [scaling(args.cases * 2, args.batch_size, w) for w in (1, 2)]
    result["scaling"] = runs
    steady = runs[1]["cases_per_second_steady"] / runs[0]["cases_per_second_steady"] / 2
    whole = (runs[1]["cases_per_second_with_startup"]
             / runs[0]["cases_per_second_with_startup"] / 2)
    result["efficiency_steady"] = round(steady, 3)
    result["efficiency_with_startup"] = round(whole, 3)
    print("| workers | cases | seconds | cases/s with start-up | cases/s steady |")
    print("|---:|---:|---:|---:|---:|")
    for row in runs:
        print(f"| {row['workers']} | {row['cases']} | {row['seconds']} | "
              f"{row['cases_per_second_with_startup']} | {row['cases_per_second_steady']} |")
    print(f"scaling efficiency 1 -> 2 workers: {100 * steady:.0f} % steady, "
          f"{100 * whole:.0f} % with start-up (target >= 80 %)")
    result["dask"] = dask_overhead(args.batches, args.batch_size)
    print("dask:", json.dumps(result["dask"], indent=2))
    result["load_end"] = load()
    print(f"load average at the end: {result['load_end']}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "campaign.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()

"""Campaign scaling: 1 and 2 local worker processes, 1 and 2 Dask workers, on >= 2,000 cases.

    python benchmarks/bench_scaling.py [--cases 2000] [--rounds 1] [--baseline PATH] [--out DIR]

Each configuration is a fresh interpreter (``--worker``) that runs hallway_door's campaign
(both methods, the default batch size) into a temporary folder: ``processes`` with 1 and 2
workers, ``dask`` on a LocalCluster of 1 and 2 worker processes of one thread each.  With
``--baseline PATH`` (an sfxeh exported from another commit, e.g. ``git archive REV | tar -x -C
PATH``) every configuration also runs with that sfxeh, alternately with this checkout's, so
both see the same load.  For each run:

* **wall**: cases a second, whole (start-up included) and steady (first finished batch to last);
* **CPU**: the campaign process's own CPU time (writing batches, and Dask's scheduler and client
  threads) and its workers' (``RUSAGE_CHILDREN`` once they are gone: start-up included), per
  case;
* the **CPU-bound scaling** from 1 to 2 workers: 2 x (worker CPU per case with 1) / (worker CPU
  per case with 2), what two idle cores would give when the workers do not wait on each other --
  the campaign process's share shown beside it.  On a machine shared with other work the wall
  clock says how many cores the campaign got, not how it scales; the CPU time per case is what
  that load disturbs least.

Then the **projection to 100 workers**: the campaign process's CPU time to take one finished
batch, measured on a real batch's records at 8 to 512 cases, both as it was (unpickle the records,
clean and encode them, write the file) and as it is (unpickle the text the worker made, write
it), fitted as a part per batch and a part per case, against a worker's CPU per case: the busy
share of the campaign process with 100 workers and the smallest batch size that keeps it under
half busy -- a projection, not a measurement (Dask's scheduler, a process of its own on a real
cluster, is not in it; ``bench_campaign.py`` measures its round trip per batch).

Writes ``DIR/scaling.json``; the load average is printed with every run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
CONFIGURATIONS = (("processes", 1), ("processes", 2), ("dask", 1), ("dask", 2))


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"{one:.2f} (5 min {five:.2f})"


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def worker(executor: str, workers: int, cases: int, batch_size: int | None) -> dict[str, Any]:
    import sfxeh
    from sfxeh.running.campaign import Campaign, spec_for

    spec = spec_for("hallway_door", seed=21, cases=cases,
                    **({"batch_size": batch_size} if batch_size else {}))
    stamps: list[tuple[float, int, float]] = []
    children, cpu = _children_cpu(), time.process_time()
    with tempfile.TemporaryDirectory() as folder:
        cluster = client = None
        if executor == "dask":
            from distributed import Client, LocalCluster

            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        started = time.perf_counter()
        try:
            campaign = Campaign(spec, Path(folder) / "out", executor=executor, workers=workers,
                                scheduler=client)
            outcome = campaign.run(
                progress=lambda done, total: stamps.append((time.perf_counter(), done,
                                                            time.process_time())))
            whole = time.perf_counter() - started
            parent = time.process_time() - cpu
        finally:
            if client is not None:
                client.close()
                cluster.close()  # type: ignore[union-attr]
        report = outcome.report
    (first_t, first_done, first_cpu), (last_t, last_done, last_cpu) = stamps[1], stamps[-1]
    runs = cases * len(spec.methods)
    return {
        "sfxeh": str(Path(sfxeh.__file__).resolve().parent.parent),
        "executor": executor, "workers": workers, "cases": cases, "runs": runs,
        "batch_size": spec.batch_size, "batches": spec.batch_count(),
        "seconds": whole, "cases_per_s": cases / whole,
        "cases_per_s_steady": (last_done - first_done) / (last_t - first_t),
        "parent_cpu_s": parent,
        # the campaign process between its first finished batch and its last: per batch
        "parent_cpu_s_per_batch_steady": (last_cpu - first_cpu) / max(1, len(stamps) - 2),
        "workers_cpu_s": _children_cpu() - children,
        "batches_cpu_s": report["timings"].get("batches_cpu_seconds"),
        "complete": report["complete"], "load": load()}


def _run(root: Path, executor: str, workers: int, cases: int, batch_size: int | None
         ) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(root))
    command = [sys.executable, __file__, "--worker", executor, str(workers), "--cases", str(cases)]
    if batch_size:
        command += ["--batch-size", str(batch_size)]
    done = subprocess.run(command, env=env, check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _median(runs: list[dict[str, Any]], key: str) -> float:
    return statistics.median(float(r[key]) for r in runs)


def campaign_process_cost(sizes: tuple[int, ...] = (8, 32, 128, 512), repeats: int = 9
                          ) -> dict[int, dict[str, float]]:
    """The campaign process's CPU milliseconds to take one finished batch of ``size`` cases
    (both methods), from a real batch's records: as it was (unpickle the records, clean them,
    encode them, write the file) and as it is (unpickle the text the worker made, write it)."""
    import pickle

    from sfxeh.running.campaign import Batch, Store, batch_text, run_batch, spec_for

    spec = spec_for("hallway_door", seed=5, cases=16, batch_size=16)
    real = run_batch(spec, Batch(0, 0, 16))
    out: dict[int, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as folder:
        store = Store(Path(folder))
        for size in sizes:
            content = {**real, "stop": size,
                       "records": [real["records"][i % len(real["records"])]
                                   for i in range(2 * size)]}
            as_records, as_text = pickle.dumps(content), pickle.dumps(batch_text(content))
            cost = {}
            for label, payload, write in (
                    ("records", as_records, lambda c: store.write(c)),
                    ("text", as_text, lambda c: store.write(c, 0))):
                times = []
                for _ in range(repeats):
                    started = time.process_time()
                    write(pickle.loads(payload))
                    times.append(time.process_time() - started)
                cost[label] = 1000 * statistics.median(times)
            out[size] = cost
    return out


def project(worker_case: float, busy_limit: float = 0.5) -> dict[str, Any]:
    """The campaign process at 100 workers (see the module): its CPU per batch fitted as
    fixed + per case x size, both ways of taking a batch; the batch size that keeps it under
    ``busy_limit`` busy."""
    costs = campaign_process_cost()
    sizes = sorted(costs)
    result: dict[str, Any] = {"note": "a projection from measured CPU times, not a measurement",
                              "worker_cpu_ms_per_case": 1000 * worker_case,
                              "campaign_process_cpu_ms_per_batch": costs}
    for label in ("records", "text"):
        small, big = sizes[0], sizes[-1]
        per_case = max((costs[big][label] - costs[small][label]) / (big - small), 0.0) / 1000
        fixed = max(costs[small][label] / 1000 - per_case * small, 0.0)
        # 100 workers finish 100 / (b * worker_case) batches a second; the campaign process
        # spends fixed + per_case * b on each: busy = 100 * (fixed + per_case * b) / (b * worker_case)
        floor = 100 * per_case / worker_case
        needed = (None if floor >= busy_limit else
                  max(1, int(-(-100 * fixed // (busy_limit * worker_case - 100 * per_case)))))
        result[label] = {"fixed_ms_per_batch": 1000 * fixed, "ms_per_case": 1000 * per_case,
                         "busy_share_floor": floor, "batch_size_for_half_busy": needed,
                         "busy_share_at_200": 100 * (fixed + per_case * 200) / (200 * worker_case)}
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--baseline", type=Path)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    parser.add_argument("--batch-size", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker[0], int(args.worker[1]), args.cases,
                                args.batch_size)))
        return
    roots = {"this": REPO}
    if args.baseline:
        roots["baseline"] = args.baseline.resolve()
    print(f"load average at the start: {load()}, {os.cpu_count()} CPUs", flush=True)
    results: dict[str, dict[str, list[dict[str, Any]]]] = {
        name: {f"{e} {w}": [] for e, w in CONFIGURATIONS} for name in roots}
    for round_ in range(args.rounds):
        for executor, workers in CONFIGURATIONS:
            for name, root in roots.items():
                run = _run(root, executor, workers, args.cases, None)
                results[name][f"{executor} {workers}"].append(run)
                print(f"round {round_ + 1} {name:8} {executor:9} {workers}: "
                      f"{run['cases_per_s']:6.1f} cases/s ({run['cases_per_s_steady']:6.1f} "
                      f"steady), CPU per case: workers {1000 * run['workers_cpu_s'] / run['cases']:.2f} ms, "
                      f"campaign process {1000 * run['parent_cpu_s'] / run['cases']:.2f} ms; "
                      f"load {run['load']}", flush=True)
    summary: dict[str, Any] = {}
    for name, configurations in results.items():
        rows = {}
        for label, runs in configurations.items():
            rows[label] = {key: _median(runs, key) for key in
                           ("cases_per_s", "cases_per_s_steady", "parent_cpu_s",
                            "workers_cpu_s")}
            rows[label]["cpu_ms_per_case"] = 1000 * rows[label]["workers_cpu_s"] / args.cases
            in_cases = [r["batches_cpu_s"] for r in runs if r.get("batches_cpu_s")]
            rows[label]["case_cpu_ms_per_case"] = (1000 * statistics.median(in_cases) / args.cases
                                                   if in_cases else None)
            rows[label]["parent_ms_per_case"] = 1000 * rows[label]["parent_cpu_s"] / args.cases
        for executor in ("processes", "dask"):
            one, two = rows[f"{executor} 1"], rows[f"{executor} 2"]
            summary.setdefault(name, {})[executor] = {
                "wall_scaling": two["cases_per_s"] / one["cases_per_s"],
                "wall_scaling_steady": two["cases_per_s_steady"] / one["cases_per_s_steady"],
                "cpu_bound_scaling": 2 * one["cpu_ms_per_case"] / two["cpu_ms_per_case"],
                # from the batches' own CPU seconds (the workers' start-up left out), where the
                # sfxeh records them
                "cpu_bound_scaling_in_cases": (
                    2 * one["case_cpu_ms_per_case"] / two["case_cpu_ms_per_case"]
                    if one["case_cpu_ms_per_case"] and two["case_cpu_ms_per_case"] else None),
                "parent_share_at_2": two["parent_ms_per_case"] / (two["cpu_ms_per_case"] / 2),
            }
        summary[name]["rows"] = rows
    one_worker = summary["this"]["rows"]["processes 1"]
    worker_case = (one_worker["case_cpu_ms_per_case"] or one_worker["cpu_ms_per_case"]) / 1000
    projection = project(worker_case)
    print()
    for name in roots:
        print(f"{name}:")
        print("| executor | workers | cases/s | steady | worker CPU ms/case (start-up incl.) | "
              "in the cases | campaign process CPU ms/case |")
        print("|---|---:|---:|---:|---:|---:|---:|")
        for label, row in summary[name]["rows"].items():
            executor, workers = label.split()
            print(f"| {executor} | {workers} | {row['cases_per_s']:.1f} | "
                  f"{row['cases_per_s_steady']:.1f} | {row['cpu_ms_per_case']:.2f} | "
                  f"{row['case_cpu_ms_per_case'] or float('nan'):.2f} | "
                  f"{row['parent_ms_per_case']:.2f} |")
        for executor in ("processes", "dask"):
            s = summary[name][executor]
            print(f"{executor}: 1 -> 2 workers {s['wall_scaling']:.2f}x by the wall clock "
                  f"({s['wall_scaling_steady']:.2f}x steady), {s['cpu_bound_scaling']:.2f}x "
                  f"CPU-bound ({s['cpu_bound_scaling_in_cases'] or float('nan'):.2f}x in the "
                  f"cases); campaign process at 2 workers: {100 * s['parent_share_at_2']:.1f} % "
                  "of a core per worker core")
    print("projection to 100 workers:", json.dumps(
        projection, indent=2, default=str))
    print(f"load average at the end: {load()}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "scaling.json").write_text(json.dumps(
        {"summary": summary, "runs": results, "projection": projection, "load_end": load(),
         "args": vars(args)}, indent=2, default=str) + "\n")


if __name__ == "__main__":
    main()

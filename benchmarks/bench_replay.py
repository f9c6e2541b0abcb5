"""Replay throughput: ``sfxeh replay``'s work on the shipped Killian bag, on one core.

    python benchmarks/bench_replay.py [--repeats 5] [--small] [--frame-hz HZ] [--bag DIR]
                                      [--compare PATH] [--cpu N] [--out DIR]

The bag is built into a temporary folder by ``scenarios/data/make_bag.py`` (``--small``: its
12-second log from the shipped files; ``--frame-hz 10``: the full log with both cameras at 10
frames a second instead of the script's 1, the issue's "10 Hz log with 480 x 480 frames"), or
read from ``--bag``.  Each repeat is a fresh interpreter (``--worker``) that pins itself to one
CPU (``--cpu``, default the first it may use; ``--cpu -1`` leaves it free) before anything is
imported, so OpenCV's threads and the sensor-module thread share that core; after a short
warm-up (the first 200 samples: rosbags' type store, OpenCV, the sensor modules) it reports:

* **whole**: what ``sfxeh replay --json`` does but printing: the bag read and decoded
  (``BagSource``), the perceptual process run over it, each record made JSON and counted by the
  replay's ``Summary``; cycles per second of wall-clock time and times faster than real time (log
  seconds over wall seconds), and the same per second of the process's CPU time (all its
  threads), which a machine shared with other work disturbs less;
* **split**: the same again in two passes with timers: reading and decoding the bag alone (every
  sample into a list), then the process over that list, its time split into extraction (the
  feature extractors, ``extract_beliefs``), handling (``ExceptionHandler.handle``: SFX and, on a
  failure, SFX-EH with its tests), restore tests and the rest (the world, staleness, the record);
* **hand-off**: every sensor-module call that went through the thread runner (extractors, tests,
  restore tests): how many, in how many hand-offs to the runner's thread, and the time the
  caller waited less the time the functions took on that thread (``sensormodule.call`` timed
  there), in all and per call.

Medians over ``--repeats``.  ``--compare PATH`` runs each repeat twice, once with the sfxeh at
PATH (a checkout, e.g. ``git archive REV | tar -x -C PATH``) and once with this checkout's,
alternately, on the same bag, prints both side by side and checks that both gave the same cycle
records (everything but ``elapsed_ms``).  Results go to ``--out``/replay.json.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent


def _early_setup(argv: list[str]) -> None:
    """Pin to one CPU and put the chosen sfxeh first, before sfxeh, numpy or OpenCV load."""
    if "--worker" not in argv:
        return
    cpu = int(argv[argv.index("--cpu") + 1]) if "--cpu" in argv else -1
    if cpu >= 0 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu})
    root = Path(argv[argv.index("--sfxeh") + 1]).resolve() if "--sfxeh" in argv else REPO
    sys.path.insert(0, str(root))


_early_setup(sys.argv)

import argparse  # noqa: E402
import hashlib  # noqa: E402
import importlib.util  # noqa: E402
import itertools  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from typing import Any, Callable  # noqa: E402


# -- one repeat, in a fresh interpreter ------------------------------------------------------------


class Timer:
    """Wraps a callable and sums the time spent in it (not re-entrant)."""

    def __init__(self, function: Callable[..., Any]) -> None:
        self.function = function
        self.seconds = 0.0
        self.calls = 0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        started = time.perf_counter()
        try:
            return self.function(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - started
            self.calls += 1


def _digest(records: list[dict[str, Any]]) -> str:
    """What the records say, but how long each cycle took."""
    text = json.dumps([{k: v for k, v in r.items() if k != "elapsed_ms"} for r in records],
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _overran(record: Any, data: dict[str, Any]) -> bool:
    """Whether a call of this cycle was cut short by its budget or the handling's deadline (on a
    loaded machine this makes a run's records differ from the others')."""
    if "within its budget" in json.dumps(data):  # an extractor's or a restore test's
        return True
    result = record.result
    return result is not None and any(
        r.classification.deadline_reached or any(t.outcome == "timeout"
                                                 for t in r.classification.tests)
        for r in result.rounds)


def _whole(bag: Path, limit: int | None = None) -> dict[str, Any]:
    from sfxeh import PerceptualProcess, load_knowledge
    from sfxeh.io import rosbag
    from sfxeh.knowledge import resolve_knowledge_path
    from sfxeh.io.cyclerecord import Summary

    kb = load_knowledge(resolve_knowledge_path("hallway_door"))
    started, cpu = time.perf_counter(), time.process_time()
    source = rosbag.BagSource(bag, kb, rosbag.topic_map(kb))
    process = PerceptualProcess(kb)
    summary = Summary()
    records, overran = [], 0
    for record in process.run(itertools.islice(source, limit)):
        records.append(summary.add(record))
        overran += _overran(record, records[-1])
    wall = time.perf_counter() - started
    cpu = time.process_time() - cpu
    log = records[-1]["stamp"] - records[0]["stamp"]
    return {"cycles": len(records), "log_s": log, "wall_s": wall, "cpu_s": cpu,
            "overran": overran,
            "cycles_per_s": len(records) / wall, "real_time": log / wall,
            "cycles_per_cpu_s": len(records) / cpu, "real_time_cpu": log / cpu,
            "digest": _digest(records)}


def _split(bag: Path) -> dict[str, Any]:
    from sfxeh import PerceptualProcess, load_knowledge
    from sfxeh.io import rosbag
    try:  # where the runner's thread looks ``call`` up: the calling module since the split
        from sfxeh.sensing import calling as sensormodule
    except ImportError:  # an sfxeh from before it
        from sfxeh.sensing import sensormodule  # type: ignore[no-redef]
    from sfxeh.running import process as process_module
    from sfxeh.knowledge import resolve_knowledge_path

    kb = load_knowledge(resolve_knowledge_path("hallway_door"))
    started = time.perf_counter()
    source = rosbag.BagSource(bag, kb, rosbag.topic_map(kb))
    samples = list(source)
    read_s = time.perf_counter() - started

    # The hand-off: the caller's wait in the runner less the function's time on its thread.
    inner = Timer(sensormodule.call)
    sensormodule.call = inner  # the runner's thread looks ``call`` up in the module
    outer = {name: Timer(getattr(sensormodule.Runner, name))
             for name in ("run", "_hand_over") if hasattr(sensormodule.Runner, name)}
    for name, timer in outer.items():
        setattr(sensormodule.Runner, name,
                lambda self, *a, _t=timer, **k: _t(self, *a, **k))
    extract = Timer(process_module.extract_beliefs)
    process_module.extract_beliefs = extract
    try:
        process = PerceptualProcess(kb)
        handle = Timer(process.handler.handle)
        process.handler.handle = handle  # type: ignore[method-assign]
        restore = Timer(process._restore)
        process._restore = restore  # type: ignore[method-assign]
        started = time.perf_counter()
        records = list(process.run(samples))
        process_s = time.perf_counter() - started
    finally:
        sensormodule.call = inner.function
        for name, timer in outer.items():
            setattr(sensormodule.Runner, name, timer.function)
        process_module.extract_beliefs = extract.function
    cycles = len(records)
    waited = sum(t.seconds for t in outer.values())
    handoff = waited - inner.seconds
    per_cycle = 1000.0 / cycles
    return {
        "samples": len(samples), "read_s": read_s, "process_s": process_s,
        "read_ms": read_s * per_cycle, "process_ms": process_s * per_cycle,
        "extraction_ms": extract.seconds * per_cycle, "handling_ms": handle.seconds * per_cycle,
        "restore_ms": restore.seconds * per_cycle,
        "rest_ms": (process_s - extract.seconds - handle.seconds - restore.seconds) * per_cycle,
        "module_calls": inner.calls, "module_ms": inner.seconds * per_cycle,
        "hand_offs": sum(t.calls for t in outer.values()),
        "handoff_ms": handoff * per_cycle,
        "handoff_us_per_call": 1e6 * handoff / inner.calls if inner.calls else 0.0,
        "handoff_share": handoff / process_s,
        # calls the findings cache answered (an sfxeh with one: sfxeh.sensing.cache)
        "cache_hits": getattr(getattr(process, "findings", None), "hits", None),
    }


def _worker(bag: Path) -> dict[str, Any]:
    import sfxeh

    out = {"sfxeh": str(Path(sfxeh.__file__).resolve().parent.parent),
           "cpus": sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None}
    _whole(bag, limit=200)  # first uses (rosbags' type store, OpenCV, the sensor modules)
    out.update(_whole(bag))
    out.update(_split(bag))
    return out


# -- the driver ------------------------------------------------------------------------------------


def _make_bag(out: Path, small: bool, frame_hz: float | None) -> Path:
    spec = importlib.util.spec_from_file_location("sfxeh_bench_make_bag",
                                                  REPO / "scenarios" / "data" / "make_bag.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    if frame_hz is not None:
        module.FRAME_HZ = frame_hz
    return module.write(out, small)  # type: ignore[no-any-return]


def _run(bag: Path, cpu: int, sfxeh_root: Path | None) -> dict[str, Any]:
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", "--bag", str(bag),
               "--cpu", str(cpu)]
    if sfxeh_root is not None:
        command += ["--sfxeh", str(sfxeh_root)]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"a repeat failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def _median(runs: list[dict[str, Any]]) -> dict[str, Any]:
    return {k: statistics.median(r[k] for r in runs) if isinstance(runs[0][k], (int, float))
            else runs[0][k] for k in runs[0]}


COLUMNS = (
    ("cycles", "cycles", "{:.0f}"), ("cycles_per_s", "cycles/s", "{:.0f}"),
    ("real_time", "x real time", "{:.1f}"), ("cycles_per_cpu_s", "cycles/CPU s", "{:.0f}"),
    ("real_time_cpu", "x real time (CPU)", "{:.1f}"), ("read_ms", "read + decode ms/cycle", "{:.3f}"),
    ("extraction_ms", "extraction ms/cycle", "{:.3f}"),
    ("handling_ms", "handling ms/cycle", "{:.3f}"), ("restore_ms", "restore ms/cycle", "{:.3f}"),
    ("rest_ms", "rest ms/cycle", "{:.3f}"), ("module_calls", "module calls", "{:.0f}"),
    ("hand_offs", "hand-offs", "{:.0f}"),
    ("handoff_us_per_call", "hand-off µs/call", "{:.1f}"),
    ("handoff_ms", "hand-off ms/cycle", "{:.3f}"), ("handoff_share", "hand-off share", "{:.1%}"),
)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--small", action="store_true", help="the 12-second log from the "
                        "shipped files instead of the Killian log")
    parser.add_argument("--frame-hz", type=float, help="camera frames per second in the built "
                        "bag (make_bag.py's FRAME_HZ, 1 by default)")
    parser.add_argument("--bag", type=Path, help="replay this bag instead of building one")
    parser.add_argument("--compare", type=Path, metavar="PATH",
                        help="also time the sfxeh of this checkout, alternately")
    parser.add_argument("--cpu", type=int, help="the CPU to pin to (default: the first allowed; "
                        "-1: not pinned)")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--sfxeh", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(_worker(args.bag)))
        return 0
    cpu = args.cpu if args.cpu is not None else (
        min(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 0)
    with tempfile.TemporaryDirectory(prefix="sfxeh-bench-replay-") as temp:
        try:
            bag = args.bag or _make_bag(Path(temp) / "bag", args.small, args.frame_hz)
        except ImportError as exc:  # the Killian log needs scikit-image and rtb-data
            print(f"bench_replay: cannot build the Killian bag ({exc}): pip install '.[data]', "
                  "or give --small or --bag; nothing measured", file=sys.stderr)
            return 0
        variants: dict[str, Path | None] = {"this checkout": None}
        if args.compare is not None:
            variants = {f"before ({args.compare})": args.compare.resolve(), "after": None}
        load = [os.getloadavg()[0]]
        runs: dict[str, list[dict[str, Any]]] = {label: [] for label in variants}
        for _ in range(args.repeats):  # alternately, so that a busy spell hits both alike
            for label, root in variants.items():
                runs[label].append(_run(bag, cpu, root))
        load.append(os.getloadavg()[0])
    rows = {label: _median(done) for label, done in runs.items()}
    digests = {r["digest"] for done in runs.values() for r in done}
    print(f"bag: {'--bag ' + str(args.bag) if args.bag else ('small' if args.small else 'Killian')}"
          f"{f', frames at {args.frame_hz:g} Hz' if args.frame_hz else ''}; "
          f"{f'pinned to CPU {cpu}' if cpu >= 0 else 'not pinned'}; "
          f"{args.repeats} repeats; load average {load[0]:.1f} at the start, {load[1]:.1f} at "
          f"the end; Python {platform.python_version()}")
    print("| sfxeh | " + " | ".join(title for _, title, _ in COLUMNS) + " |")
    print("|---|" + "---:|" * len(COLUMNS))
    for label, row in rows.items():
        print(f"| {label} | " + " | ".join(fmt.format(row[key]) for key, _, fmt in COLUMNS) + " |")
    if len(rows) == 2:
        before, after = rows.values()
        print(f"\nafter / before cycles per second: {after['cycles_per_s'] / before['cycles_per_s']:.2f}; "
              f"hand-off per call {before['handoff_us_per_call']:.1f} -> "
              f"{after['handoff_us_per_call']:.1f} µs")
    overran = {label: [r["overran"] for r in done] for label, done in runs.items()}
    print(f"same cycle records in every run: {'yes' if len(digests) == 1 else 'NO'}; cycles "
          f"with a call cut short by its budget or the deadline, per run: {overran}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "replay.json").write_text(json.dumps({
        "bag": str(args.bag) if args.bag else ("small" if args.small else "killian"),
        "frame_hz": args.frame_hz, "cpu": cpu, "load_average": load, "runs": runs,
        "medians": rows, "same_records": len(digests) == 1}, indent=2))
    return 0 if len(digests) == 1 else 1


if __name__ == "__main__":
    raise SystemExit(main())

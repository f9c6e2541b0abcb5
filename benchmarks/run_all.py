"""The one entry point for sfxeh's benchmarks: handler latency, then every other bench_*.py.

    python benchmarks/run_all.py [--quick] [--at REV] [--out DIR] [--handler-only] [-- ARGS...]

* ``bench_handler.py`` (handler latency against the plain-Python and CLIPS references, experta's
  costs, profiles, memory soak) writes ``DIR/handler.json`` and prints the latency table;
* this script then draws ``DIR/handler_latency.png`` (median handling time, sensor-module time
  excluded, against bodies of evidence);
* every other ``bench_*.py`` (calls per handling, experta's floor costs, Dempster combination,
  sensor modules, feature extractors, isolation of sensor-module calls) runs last, on the working
  tree's sfxeh (``--handler-only`` leaves them out); ``bench_calls.py``, ``bench_experta.py``
  and ``bench_instructions.py`` write ``DIR/calls.json``, ``DIR/experta.json`` and
  ``DIR/instructions.json`` and, with ``--at``, measure that revision's sfxeh too (instructions
  only where valgrind is installed); ``bench_isolation.py`` writes ``DIR/isolation.json``.

``--at REV`` benchmarks the sfxeh of a git revision (exported with ``git archive`` into a
temporary folder) instead of the working tree, which other people may be editing.  Arguments
after ``--`` go to bench_handler.py unchanged.  A full run takes about ten minutes on two cores,
``--quick`` two to four (the machine is often shared).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def export(rev: str) -> Path:
    """The tree of ``rev`` in a temporary folder (sfxeh/, knowledge/, sensors/, scenarios/)."""
    target = Path(tempfile.mkdtemp(prefix=f"sfxeh-{rev.replace('/', '_')}-"))
    archive = target / "tree.tar"
    with archive.open("wb") as out:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev], stdout=out, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(target, filter="data")
    archive.unlink()
    return target


KINDS = ("missing_data", "high_uncertainty", "high_conflict")


def plot(results: dict[str, Any], path: Path) -> bool:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    rows = results["latency"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), sharey=True)
    styles = {"sfxeh": ("sfxeh", "C3", "o-"), "sfxeh_inline": ("sfxeh, tests inline", "C1", "o--"),
              "baseline": ("plain-Python baseline", "C0", "s-"), "clips": ("CLIPS (clipspy)", "C2", "^-")}
    for ax, kind in zip(axes, KINDS):
        sel = sorted((r for r in rows if r["kind"] == kind), key=lambda r: r["bodies"])
        for name, (label, color, fmt) in styles.items():
            # Excluding sensor-module time (what the targets are about); a handler.json from
            # before that column has only the whole call.
            pts = [(r["bodies"], r[name].get("excl_sensor", r[name])["median_ms"])
                   for r in sel if name in r]
            if pts:
                ax.plot([p[0] for p in pts], [p[1] for p in pts], fmt, color=color, label=label)
        ax.plot([3], [1.0], "k*", markersize=10, label="targets (3: 1 ms, 100: 20 ms)")
        ax.plot([100], [20.0], "k*", markersize=10)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(kind.replace("_", " "))
        ax.set_xlabel("bodies of evidence (3 = the paper's plan)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("median handling time, sensor modules excluded, ms")
    axes[0].legend(fontsize=8, loc="upper left")
    m = results["machine"]
    fig.suptitle(f"Handler latency, {m['date']}, {m['cpu']} ({m['nproc']} cpus), "
                 f"Python {m['python']}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def main() -> int:
    argv = sys.argv[1:]
    passthrough: list[str] = []
    if "--" in argv:
        cut = argv.index("--")
        argv, passthrough = argv[:cut], argv[cut + 1:]
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a short run (a few minutes)")
    parser.add_argument("--at", metavar="REV", help="benchmark sfxeh as committed at REV")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--handler-only", action="store_true",
                        help="leave the other bench_*.py scripts out")
    args = parser.parse_args(argv)

    started = time.perf_counter()
    handler_args = [sys.executable, str(HERE / "bench_handler.py"), "--out", str(args.out)]
    if args.quick:
        handler_args.append("--quick")
    tree: Path | None = None
    if args.at:
        tree = export(args.at)
        revision = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.at],
                                  capture_output=True, text=True, check=True).stdout.strip()
        print(f"benchmarking sfxeh at {args.at} = {revision} (exported to {tree})",
              file=sys.stderr)
        handler_args += ["--sfxeh", str(tree), "--revision", revision]
    subprocess.run(handler_args + passthrough, check=True)

    results = json.loads((args.out / "handler.json").read_text())
    if "latency" in results:
        png = args.out / "handler_latency.png"
        if plot(results, png):
            print(f"plot: {png}", file=sys.stderr)
        else:
            print("matplotlib is not installed: no plot (pip install '.[bench]')", file=sys.stderr)

    if not args.handler_only:
        # Every other bench_*.py, on the working tree's sfxeh; --quick shortens the known ones.
        quick_args = {"bench_dempster.py": ["--seconds", "0.1", "--checks", "10"],
                      "bench_calls.py": ["--quick"],
                      "bench_experta.py": ["--quick"],
                      "bench_sensors.py": ["--repeat", "20"],
                      "bench_extractors.py": ["--repeat", "20"],
                      "bench_instructions.py": ["--reps", "20"],
                      "bench_isolation.py": ["--seconds", "0.5", "--starts", "2",
                                             "--after-work", "30"],
                      "bench_replay.py": ["--repeats", "1", "--small"],
                      "bench_levers.py": ["--sizes", "10", "--seconds", "0.5"],
                      "bench_allocator.py": ["--rounds", "1", "--handlings", "50", "--cases",
                                             "30"],
                      "bench_scaling.py": ["--cases", "200"]}
        # Scripts that take --out and --sfxeh (the exported revision, with --at).
        takes_tree = {"bench_calls.py", "bench_experta.py", "bench_instructions.py"}
        takes_out = takes_tree | {"bench_isolation.py", "bench_replay.py", "bench_levers.py",
                                  "bench_allocator.py", "bench_scaling.py"}
        for script in sorted(HERE.glob("bench_*.py")):
            if script.name == "bench_handler.py":
                continue
            command = [sys.executable, str(script)]
            if args.quick:
                command += quick_args.get(script.name, [])
            if script.name in takes_out:
                command += ["--out", str(args.out)]
            if script.name in takes_tree:
                if tree is not None:
                    command += ["--sfxeh", str(tree)]
            print(f"== {script.name}", file=sys.stderr, flush=True)
            subprocess.run(command, check=True)
    print(f"all benchmarks done in {time.perf_counter() - started:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

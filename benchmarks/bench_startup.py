"""Start-up: what a command pays before it does anything, for the working tree and a revision.

    python benchmarks/bench_startup.py [--at REV] [--repeats N] [--out FILE.json]

Each command runs in a fresh interpreter (``python -c`` calling sfxeh's click group, as the
``sfxeh`` script does), the two trees' runs interleaved so that a load change on a shared machine
hits both alike; medians, p90 and the ratio per command, with the load average before and after.
Also counted: the sfxeh modules and whether experta is loaded after ``import sfxeh`` and after
``import sfxeh.fusion.belief`` (``sfxeh.belief`` in trees before the layered layout).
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
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from run_all import export  # noqa: E402

COMMANDS = {
    "sfxeh --help": ["--help"],
    "sfxeh check hallway_door": ["check", "hallway_door"],
    "sfxeh plan hallway_door": ["plan", "hallway_door"],
}


def _run(tree: Path, args: list[str]) -> float:
    code = ("import sys, time\nt = time.perf_counter()\nfrom sfxeh.cli import main\n"
            f"sys.argv = ['sfxeh'] + {args!r}\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\n")
    env = dict(os.environ, PYTHONPATH=str(tree))
    started = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], cwd=tree, env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - started


def _loaded(tree: Path, module: str) -> dict[str, Any]:
    code = (f"import sys\nimport {module}\n"
            "names = [m for m in sys.modules if m == 'sfxeh' or m.startswith('sfxeh.')]\n"
            "print(len(names), int('experta' in sys.modules), int('cv2' in sys.modules))")
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", code], cwd=tree, env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    total = sum(1 for _ in (tree / "sfxeh").rglob("*.py"))
    return {"module": module, "sfxeh_modules_loaded": int(out[0]), "sfxeh_modules": total,
            "experta": bool(int(out[1])), "cv2": bool(int(out[2]))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--at", default="c7dd084", help="the revision to compare with")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    base = export(args.at)
    trees = {"working tree": ROOT, args.at: base}
    load_before = os.getloadavg()
    times: dict[str, dict[str, list[float]]] = {c: {t: [] for t in trees} for c in COMMANDS}
    for command, argv in COMMANDS.items():
        for _ in range(args.repeats):
            for name, tree in trees.items():
                times[command][name].append(_run(tree, argv))
    load_after = os.getloadavg()
    imports = {name: [_loaded(tree, "sfxeh"),
                      _loaded(tree, "sfxeh.fusion.belief" if (tree / "sfxeh" / "fusion").is_dir()
                              else "sfxeh.belief")]
               for name, tree in trees.items()}
    report: dict[str, Any] = {"load_average": {"before": load_before, "after": load_after},
                              "repeats": args.repeats, "commands": {}, "imports": imports}
    print(f"load average {load_before[0]:.1f} before, {load_after[0]:.1f} after; "
          f"{args.repeats} interleaved runs each")
    print(f"{'command':28} {'working tree':>22} {args.at:>22} {'ratio':>6}")
    for command, by_tree in times.items():
        row = {}
        for name, values in by_tree.items():
            ordered = sorted(values)
            row[name] = {"median_s": statistics.median(values),
                         "p90_s": ordered[min(len(ordered) - 1, int(0.9 * len(ordered)))]}
        ratio = row["working tree"]["median_s"] / row[args.at]["median_s"]
        report["commands"][command] = {**row, "ratio": ratio}
        cells = [f"{row[n]['median_s'] * 1000:7.0f} ms (p90 {row[n]['p90_s'] * 1000:5.0f})"
                 for n in trees]
        print(f"{command:28} {cells[0]:>22} {cells[1]:>22} {ratio:6.2f}")
    for name, rows in imports.items():
        for row in rows:
            print(f"{name}: import {row['module']}: {row['sfxeh_modules_loaded']} of "
                  f"{row['sfxeh_modules']} sfxeh modules, experta {'yes' if row['experta'] else 'no'}, "
                  f"OpenCV {'yes' if row['cv2'] else 'no'}")
    if args.out:
        args.out.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

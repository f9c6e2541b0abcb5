"""Machine instructions per handling, counted by valgrind: a cost measure that load cannot move.

A plain script, not a test:  python benchmarks/bench_instructions.py [--reps N] [--sfxeh PATH]...

Python calls per handling (``bench_calls.py``) miss work that makes no call: attribute reads,
loops, allocation, frozen-dataclass fields (draining only the conflict sets that changed cut 4 %
of a handling's instructions and added calls).  valgrind's callgrind counts every instruction
the process executes; here it counts only those executed inside one ``functools.reduce`` call
that makes the timed handlings (``--collect-atstart=no --toggle-collect=functools_reduce``), so
start-up, imports and the warm-up are left out, and two runs of the same code and data (hash
seed fixed) agree to within a few hundred instructions in 500 million: any change can be judged,
which the wall clock of a shared machine cannot do.

Per case (the paper's plan: scenarios 04, 05 and 01, or ``--scenario``) a child process builds
the handler, handles the case twenty times, then ``--reps`` more times inside the counted call;
the count divided by ``--reps`` is one handling.  The sensor-module functions run once per test
and their findings are reused (the engine's test runner is replaced by a cache of the first
answers), so the count is the handling's own work, without image processing or the thread
hand-off.

``--sfxeh PATH`` (repeatable) counts an sfxeh exported elsewhere (``git archive REV sfxeh
knowledge sensors scenarios | tar -x -C PATH``), so revisions can be compared side by side.
Needs valgrind on the PATH (without it, says so and measures nothing); prints a Markdown table
and writes ``DIR/instructions.json`` (``--out DIR``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
PAPER = {"missing_data": "04", "high_uncertainty": "05", "high_conflict": "01"}

#: The child: handle one scenario with cached sensor findings, ``reps`` times after a warm-up.
CHILD = """
import functools
import sys
sys.path.insert(0, sys.argv[1])
from sfxeh.handling.handler import ExceptionHandler
from sfxeh.common.resources import builtin_root
from sfxeh.io.scenario import load_scenario
from sfxeh import sensing as sensormodule

path = next(iter(sorted((builtin_root() / "scenarios").glob(sys.argv[2] + "_*.yaml"))))
case = load_scenario(path)
handler = ExceptionHandler(case.kb)
answers = {}

def cached(function, query, budget, expected=sensormodule.Finding):
    key = (function, query.sensors)
    if key not in answers:
        answers[key] = sensormodule.call(function, query, expected)
    return answers[key], False

handler.classifier.engine._runner.run = cached
handler.classifier.engine._runner.run_many = None  # every test through cached, one by one
for _ in range(20):
    handler.handle(case.plan, case.beliefs, case.world)
# Only the instructions inside this one C call are counted (--toggle-collect).
functools.reduce(lambda done, _: handler.handle(case.plan, case.beliefs, case.world),
                 range(int(sys.argv[3])), None)
"""


def instructions(tree: Path, scenario: str, reps: int) -> int:
    """valgrind's instruction count of ``reps`` handlings of ``scenario`` in the child."""
    env = dict(os.environ, PYTHONHASHSEED="0")
    out = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
         "--collect-atstart=no", "--toggle-collect=functools_reduce", sys.executable,
         "-c", CHILD, str(tree), scenario, str(reps)],
        capture_output=True, text=True, env=env, check=True)
    found = re.search(r"Collected : (\d+)", out.stderr)
    if found is None:
        raise RuntimeError(f"valgrind printed no instruction count:\n{out.stderr[-2000:]}")
    return int(found.group(1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reps", type=int, default=100, help="handlings counted per case")
    parser.add_argument("--sfxeh", type=Path, action="append",
                        help="an exported sfxeh tree (default: this checkout); repeatable")
    parser.add_argument("--scenario", action="append",
                        help="a shipped scenario's number prefix (default: 04, 05, 01)")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args(argv)
    if shutil.which("valgrind") is None:
        print("valgrind is not installed: no instruction counts", file=sys.stderr)
        return 0
    trees = args.sfxeh or [HERE.parent]
    cases = ({p: p for p in args.scenario} if args.scenario
             else {kind: prefix for kind, prefix in PAPER.items()})
    rows = []
    print("| sfxeh | case | instructions per handling |")
    print("|---|---|---:|")
    for tree in trees:
        for label, prefix in cases.items():
            per = instructions(tree, prefix, args.reps) // args.reps
            rows.append({"sfxeh": str(tree), "case": label, "instructions": per})
            print(f"| {tree} | {label} | {per:,} |", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "instructions.json").write_text(json.dumps({"reps": args.reps, "rows": rows},
                                                           indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Python function calls per handling: a cost measure that machine load does not change.

A plain script, not a test:  python benchmarks/bench_calls.py [--quick] [--out DIR] [--sfxeh PATH]

The wall clock on these shared machines moves by 30 % between runs, so a change worth 5 % cannot
be seen in it.  The number of Python function calls (builtins included) that one handling makes,
counted by cProfile, is within 2 % on every run of the same code and data, and on this workload it
tracks CPU time closely (about 0.35 µs per call here).  This script counts them per handling for
the paper's plan (hallway_door, plan ``door``, with the shipped scenarios 04, 05 and 01: missing
data, high uncertainty, high conflict, real sensor modules) and for the generated knowledge bases
of ``kbgen.py`` (10, 30, 100 and 300 bodies; 10 and 100 with ``--quick``), and splits each count
into where the calls are made: inside the Rete network (the matcher's ``changes``), in the rules'
bodies, in the agenda, in fact construction and declaration, in recovery, in SFX execution and
in building the EHKS.

With ``--sfxeh PATH`` it counts an sfxeh exported elsewhere (``run_all.py --at REV`` passes the
exported revision), so two revisions can be compared call for call.  Prints a Markdown table and
writes ``DIR/calls.json``.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
if "--sfxeh" in sys.argv:  # must take effect before sfxeh is first imported
    sys.path.insert(0, str(Path(sys.argv[sys.argv.index("--sfxeh") + 1]).resolve()))
else:
    sys.path.insert(0, str(HERE.parent))
sys.path.insert(1, str(HERE))

import argparse  # noqa: E402
import cProfile  # noqa: E402
import json  # noqa: E402
import pstats  # noqa: E402
import tempfile  # noqa: E402
from collections import Counter  # noqa: E402
from typing import Any  # noqa: E402

import kbgen  # noqa: E402
from sfxeh.handling.handler import ExceptionHandler  # noqa: E402
from sfxeh.knowledge import load_knowledge  # noqa: E402
from sfxeh.common.resources import builtin_root  # noqa: E402
from sfxeh.io.scenario import load_scenario  # noqa: E402

PAPER = {"missing_data": "04", "high_uncertainty": "05", "high_conflict": "01"}

#: Where a call is counted: the innermost of these functions (by code name) on the stack.
PLACES = {
    "get_activations": "Rete network",
    "changes": "Rete network",          # the matcher's (a FactList property has the name too)
    "update_agenda": "agenda",
    "_update_agenda": "agenda",
    "reset": "engine reset",
    "facts": "EHKS facts built",
    "build_ehks": "EHKS frame built",
    "execute": "SFX execution",
    "recover": "recovery",
    "_run_test": "tests (sensor-module call excluded)",
    "declare": "fact declaration",
    "retract": "fact declaration",
    "modify": "fact declaration",
}


def count(handler: ExceptionHandler, case: Any, reps: int) -> dict[str, Any]:
    """Total calls per handling (cProfile) and their split by place (a profile hook)."""
    for _ in range(3):  # warm-up: module imports, caches
        handler.handle(case.plan, case.beliefs, case.world)
    profile = cProfile.Profile()
    profile.enable()
    for _ in range(reps):
        handler.handle(case.plan, case.beliefs, case.world)
    profile.disable()
    total = pstats.Stats(profile).total_calls / reps  # type: ignore[attr-defined]

    places: Counter[str] = Counter()
    stack: list[str | None] = []

    def hook(frame: Any, event: str, arg: Any) -> None:
        if event in ("call", "c_call"):
            place = None
            if event == "call":
                code = frame.f_code
                if code.co_name == "run" and code.co_filename.endswith("sensormodule.py"):
                    place = "sensor module"
                elif code.co_name in PLACES and ("sfxeh" in code.co_filename
                                                 or "experta" in code.co_filename):
                    if code.co_name != "changes" or not code.co_filename.endswith("factlist.py"):
                        place = PLACES[code.co_name]
            stack.append(place)
            inner = next((p for p in reversed(stack) if p), "rule bodies and the rest")
            places[inner] += 1
        elif event in ("return", "c_return", "c_exception") and stack:
            stack.pop()

    sys.setprofile(hook)
    try:
        for _ in range(max(1, reps // 5)):
            handler.handle(case.plan, case.beliefs, case.world)
    finally:
        sys.setprofile(None)
    share = sum(places.values()) or 1
    split = {k: round(100.0 * v / share, 1) for k, v in places.most_common()}
    sensor = split.get("sensor module", 0.0)
    return {"calls": round(total), "calls_excl_sensor": round(total * (1 - sensor / 100.0)),
            "split_percent": split}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="sizes 10 and 100 only, fewer runs")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--sfxeh", type=Path, help="import sfxeh from this folder")
    args = parser.parse_args(argv)
    reps = 10 if args.quick else 30
    rows: list[dict[str, Any]] = []
    scenarios = builtin_root() / "scenarios"
    handler = None
    for kind, prefix in PAPER.items():
        scenario = load_scenario(next(iter(sorted(scenarios.glob(prefix + "_*.yaml")))))
        if handler is None:
            handler = ExceptionHandler(scenario.kb)
        case = kbgen.Case(f"paper/{kind}", kind, scenario.plan, scenario.beliefs, scenario.world)
        rows.append({"plan": "paper", "bodies": 3, "kind": kind, **count(handler, case, reps)})
    with tempfile.TemporaryDirectory() as tmp:
        for n in ((10, 100) if args.quick else (10, 30, 100, 300)):
            kb = load_knowledge(kbgen.generate(n, Path(tmp)))
            handler = ExceptionHandler(kb)
            for kind, case in kbgen.timed_cases(kb).items():
                few = max(2, reps // (1 + n // 30))
                rows.append({"plan": "generated", "bodies": n, "kind": kind,
                             **count(handler, case, few)})
    print("| plan | bodies | failure | calls per handling | excl. sensor modules | "
          "Rete network | rule bodies and the rest | fact declaration | agenda | recovery | "
          "SFX execution |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        s = r["split_percent"]
        print(f"| {r['plan']} | {r['bodies']} | {r['kind']} | {r['calls']:,} | "
              f"{r['calls_excl_sensor']:,} | {s.get('Rete network', 0)} % | "
              f"{s.get('rule bodies and the rest', 0)} % | {s.get('fact declaration', 0)} % | "
              f"{s.get('agenda', 0)} % | {s.get('recovery', 0)} % | "
              f"{s.get('SFX execution', 0)} % |")
    args.out.mkdir(parents=True, exist_ok=True)
    results = {"rows": rows, "sfxeh": str(Path(sys.modules["sfxeh"].__file__).parent)}
    (args.out / "calls.json").write_text(json.dumps(results, indent=1))
    print(f"results in {args.out / 'calls.json'}", file=sys.stderr)
    return results


if __name__ == "__main__":
    main()

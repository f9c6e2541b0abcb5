"""What a sensor's history costs a perceptual process: time per cycle and memory kept.

The timeline is bench_process.py's (12 s of log at 10 cycles a second, two cameras at 10 frames
a second, 600 x 480, the sonar ring's six Killian scans 2.4 s apart; one exception handled and
restored).  The baseline is the shipped knowledge base, where no sensor declares a history; the
other runs declare ``history: N`` on all three sensors of the plan (sensors.yaml), so each
cycle records the readings and every extractor and test query carries them.  Runs are
interleaved so a busy spell hits all alike.

Reported: the median and 99th percentile of the cycle time (the records' ``elapsed_ms``) over
every cycle of ``--repeats`` runs, their ratio to the baseline, and the bytes the process holds
in its histories at the end (the arrays of ``PerceptualProcess._past``; frames are the samples'
own arrays, so a history adds references, not copies, and this is what they keep alive).  Print
the load average beside the numbers.

    python benchmarks/bench_history.py [--repeats 5] [--history 5 20]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from sfxeh import PerceptualProcess, load_knowledge  # noqa: E402
from bench_process import samples  # noqa: E402

SENSORS = ("ultrasonics", "bw_camera", "color_camera")


def knowledge(folder: Path, history: int) -> Any:
    """hallway_door with ``history`` declared on the plan's three sensors (0: as shipped)."""
    root = folder / f"kb{history}"
    shutil.copytree(REPO / "knowledge" / "hallway_door", root)
    if history:
        text = (root / "sensors.yaml").read_text()
        for sensor in SENSORS:
            text = re.sub(rf"(  - id: {sensor}\n)", rf"\1    history: {history}\n", text, count=1)
        (root / "sensors.yaml").write_text(text)
    return load_knowledge(root)


def held_bytes(process: PerceptualProcess) -> int:
    """Bytes of the distinct arrays the process's histories keep alive."""
    seen: dict[int, int] = {}
    for past in process._past.values():
        for _, _, data in past:
            arrays = data if isinstance(data, tuple) else (data,)
            for array in arrays:
                base = array.base if isinstance(array.base, np.ndarray) else array
                seen[id(base)] = base.nbytes
    return sum(seen.values())


def run(kb: Any, stream: list[Any]) -> tuple[list[float], int]:
    process = PerceptualProcess(kb)
    records = list(process.run(stream))
    assert sum(bool(r.restored) for r in records) == 1, "the timeline no longer restores"
    return [r.elapsed_ms for r in records], held_bytes(process)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--history", type=int, nargs="+", default=[5, 20])
    args = parser.parse_args()
    stream = samples()
    with tempfile.TemporaryDirectory() as scratch:
        kbs = {n: knowledge(Path(scratch), n) for n in [0, *args.history]}
        times: dict[int, list[float]] = {n: [] for n in kbs}
        held: dict[int, int] = {}
        for _ in range(args.repeats):
            for n, kb in kbs.items():
                elapsed, held[n] = run(kb, stream)
                times[n] += elapsed
    load = os.getloadavg()
    base = statistics.median(times[0])
    base_p99 = float(np.percentile(times[0], 99))
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; {args.repeats} runs, "
          f"{len(times[0]) // args.repeats} cycles each")
    print("| history per sensor | median ms/cycle | p99 ms/cycle | median / baseline | "
          "p99 / baseline | held by histories |")
    print("|---|---:|---:|---:|---:|---:|")
    for n, values in times.items():
        median, p99 = statistics.median(values), float(np.percentile(values, 99))
        label = "none (baseline)" if n == 0 else str(n)
        print(f"| {label} | {median:.3f} | {p99:.3f} | {median / base:.2f} | "
              f"{p99 / base_p99:.2f} | {held[n] / 1e6:.2f} MB |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

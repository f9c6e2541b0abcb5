"""Throughput of the perceptual process (sfxeh.running.process) on the dim-lights timeline of the tests.

The timeline (tests/unit/test_process.py builds the same): 12 s of log at 10 cycles a second, the
b&w camera and the camcorder at 10 frames a second (600 x 480, a slow pan across the rendered
hallway photographs, dimmed from 4 s to 7 s), the sonar ring's six Killian scans 2.4 s apart.
One exception is handled (the b&w camera pruned at 4 s) and restored (at 9 s).

Reported, as medians over ``--repeats`` runs of the whole timeline: cycles per second, how many
times faster than real time, and where a cycle's time goes (extraction, SFX with the handler,
restore tests, the rest).  The baseline is the same process with its extraction cache off (every
sensor's extractor re-run each cycle, as a driver that calls the handler on each snapshot does):
the ratio is what the cache saves when sensors report more slowly than the process cycles.

    python benchmarks/bench_process.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from sfxeh import PerceptualProcess, Sample, load_knowledge  # noqa: E402
from sfxeh.running import process as process_module  # noqa: E402
from bench_replay import Timer  # noqa: E402


def samples() -> list[Sample]:
    data = REPO / "scenarios" / "data"
    read = {name: cv2.imread(str(data / f"{name}.png"), cv2.IMREAD_UNCHANGED)
            for name in ("hallway_bw", "hallway_color", "hallway_dark_bw", "hallway_dark_color")}
    out = []
    for i in range(121):
        t = i / 10
        dim = "dark_" if 4.0 <= t < 7.0 else ""
        x = abs(i % 80 - 40)
        out.append(Sample(t, "bw_camera", "image", read[f"hallway_{dim}bw"][:, x:x + 600]))
        out.append(Sample(t, "color_camera", "image", read[f"hallway_{dim}color"][:, x:x + 600]))
    ring = np.loadtxt(data / "ring_corner.csv", delimiter=",", ndmin=2)
    out += [Sample(j * 2.4, "ultrasonics", "ranges", row) for j, row in enumerate(ring)]
    return sorted(out, key=lambda s: (s.stamp, s.sensor))


def run(stream: list[Sample], cached: bool) -> dict[str, float]:
    kb = load_knowledge(REPO / "knowledge" / "hallway_door")
    process = PerceptualProcess(kb)
    extract = Timer(process_module.extract_beliefs)
    process_module.extract_beliefs = extract  # type: ignore[assignment]
    handle = Timer(process.handler.handle)
    process.handler.handle = handle  # type: ignore[method-assign]
    restore = Timer(process._restore)
    process._restore = restore  # type: ignore[method-assign]
    if not cached:
        process._extracted = _Forgetful()  # type: ignore[assignment]
    try:
        started = time.perf_counter()
        records = list(process.run(stream))
        wall = time.perf_counter() - started
    finally:
        process_module.extract_beliefs = extract.function  # type: ignore[assignment]
    assert sum(bool(r.restored) for r in records) == 1, "the timeline no longer restores"
    log = records[-1].stamp - records[0].stamp
    return {"cycles": len(records), "wall_s": wall, "cycles_per_s": len(records) / wall,
            "real_time": log / wall, "extraction_ms": 1000 * extract.seconds / len(records),
            "handling_ms": 1000 * handle.seconds / len(records),
            "restore_ms": 1000 * restore.seconds / len(records),
            "rest_ms": 1000 * (wall - extract.seconds - handle.seconds - restore.seconds)
            / len(records)}


class _Forgetful(dict):  # type: ignore[type-arg]
    """An extraction cache that never finds anything."""

    def get(self, key: Any, default: Any = None) -> Any:
        return default


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    stream = samples()
    labels = {"cache off (baseline)": False, "sfxeh": True}
    runs: dict[str, list[dict[str, float]]] = {label: [] for label in labels}
    for _ in range(args.repeats):  # interleaved, so that a busy spell hits both alike
        for label, cached in labels.items():
            runs[label].append(run(stream, cached))
    rows = {label: {key: statistics.median(r[key] for r in done) for key in done[0]}
            for label, done in runs.items()}
    print("| process | cycles | cycles/s | x real time | extraction ms/cycle | SFX + handler "
          "ms/cycle | restore tests ms/cycle | rest ms/cycle |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for label, row in rows.items():
        print(f"| {label} | {row['cycles']:.0f} | {row['cycles_per_s']:.0f} | "
              f"{row['real_time']:.1f} | {row['extraction_ms']:.2f} | {row['handling_ms']:.2f} | "
              f"{row['restore_ms']:.2f} | {row['rest_ms']:.2f} |")
    base, ours = rows["cache off (baseline)"], rows["sfxeh"]
    print(f"\nsfxeh / baseline cycles per second: {ours['cycles_per_s'] / base['cycles_per_s']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

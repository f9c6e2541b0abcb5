"""Peak memory and time of reading range files: ``sfxeh.io.scenario.read_ranges`` against the reader
it replaced (0cf697e: the whole text, its lines, a list of Python floats per line; kept below as
the baseline).

    python benchmarks/bench_ranges.py [--scans 2000] [--repeat 3]

Two shapes of file: a 24-transducer sonar ring (``ring.csv``) and a 1081-beam laser scan (the
MIT Killian Court log's width), values with three decimals, written to a temporary folder.
Peak memory is tracemalloc's peak while one read runs (numpy's and Python's allocations), as a
multiple of the file's size; time is the median of ``--repeat`` reads.  Asserts that both
readers give the same array; prints a Markdown table.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import statistics
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if importlib.util.find_spec("sfxeh") is None:
    sys.path.insert(0, str(ROOT))

from sfxeh.io.scenario import _Problems
from sfxeh.io.worlddata import read_ranges


def baseline(path: Path) -> np.ndarray:
    """The reader of 0cf697e, without its error reporting (the files here are valid)."""
    text = path.read_text(encoding="utf-8")
    rows: list[list[float]] = []
    for raw_line in text.splitlines():
        stripped = raw_line.split("#", 1)[0].strip()
        if not stripped:
            continue
        values = [float(c.strip()) for c in stripped.split(",")]
        assert not any(math.isinf(v) for v in values)
        rows.append(values)
    return np.asarray(rows, dtype=float)


def current(path: Path) -> np.ndarray:
    problems = _Problems(str(path))
    scans = read_ranges(problems, path, None, "bench")
    assert scans is not None, problems.items
    return scans


def measure(reader: Callable[[Path], np.ndarray], path: Path, repeat: int
            ) -> tuple[np.ndarray, int, float]:
    tracemalloc.start()
    try:
        result = reader(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        reader(path)
        times.append(time.perf_counter() - start)
    return result, peak, statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scans", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(1995)
    print("| file | size MiB | reader | peak MiB | peak / size | median s |")
    print("|---|---:|---|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as folder:
        for name, width in (("ring, 24 transducers", 24), ("laser, 1081 beams", 1081)):
            path = Path(folder) / f"{width}.csv"
            scans = rng.uniform(0.2, 30.0, size=(args.scans, width)).round(3)
            path.write_text("\n".join(",".join(f"{v:.3f}" for v in row) for row in scans) + "\n")
            size = path.stat().st_size
            results = {}
            for label, reader in (("0cf697e", baseline), ("read_ranges", current)):
                array, peak, median = measure(reader, path, args.repeat)
                results[label] = array
                print(f"| {name} | {size / 2**20:.1f} | {label} | {peak / 2**20:.1f} | "
                      f"{peak / size:.1f} | {median:.3f} |")
            assert np.array_equal(results["0cf697e"], results["read_ranges"])


if __name__ == "__main__":
    main()

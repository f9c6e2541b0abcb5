"""Median run times of the sensor-module functions on 640 x 480 frames and the shipped ring.

    python benchmarks/bench_sensors.py [--repeat N]

The frames are the shipped scenario photographs resized to 640 x 480 (gray for the b&w camera,
BGR for the colour one); the camera diagnostic gets two different frames, so that it runs every
test (constant, saturated, frozen) and denies.  The target is under 1 ms median for the intensity
challenge and the camera diagnostic.  Prints medians, measured with time.perf_counter; asserts
nothing.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Callable

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if importlib.util.find_spec("sfxeh") is None:
    sys.path.insert(0, str(ROOT))

from sfxeh.sensing import SensorQuery

DATA = ROOT / "scenarios" / "data"


def load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"bench_{name}", ROOT / "sensors" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def frame(name: str) -> np.ndarray:
    image = cv2.imread(str(DATA / name), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise SystemExit(f"cannot read {DATA / name}")
    return cv2.resize(image, (640, 480), interpolation=cv2.INTER_LINEAR)


def median_ms(function: Callable[[], object], repeat: int) -> float:
    for _ in range(min(50, repeat)):  # warm up
        function()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2000)
    args = parser.parse_args()
    camera, ultrasonics = load("camera"), load("ultrasonics")

    bw, color = frame("door_dark_bw.png"), frame("door_dark_color.png")
    bits = {"ultrasonics": 1, "bw_camera": 2, "color_camera": 4}
    expected = {"bw_camera": {"min": 110}, "color_camera": {"min": 100}}
    challenge = SensorQuery(
        sensors=("bw_camera", "color_camera"),
        params={"expected": expected},
        frames={"bw_camera": [bw], "color_camera": [color]},
        bits=bits,
    )
    one_camera = SensorQuery(
        sensors=("bw_camera",), params={"expected": {"bw_camera": {"min": 110}}}, frames={"bw_camera": [bw]}
    )
    previous_color = np.roll(color, 1, axis=1)
    previous_bw = np.roll(bw, 1, axis=1)
    diag_color = SensorQuery(sensors=("color_camera",), frames={"color_camera": [previous_color, color]})
    diag_bw = SensorQuery(sensors=("bw_camera",), frames={"bw_camera": [previous_bw, bw]})
    ring = np.loadtxt(DATA / "ring.csv", delimiter=",", ndmin=2)
    sonar = SensorQuery(
        sensors=("ultrasonics",),
        params={"min_range": 0.15, "max_range": 10.0, "stuck_scans": 3, "max_dropout": 0.25},
        scans={"ultrasonics": ring},
    )
    for query, function in ((challenge, camera.intensity_challenge), (diag_color, camera.diagnostic),
                            (diag_bw, camera.diagnostic), (sonar, ultrasonics.diagnostic)):
        outcome = function(query).outcome
        assert outcome in ("confirmed", "denied"), outcome

    print(f"median of {args.repeat} runs, 640 x 480 frames (OpenCV {cv2.__version__}, "
          f"{cv2.getNumThreads()} threads)")
    rows = [
        ("camera:intensity_challenge, gray + BGR cameras", lambda: camera.intensity_challenge(challenge)),
        ("camera:intensity_challenge, one gray camera", lambda: camera.intensity_challenge(one_camera)),
        ("camera:diagnostic, BGR, 2 frames", lambda: camera.diagnostic(diag_color)),
        ("camera:diagnostic, gray, 2 frames", lambda: camera.diagnostic(diag_bw)),
        ("ultrasonics:diagnostic, ring.csv (6 x 24)", lambda: ultrasonics.diagnostic(sonar)),
    ]
    for label, function in rows:
        print(f"{label:50s} {median_ms(function, args.repeat):8.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())

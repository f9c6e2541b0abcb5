"""Median run times of the feature extractors on 640 x 480 frames and on one sonar-ring scan.

    python benchmarks/bench_extractors.py [--repeat N]

Frames: the rendered hallway of ``scenarios/data`` (640 x 480: gray for ``camera:vertical_edges``,
BGR for ``camera:red_region``), lit and dimmed; with scikit-image installed also real photographs
(brick, coffee) resized to 640 x 480.  Range: the newest scan of ``ring_corner.csv`` (24
transducers) for ``ultrasonics:cornerness``.

For the choice of the vertical-edge measure the script also times the classic alternative,
Canny (thresholds 50 and 150) + HoughLinesP (1 px, 1 degree, 40 votes, lines of at least 1/8 of
the height, gaps up to 5 px) keeping lines within 20 degrees of vertical, on the same frames,
and prints both measures on lit and darkened photographs: the Sobel-x profile strength falls
by the darkening factor on every image, the Hough line length does not (Canny's thresholds keep
the strong lines of a dimmed image), which is the dim-light behaviour the b&w camera needs.

Prints medians (time.perf_counter, after a warm-up); asserts nothing.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if importlib.util.find_spec("sfxeh") is None:
    sys.path.insert(0, str(ROOT))

from bench_sensors import load, median_ms  # noqa: E402  (the sibling script's helpers)
from sfxeh.sensing import SensorQuery

DATA = ROOT / "scenarios" / "data"


def hough_vertical(gray: np.ndarray) -> float:
    """Canny + HoughLinesP: total length of the near-vertical lines, in image heights."""
    edges = cv2.Canny(gray, 50, 150)
    lines = cv2.HoughLinesP(edges, 1, math.pi / 180, threshold=40,
                            minLineLength=gray.shape[0] // 8, maxLineGap=5)
    if lines is None:
        return 0.0
    x0, y0, x1, y1 = lines.reshape(-1, 4).astype(np.float64).T
    upright = np.degrees(np.arctan2(np.abs(x1 - x0), np.abs(y1 - y0))) <= 20
    return float(np.hypot(x1 - x0, y1 - y0)[upright].sum() / gray.shape[0])


def read(name: str) -> np.ndarray:
    image = cv2.imread(str(DATA / name), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise SystemExit(f"cannot read {DATA / name}")
    return image


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1000)
    args = parser.parse_args()
    camera, ultrasonics = load("camera"), load("ultrasonics")

    gray = {"hallway lit": read("hallway_bw.png"), "hallway dim": read("hallway_dark_bw.png")}
    color = {"hallway lit": read("hallway_color.png"), "hallway dim": read("hallway_dark_color.png")}
    try:
        from skimage import data
    except ImportError:
        data = None
        print("(scikit-image not installed: the photographs are left out)")
    if data is not None:
        gray["brick 640x480"] = cv2.resize(data.brick(), (640, 480), interpolation=cv2.INTER_LINEAR)
        color["coffee 640x480"] = cv2.resize(cv2.cvtColor(data.coffee(), cv2.COLOR_RGB2BGR), (640, 480),
                                             interpolation=cv2.INTER_AREA)
    for image in list(gray.values()) + list(color.values()):
        assert image.shape[:2] == (480, 640), image.shape
    ring = np.loadtxt(DATA / "ring_corner.csv", delimiter=",", ndmin=2)

    def frame_query(sensor: str, image: np.ndarray) -> SensorQuery:
        return SensorQuery(sensors=(sensor,), frames={sensor: [image]})

    print(f"median of {args.repeat} runs (OpenCV {cv2.__version__}, {cv2.getNumThreads()} threads, "
          f"numpy {np.__version__})")
    rows: list[tuple[str, Callable[[], object]]] = []
    for label, image in gray.items():
        q = frame_query("bw_camera", image)
        rows.append((f"camera:vertical_edges, {label} (gray)", lambda q=q: camera.vertical_edges(q)))
    for label, image in gray.items():
        rows.append((f"  reference Canny + HoughLinesP, {label}", lambda image=image: hough_vertical(image)))
    for label, image in color.items():
        q = frame_query("color_camera", image)
        rows.append((f"camera:red_region, {label} (BGR)", lambda q=q: camera.red_region(q)))
    newest = SensorQuery(sensors=("ultrasonics",), scans={"ultrasonics": ring[-1:]})
    window = SensorQuery(sensors=("ultrasonics",), scans={"ultrasonics": ring})
    rows.append(("ultrasonics:cornerness, one scan (1 x 24)", lambda: ultrasonics.cornerness(newest)))
    rows.append(("ultrasonics:cornerness, ring_corner.csv (6 x 24)", lambda: ultrasonics.cornerness(window)))
    medians = {}
    for label, function in rows:
        medians[label] = median_ms(function, args.repeat)
        print(f"{label:56s} {medians[label]:8.3f} ms")
    for label in gray:
        sobel = medians[f"camera:vertical_edges, {label} (gray)"]
        hough = medians[f"  reference Canny + HoughLinesP, {label}"]
        print(f"Canny + HoughLinesP / vertical_edges, {label}: {hough / sobel:5.1f} x")

    if data is not None:
        print("\nvertical-edge measures, lit and darkened by two histogram compressions (x 0.5625):")
        print(f"{'photograph':10s} {'Sobel strength lit':>19s} {'dim':>6s} {'ratio':>6s} "
              f"{'Hough length lit':>17s} {'dim':>6s} {'ratio':>6s}")
        for name in ("brick", "camera", "grass", "gravel", "moon"):
            image = getattr(data, name)()
            dim = camera.darken(image, 2)
            s_lit = camera.vertical_edges(frame_query("b", image)).feature["strength"]
            s_dim = camera.vertical_edges(frame_query("b", dim)).feature["strength"]
            h_lit, h_dim = hough_vertical(image), hough_vertical(dim)
            print(f"{name:10s} {s_lit:19.1f} {s_dim:6.1f} {s_dim / s_lit if s_lit else 0:6.2f} "
                  f"{h_lit:17.2f} {h_dim:6.2f} {h_dim / h_lit if h_lit else 0:6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Regenerate the scenario data files in this folder from real data, deterministically.

Sources (see README.md for licences):

- photographs bundled with scikit-image: ``skimage.data.camera()`` (gray) for the b&w camera and
  ``skimage.data.chelsea()`` (colour) for the colour camcorder;
- the MIT Killian Court laser log bundled with the ``rtb-data`` package
  (``rtbdata/data/killian.g2o.zip``: a g2o pose graph whose ``ROBOTLASER1`` lines are CARMEN laser
  scans, 180 beams at 1 degree from -90 degrees), turned into sonar-ring stand-ins by
  ``sensors/ultrasonics.py:ring_from_laser``.

Run ``python scenarios/data/make_data.py`` (needs ``pip install .[data]``) to rewrite the files and
print their measurements; ``--survey`` prints, in addition, how often healthy Killian windows trip
the sonar diagnostic's stuck-transducer test for several ``stuck_scans`` values (the numbers
quoted in ``sensors/ultrasonics.py``).  ``--check`` regenerates in memory and reports any file that
differs from what is on disk, without writing.

The parser (:func:`read_killian`) and the ring builder (:func:`killian_rings`) are also used by the
tests in ``tests/unit/sensors``.  This module imports scikit-image and rtb-data only inside the
functions that need them, so it can be imported without them.
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Iterator

import numpy as np

HERE = Path(__file__).resolve().parent
#: ``sensors/`` beside ``scenarios/`` (in a clone, and in the wheel's ``sfxeh/_data``).
SENSORS = HERE.parent.parent / "sensors"

#: The sonar ring of the paper's robot: 24 Polaroid transducers reporting at most 10 m.
N_TRANSDUCERS = 24
MAX_RANGE = 10.0
#: How many consecutive scans the ring files hold.
WINDOW = 6
#: The stuck transducer planted in ring_stuck.csv; it is transducer 15 - 12 = 3 of ring_left.csv.
STUCK_TRANSDUCER = 15
#: The knowledge base's sonar diagnostic parameters (knowledge/hallway_door/diagnostics.yaml).
SONAR_PARAMS: dict[str, Any] = {"min_range": 0.15, "max_range": 10.0, "stuck_scans": 3, "max_dropout": 0.25}

#: One histogram compression maps [0, 255] onto [0, 255 * 0.75]; the paper applied two.
COMPRESSION_FACTOR = 0.75
#: The colour camcorder's auto-gain set-point: the paper's measured mean of the darkened colour
#: image (Figure 5b: "Average pixel value is for color image: 113.089714").
AUTO_GAIN_TARGET = 113.09


def load_sensor_module(name: str) -> ModuleType:
    """A module of ``sensors/`` loaded by file path, as the handler loads it."""
    path = SENSORS / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"sfxeh_make_data_{name}", path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


# --------------------------------------------------------------------------------------------
# The Killian Court laser log
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LaserLog:
    """The laser scans of a CARMEN log: ``ranges`` (n_scans, n_beams) in metres, ``angles``
    (n_beams,) in radians in the laser frame (counter-clockwise, 0 ahead), the laser's
    ``max_range``, and per scan the robot pose (x, y, theta) and timestamp."""

    ranges: np.ndarray
    angles: np.ndarray
    max_range: float
    poses: np.ndarray
    timestamps: np.ndarray


def killian_path() -> Path:
    """Where rtb-data keeps the Killian log; ImportError when rtb-data is not installed."""
    spec = importlib.util.find_spec("rtbdata")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("rtb-data is not installed (pip install rtb-data, or pip install .[data])")
    path = Path(list(spec.submodule_search_locations)[0]) / "data" / "killian.g2o.zip"
    if not path.is_file():
        raise ImportError(f"rtb-data has no {path.name} at {path}")
    return path


def _robotlaser_lines(path: Path) -> Iterator[str]:
    with zipfile.ZipFile(path) as archive:
        member = next(n for n in archive.namelist() if n.endswith(".g2o") and "/" not in n)
        with archive.open(member) as raw:
            for line in io.TextIOWrapper(raw, encoding="ascii"):
                if line.startswith("ROBOTLASER1 "):
                    yield line


def read_killian(path: Path | None = None) -> LaserLog:
    """Parse the ``ROBOTLASER1`` lines of the Killian g2o file (inside its zip).

    CARMEN's ROBOTLASER1 layout: ``ROBOTLASER1 laser_type start_angle field_of_view
    angular_resolution maximum_range accuracy remission_mode num_readings r_1 .. r_n
    num_remissions [remissions] laser_x laser_y laser_theta robot_x robot_y robot_theta tv rv
    forward_safety_dist side_safety_dist turn_axis timestamp host logger_timestamp``.  Beam ``i``
    points at ``start_angle + i * angular_resolution``.  Every scan must have the same geometry;
    a line that does not parse raises ``ValueError`` naming it.
    """
    ranges: list[np.ndarray] = []
    poses: list[list[float]] = []
    stamps: list[float] = []
    geometry: tuple[float, float, float, int] | None = None
    for number, line in enumerate(_robotlaser_lines(path or killian_path()), 1):
        fields = line.split()
        try:
            start, fov, resolution, max_range = (float(v) for v in fields[2:6])
            n = int(fields[8])
            scan = np.array(fields[9 : 9 + n], dtype=np.float64)
            n_remissions = int(fields[9 + n])
            rest = fields[10 + n + n_remissions :]
            pose = [float(v) for v in rest[3:6]]
            stamp = float(rest[11])
        except (ValueError, IndexError) as exc:
            raise ValueError(f"ROBOTLASER1 line {number} does not parse: {exc}") from None
        if scan.shape != (n,):
            raise ValueError(f"ROBOTLASER1 line {number}: {scan.size} readings, header says {n}")
        this = (start, resolution, max_range, n)
        if geometry is None:
            geometry = this
        elif this != geometry:
            raise ValueError(f"ROBOTLASER1 line {number}: geometry {this} differs from {geometry}")
        ranges.append(scan)
        poses.append(pose)
        stamps.append(stamp)
    if geometry is None:
        raise ValueError("no ROBOTLASER1 line in the log")
    start, resolution, max_range, n = geometry
    return LaserLog(
        ranges=np.vstack(ranges),
        angles=start + resolution * np.arange(n),
        max_range=max_range,
        poses=np.array(poses),
        timestamps=np.array(stamps),
    )


def killian_rings(
    log: LaserLog, n_transducers: int = N_TRANSDUCERS, max_range: float = MAX_RANGE
) -> np.ndarray:
    """Every scan of the log as a sonar ring, (n_scans, n_transducers), via ring_from_laser."""
    ultrasonics = load_sensor_module("ultrasonics")
    return np.vstack(
        [ultrasonics.ring_from_laser(s, log.angles, n_transducers, max_range) for s in log.ranges]
    )


def _sonar_outcome(ultrasonics: ModuleType, scans: np.ndarray, params: dict[str, Any]) -> str:
    from sfxeh.sensormodule import SensorQuery

    query = SensorQuery(sensors=("sonar",), params=params, scans={"sonar": scans})
    return ultrasonics.diagnostic(query).outcome


def healthy_window(rings: np.ndarray, width: int = WINDOW) -> int:
    """The first scan index where ``width`` consecutive rings, and their two halves, are denied
    by the diagnostic with the knowledge base's parameters, and the planted stuck transducer
    would be found (it is not at max range and its neighbours change)."""
    ultrasonics = load_sensor_module("ultrasonics")
    half = rings.shape[1] // 2
    for start in range(rings.shape[0] - width + 1):
        window = rings[start : start + width]
        parts = (window, window[:, :half], window[:, half:])
        if any(_sonar_outcome(ultrasonics, p, SONAR_PARAMS) != "denied" for p in parts):
            continue
        stuck = plant_stuck(window, STUCK_TRANSDUCER)
        if _sonar_outcome(ultrasonics, stuck, SONAR_PARAMS) != "confirmed":
            continue
        if _sonar_outcome(ultrasonics, stuck[:, half:], SONAR_PARAMS) != "confirmed":
            continue
        return start
    raise ValueError("no healthy window in the log")


def plant_stuck(scans: np.ndarray, transducer: int) -> np.ndarray:
    """A copy of ``scans`` with ``transducer`` stuck at its reading in the first scan."""
    out = np.array(scans, dtype=np.float64, copy=True)
    out[:, transducer] = out[0, transducer]
    return out


def survey(rings: np.ndarray) -> list[str]:
    """How often healthy windows of ``stuck_scans`` scans trip the diagnostic, per stuck_scans."""
    ultrasonics = load_sensor_module("ultrasonics")
    lines = []
    for stuck_scans in (3, 4, 5, 6):
        params = dict(SONAR_PARAMS, stuck_scans=stuck_scans)
        for label, data in (("ring", [rings]), ("halves", [rings[:, :12], rings[:, 12:]])):
            total = tripped = 0
            for x in data:
                for start in range(x.shape[0] - stuck_scans + 1):
                    total += 1
                    tripped += _sonar_outcome(ultrasonics, x[start : start + stuck_scans], params) != "denied"
            lines.append(
                f"stuck_scans {stuck_scans}, {label}: {tripped}/{total} healthy windows confirmed "
                f"({tripped / total:.1%})"
            )
    return lines


# --------------------------------------------------------------------------------------------
# Photographs
# --------------------------------------------------------------------------------------------


def auto_gain(image: np.ndarray, target: float = AUTO_GAIN_TARGET, max_gain: float = 8.0) -> np.ndarray:
    """The camcorder's auto-gain: one global gain, clipped to 255, that brings the gray mean to
    ``target`` (found by bisection, as a gain-control loop would settle; capped at ``max_gain``)."""
    import cv2

    camera = load_sensor_module("camera")

    def mean_at(gain: float) -> float:
        gray, _ = camera._gray(cv2.convertScaleAbs(image, alpha=gain))
        return float(cv2.mean(gray)[0])

    low, high = 0.0, max_gain
    for _ in range(60):
        mid = (low + high) / 2
        low, high = (mid, high) if mean_at(mid) < target else (low, mid)
    gain = low if abs(mean_at(low) - target) <= abs(mean_at(high) - target) else high
    return cv2.convertScaleAbs(image, alpha=gain)


def fit(image: np.ndarray, width: int = 640, height: int = 480) -> np.ndarray:
    """The image shrunk (area averaging, aspect ratio kept) to fit in width x height; an image
    that already fits is returned unchanged."""
    import cv2

    scale = min(width / image.shape[1], height / image.shape[0])
    if scale >= 1:
        return image
    size = (round(image.shape[1] * scale), round(image.shape[0] * scale))
    return cv2.resize(image, size, interpolation=cv2.INTER_AREA)


def photographs() -> dict[str, np.ndarray]:
    """The image files: name -> uint8 array (gray 2-D, colour BGR)."""
    import cv2
    from skimage import data

    camera = load_sensor_module("camera")
    bw = fit(data.camera())  # 512 x 512 gray, to 480 x 480
    color = fit(cv2.cvtColor(data.chelsea(), cv2.COLOR_RGB2BGR))  # 300 x 451, kept
    return {
        "door_bw.png": bw,
        "door_color.png": color,
        "door_dark_bw.png": camera.darken(bw, 2, COMPRESSION_FACTOR),
        "door_dark_color.png": auto_gain(camera.darken(color, 2, COMPRESSION_FACTOR)),
        "door_blank_bw.png": np.zeros_like(bw),
    }


# --------------------------------------------------------------------------------------------
# Range files
# --------------------------------------------------------------------------------------------


def ranges() -> tuple[dict[str, np.ndarray], int]:
    """The range files: name -> (n_scans, n_transducers) array; and the first Killian scan used."""
    rings = killian_rings(read_killian())
    start = healthy_window(rings)
    ring = rings[start : start + WINDOW]
    half = N_TRANSDUCERS // 2
    stuck = plant_stuck(ring, STUCK_TRANSDUCER)
    return {
        "ring.csv": ring,
        "ring_stuck.csv": stuck,
        "ring_dead.csv": np.full_like(ring, MAX_RANGE),
        "ring_right.csv": ring[:, :half],
        "ring_left.csv": ring[:, half:],
        "ring_left_stuck.csv": stuck[:, half:],
    }, start


def csv_text(scans: np.ndarray) -> str:
    """One scan per line, one column per transducer, metres to the centimetre (as logged)."""
    return "".join(",".join(f"{v:.2f}" for v in row) + "\n" for row in scans)


def _png(image: np.ndarray) -> bytes:
    import cv2

    ok, encoded = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if not ok:
        raise ValueError("PNG encoding failed")
    return encoded.tobytes()


def _same_file(path: Path, content: bytes) -> bool:
    """Whether ``path`` holds ``content``; PNGs compare by pixels (encoders differ by version)."""
    import cv2

    if not path.is_file():
        return False
    on_disk = path.read_bytes()
    if path.suffix != ".png":
        return on_disk == content
    a = cv2.imdecode(np.frombuffer(on_disk, np.uint8), cv2.IMREAD_UNCHANGED)
    b = cv2.imdecode(np.frombuffer(content, np.uint8), cv2.IMREAD_UNCHANGED)
    return a is not None and a.shape == b.shape and bool(np.array_equal(a, b))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the files on disk, write nothing")
    parser.add_argument("--survey", action="store_true", help="also print the stuck-test false-alarm survey")
    args = parser.parse_args(argv)
    import cv2

    camera = load_sensor_module("camera")
    files: dict[str, bytes] = {}
    for name, image in photographs().items():
        gray, _ = camera._gray(image)
        mean, std = cv2.meanStdDev(gray)
        saturated = float(np.count_nonzero(gray >= 250)) / gray.size
        print(
            f"{name}: {image.shape}, gray mean {mean[0, 0]:.3f}, std {std[0, 0]:.3f}, "
            f"{saturated:.2%} >= 250"
        )
        files[name] = _png(image)
    range_files, start = ranges()
    print(f"range files from Killian scans {start}..{start + WINDOW - 1} (0-based ROBOTLASER1 order)")
    for name, scans in range_files.items():
        print(f"{name}: {scans.shape}, min {scans.min():.2f} m, at max {int((scans >= MAX_RANGE).sum())}")
        files[name] = csv_text(scans).encode("ascii")
    if args.survey:
        for line in survey(killian_rings(read_killian())):
            print(line)

    differ = [n for n, content in files.items() if not _same_file(HERE / n, content)]
    if args.check:
        for name in differ:
            print(f"differs from disk: {name}")
        return 1 if differ else 0
    for name, content in files.items():
        (HERE / name).write_bytes(content)
    print(f"wrote {len(files)} files to {HERE} ({sum(map(len, files.values()))} bytes)")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parent.parent))  # so `sfxeh` imports from a clone
    sys.exit(main())

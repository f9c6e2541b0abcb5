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
import math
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
#: Compressions of the "lights off" pair (door_night_*.png): 0.75 ** 8 = 0.100 of the light.
NIGHT_COMPRESSIONS = 8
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
    """The camcorder's auto-gain, as the camera module's fault injector applies it
    (``camera.auto_gain``)."""
    return load_sensor_module("camera").auto_gain(image, target, max_gain)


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
        # The hallway lights switched off: a tenth of the light (eight compressions, 0.75^8 =
        # 0.100); the camcorder's auto-gain tops out at its maximum gain and stays dark.
        "door_night_bw.png": camera.darken(bw, NIGHT_COMPRESSIONS, COMPRESSION_FACTOR),
        "door_night_color.png": auto_gain(camera.darken(color, NIGHT_COMPRESSIONS, COMPRESSION_FACTOR)),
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


# --------------------------------------------------------------------------------------------
# Data for the feature extractors: a rendered hallway door, and Killian windows with and
# without a corner
# --------------------------------------------------------------------------------------------

#: Killian scans (0-based ROBOTLASER1 order) of the extractor windows, WINDOW scans each.  Scans
#: 106-111: the robot drives up to the end of a corridor (a T: the end wall 5.4 m ahead in scan
#: 106, 3.3 m in scan 111, the left wall ending in 111), cornerness high in every scan.  Scans
#: 361-366: a straight stretch of corridor, two parallel walls 1.9 m apart and nothing ahead
#: within 10 m, cornerness 0 in every scan.  Both are healthy for the sonar diagnostic with the
#: knowledge base's stuck_scans 5 (with 3, transducers 5 and 23 of the corner window, facing the
#: side walls, hold their readings for three scans and trip the stuck test).
CORNER_WINDOW = 106
STRAIGHT_WINDOW = 361
#: The transducer stuck in ring_corner_stuck.csv: 11, the one looking straight ahead (bearing
#: -4.25 degrees).  Stuck at its reading of scan 106 (6.06 m) while the end wall comes to 3.24 m,
#: it puts a phantom echo 2.8 m behind the wall, which splits the wall and hides the corner.
CORNER_STUCK_TRANSDUCER = 11
#: Transducers of the right arc (ring transducers 5-8, bearings -49.25 to -26.75 degrees) that
#: meet the right-hand wall, 0.8 m away and parallel to the path, 41 to 63 degrees off its
#: normal: a smooth wall there reflects the ping away and they hear no echo, while the laser
#: (scattered back by the same wall) still sees it (ring_corner_right_silent.csv).
SILENT_TRANSDUCERS = (5, 6, 7, 8)
#: The right arc of the ring (transducers 0-11) in the REP 117 files: dead, its readings NaN
#: (written as empty cells, as a driver reports an erroneous reading, ring_corner_dead_right_nan.csv),
#: or hearing no echo, its silent transducers +inf (REP 117's "no return",
#: ring_corner_right_silent_inf.csv).
DEAD_ARC = tuple(range(12))
#: The laser's maximum range (the Killian log's header): what every beam of a laser whose
#: receiver died reads (laser_corner_dead.csv).
LASER_MAX_RANGE = 50.0

#: The rendered hallway: camera 1.0 m above the floor, focal length 480 px (67 x 53 degrees at
#: 640 x 480), the door's centre 1.83 m (six feet) away 5 degrees right of ahead, its wall at 45
#: degrees to the line of sight (the paper's viewpoint, section 4.1), the wall corner 1.3 m left
#: of the door's centre, the extinguisher between them.
HALLWAY_SIZE = (640, 480)
#: The exposure: scales the rendered radiance so the lit b&w image has a mean of 129 (the dimmed
#: one then 72.6, the paper's 72.09; the colour one is auto-gained to 113.09).
HALLWAY_EXPOSURE = 0.905


def _direction(degrees: float) -> np.ndarray:
    """A unit vector in the floor plane (x right, z ahead) at ``degrees`` from the x axis."""
    radians = math.radians(degrees)
    return np.array([math.cos(radians), 0.0, math.sin(radians)])


def _cylinder(rays: tuple[np.ndarray, np.ndarray, np.ndarray], centre: np.ndarray, radius: float,
              bottom: float, top: float, eye_height: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Where each ray first meets an upright cylinder: (distance or inf, height above the floor,
    and the surface normal's x and z)."""
    dx, dy, dz = rays
    a = dx * dx + dz * dz
    b = -2.0 * (dx * centre[0] + dz * centre[2])
    c = centre[0] ** 2 + centre[2] ** 2 - radius * radius
    disc = b * b - 4.0 * a * c
    t = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * a)
    height = dy * t + eye_height
    hit = (disc > 0) & (t > 0) & (height >= bottom) & (height <= top)
    return np.where(hit, t, np.inf), height, (dx * t - centre[0]) / radius, (dz * t - centre[2]) / radius


def render_hallway(door: bool = True, lockers: bool = False) -> np.ndarray:
    """A ray-cast hallway corner as BGR radiance in [0, 1] (float64, HALLWAY_SIZE).

    Four planes (the door's wall, the wall meeting it at the corner, floor, ceiling 2.6 m high)
    seen from inside, so each ray shows the nearest one.  Paint: off-white walls (the second one
    in shadow), dark baseboards, gray floor, white ceiling, light falling off from a ceiling lamp.
    With ``door``: a wooden door 0.9 x 2.05 m with a faint grain, in a mid-gray frame 7 cm wide,
    a knob, and beside it a red fire extinguisher (a cylinder 16 cm across, 0.6 to 1.1 m above
    the floor, a white label, a black valve).  With ``lockers``: a bank of gray metal lockers,
    30 cm wide with dark seams and vents, on the door's wall.  Only +, -, x, /, sqrt and
    comparisons act per pixel, so the result is the same on every IEEE machine.
    """
    width, height = HALLWAY_SIZE
    focal, eye = 480.0 * width / 640.0, 1.0
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    rays = ((u - width / 2) / focal, (height / 2 - v) / focal, np.ones((height, width)))
    door_centre = 1.83 * _direction(85.0)
    along = _direction(85.0 - 135.0)    # along the door's wall, rightwards: 45 deg to the line of sight
    normal = _direction(85.0 - 225.0)   # the door wall's normal toward the camera = along the other wall
    corner = door_centre - 1.3 * along

    def plane(n: np.ndarray, point: np.ndarray) -> np.ndarray:
        den = rays[0] * n[0] + rays[1] * n[1] + rays[2] * n[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = float(point @ n) / den
        return np.where(np.isfinite(t) & (t > 0), t, np.inf)

    up = np.array([0.0, 1.0, 0.0])
    distances = np.stack([plane(normal, corner), plane(along, corner),
                          plane(up, np.array([0.0, -eye, 0.0])), plane(up, np.array([0.0, 2.6 - eye, 0.0]))])
    surface = np.argmin(distances, axis=0)
    t = np.min(distances, axis=0)
    points = np.stack([rays[0] * t, rays[1] * t, rays[2] * t], axis=-1)
    s = (points - door_centre) @ along  # position along the door's wall (m, + right)
    above = points[..., 1] + eye         # height above the floor
    paint = np.empty((height, width, 3))
    paint[:] = (0.80, 0.85, 0.88)
    paint[surface == 2] = (0.42, 0.46, 0.50)
    paint[surface == 3] = (0.90, 0.90, 0.90)
    paint[(surface <= 1) & (above < 0.10)] = (0.20, 0.20, 0.22)
    wall = surface == 0
    if door:
        paint[wall & (np.abs(s) <= 0.52) & (above <= 2.12)] = (0.40, 0.42, 0.45)
        leaf = wall & (np.abs(s) <= 0.45) & (above <= 2.05)
        phase = (s * 14.0 + 0.3 * above) % 1.0
        grain = 0.024 * np.abs(phase - 0.5) - 0.006  # a triangle wave: faint vertical grain
        paint[leaf] = np.stack([0.22 + grain, 0.37 + grain, 0.55 + grain], axis=-1)[leaf]
        paint[wall & ((s - 0.36) ** 2 + (above - 1.0) ** 2 <= 0.03**2)] = (0.70, 0.72, 0.72)
    if lockers:
        body = wall & (s >= -1.1) & (s <= 1.6) & (above <= 1.85)
        paint[body] = (0.56, 0.52, 0.47)
        cell = (s + 1.1) % 0.3
        paint[body & ((cell < 0.008) | (cell > 0.292))] = (0.18, 0.18, 0.18)
        slots = body & (above > 1.45) & (above < 1.70) & ((above % 0.04) < 0.016) & (np.abs(cell - 0.15) < 0.08)
        paint[slots] = (0.28, 0.28, 0.28)
    lamp = np.array([0.3, 2.5 - eye, 1.5])
    falloff = 0.6 + 0.4 / (1.0 + ((points - lamp) ** 2).sum(axis=-1) / 3.0)
    shade = np.choose(surface, [1.0, 0.78, 0.80, 0.72])
    image = paint * (shade * falloff * 1.12)[..., None]
    if door:
        axis = door_centre - 0.78 * along + 0.09 * normal
        light = _direction(-60.0)
        t_body, h_body, nx, nz = _cylinder(rays, axis, 0.08, 0.60, 1.10, eye)
        t_valve, _, vx, vz = _cylinder(rays, axis, 0.03, 1.10, 1.20, eye)
        body = t_body < t
        valve = (t_valve < t) & ~body
        lambert = np.clip(nx * light[0] + nz * light[2], 0.0, 1.0)
        paint = np.empty_like(image)
        paint[:] = (0.10, 0.08, 0.80)
        label_axis = (math.sin(-0.1), -math.cos(-0.1))  # the label faces the camera, slightly left
        label = (nx * label_axis[0] + nz * label_axis[1] > math.cos(0.55)) & (h_body > 0.72) & (h_body < 0.92)
        paint[label] = (0.82, 0.88, 0.90)
        image[body] = (paint * (0.30 + 0.80 * lambert)[..., None])[body]
        image[valve] = (0.10 + 0.05 * np.clip(vx * light[0] + vz * light[2], 0.0, 1.0))[valve][:, None]
    return np.clip(image * HALLWAY_EXPOSURE, 0.0, 1.0)


def _to_uint8(radiance: np.ndarray) -> np.ndarray:
    return np.clip(np.floor(radiance * 255.0 + 0.5), 0, 255).astype(np.uint8)


def hallway_images() -> dict[str, np.ndarray]:
    """The rendered image files: name -> uint8 array (gray 2-D, colour BGR).  The b&w camera sees
    the luma (0.114 B + 0.587 G + 0.299 R) of the scene the colour camcorder sees."""
    camera = load_sensor_module("camera")
    files = {}
    for stem, scene in (("hallway", render_hallway()), ("lockers", render_hallway(door=False, lockers=True))):
        color = _to_uint8(scene)
        bw = _to_uint8(scene[..., 0] * 0.114 + scene[..., 1] * 0.587 + scene[..., 2] * 0.299)
        files[f"{stem}_bw.png"] = bw
        files[f"{stem}_color.png"] = color
        if stem == "hallway":
            files["hallway_dark_bw.png"] = camera.darken(bw, 2, COMPRESSION_FACTOR)
            files["hallway_dark_color.png"] = auto_gain(camera.darken(color, 2, COMPRESSION_FACTOR))
    return files


def extractor_ranges(rings: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The range files for the extractors: name -> (WINDOW, N_TRANSDUCERS) array."""
    rings = killian_rings(read_killian()) if rings is None else rings
    corner = rings[CORNER_WINDOW : CORNER_WINDOW + WINDOW]
    stuck = plant_stuck(corner, CORNER_STUCK_TRANSDUCER)
    half = N_TRANSDUCERS // 2
    return {
        "ring_corner.csv": corner,
        "ring_corner_stuck.csv": stuck,
        "ring_straight.csv": rings[STRAIGHT_WINDOW : STRAIGHT_WINDOW + WINDOW],
        # The corner window as the two like sonar arcs of the door_arcs plan (right half 0-11,
        # left half 12-23), with the stuck transducer 11 in the right arc, and a dead left arc.
        "ring_corner_right.csv": corner[:, :half],
        "ring_corner_left.csv": corner[:, half:],
        "ring_corner_stuck_right.csv": stuck[:, :half],
        "ring_left_dead.csv": np.full_like(corner[:, half:], MAX_RANGE),
        "ring_corner_right_silent.csv": _silenced(corner[:, :half], SILENT_TRANSDUCERS),
    }


def rep117_ranges(rings: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Range files that say what REP 117 lets a driver say: the corner window with the right arc
    dead (NaN, an erroneous reading), and the right arc with its silent transducers reading
    +inf (no return) instead of the Polaroid firmware's 10.0."""
    rings = killian_rings(read_killian()) if rings is None else rings
    corner = np.array(rings[CORNER_WINDOW : CORNER_WINDOW + WINDOW], dtype=np.float64)
    dead = corner.copy()
    dead[:, list(DEAD_ARC)] = np.nan
    silent = corner[:, : N_TRANSDUCERS // 2].copy()
    silent[:, list(SILENT_TRANSDUCERS)] = np.inf
    return {"ring_corner_dead_right_nan.csv": dead, "ring_corner_right_silent_inf.csv": silent}


def _silenced(scans: np.ndarray, transducers: tuple[int, ...]) -> np.ndarray:
    """A copy of ``scans`` where ``transducers`` hear no echo (read MAX_RANGE) in every scan."""
    out = np.array(scans, dtype=np.float64, copy=True)
    out[:, list(transducers)] = MAX_RANGE
    return out


def laser_ranges(log: LaserLog | None = None) -> dict[str, np.ndarray]:
    """The laser range finder's own scans of the corner window (the sonar arcs' corroborator):
    name -> (WINDOW, 180) array, metres as logged."""
    log = read_killian() if log is None else log
    laser = log.ranges[CORNER_WINDOW : CORNER_WINDOW + WINDOW]
    return {"laser_corner.csv": laser,
            "laser_corner_dead.csv": np.full_like(laser, LASER_MAX_RANGE)}


def csv_text(scans: np.ndarray) -> str:
    """One scan per line, one column per transducer, metres to the centimetre (as logged); an
    erroneous reading (NaN) an empty cell, no return ``inf``, too close ``-inf`` (REP 117)."""
    def cell(v: float) -> str:
        if np.isnan(v):
            return ""
        if np.isinf(v):
            return "inf" if v > 0 else "-inf"
        return f"{v:.2f}"

    return "".join(",".join(cell(v) for v in row) + "\n" for row in scans)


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


def sync(files: dict[Path, bytes], check: bool, root: Path) -> int:
    """Write the files that differ from those on disk (PNGs compared by pixels), naming each
    relative to ``root``; with ``check``, only name them.  0, or 1 when checking found any."""
    differ = [path for path, content in files.items() if not _same_file(path, content)]
    for path in differ:
        if check:
            print(f"differs: {path.relative_to(root)}")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(files[path])
            print(f"wrote {path.relative_to(root)} ({len(files[path])} bytes)")
    return 1 if check and differ else 0


def regenerate(argv: list[str] | None, doc: str, build: Any, root: Path) -> int:
    """The command line of a data generator: ``build()`` gives path -> content; ``--check``
    names the files that differ, without it they are written (see :func:`sync`)."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the files on disk, write nothing")
    args = parser.parse_args(argv)
    return sync(build(), args.check, root)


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
    for name, image in hallway_images().items():
        gray, _ = camera._gray(image)
        mean, std = cv2.meanStdDev(gray)
        print(f"{name}: {image.shape}, gray mean {mean[0, 0]:.3f}, std {std[0, 0]:.3f} (rendered)")
        files[name] = _png(image)
    range_files, start = ranges()
    print(f"range files from Killian scans {start}..{start + WINDOW - 1} (0-based ROBOTLASER1 order)")
    print(f"extractor windows: scans {CORNER_WINDOW}..{CORNER_WINDOW + WINDOW - 1} (corner), "
          f"{STRAIGHT_WINDOW}..{STRAIGHT_WINDOW + WINDOW - 1} (straight)")
    range_files.update(extractor_ranges())
    range_files.update(laser_ranges())
    range_files.update(rep117_ranges())
    for name, scans in range_files.items():
        print(f"{name}: {scans.shape}, min {np.nanmin(scans):.2f} m, at max "
              f"{int((scans >= MAX_RANGE).sum())}, NaN {int(np.isnan(scans).sum())}")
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

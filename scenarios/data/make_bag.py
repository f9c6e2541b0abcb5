"""Build the Killian replay log: a rosbag2 (MCAP) of real laser scans with a scripted timeline.

Deterministic: the same bag (message for message) on every run.  What goes in (``python
scenarios/data/make_bag.py OUT`` after ``pip install .[data]``; see README.md, "The replay log"):

- ``/scan`` (``sensor_msgs/msg/LaserScan``): the MIT Killian Court laser scans (``make_data.py``'s
  :func:`read_killian`), scans ``FIRST`` to ``FIRST + SCANS - 1``, at their real log times shifted
  so that the first is at ``T0``; 180 beams at 1 degree from -90 degrees, 0.05 to 50 m.
- ``/sonar/range_00`` .. ``/sonar/range_23`` (``sensor_msgs/msg/Range``): the sonar ring derived
  from each scan as the shipped ``ring*.csv`` are (``ring_from_laser``, 24 transducers, 10 m), one
  topic per transducer (a ring in the declared order), published with the scan.
- ``/bw_camera/image_raw/compressed`` and ``/color_camera/image_raw/compressed``
  (``sensor_msgs/msg/CompressedImage``, JPEG at quality ``JPEG_QUALITY``, as a robot's
  ``image_transport`` records them; PNG would make the log several times larger): ``FRAME_HZ``
  frames a second, and one more at each scan where the view changes, of a slow pan across
  scikit-image photographs (a window of 7/8 of each side moving left to right and back at
  ``PAN_SPEED``), shrunk to 640 x 480 at most as the scenario files' photographs are.
- ``/sonar/diagnostics`` (``diagnostic_msgs/msg/DiagnosticArray``): the ring driver's on-board
  self-test, status ``sonar driver`` level OK, once a second.

**The scene.**  The ranges are real; the cameras are scripted to agree with them.  The robot drives
along the Killian corridor and the hallway door stands beside each corner the *healthy* sonar ring
sees (the paper's door is beside a corner: the cornerness description): wherever the ring's
cornerness leans to a corner (:func:`views`), both cameras see the door (``camera()``, the
cameraman's tripod and building edges for the b&w camera; ``coffee()``, its red cup, for the
camcorder's red region), and elsewhere a plain view (``gravel()``: no strong vertical lines;
``chelsea()``: no red region).  So on the healthy stretches every sensor of the plan agrees, up to the ring's own
readings that lean neither way (total or high uncertainty: a failure of fusion that the handler
rightly classifies as an errant expectation, leaving the plan as it is; the ground-truth test
reports them).  The laser, the ring's backup, sees 50 m and disagrees with the
10 m ring on about a third of the Killian scans (its beams against the ring's sector minima); it
is not the scene's truth.  The camcorder's auto-gain runs on every frame, as a camcorder's does.

The timeline (:data:`EVENTS`, seconds of log time from ``T0``) is written beside the bag as
``ground_truth.yaml``, with the door's views: lights dimmed (both cameras' frames darkened by two
histogram compressions as ``door_dark_*.png``; the camcorder's auto-gain keeps its frames usable),
a stuck sonar transducer (transducer 15 reads ``STUCK_READING`` m throughout, a ringing Polaroid
transducer hearing its own echo), a b&w camera blackout (constant black frames), healthy stretches
between.  Each event overlaps a door view, where it makes fusion fail; a fault that changes no
belief is invisible to SFX-EH by design (it is detected only through fusion failures).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
from pathlib import Path
from typing import Any, Iterator

import numpy as np

HERE = Path(__file__).resolve().parent

#: The Killian scans used: a stretch of corridor with five corners the ring sees, 1.8 s a scan.
FIRST = 1125
SCANS = 120
#: Log time of the first scan (seconds since the epoch, a date in 2026, so tools show a date).
T0 = 1_790_000_000.0
FRAME_HZ = 1.0
#: Pixels a second the cameras' window moves across the photographs.
PAN_SPEED = 4.0
JPEG_QUALITY = 90
N_TRANSDUCERS = 24
STUCK_TRANSDUCER = 15
#: What the stuck transducer reads, metres.
STUCK_READING = 0.4
#: (event, onset, end, what, sensor) in seconds from T0; healthy stretches between.
EVENTS: tuple[tuple[str, float, float, str, str], ...] = (
    ("dim_lights", 22.0, 50.0, "environmental_change", "bw_camera"),
    ("stuck_transducer", 88.0, 112.0, "sensor_malfunction", "ultrasonics"),
    ("camera_blackout", 128.0, 145.0, "sensor_malfunction", "bw_camera"),
)
TOPICS = {
    "bw_camera": "/bw_camera/image_raw/compressed",
    "color_camera": "/color_camera/image_raw/compressed",
    "laser": "/scan",
    "ultrasonics": [f"/sonar/range_{i:02d}" for i in range(N_TRANSDUCERS)],
}
SELFTEST_TOPIC = "/sonar/diagnostics"
#: The small log's timeline (:func:`small_messages`): the rendered hallway's lights dimmed.
SMALL_EVENTS: tuple[tuple[str, float, float, str, str], ...] = (
    ("dim_lights", 4.0, 8.0, "environmental_change", "bw_camera"),
)
SMALL_SECONDS = 12


def _make_data() -> Any:
    spec = importlib.util.spec_from_file_location("sfxeh_make_bag_data", HERE / "make_data.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def active(event: str, t: float) -> bool:
    """Whether ``event`` is in force at ``t`` seconds from T0 (onset included, end excluded)."""
    for name, onset, end, _, _ in EVENTS:
        if name == event and onset <= t < end:
            return True
    return False


def _pan(photo: np.ndarray, t: float) -> np.ndarray:
    """The window at ``t`` seconds of a left-right-left pan across the photograph at
    ``PAN_SPEED``: fast enough that no two frames of the log are alike (a camera whose frame
    repeats is frozen, to the camera diagnostic)."""
    height, width = photo.shape[:2]
    h, w = height * 7 // 8, width * 7 // 8
    travel = width - w
    step = int(round(t * PAN_SPEED)) % (2 * travel)
    x = step if step <= travel else 2 * travel - step
    y = (height - h) // 2
    return np.ascontiguousarray(photo[y : y + h, x : x + w])


def views(ultrasonics: Any, rings: np.ndarray) -> list[bool]:
    """Per scan, whether the door is in view: the healthy ring's cornerness leans to a corner
    (support above against), or away from one (against above support: no door); a reading that
    leans neither way (no support, no against) keeps the view before it (no door before the
    first)."""
    from sfxeh.sensing import SensorQuery

    out: list[bool] = []
    for ring in rings:
        belief = ultrasonics.cornerness(SensorQuery(sensors=("ultrasonics",),
                                                    scans={"ultrasonics": ring[None, :]})).belief
        support, against = belief[0], belief[1]
        out.append(support > against if support != against else (out[-1] if out else False))
    return out


def _photographs(md: Any) -> dict[tuple[str, bool], np.ndarray]:
    """(sensor, door in view) -> the photograph the pan crosses."""
    import cv2
    from skimage import data

    def color(photo: np.ndarray) -> np.ndarray:
        return md.fit(cv2.cvtColor(photo, cv2.COLOR_RGB2BGR))

    return {("bw_camera", True): md.fit(data.camera()), ("bw_camera", False): md.fit(data.gravel()),
            ("color_camera", True): color(data.coffee()),
            ("color_camera", False): color(data.chelsea())}


def _scene(md: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, list[bool]]:
    """The log, its scans used, their times from T0, the healthy rings and the door's views."""
    ultrasonics = md.load_sensor_module("ultrasonics")
    log = md.read_killian()
    scans = log.ranges[FIRST : FIRST + SCANS]
    stamps = log.timestamps[FIRST : FIRST + SCANS] - log.timestamps[FIRST]
    rings = np.vstack([ultrasonics.ring_from_laser(scan, log.angles, N_TRANSDUCERS, 10.0)
                       for scan in scans])
    return log, scans, stamps, rings, views(ultrasonics, rings)


def messages(make_data: Any | None = None) -> Iterator[tuple[str, float, str, Any]]:
    """(topic, log time, message type, fields) in log-time order."""
    import cv2

    md = make_data or _make_data()
    camera = md.load_sensor_module("camera")
    log, scans, stamps, rings, door = _scene(md)
    duration = float(stamps[-1])
    photos = _photographs(md)
    out: list[tuple[float, int, str, str, Any]] = []
    for scan, ring, t in zip(scans, rings, stamps):
        t = float(t)
        out.append((t, 0, "/scan", "sensor_msgs/msg/LaserScan", {
            "angle_min": float(log.angles[0]), "angle_increment": float(log.angles[1] - log.angles[0]),
            "angle_max": float(log.angles[-1]), "range_min": 0.05, "range_max": float(log.max_range),
            "ranges": scan}))
        ring = ring.copy()
        if active("stuck_transducer", t):
            ring[STUCK_TRANSDUCER] = STUCK_READING
        for i, value in enumerate(ring):
            out.append((t, 1 + i, TOPICS["ultrasonics"][i], "sensor_msgs/msg/Range",
                        {"range": float(value)}))
    # Frames at FRAME_HZ, and at each scan where the view changes, so the cameras and the ring
    # see the door come and go together.
    times = {f / FRAME_HZ for f in range(int(math.floor(duration * FRAME_HZ)) + 1)}
    times |= {float(stamps[k]) for k in range(1, len(door)) if door[k] != door[k - 1]}
    for t in sorted(times):
        in_view = door[int(np.searchsorted(stamps, t, side="right")) - 1]
        for sid in ("bw_camera", "color_camera"):
            frame = _pan(photos[(sid, in_view)], t)
            if active("dim_lights", t):
                frame = camera.darken(frame, 2, md.COMPRESSION_FACTOR)
            if sid == "color_camera":
                frame = md.auto_gain(frame)
            elif active("camera_blackout", t):
                frame = np.zeros_like(frame)
            ok, jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            assert ok
            out.append((t, 30, TOPICS[sid], "sensor_msgs/msg/CompressedImage",
                        {"format": "jpeg", "data": jpeg.reshape(-1)}))
        if abs(t * FRAME_HZ - round(t * FRAME_HZ)) < 1e-9:
            out.append((t, 40, SELFTEST_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", {}))
    out.sort(key=lambda m: (m[0], m[1], m[2]))
    for t, _, topic, msgtype, fields in out:
        yield topic, t, msgtype, fields


def door_views(make_data: Any | None = None) -> list[tuple[float, float]]:
    """The door's views, (from, to) in seconds from T0: the scene's truth of the percept."""
    _, _, stamps, _, door = _scene(make_data or _make_data())
    out: list[tuple[float, float]] = []
    for k, in_view in enumerate(door):
        end = float(stamps[k + 1]) if k + 1 < len(stamps) else float(stamps[-1])
        if in_view and out and out[-1][1] == float(stamps[k]):
            out[-1] = (out[-1][0], end)
        elif in_view:
            out.append((float(stamps[k]), end))
    return out


def small_messages() -> Iterator[tuple[str, float, str, Any]]:
    """A 12-second log from the shipped files only (no scikit-image or rtb-data needed): the
    rendered hallway at 1 Hz (``hallway_*.png``, dimmed from 4 to 8 s: ``hallway_dark_*.png``),
    the Killian corner scans ``laser_corner.csv`` and rings ``ring_corner.csv`` cycled at 1 Hz,
    every sensor's message of a second at the same log time.  The door is in view throughout
    (:data:`SMALL_EVENTS`).  For the README's commands and CI."""
    import cv2

    laser = np.loadtxt(HERE / "laser_corner.csv", delimiter=",", ndmin=2)
    rings = np.loadtxt(HERE / "ring_corner.csv", delimiter=",", ndmin=2)
    images = {name: cv2.imread(str(HERE / f"{name}.png"), cv2.IMREAD_UNCHANGED)
              for name in ("hallway_bw", "hallway_color", "hallway_dark_bw", "hallway_dark_color")}
    for t in range(SMALL_SECONDS):
        k = min(t, len(laser) - 1)
        yield "/scan", float(t), "sensor_msgs/msg/LaserScan", {
            "angle_min": -math.pi / 2, "angle_increment": math.radians(1),
            "angle_max": math.radians(89), "range_min": 0.05, "range_max": 50.0, "ranges": laser[k]}
        for i, value in enumerate(rings[k]):
            yield TOPICS["ultrasonics"][i], float(t), "sensor_msgs/msg/Range", {
                "range": float(value)}
        dark = "_dark" if any(onset <= t < end for _, onset, end, _, _ in SMALL_EVENTS) else ""
        for sid, name in (("bw_camera", "bw"), ("color_camera", "color")):
            ok, jpeg = cv2.imencode(".jpg", images[f"hallway{dark}_{name}"],
                                    [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            assert ok
            yield TOPICS[sid], float(t), "sensor_msgs/msg/CompressedImage", {
                "format": "jpeg", "data": jpeg.reshape(-1)}
        yield SELFTEST_TOPIC, float(t), "diagnostic_msgs/msg/DiagnosticArray", {}


def _message(types: Any, msgtype: str, t: float, fields: dict[str, Any]) -> Any:
    ns = int(round((T0 + t) * 1e9))
    header = types["std_msgs/msg/Header"](
        stamp=types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id="base_link")
    if msgtype == "sensor_msgs/msg/LaserScan":
        return types[msgtype](header=header, time_increment=0.0, scan_time=0.0,
                              intensities=np.zeros(0, np.float32),
                              **{**fields, "ranges": np.asarray(fields["ranges"], np.float32)})
    if msgtype == "sensor_msgs/msg/Range":
        return types[msgtype](header=header, radiation_type=0, field_of_view=math.radians(7.5),
                              min_range=0.15, max_range=10.0, variance=0.0, **fields)
    if msgtype == "sensor_msgs/msg/CompressedImage":
        return types[msgtype](header=header, **fields)
    status = types["diagnostic_msgs/msg/DiagnosticStatus"](
        level=0, name="sonar driver", message="self-test passed", hardware_id="sonar ring",
        values=[])
    return types[msgtype](header=header, status=[status])


def ground_truth(small: bool = False) -> str:
    """The timeline as YAML text (seconds from the bag's first message, and absolute); read by
    ``sfxeh replay --truth`` (sfxeh/io/groundtruth.py)."""
    lines = [
        f"# Ground truth of the {'small' if small else 'Killian'} replay log (make_bag.py): "
        "what happens when.",
        "# Times in seconds from the first message; absolute log time = t0 + time.",
        f"t0: {T0}",
        "events:",
    ]
    for name, onset, end, kind, sensor in (SMALL_EVENTS if small else EVENTS):
        lines += [f"  - {{event: {name}, onset: {onset}, end: {end}, cause: {kind}, "
                  f"sensor: {sensor}}}"]
    if small:
        lines += ["# The percept's truth: the rendered door is in view throughout.", "present:",
                  f"  - [0.0, {float(SMALL_SECONDS)}]"]
    else:
        lines += ["# The percept's truth: when the door is in view (the healthy ring sees its "
                  "corner).", "present:"]
        lines += [f"  - [{round(a, 3)}, {round(b, 3)}]" for a, b in door_views() if b > a]
    return "\n".join(lines) + "\n"


def write(out: Path, small: bool = False) -> Path:
    """Write the bag folder ``out`` (must not exist) and ``out/ground_truth.yaml``; ``small``:
    the log of :func:`small_messages` instead."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.LATEST)
    connections: dict[str, Any] = {}
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for topic, t, msgtype, fields in (small_messages() if small else messages()):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            message = _message(store.types, msgtype, t, fields)
            writer.write(connections[topic], int(round((T0 + t) * 1e9)),
                         store.serialize_cdr(message, msgtype))
    (out / "ground_truth.yaml").write_text(ground_truth(small), encoding="utf-8")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the rosbag2 folder to create (must not exist)")
    parser.add_argument("--small", action="store_true",
                        help="a 12-second log from the shipped files (no extras needed)")
    args = parser.parse_args(argv)
    if args.out.exists():
        print(f"{args.out} exists already; give a new folder", file=sys.stderr)
        return 2
    write(args.out, args.small)
    print(f"wrote {args.out} (rosbag2, MCAP storage) and {args.out / 'ground_truth.yaml'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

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
  (``sensor_msgs/msg/CompressedImage``, JPEG at quality
  ``JPEG_QUALITY``, as a robot's ``image_transport`` records them; PNG would make the log 41 MB): ``FRAME_HZ`` frames a second of a slow pan
  across the scikit-image photographs (``camera()`` shrunk to 480 x 480 for the b&w camera,
  ``chelsea()`` for the colour camcorder, as ``door_bw.png`` and ``door_color.png``): a window
  of 7/8 of each side moving left to right and back once over the log.
- ``/sonar/diagnostics`` (``diagnostic_msgs/msg/DiagnosticArray``): the ring driver's on-board
  self-test, status ``sonar driver`` level OK, once a second.

The timeline (:data:`EVENTS`, seconds of log time from ``T0``) is written beside the bag as
``ground_truth.yaml``: lights dimmed (both cameras' frames darkened by two histogram compressions
as ``door_dark_*.png``, the camcorder's auto-gain applied), a stuck sonar transducer (transducer
15 held at its reading at the onset), a b&w camera blackout (constant black frames), healthy
stretches between.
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

#: The Killian scans used: a stretch of corridor driven at 0.5 m a scan.
FIRST = 0
SCANS = 70
#: Log time of the first scan (seconds since the epoch, a date in 2026, so tools show a date).
T0 = 1_790_000_000.0
FRAME_HZ = 1.0
JPEG_QUALITY = 90
N_TRANSDUCERS = 24
STUCK_TRANSDUCER = 15
#: (event, onset, end, what, sensor) in seconds from T0; healthy stretches between.
EVENTS: tuple[tuple[str, float, float, str, str], ...] = (
    ("dim_lights", 30.0, 55.0, "environmental_change", "bw_camera"),
    ("stuck_transducer", 75.0, 100.0, "sensor_malfunction", "ultrasonics"),
    ("camera_blackout", 120.0, 140.0, "sensor_malfunction", "bw_camera"),
)
TOPICS = {
    "bw_camera": "/bw_camera/image_raw/compressed",
    "color_camera": "/color_camera/image_raw/compressed",
    "laser": "/scan",
    "ultrasonics": [f"/sonar/range_{i:02d}" for i in range(N_TRANSDUCERS)],
}
SELFTEST_TOPIC = "/sonar/diagnostics"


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


def _pan(photo: np.ndarray, phase: float) -> np.ndarray:
    """The window at ``phase`` in [0, 1] of a left-right-left pan across the photograph."""
    height, width = photo.shape[:2]
    h, w = height * 7 // 8, width * 7 // 8
    along = 1.0 - abs(2.0 * phase - 1.0)
    x = int(round(along * (width - w)))
    y = (height - h) // 2
    return np.ascontiguousarray(photo[y : y + h, x : x + w])


def messages(make_data: Any | None = None) -> Iterator[tuple[str, float, str, Any]]:
    """(topic, log time, message type, fields) in log-time order."""
    import cv2
    from skimage import data

    md = make_data or _make_data()
    camera = md.load_sensor_module("camera")
    ultrasonics = md.load_sensor_module("ultrasonics")
    log = md.read_killian()
    scans = log.ranges[FIRST : FIRST + SCANS]
    stamps = log.timestamps[FIRST : FIRST + SCANS] - log.timestamps[FIRST]
    duration = float(stamps[-1])
    bw_photo = md.fit(data.camera())
    color_photo = md.fit(cv2.cvtColor(data.chelsea(), cv2.COLOR_RGB2BGR))
    out: list[tuple[float, int, str, str, Any]] = []
    held: float | None = None
    for k, (scan, t) in enumerate(zip(scans, stamps)):
        t = float(t)
        out.append((t, 0, "/scan", "sensor_msgs/msg/LaserScan", {
            "angle_min": float(log.angles[0]), "angle_increment": float(log.angles[1] - log.angles[0]),
            "angle_max": float(log.angles[-1]), "range_min": 0.05, "range_max": float(log.max_range),
            "ranges": scan}))
        ring = ultrasonics.ring_from_laser(scan, log.angles, N_TRANSDUCERS, 10.0)
        if active("stuck_transducer", t):
            held = ring[STUCK_TRANSDUCER] if held is None else held
            ring[STUCK_TRANSDUCER] = held
        else:
            held = None
        for i, value in enumerate(ring):
            out.append((t, 1 + i, TOPICS["ultrasonics"][i], "sensor_msgs/msg/Range",
                        {"range": float(value)}))
    n_frames = int(math.floor(duration * FRAME_HZ)) + 1
    for f in range(n_frames):
        t = f / FRAME_HZ
        phase = t / duration if duration else 0.0
        bw, color = _pan(bw_photo, phase), _pan(color_photo, phase)
        if active("dim_lights", t):
            bw = camera.darken(bw, 2, md.COMPRESSION_FACTOR)
            color = md.auto_gain(camera.darken(color, 2, md.COMPRESSION_FACTOR))
        if active("camera_blackout", t):
            bw = np.zeros_like(bw)
        for sid, frame in (("bw_camera", bw), ("color_camera", color)):
            ok, jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            assert ok
            out.append((t, 30, TOPICS[sid], "sensor_msgs/msg/CompressedImage",
                        {"format": "jpeg", "data": jpeg.reshape(-1)}))
        out.append((t, 40, SELFTEST_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", {}))
    out.sort(key=lambda m: (m[0], m[1], m[2]))
    for t, _, topic, msgtype, fields in out:
        yield topic, t, msgtype, fields


def small_messages() -> Iterator[tuple[str, float, str, Any]]:
    """A 12-second log from the shipped files only (no scikit-image or rtb-data needed): the
    rendered hallway at 1 Hz (``hallway_*.png``, dimmed from 4 to 8 s: ``hallway_dark_*.png``),
    the Killian corner scans ``laser_corner.csv`` and rings ``ring_corner.csv`` cycled at 1 Hz.
    For the README's commands and CI."""
    import cv2

    laser = np.loadtxt(HERE / "laser_corner.csv", delimiter=",", ndmin=2)
    rings = np.loadtxt(HERE / "ring_corner.csv", delimiter=",", ndmin=2)
    images = {name: cv2.imread(str(HERE / f"{name}.png"), cv2.IMREAD_UNCHANGED)
              for name in ("hallway_bw", "hallway_color", "hallway_dark_bw", "hallway_dark_color")}
    for t in range(12):
        k = min(t, len(laser) - 1)
        yield "/scan", float(t), "sensor_msgs/msg/LaserScan", {
            "angle_min": -math.pi / 2, "angle_increment": math.radians(1),
            "angle_max": math.radians(89), "range_min": 0.05, "range_max": 50.0, "ranges": laser[k]}
        for i, value in enumerate(rings[k]):
            yield TOPICS["ultrasonics"][i], t + 0.001 * (i + 1), "sensor_msgs/msg/Range", {
                "range": float(value)}
        dark = "_dark" if 4 <= t < 8 else ""
        for sid, name in (("bw_camera", "bw"), ("color_camera", "color")):
            ok, jpeg = cv2.imencode(".jpg", images[f"hallway{dark}_{name}"],
                                    [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            assert ok
            yield TOPICS[sid], t + 0.05, "sensor_msgs/msg/CompressedImage", {
                "format": "jpeg", "data": jpeg.reshape(-1)}
        yield SELFTEST_TOPIC, t + 0.06, "diagnostic_msgs/msg/DiagnosticArray", {}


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


def ground_truth() -> str:
    """The timeline as YAML text (seconds from the bag's first message, and absolute)."""
    lines = [
        "# Ground truth of the Killian replay log (make_bag.py): what happens when.",
        "# Times in seconds from the first message; absolute log time = t0 + time.",
        f"t0: {T0}",
        "events:",
    ]
    for name, onset, end, kind, sensor in EVENTS:
        lines += [f"  - {{event: {name}, onset: {onset}, end: {end}, cause: {kind}, "
                  f"sensor: {sensor}}}"]
    return "\n".join(lines) + "\n"


def write(out: Path, small: bool = False) -> Path:
    """Write the bag folder ``out`` (must not exist) and ``out/ground_truth.yaml``; ``small``:
    the log of :func:`small_messages` instead, without a ground truth."""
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
    if not small:
        (out / "ground_truth.yaml").write_text(ground_truth(), encoding="utf-8")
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
    print(f"wrote {args.out} (rosbag2, MCAP storage)" +
          ("" if args.small else f" and {args.out / 'ground_truth.yaml'}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""ROS logs in and out: each message type, the /diagnostics round trip, and every bad input.

Bags are written with rosbags itself into tmp_path, so the tests exercise the same reader a user's
recorder output meets (rosbag2 MCAP and sqlite3, and ROS 1).
"""

from __future__ import annotations

import json
import math
import re
import shutil
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from sfxeh.io import rosbag  # noqa: E402
from sfxeh.common.errors import InputError, KnowledgeError  # noqa: E402
from sfxeh.knowledge import load_knowledge  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
KB = REPO / "knowledge" / "hallway_door"
STORE = get_typestore(Stores.LATEST)
T = STORE.types


def header(stamp: float) -> Any:
    ns = int(round(stamp * 1e9))
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
        sec=ns // 10**9, nanosec=ns % 10**9), frame_id="f")


def image_msg(stamp: float, frame: np.ndarray, encoding: str, step_pad: int = 0,
              bigendian: bool = False) -> Any:
    height, width = frame.shape[:2]
    row = frame.reshape(height, -1)
    if step_pad:
        row = np.hstack([row, np.zeros((height, step_pad), frame.dtype)])
    if frame.dtype.itemsize > 1:
        row = row.astype(row.dtype.newbyteorder(">" if bigendian else "<"))
    raw = row.view(np.uint8).reshape(-1)
    return T["sensor_msgs/msg/Image"](
        header=header(stamp), height=height, width=width, encoding=encoding,
        is_bigendian=int(bigendian), step=row.shape[1] * frame.dtype.itemsize, data=raw.copy())


def compressed_msg(stamp: float, frame: np.ndarray, fmt: str = "png") -> Any:
    ok, encoded = cv2.imencode(f".{fmt}", frame)
    assert ok
    return T["sensor_msgs/msg/CompressedImage"](header=header(stamp), format=fmt,
                                                 data=encoded.reshape(-1))


def scan_msg(stamp: float, ranges: np.ndarray, range_max: float = 50.0) -> Any:
    return T["sensor_msgs/msg/LaserScan"](
        header=header(stamp), angle_min=-math.pi / 2, angle_max=math.radians(89),
        angle_increment=math.radians(1), time_increment=0.0, scan_time=0.0, range_min=0.05,
        range_max=range_max, ranges=np.asarray(ranges, np.float32),
        intensities=np.zeros(0, np.float32))


def range_msg(stamp: float, value: float) -> Any:
    return T["sensor_msgs/msg/Range"](header=header(stamp), radiation_type=0, field_of_view=0.1,
                                      min_range=0.15, max_range=10.0, range=value, variance=0.0)


def diag_msg(stamp: float, name: str, level: int) -> Any:
    status = T["diagnostic_msgs/msg/DiagnosticStatus"](level=level, name=name, message="",
                                                        hardware_id=name, values=[])
    return T["diagnostic_msgs/msg/DiagnosticArray"](header=header(stamp), status=[status])


def write_bag(path: Path, messages: list[tuple[str, float, Any]],
              storage: StoragePlugin = StoragePlugin.MCAP) -> Path:
    """A rosbag2 with (topic, log time, message), written in the order given."""
    with Writer(path, version=9, storage_plugin=storage) as writer:
        conns: dict[str, Any] = {}
        for topic, stamp, msg in messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msg.__msgtype__, typestore=STORE)
            writer.write(conns[topic], int(round(stamp * 1e9)),
                         STORE.serialize_cdr(msg, msg.__msgtype__))
    return path


def kb_with_topics(tmp_path: Path, topics: dict[str, str]) -> Path:
    """The hallway knowledge base with ``topic:`` lines added to sensors.yaml."""
    root = tmp_path / "kb"
    shutil.copytree(KB, root)
    text = re.sub(r"\n    topic:.*(\n      .*)*", "", (root / "sensors.yaml").read_text())
    for sid, line in topics.items():
        text = text.replace(f"  - id: {sid}\n", f"  - id: {sid}\n    topic: {line}\n", 1)
    (root / "sensors.yaml").write_text(text)
    return root


def samples(bag: Path, kb: Any, topics: dict[str, str]) -> tuple[list[Any], rosbag.BagSource]:
    mapped = {sid: t for sid, t in rosbag.topic_map(kb, topics).items() if sid in topics}
    source = rosbag.BagSource(bag, kb, mapped)
    return list(source), source


@pytest.fixture(scope="module")
def kb() -> Any:
    return load_knowledge(KB)


GRAY = (np.arange(48 * 64, dtype=np.uint16).reshape(48, 64) % 251).astype(np.uint8)
BGR = np.dstack([GRAY, 255 - GRAY, GRAY // 2]).astype(np.uint8)


# --------------------------------------------------------------------------------------------
# Each message type
# --------------------------------------------------------------------------------------------


def photographs() -> tuple[np.ndarray, np.ndarray]:
    """The scikit-image photographs (the cameraman, the astronaut) as a gray and a BGR frame of
    a size a test bag carries easily."""
    data = pytest.importorskip("skimage.data")
    gray = cv2.resize(data.camera(), (160, 120), interpolation=cv2.INTER_AREA)
    bgr = cv2.resize(data.astronaut()[:, :, ::-1], (160, 120), interpolation=cv2.INTER_AREA)
    assert gray.std() > 30 and bgr.std() > 30          # photographs, not blank frames
    return np.ascontiguousarray(gray), np.ascontiguousarray(bgr)


GRAY16 = lambda g, c: g.astype(np.uint16) * 257              # noqa: E731 the full 16-bit range
DEPTH_MM = lambda g, c: g.astype(np.uint16) * 20             # noqa: E731 gray x 20 mm: to 5.1 m
SAME_GRAY = lambda g, c: g                                   # noqa: E731


@pytest.mark.parametrize("encoding, make, expected, scale, bigendian", [
    ("mono8", SAME_GRAY, SAME_GRAY, None, False),
    ("8UC1", SAME_GRAY, SAME_GRAY, None, False),
    ("bgr8", lambda g, c: c, lambda g, c: c, None, False),
    ("rgb8", lambda g, c: c[:, :, ::-1], lambda g, c: c, None, False),
    # 16 bits by the default scale, 255/65535 (v * 257 reads v), in either byte order
    ("mono16", GRAY16, SAME_GRAY, None, False),
    ("mono16", GRAY16, SAME_GRAY, None, True),
    ("16UC1", GRAY16, SAME_GRAY, None, False),
    # depth in millimetres with the topic's scale: 0.05 (20 mm a gray level)
    ("16UC1", DEPTH_MM, SAME_GRAY, 0.05, False),
    ("16UC1", DEPTH_MM, SAME_GRAY, 0.05, True),
    # a scale that overshoots clips at 255 rather than wrapping round
    ("16UC1", DEPTH_MM, lambda g, c: np.minimum(g.astype(np.int64) * 2, 255).astype(np.uint8),
     0.1, False),
])
def test_raw_image_encodings_of_real_photographs(tmp_path: Path, encoding: str, make: Any,
                                                 expected: Any, scale: float | None,
                                                 bigendian: bool) -> None:
    gray, bgr = photographs()
    frame = make(gray, bgr)
    bag = write_bag(tmp_path / "b", [("/cam", 1.0, image_msg(1.0, frame, encoding,
                                                             bigendian=bigendian))])
    topic = "/cam" if scale is None else f"{{name: /cam, scale: {scale}}}"
    kb = load_knowledge(kb_with_topics(tmp_path, {"bw_camera": topic}))
    source = rosbag.BagSource(bag, kb)
    out = list(source)
    assert [(s.sensor, s.kind, s.stamp) for s in out] == [("bw_camera", "image", 1.0)]
    np.testing.assert_array_equal(out[0].data, expected(gray, bgr))
    assert out[0].data.dtype == np.uint8 and not source.problems


def test_sixteen_bit_png_takes_the_topics_scale_too(tmp_path: Path) -> None:
    gray, _ = photographs()
    ok, png = cv2.imencode(".png", gray.astype(np.uint16) * 20)
    assert ok
    message = T["sensor_msgs/msg/CompressedImage"](header=header(1.0), format="png",
                                                   data=png.reshape(-1))
    kb = load_knowledge(kb_with_topics(tmp_path, {"bw_camera": "{name: /depth, scale: 0.05}"}))
    (sample,) = rosbag.BagSource(write_bag(tmp_path / "b", [("/depth", 1.0, message)]), kb)
    np.testing.assert_array_equal(sample.data, gray)


def test_raw_image_with_padded_rows(tmp_path: Path, kb: Any) -> None:
    gray, _ = photographs()
    bag = write_bag(tmp_path / "b", [("/cam", 1.0, image_msg(1.0, gray, "mono8", step_pad=7))])
    out, _ = samples(bag, kb, {"bw_camera": "/cam"})
    np.testing.assert_array_equal(out[0].data, gray)


@pytest.mark.parametrize("fmt", ["png", "jpg"])
def test_compressed_image(tmp_path: Path, kb: Any, fmt: str) -> None:
    bag = write_bag(tmp_path / "b", [("/cam/compressed", 2.5, compressed_msg(2.5, BGR, fmt))])
    out, _ = samples(bag, kb, {"color_camera": "/cam/compressed"})
    assert out[0].data.shape == BGR.shape
    if fmt == "png":
        np.testing.assert_array_equal(out[0].data, BGR)
    else:
        # lossy: the channel means survive (and the channel order: BGR, not RGB)
        np.testing.assert_allclose(out[0].data.reshape(-1, 3).mean(0), BGR.reshape(-1, 3).mean(0),
                                   atol=4)


def test_compressed_image_over_the_pixel_limit_makes_the_sensor_stale(
        tmp_path: Path, kb: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SFXEH_MAX_IMAGE_PIXELS", "1000")
    bag = write_bag(tmp_path / "b", [("/cam/compressed", 1.0, compressed_msg(1.0, GRAY)),
                                     ("/scan", 1.1, scan_msg(1.1, np.full(180, 3.0)))])
    out, source = samples(bag, kb, {"color_camera": "/cam/compressed", "laser": "/scan"})
    assert [s.sensor for s in out] == ["laser"]
    (problem,) = source.problems
    assert problem.topic == "/cam/compressed" and problem.index == 0
    assert "more than the limit of 1,000 pixels" in problem.reason


def test_laser_scan_discards_values_outside_its_limits(tmp_path: Path, kb: Any) -> None:
    ranges = np.full(180, 4.0)
    ranges[:4] = [math.inf, -math.inf, math.nan, 0.01]
    ranges[4] = 60.0
    bag = write_bag(tmp_path / "b", [("/scan", 3.0, scan_msg(3.0, ranges))])
    out, _ = samples(bag, kb, {"laser": "/scan"})
    data = out[0].data
    assert data.shape == (180,)
    np.testing.assert_allclose(data[:5], [50.0, 0.05, 50.0, 50.0, 50.0], rtol=1e-6)
    assert np.allclose(data[5:], 4.0)


def test_range_topics_form_one_ring_in_declared_order(tmp_path: Path, kb: Any) -> None:
    names = [f"/sonar/r{i}" for i in range(4)]
    messages = []
    for k, t in enumerate((1.0, 2.0)):
        for i in reversed(range(4)):  # the topics arrive in any order
            messages.append((names[i], t + i * 0.01, range_msg(t + i * 0.01, 1.0 + i + k)))
    messages.append((names[0], 3.0, range_msg(3.0, math.inf)))  # an incomplete third round
    bag = write_bag(tmp_path / "b", messages)
    out, _ = samples(bag, kb, {"ultrasonics": ",".join(names)})
    assert [list(s.data) for s in out] == [[1.0, 2.0, 3.0, 4.0], [2.0, 3.0, 4.0, 5.0]]


def test_range_reading_follows_rep_117() -> None:
    assert rosbag.range_reading(range_msg(0, math.inf)) == 10.0
    assert rosbag.range_reading(range_msg(0, -math.inf)) == 0.15
    assert rosbag.range_reading(range_msg(0, math.nan)) == 10.0
    assert rosbag.range_reading(range_msg(0, 2.5)) == 2.5


def test_diagnostic_array_is_the_sensors_selftest(tmp_path: Path) -> None:
    root = kb_with_topics(tmp_path, {
        "ultrasonics": "{name: /scan, transform: ultrasonics:ring_from_scan, "
                       "selftest: /driver/diagnostics, status: sonar driver}"})
    kb = load_knowledge(root)
    bag = write_bag(tmp_path / "b", [
        ("/driver/diagnostics", 1.0, diag_msg(1.0, "sonar driver", 0)),
        ("/driver/diagnostics", 2.0, diag_msg(2.0, "other", 2)),
        ("/driver/diagnostics", 3.0, diag_msg(3.0, "sonar driver", 2)),
        ("/driver/diagnostics", 4.0, diag_msg(4.0, "sonar driver", 3)),   # STALE: says nothing
        ("/scan", 4.5, scan_msg(4.5, np.full(180, 3.0)))])
    out = list(rosbag.BagSource(bag, kb))
    assert [(s.kind, s.data) for s in out if s.kind == "selftest"] == [("selftest", "pass"),
                                                                       ("selftest", "fail")]


def test_transform_turns_a_laser_scan_into_the_shipped_sonar_ring(tmp_path: Path) -> None:
    """The knowledge base's transform reproduces ring.csv from the Killian scans it was made of."""
    make_data = _make_data()
    try:
        laser = make_data.read_killian()
    except ImportError:
        pytest.skip("rtb-data is not installed")
    root = kb_with_topics(tmp_path, {
        "ultrasonics": "{name: /scan, transform: ultrasonics:ring_from_scan, "
                       "params: {n_transducers: 24, max_range: 10.0}}"})
    kb = load_knowledge(root)
    bag = write_bag(tmp_path / "b", [("/scan", float(i + 1), scan_msg(float(i + 1), laser.ranges[i]))
                                     for i in range(6)])
    rings = np.vstack([s.data for s in rosbag.BagSource(bag, kb)])
    expected = np.loadtxt(REPO / "scenarios" / "data" / "ring.csv", delimiter=",", ndmin=2)
    np.testing.assert_allclose(rings, expected, atol=1e-5)


def _make_data() -> Any:
    import importlib.util

    spec = importlib.util.spec_from_file_location("sfxeh_test_make_data",
                                                  REPO / "scenarios" / "data" / "make_data.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses need it registered
    spec.loader.exec_module(module)
    return module


def test_sqlite3_and_ros1_bags_read_the_same(tmp_path: Path, kb: Any) -> None:
    msgs = [("/scan", 1.0 + i, scan_msg(1.0 + i, np.full(180, 2.0 + i))) for i in range(3)]
    mcap = write_bag(tmp_path / "m", msgs)
    sqlite = write_bag(tmp_path / "s", msgs, StoragePlugin.SQLITE3)
    ros1_store = get_typestore(Stores.ROS1_NOETIC)
    ros1 = tmp_path / "r.bag"
    with Writer1(ros1) as writer:
        conn = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=ros1_store)
        for _, stamp, _msg in msgs:
            m = ros1_store.types["sensor_msgs/msg/LaserScan"](
                header=ros1_store.types["std_msgs/msg/Header"](
                    seq=0, stamp=ros1_store.types["builtin_interfaces/msg/Time"](sec=int(stamp), nanosec=0),
                    frame_id="f"),
                angle_min=-math.pi / 2, angle_max=math.radians(89), angle_increment=math.radians(1),
                time_increment=0.0, scan_time=0.0, range_min=0.05, range_max=50.0,
                ranges=np.full(180, 2.0 + stamp - 1.0, np.float32), intensities=np.zeros(0, np.float32))
            writer.write(conn, int(stamp * 1e9), ros1_store.serialize_ros1(m, conn.msgtype))
    reads = [[(s.stamp, float(s.data[0])) for s in samples(b, kb, {"laser": "/scan"})[0]]
             for b in (mcap, sqlite, ros1)]
    assert reads[0] == reads[1] == reads[2] == [(1.0, 2.0), (2.0, 3.0), (3.0, 4.0)]
    # a ROS 1 bag's /diagnostics copy is a ROS 1 bag
    copy = rosbag.write_diagnostics(ros1, tmp_path / "copy.bag", [_Record(_records()[0])],
                                    sensors=["laser"])
    assert [(s.stamp, float(s.data[0])) for s in samples(copy, kb, {"laser": "/scan"})[0]] == \
        reads[0]
    assert len(rosbag.read_diagnostics(copy)) == 1


# --------------------------------------------------------------------------------------------
# The knowledge base's topic section
# --------------------------------------------------------------------------------------------


def test_topic_section_is_loaded_and_the_command_line_overrides_it(tmp_path: Path) -> None:
    kb = load_knowledge(kb_with_topics(tmp_path, {"bw_camera": "/camera/image_raw"}))
    assert kb.sensors["bw_camera"].topic.names == ("/camera/image_raw",)
    topics = rosbag.topic_map(kb, {"bw_camera": "/other", "laser": "/scan"})
    assert topics["bw_camera"].names == ("/other",) and topics["laser"].names == ("/scan",)


@pytest.mark.parametrize("line, message", [
    ("not a topic!", "is not a ROS topic name"),
    ("{name: /scan, transform: ultrasonics:nope}", "defines no function 'nope'"),
    ("{name: /scan, colour: red}", "unknown key 'colour'"),
    ("[/a, /a]", "names a topic twice"),
    ("{name: /scan, scale: 2}", "scale reads a 16-bit image into 8 bits; this sensor's data is "
     "ranges"),
])
def test_bad_topic_entries_are_reported_with_file_and_line(tmp_path: Path, line: str,
                                                           message: str) -> None:
    with pytest.raises(KnowledgeError) as caught:
        load_knowledge(kb_with_topics(tmp_path, {"ultrasonics": line}))
    assert "sensors.yaml:" in str(caught.value) and message in str(caught.value)


def test_knowledge_base_topic_missing_from_the_log_leaves_that_sensor_stale(
        tmp_path: Path, kb: Any) -> None:
    bag = write_bag(tmp_path / "b", [("/scan", 1.0, scan_msg(1.0, np.full(180, 3.0)))])
    source = rosbag.BagSource(bag, kb, rosbag.topic_map(kb), required=())
    assert [s.sensor for s in source] == ["laser"]
    stale = {p.sensor: p.reason for p in source.problems}
    assert stale["bw_camera"] == "topic not in the log" and "laser" not in stale
    with pytest.raises(InputError, match="has none of the topics the knowledge base names"):
        rosbag.BagSource(write_bag(tmp_path / "c", [("/other", 1.0, range_msg(1.0, 1.0))]), kb,
                         required=())


def test_override_of_an_undeclared_sensor_is_refused(kb: Any) -> None:
    with pytest.raises(InputError, match="sensor 'nosuch' is not declared"):
        rosbag.topic_map(kb, {"nosuch": "/x"})


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------


def test_unknown_topic_is_refused_naming_it_and_the_topics_there(tmp_path: Path, kb: Any) -> None:
    bag = write_bag(tmp_path / "b", [("/scan", 1.0, scan_msg(1.0, np.full(180, 3.0)))])
    with pytest.raises(InputError, match=r"has no topic /camera \(for sensor 'bw_camera'\).*/scan"):
        samples(bag, kb, {"bw_camera": "/camera"})


def test_topic_whose_type_does_not_fit_the_sensor_is_refused(tmp_path: Path, kb: Any) -> None:
    bag = write_bag(tmp_path / "b", [("/scan", 1.0, scan_msg(1.0, np.full(180, 3.0)))])
    with pytest.raises(InputError, match="topic /scan carries sensor_msgs/msg/LaserScan, which "
                                         "does not fit the image data of sensor 'bw_camera'"):
        samples(bag, kb, {"bw_camera": "/scan"})


def test_empty_bag_is_refused(tmp_path: Path, kb: Any) -> None:
    bag = tmp_path / "b"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=STORE)
    with pytest.raises(InputError, match="is empty"):
        samples(bag, kb, {"laser": "/scan"})


def test_not_a_bag_is_refused(tmp_path: Path, kb: Any) -> None:
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"this is not a bag\n" * 10)
    with pytest.raises(InputError, match="cannot be opened as a rosbag2 or ROS 1 bag"):
        samples(junk, kb, {"laser": "/scan"})
    picture = tmp_path / "picture.png"
    picture.write_bytes(b"\x89PNG\r\n\x1a\n")
    with pytest.raises(InputError, match="cannot be opened as a rosbag2 or ROS 1 bag"):
        samples(picture, kb, {"laser": "/scan"})
    with pytest.raises(InputError, match="cannot read robot log"):
        samples(tmp_path / "missing", kb, {"laser": "/scan"})


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_truncated_bag_is_an_input_error_not_a_traceback(tmp_path: Path, kb: Any,
                                                         storage: StoragePlugin) -> None:
    bag = write_bag(tmp_path / "b", [("/scan", 1.0 + i, scan_msg(1.0 + i, np.full(180, 3.0)))
                                     for i in range(50)], storage)
    (data,) = [p for p in bag.iterdir() if p.suffix in (".mcap", ".db3")]
    content = data.read_bytes()
    data.write_bytes(content[: len(content) // 2])
    with pytest.raises(InputError, match="robot log") as caught:
        samples(bag, kb, {"laser": "/scan"})
    assert "truncated or corrupt" in str(caught.value) or "cannot be opened" in str(caught.value)


def ros1_scan_bag(path: Path, seconds: int = 60) -> Path:
    store = get_typestore(Stores.ROS1_NOETIC)
    types = store.types
    with Writer1(path) as writer:
        conn = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=store)
        for t in range(1, seconds + 1):
            message = types["sensor_msgs/msg/LaserScan"](
                header=types["std_msgs/msg/Header"](
                    seq=t, stamp=types["builtin_interfaces/msg/Time"](sec=t, nanosec=0),
                    frame_id="f"),
                angle_min=-math.pi / 2, angle_max=math.radians(89),
                angle_increment=math.radians(1), time_increment=0.0, scan_time=0.0,
                range_min=0.05, range_max=50.0, ranges=np.full(180, 3.0, np.float32),
                intensities=np.zeros(0, np.float32))
            writer.write(conn, t * 10**9, store.serialize_ros1(message, conn.msgtype))
    return path


def test_truncated_ros1_bag_is_an_input_error(tmp_path: Path, kb: Any) -> None:
    bag = ros1_scan_bag(tmp_path / "r.bag")
    bag.write_bytes(bag.read_bytes()[: bag.stat().st_size // 2])
    with pytest.raises(InputError, match="robot log .*r.bag"):
        samples(bag, kb, {"laser": "/scan"})


def test_corrupt_records_of_a_ros1_bag_are_an_input_error_naming_the_message(
        tmp_path: Path, kb: Any) -> None:
    """Bytes flipped inside the bag's records (its index intact): reading stops with the count
    of messages read before, in log order."""
    import random

    bag = ros1_scan_bag(tmp_path / "r.bag")
    data = bytearray(bag.read_bytes())
    rng = random.Random(7)
    for _ in range(20):
        data[rng.randrange(len(data) // 4, len(data) * 3 // 4)] ^= 0xFF
    bag.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"is truncated or corrupt after message \d+ \(log order\)"):
        samples(bag, kb, {"laser": "/scan"})


def test_a_message_that_does_not_deserialize_is_skipped_with_its_index(
        tmp_path: Path, kb: Any) -> None:
    bag = tmp_path / "b"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=STORE)
        for t in (1.0, 2.0, 3.0):
            raw = STORE.serialize_cdr(scan_msg(t, np.full(180, t)), "sensor_msgs/msg/LaserScan")
            writer.write(conn, int(t * 1e9), raw[:20] if t == 2.0 else raw)   # cut short
    out, source = samples(bag, kb, {"laser": "/scan"})
    assert [s.stamp for s in out] == [1.0, 3.0]
    (problem,) = source.problems
    assert (problem.topic, problem.index) == ("/scan", 1)
    assert "does not deserialize as sensor_msgs/msg/LaserScan" in problem.reason


def test_a_compressed_frame_that_does_not_decode_is_skipped_with_its_index(
        tmp_path: Path, kb: Any) -> None:
    gray, _ = photographs()
    good = compressed_msg(1.0, gray)
    broken = T["sensor_msgs/msg/CompressedImage"](header=header(2.0), format="png",
                                                  data=good.data[: good.data.size // 2])
    bag = write_bag(tmp_path / "b", [("/cam", 1.0, good), ("/cam", 2.0, broken)])
    out, source = samples(bag, kb, {"bw_camera": "/cam"})
    assert [s.stamp for s in out] == [1.0]
    (problem,) = source.problems
    assert problem.index == 1 and "is not a readable image" in problem.reason


def test_regression_an_interrupted_diagnostics_write_leaves_no_partial_output(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The copy is built in a temporary folder beside OUT and renamed into place: stopped part
    way (Ctrl-C, a full disk), OUT is absent or still the bag written before, whole."""
    bag = write_bag(tmp_path / "in", [("/scan", 1.0 + i, scan_msg(1.0 + i, np.full(180, 3.0)))
                                      for i in range(4)])
    out = tmp_path / "out"
    real = rosbag._copy_with_diagnostics

    def stopped(reader: Any, target: Path, ros1: bool, arrays: Any) -> None:
        real(reader, target, ros1, arrays)             # the copy is complete in the temp folder
        assert any(target.iterdir())
        raise KeyboardInterrupt

    monkeypatch.setattr(rosbag, "_copy_with_diagnostics", stopped)
    with pytest.raises(KeyboardInterrupt):
        rosbag.write_diagnostics(bag, out, [_Record(r) for r in _records()])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]
    monkeypatch.setattr(rosbag, "_copy_with_diagnostics", real)
    rosbag.write_diagnostics(bag, out, [_Record(_records()[0])])
    monkeypatch.setattr(rosbag, "_copy_with_diagnostics", stopped)
    with pytest.raises(KeyboardInterrupt):
        rosbag.write_diagnostics(bag, out, [_Record(r) for r in _records()])
    assert len(rosbag.read_diagnostics(out)) == 1     # the earlier bag, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in", "out"]


def test_unsupported_encoding_makes_that_sensor_stale_and_the_rest_goes_on(
        tmp_path: Path, kb: Any) -> None:
    gray, _ = photographs()
    bag = write_bag(tmp_path / "b", [
        ("/cam", 1.0, image_msg(1.0, gray, "mono8")),
        ("/cam", 2.0, image_msg(2.0, gray, "bayer_rggb8")),
        ("/cam", 3.0, image_msg(3.0, gray[:, :160 // 2 * 2], "yuv422")),
        ("/scan", 3.1, scan_msg(3.1, np.full(180, 3.0))),
        ("/cam", 4.0, image_msg(4.0, gray, "mono8"))])
    out, source = samples(bag, kb, {"bw_camera": "/cam", "laser": "/scan"})
    assert [(s.sensor, s.stamp) for s in out] == [("bw_camera", 1.0), ("laser", 3.1),
                                                  ("bw_camera", 4.0)]
    assert [(p.sensor, p.topic, p.index) for p in source.problems] == [
        ("bw_camera", "/cam", 1), ("bw_camera", "/cam", 2)]
    assert "encoding 'bayer_rggb8' is not supported" in source.problems[0].reason
    assert "encoding 'yuv422' is not supported" in source.problems[1].reason


def test_short_image_buffer_is_skipped_with_its_index(tmp_path: Path, kb: Any) -> None:
    msg = image_msg(1.0, GRAY, "mono8")
    short = T["sensor_msgs/msg/Image"](header=msg.header, height=msg.height, width=msg.width,
                                       encoding="mono8", is_bigendian=0, step=msg.step,
                                       data=msg.data[:100])
    bag = write_bag(tmp_path / "b", [("/cam", 1.0, short)])
    out, source = samples(bag, kb, {"bw_camera": "/cam"})
    assert out == [] and "the message has 100" in source.problems[0].reason


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_timestamps_written_out_of_order_come_out_in_log_time(tmp_path: Path, kb: Any,
                                                              storage: StoragePlugin) -> None:
    """rosbags merges a bag's messages by log time, so a recorder that wrote them out of order
    loses none; the header stamps (here the reverse of the log times) are not used."""
    bag = write_bag(tmp_path / "b", [("/scan", t, scan_msg(10.0 - t, np.full(180, t)))
                                     for t in (3.0, 1.0, 2.0)], storage)
    out, source = samples(bag, kb, {"laser": "/scan"})
    assert [(s.stamp, float(s.data[0])) for s in out] == [(1.0, 1.0), (2.0, 2.0), (3.0, 3.0)]
    assert not source.problems


def test_a_message_whose_log_time_runs_backwards_is_skipped_and_reported(
        tmp_path: Path, kb: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    """Guard for readers that do not merge by time (several bag files, a damaged index)."""
    bag = write_bag(tmp_path / "b", [("/scan", t, scan_msg(t, np.full(180, t)))
                                     for t in (1.0, 2.0, 3.0)])
    source = rosbag.BagSource(bag, kb, {"laser": rosbag.topic_map(kb, {"laser": "/scan"})["laser"]})
    messages = list(source._reader.messages())
    monkeypatch.setattr(source._reader, "messages",
                        lambda connections=(): iter([messages[0], messages[2], messages[1]]))
    assert [s.stamp for s in source] == [1.0, 3.0]
    (problem,) = source.problems
    assert (problem.topic, problem.index) == ("/scan", 2)
    assert "earlier than the message before it" in problem.reason


def test_failing_transform_is_contained(tmp_path: Path) -> None:
    root = kb_with_topics(tmp_path, {"ultrasonics": "{name: /scan, transform: ultrasonics:ring_from_scan}"})
    kb = load_knowledge(root)
    bag = write_bag(tmp_path / "b", [("/scan", 1.0, scan_msg(1.0, np.full(180, 3.0)))])
    source = rosbag.BagSource(bag, kb)
    source.topics["ultrasonics"] = type(source.topics["ultrasonics"])(
        ("/scan",), "x:boom", lambda q: 1 / 0)
    assert list(source) == [] and "ZeroDivisionError" in source.problems[0].reason


TRANSFORMS = """
import time

import numpy as np

from sfxeh.sensing import SensorQuery


def _scan(query: SensorQuery) -> np.ndarray:
    (scan,) = query.scans.values()
    return np.asarray(scan)[-1]


def raises(query: SensorQuery) -> np.ndarray:
    raise RuntimeError("calibration table missing")


def exits(query: SensorQuery) -> np.ndarray:
    raise SystemExit(3)


def hangs(query: SensorQuery) -> np.ndarray:
    while True:
        time.sleep(0.01)


def wrong_shape(query: SensorQuery) -> np.ndarray:
    return np.full((3, 8), 2.0)


def not_ranges(query: SensorQuery) -> dict:
    return {"ranges": [1.0, 2.0]}


def nan(query: SensorQuery) -> np.ndarray:
    ring = np.full(24, 2.0)
    ring[5] = np.nan
    return ring


def chatty(query: SensorQuery) -> list:
    print("transform here")
    return [2.0] * 24


def grows(query: SensorQuery) -> np.ndarray:
    return np.full(int(_scan(query)[0]), 2.0)   # as wide as the scan's first range says


def writes(query: SensorQuery) -> np.ndarray:
    (scan,) = query.scans.values()
    scan[0, 0] = 0.0
    return np.full(24, 2.0)


def slow(query: SensorQuery) -> np.ndarray:
    time.sleep(0.3)
    return np.full(24, 2.0)


def flaky(query: SensorQuery) -> np.ndarray:
    # NaN while the scan's ranges read 9 m (the test's "bad stretch"), else a ring
    return np.full(24, np.nan if _scan(query)[0] == 9.0 else 2.0)
"""


def transform_kb(tmp_path: Path, function: str, budget: float = 0.3) -> Any:
    """The hallway knowledge base reading the ring from /scan through ``probe:FUNCTION`` (a
    sensor module of its own), within ``budget`` seconds."""
    root = kb_with_topics(tmp_path, {
        "ultrasonics": f"{{name: /scan, transform: probe:{function}}}\n    budget: {budget}",
        "laser": "/scan"})
    (root / "sensors").mkdir(exist_ok=True)
    (root / "sensors" / "probe.py").write_text(TRANSFORMS)
    return load_knowledge(root)


def scan_bag(path: Path, values: list[float]) -> Path:
    return write_bag(path, [("/scan", 1.0 + i, scan_msg(1.0 + i, np.full(180, v)))
                            for i, v in enumerate(values)])


@pytest.mark.parametrize("function, reason", [
    ("raises", "transform probe:raises failed: RuntimeError: calibration table missing"),
    ("exits", "transform probe:exits failed: SystemExit: 3"),
    ("wrong_shape", "returned ranges of shape (3, 8), not one range per transducer"),
    ("not_ranges", "returned dict, not ranges"),
    ("nan", "ranges[5] is nan, not a finite range"),
    ("writes", "assignment destination is read-only"),
])
def test_regression_a_bad_transform_skips_that_sensors_messages_and_the_log_goes_on(
        tmp_path: Path, function: str, reason: str) -> None:
    """A transform is sensor-module code: what it does wrong is that message skipped with the
    reason, never an exception out of the replay; the other sensors of the topic go on."""
    kb = transform_kb(tmp_path, function)
    source = rosbag.BagSource(scan_bag(tmp_path / "b", [3.0, 3.0, 3.0]), kb)
    out = list(source)
    assert [(s.sensor, s.stamp) for s in out] == [("laser", 1.0), ("laser", 2.0), ("laser", 3.0)]
    assert [(p.sensor, p.topic, p.index) for p in source.problems] == [
        ("ultrasonics", "/scan", i) for i in range(3)]
    assert all(reason in p.reason for p in source.problems), source.problems[0].reason


@pytest.mark.parametrize("isolation", ["thread", "process"])
def test_regression_a_hanging_transform_is_abandoned_at_its_budget(
        tmp_path: Path, isolation: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """A hang costs one budget per message, and after MAX_OVERRUNS in a row the transform is
    called no more, so a log of thousands of scans does not take thousands of budgets."""
    from sfxeh.sensing import runners

    monkeypatch.setattr(runners, "_isolation", isolation)
    kb = transform_kb(tmp_path, "hangs", budget=0.2)
    source = rosbag.BagSource(scan_bag(tmp_path / "b", [3.0] * 5), kb)
    assert [s.sensor for s in source] == ["laser"] * 5
    reasons = [p.reason for p in source.problems]
    assert reasons[:3] == ["transform probe:hangs gave no answer within its budget of 0.200 s"] * 3
    assert reasons[3:] == ["transform probe:hangs is no longer called: it overran its budget "
                           "3 times in a row"] * 2


@pytest.mark.parametrize("isolation", ["thread", "process"])
def test_a_transforms_ranges_cross_either_isolation_unchanged(
        tmp_path: Path, isolation: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """In process isolation the ranges come back from the worker as JSON and are checked again."""
    from sfxeh.sensing import runners

    monkeypatch.setattr(runners, "_isolation", isolation)
    kb = transform_kb(tmp_path, "grows")
    rings = [s.data for s in rosbag.BagSource(scan_bag(tmp_path / "b", [24.0, 24.0]), kb)
             if s.sensor == "ultrasonics"]
    assert [r.tolist() for r in rings] == [[2.0] * 24] * 2


def test_transform_prints_go_to_stderr_and_its_ranges_are_the_sensors(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    kb = transform_kb(tmp_path, "chatty")
    out = [s for s in rosbag.BagSource(scan_bag(tmp_path / "b", [3.0]), kb)
           if s.sensor == "ultrasonics"]
    assert len(out) == 1 and out[0].data.tolist() == [2.0] * 24
    captured = capfd.readouterr()
    assert "transform here" in captured.err and "transform here" not in captured.out


def test_transform_whose_width_changes_is_skipped_not_fed(tmp_path: Path) -> None:
    """The process keeps one sensor's scans in one array: a reading of another width would be
    an InputError ending the replay, so that message is skipped instead."""
    kb = transform_kb(tmp_path, "grows")
    source = rosbag.BagSource(scan_bag(tmp_path / "b", [24.0, 12.0, 24.0]), kb)
    assert [s.stamp for s in source if s.sensor == "ultrasonics"] == [1.0, 3.0]
    (problem,) = source.problems
    assert problem.index == 1 and "returned 12 ranges, the sensor's earlier data had 24" in \
        problem.reason


def test_a_sensor_whose_transform_fails_is_stale_until_fresh_data(tmp_path: Path) -> None:
    """Through the perceptual process: the skipped messages leave the ring's newest data
    growing old, STALE once older than its stale_after (5 s for sonar), fresh again after."""
    from sfxeh import PerceptualProcess

    kb = transform_kb(tmp_path, "flaky")
    values = [3.0, 3.0] + [9.0] * 8 + [3.0] * 3       # t = 1..13; the transform fails 3..10
    source = rosbag.BagSource(scan_bag(tmp_path / "b", values), kb)
    records = {round(r.stamp): r for r in PerceptualProcess(kb, rate=1.0).run(source)}
    assert len(source.problems) == 8
    assert records[6].beliefs["ultrasonics"]["source"] != "stale"     # 4 s old: not yet
    for t in (8, 9, 10):                                              # 6 to 8 s old
        assert records[t].beliefs["ultrasonics"]["source"] == "stale", t
    assert records[11].beliefs["ultrasonics"]["source"] == "extracted"


# --------------------------------------------------------------------------------------------
# /diagnostics out: the round trip
# --------------------------------------------------------------------------------------------


def _records() -> list[dict[str, Any]]:
    base = {"plan": {"name": "door_full", "sensors": ["bw_camera", "color_camera", "ultrasonics"]},
            "beliefs": {"bw_camera": [0.9, 0, 0.1], "color_camera": [0.9, 0, 0.1],
                        "ultrasonics": [0.9, 0, 0.1]},
            "fused": [0.99, 0, 0.01], "status": "ok", "failure": None, "causes": [],
            "recovery": None, "restored": [], "stale": [], "elapsed_ms": 1.0}
    failed = dict(base, stamp=2.0, status="recovered", failure="conflict",
                  causes=[{"kind": "environmental_change", "sensors": ["bw_camera"],
                           "precondition": "lighting"}],
                  recovery={"scheme": "remove", "sensors": ["bw_camera"]},
                  plan={"name": "door_full-bw_camera", "sensors": ["color_camera", "ultrasonics"]},
                  stale=["ultrasonics"])
    return [dict(base, stamp=1.0), failed, dict(base, stamp=3.5, restored=["bw_camera"])]


class _Record:
    """A cycle record object as the perceptual process gives them (``to_json()``)."""

    def __init__(self, data: dict[str, Any]) -> None:
        self.data = data

    def to_json(self) -> str:
        return json.dumps(self.data)


def test_write_diagnostics_round_trip(tmp_path: Path, kb: Any) -> None:
    msgs = [("/scan", 0.5 + i, scan_msg(0.5 + i, np.full(180, 3.0))) for i in range(4)]
    bag = write_bag(tmp_path / "in", msgs)
    out = tmp_path / "out"
    sensors = ["bw_camera", "color_camera", "ultrasonics"]
    written = rosbag.write_diagnostics(bag, out, [_Record(r) for r in _records()],
                                       sensors=sensors, percept="door")
    assert written == out and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    # the original messages are all there, unchanged
    copied, _ = samples(out, kb, {"laser": "/scan"})
    assert [s.stamp for s in copied] == [0.5, 1.5, 2.5, 3.5]
    diagnostics = rosbag.read_diagnostics(out)
    assert [stamp for stamp, _ in diagnostics] == [1.0, 2.0, 3.5]
    _, statuses = diagnostics[1]
    by_name = {s["name"]: s for s in statuses}
    assert set(by_name) == {"sfxeh: bw_camera", "sfxeh: color_camera", "sfxeh: ultrasonics",
                            "sfxeh: door"}
    assert by_name["sfxeh: bw_camera"]["level"] == rosbag.ERROR
    assert "environmental_change" in by_name["sfxeh: bw_camera"]["message"]
    assert by_name["sfxeh: ultrasonics"]["level"] == rosbag.STALE
    assert by_name["sfxeh: color_camera"]["level"] == rosbag.OK
    door = by_name["sfxeh: door"]
    assert door["level"] == rosbag.WARN and door["values"]["plan"] == "door_full-bw_camera"
    assert json.loads(door["values"]["recovery"]) == {"scheme": "remove", "sensors": ["bw_camera"]}
    assert json.loads(door["values"]["belief"]) == [0.99, 0, 0.01]
    assert all(s["level"] == rosbag.OK for s in diagnostics[0][1])
    assert json.loads(diagnostics[2][1][-1]["values"]["restored"]) == ["bw_camera"]
    # written again over its own earlier output: replaced whole
    rosbag.write_diagnostics(bag, out, [_Record(_records()[0])], sensors=sensors, percept="door")
    assert len(rosbag.read_diagnostics(out)) == 1


def test_write_diagnostics_refuses_to_replace_what_is_not_a_bag(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "in", [("/scan", 1.0, scan_msg(1.0, np.full(180, 3.0)))])
    precious = tmp_path / "precious.txt"
    precious.write_text("keep")
    with pytest.raises(InputError, match="is not a rosbag2 folder"):
        rosbag.write_diagnostics(bag, precious, [_Record(_records()[0])])
    assert precious.read_text() == "keep"


# --------------------------------------------------------------------------------------------
# The shipped replay log (scenarios/data/make_bag.py) holds its ground truth
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def killian_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("skimage")
    make_data = _make_data()
    try:
        make_data.killian_path()
    except ImportError:
        pytest.skip("rtb-data is not installed")
    import importlib.util

    spec = importlib.util.spec_from_file_location("sfxeh_test_make_bag",
                                                  REPO / "scenarios" / "data" / "make_bag.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.write(tmp_path_factory.mktemp("killian") / "killian")


@pytest.mark.data
def test_killian_bag_has_the_scripted_timeline(killian_bag: Path, kb: Any) -> None:
    import yaml

    truth = yaml.safe_load((killian_bag / "ground_truth.yaml").read_text())
    assert [(e["event"], e["onset"], e["end"], e["cause"], e["sensor"]) for e in truth["events"]] \
        == [tuple(e) for e in sys.modules["sfxeh_test_make_bag"].EVENTS]
    t0 = truth["t0"]
    events = {e["event"]: (e["onset"], e["end"]) for e in truth["events"]}

    def during(event: str, t: float) -> bool:
        onset, end = events[event]
        return onset <= t - t0 < end

    source = rosbag.BagSource(killian_bag, kb)
    got = list(source)
    assert not source.problems and [s.stamp for s in got] == sorted(s.stamp for s in got)
    bw = [(s.stamp, float(s.data.mean())) for s in got if s.sensor == "bw_camera"]
    assert len(bw) > 100
    for stamp, mean in bw:
        if during("camera_blackout", stamp):
            assert mean == 0.0
        elif during("dim_lights", stamp):
            assert 50 < mean < 110       # the b&w camera's intensity threshold
        else:
            assert mean > 110
    color = [float(s.data.mean()) for s in got if s.sensor == "color_camera"]
    assert min(color) > 100              # the camcorder's auto-gain keeps it above its threshold
    rings = [(s.stamp, s.data) for s in got if s.sensor == "ultrasonics" and s.kind == "ranges"]
    stuck = [r[15] for t, r in rings if during("stuck_transducer", t)]
    assert len(stuck) >= 8 and len(set(stuck)) == 1   # Range.range is float32
    assert stuck[0] == pytest.approx(sys.modules["sfxeh_test_make_bag"].STUCK_READING, abs=1e-6)
    healthy = [r[15] for t, r in rings if not during("stuck_transducer", t)]
    assert len(set(healthy)) > 5
    assert {s.data for s in got if s.kind == "selftest"} == {"pass"}
    assert any(s.sensor == "laser" and s.data.shape == (180,) for s in got)

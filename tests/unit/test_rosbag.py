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

from sfxeh import rosbag  # noqa: E402
from sfxeh.errors import InputError, KnowledgeError  # noqa: E402
from sfxeh.knowledge import load_knowledge  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
KB = REPO / "knowledge" / "hallway_door"
STORE = get_typestore(Stores.LATEST)
T = STORE.types


def header(stamp: float) -> Any:
    ns = int(round(stamp * 1e9))
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
        sec=ns // 10**9, nanosec=ns % 10**9), frame_id="f")


def image_msg(stamp: float, frame: np.ndarray, encoding: str, step_pad: int = 0) -> Any:
    height, width = frame.shape[:2]
    row = frame.reshape(height, -1)
    if step_pad:
        row = np.hstack([row, np.zeros((height, step_pad), frame.dtype)])
    raw = row.view(np.uint8).reshape(-1)
    return T["sensor_msgs/msg/Image"](
        header=header(stamp), height=height, width=width, encoding=encoding, is_bigendian=0,
        step=row.shape[1] * frame.dtype.itemsize, data=raw.copy())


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


@pytest.mark.parametrize("encoding, frame, expected", [
    ("mono8", GRAY, GRAY),
    ("bgr8", BGR, BGR),
    ("rgb8", BGR[:, :, ::-1].copy(), BGR),
    ("16UC1", GRAY.astype(np.uint16) * 257, GRAY),       # 255/65535 scale: v*257 -> v
    ("mono16", GRAY.astype(np.uint16) * 257, GRAY),
])
def test_raw_image_encodings(tmp_path: Path, kb: Any, encoding: str, frame: np.ndarray,
                             expected: np.ndarray) -> None:
    bag = write_bag(tmp_path / "b", [("/cam", 1.0, image_msg(1.0, frame, encoding))])
    out, source = samples(bag, kb, {"bw_camera": "/cam"})
    assert [(s.sensor, s.kind, s.stamp) for s in out] == [("bw_camera", "image", 1.0)]
    np.testing.assert_array_equal(out[0].data, expected)
    assert out[0].data.dtype == np.uint8 and not source.problems


def test_raw_image_with_padded_rows(tmp_path: Path, kb: Any) -> None:
    bag = write_bag(tmp_path / "b", [("/cam", 1.0, image_msg(1.0, GRAY, "mono8", step_pad=7))])
    out, _ = samples(bag, kb, {"bw_camera": "/cam"})
    np.testing.assert_array_equal(out[0].data, GRAY)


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


def test_unsupported_encoding_makes_that_sensor_stale_and_the_rest_goes_on(
        tmp_path: Path, kb: Any) -> None:
    bag = write_bag(tmp_path / "b", [
        ("/cam", 1.0, image_msg(1.0, GRAY, "mono8")),
        ("/cam", 2.0, image_msg(2.0, GRAY, "bayer_rggb8")),
        ("/scan", 2.1, scan_msg(2.1, np.full(180, 3.0)))])
    out, source = samples(bag, kb, {"bw_camera": "/cam", "laser": "/scan"})
    assert [(s.sensor, s.stamp) for s in out] == [("bw_camera", 1.0), ("laser", 2.1)]
    (problem,) = source.problems
    assert (problem.sensor, problem.topic, problem.index) == ("bw_camera", "/cam", 1)
    assert "encoding 'bayer_rggb8' is not supported" in problem.reason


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
    assert len(stuck) >= 8 and len(set(stuck)) == 1
    healthy = [r[15] for t, r in rings if not during("stuck_transducer", t)]
    assert len(set(healthy)) > 5
    assert {s.data for s in got if s.kind == "selftest"} == {"pass"}
    assert any(s.sensor == "laser" and s.data.shape == (180,) for s in got)

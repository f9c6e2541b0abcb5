"""`sfxeh node`'s driver on a live ROS 2 graph: it equals the replay, and bad input on the wire.

Needs the optional extra ``ros`` (rclpy and the message packages); skipped without it.  DDS stays
on this machine: every test sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a ROS_DOMAIN_ID of
its own before its ROS context starts.
"""

from __future__ import annotations

import json
import math
import threading
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pytest

pytest.importorskip("rosbags")
rclpy = pytest.importorskip("rclpy", reason="the optional extra 'ros' is not installed")
pytestmark = pytest.mark.ros

from rosplayer import Player, bag_messages, domain_for, local_ros, stamp, to_rclpy, wait_for  # noqa: E402
from test_cli_replay import RING, robot_log  # noqa: E402
from test_rosbag import BGR, GRAY, compressed_msg, image_msg, range_msg, scan_msg  # noqa: E402

from sfxeh.io.rosbag import BagSource, topic_map  # noqa: E402
from sfxeh.knowledge import load_knowledge  # noqa: E402
from sfxeh.running.node import NodeSettings, SfxehNode, parse_report  # noqa: E402
from sfxeh.running.process import PerceptualProcess  # noqa: E402
from sfxeh.common.errors import InputError  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
KB = REPO / "knowledge" / "hallway_door"


@pytest.fixture
def context(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> Iterator[Any]:
    """A ROS context of the test's own, on loopback, on sim time (/clock)."""
    from rclpy.context import Context

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain_for(request.node.name)))
    local_ros(domain_for(request.node.name))
    ctx = Context()
    rclpy.init(args=["--ros-args", "-p", "use_sim_time:=true"], context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


class Running:
    """A node spinning in a thread, with what it published collected."""

    def __init__(self, node: SfxehNode, context: Any) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        self.node = node
        self.records: list[dict[str, Any]] = []
        self.cycles: list[dict[str, Any]] = []   # from ~/cycle on the wire
        self.arrays: list[Any] = []
        self.alerts: list[dict[str, Any]] = []
        self.listener = Node("sfxeh_test_listener", context=context)
        name = node.name
        self.listener.create_subscription(String, f"/{name}/cycle",
                                          lambda m: self.cycles.append(json.loads(m.data)), 100)
        self.listener.create_subscription(DiagnosticArray, "/diagnostics", self.arrays.append, 100)
        self.listener.create_subscription(
            String, f"/{name}/alert", lambda m: self.alerts.append(json.loads(m.data)),
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.listener)
        self._threads = [threading.Thread(target=node.spin, daemon=True),
                         threading.Thread(target=self._executor.spin, daemon=True)]
        for thread in self._threads:
            thread.start()

    def close(self) -> None:
        self.node.stop()
        self._threads[0].join(timeout=5)
        self.node.close()
        self._executor.shutdown(timeout_sec=5)
        # the listener's spin must have returned before its node goes: a spin still waiting
        # triggers a guard condition of the destroyed node (an exception in its thread)
        self._threads[1].join(timeout=5)
        self.listener.destroy_node()


def start(context: Any, kb: Any, topics: dict[str, Any], **settings: Any) -> Running:
    records: list[dict[str, Any]] = []
    node = SfxehNode(kb, topics, settings=NodeSettings(**settings), context=context,
                     on_record=records.append)
    running = Running(node, context)
    running.records = records
    return running


def play(player: Player, running: Running, messages: list[tuple[str, str, float, Any]],
         ticks: list[float]) -> None:
    """Each tick: the messages logged up to it, taken by the node, then /clock at the tick and
    the cycle it runs."""
    node = running.node
    player.clock(messages[0][2] - 1e-3)
    assert wait_for(lambda: node._now() > 0)
    sent = 0
    for k, tick in enumerate(ticks):
        while sent < len(messages) and messages[sent][2] <= tick + 1e-9:
            topic, msgtype, _, message = messages[sent]
            player.publish(topic, msgtype, message)
            sent += 1
        assert wait_for(lambda: node.taken >= sent), (node.taken, sent)
        player.clock(tick)
        assert wait_for(lambda: len(running.records) > k), (k, tick, len(running.records))


def comparable(record: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in record.items() if k != "elapsed_ms"}


def subscribed(player: Player, running: Running, topic: str, msgtype: str) -> None:
    """Publish ``topic`` and wait until the node subscribed to it and the two matched."""
    player.publisher(topic, msgtype)
    assert wait_for(lambda: (running.node._discover() or True)
                    and topic in running.node._subscribed, timeout=15)
    assert player.matched(1)


def subscribe_all(player: Player, running: Running, messages: list[Any]) -> None:
    for topic, msgtype, _, _ in messages:
        player.publisher(topic, msgtype)
    node = running.node
    wanted = {n for t in node.topics.values() for n in t.names if any(m[0] == n for m in messages)}
    assert wait_for(lambda: (node._discover() or True) and wanted <= set(node._subscribed),
                    timeout=15), (wanted - set(node._subscribed))
    assert player.matched(1)


# --------------------------------------------------------------------------------------------
# The node equals the replay
# --------------------------------------------------------------------------------------------


def test_node_equals_the_replay_cycle_for_cycle(tmp_path: Path, context: Any) -> None:
    """A bag's messages published in log time with /clock: the node's cycle records (on
    ~/cycle) are the replay's, cycle for cycle, and its /diagnostics the statuses the replay
    writes for the same cycles."""
    kb = load_knowledge(KB)
    log = robot_log(tmp_path / "log", seconds=8)
    mapping = topic_map(kb)
    replay = [r.to_json() for r in PerceptualProcess(kb, rate=2.0).run(BagSource(log, kb, mapping))]
    assert any(r["causes"] for r in replay) and any(r["status"] == "no_failure" for r in replay)
    messages = list(bag_messages(log))
    player = Player(context)
    running = start(context, kb, mapping, rate=2.0, qos_reliability="reliable", qos_depth=1000)
    try:
        subscribe_all(player, running, messages)
        play(player, running, messages, [r["stamp"] for r in replay])
        assert wait_for(lambda: len(running.cycles) >= len(replay))
    finally:
        running.close()
        player.node.destroy_node()
    assert [comparable(r) for r in running.records] == [comparable(r) for r in replay]
    assert [comparable(r) for r in running.cycles] == [comparable(r) for r in replay]
    # the same statuses as `sfxeh replay --output-bag` writes, at each array's stamp
    from click.testing import CliRunner

    from sfxeh.cli import main
    from sfxeh.io.rosbag import read_diagnostics

    written = CliRunner().invoke(main, ["replay", str(log), str(KB), "--rate", "2",
                                        "--output-bag", str(tmp_path / "diag")])
    assert written.exit_code == 0, written.output
    expected = {round(at, 6): [(s["name"], s["level"], s["message"]) for s in statuses]
                for at, statuses in read_diagnostics(tmp_path / "diag")}
    assert len(expected) == len(replay)
    assert running.arrays
    waiting = [a for a in running.arrays if a.status[-1].message.startswith("no data yet")]
    assert waiting and all(s.level[0] == 3 for a in waiting for s in a.status)  # before data
    for array in running.arrays:
        if array in waiting:
            continue
        at = round(array.header.stamp.sec + array.header.stamp.nanosec * 1e-9, 6)
        got = [(s.name, s.level[0], s.message) for s in array.status]
        assert got == expected[at]
    levels = {s.name: s.level[0] for a in running.arrays for s in a.status}
    assert set(levels) >= {"sfxeh/hallway_door", "sfxeh/hallway_door/ultrasonics"}


def test_a_weight_plate_s_float64_topic_is_read_live_as_in_the_replay(tmp_path: Path,
                                                                      context: Any) -> None:
    """A scalar sensor on a std_msgs/msg/Float64 topic: the node subscribes to it as the topic
    map says and its cycles handle what the replay's do, the stuck plate replaced alike.  A
    Float64 has no header, so the node stamps it on arrival: each message is published once
    the clock shows its log time, and the plates report 3 ms after the camera (a reading
    stamped at a cycle's very time could fall either side of it, by the rounding of nanoseconds
    to seconds)."""
    from test_replay_scalar import DOCK, dock_log

    kb = load_knowledge(DOCK)
    log = dock_log(tmp_path / "dock", seconds=2, lag=0.003)
    mapping = topic_map(kb)
    replay = [r.to_json() for r in PerceptualProcess(kb, rate=5.0).run(BagSource(log, kb, mapping))]
    assert any(r["recovery"] and r["recovery"]["action"] == "replace" for r in replay)
    messages = list(bag_messages(log))
    player = Player(context)
    running = start(context, kb, mapping, rate=5.0, qos_reliability="reliable", qos_depth=1000)
    try:
        subscribe_all(player, running, messages)
        assert {"/dock/weight_plate/load", "/dock/spare_plate/load"} <= set(
            running.node._subscribed)
        node = running.node
        player.clock(messages[0][2] - 1e-3)
        assert wait_for(lambda: node._now() > 0)
        sent = 0
        for k, tick in enumerate(r["stamp"] for r in replay):
            while sent < len(messages) and messages[sent][2] <= tick + 1e-9:
                topic, msgtype, at, message = messages[sent]
                player.clock(at)
                assert wait_for(lambda: node._now() >= at - 1e-9)
                player.publish(topic, msgtype, message)
                sent += 1
                assert wait_for(lambda: node.taken >= sent), (node.taken, sent)
            player.clock(tick + 1e-6)  # past the tick, whatever the clock showed: its cycle
            assert wait_for(lambda: len(running.records) > k), (k, tick)
    finally:
        running.close()
        player.node.destroy_node()

    def handled(record: dict[str, Any]) -> tuple[Any, ...]:
        recovery = record["recovery"] or {}
        return (record["status"], [c["type"] for c in record["causes"]],
                recovery.get("removed"), recovery.get("added"), record["plan_after"])

    assert [handled(r) for r in running.records] == [handled(r) for r in replay]


# --------------------------------------------------------------------------------------------
# Bad input on the wire
# --------------------------------------------------------------------------------------------


def test_bad_input_on_the_wire_is_skipped_named_once_and_the_node_keeps_cycling(
        tmp_path: Path, context: Any, caplog: pytest.LogCaptureFixture,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Wrong encodings, a frame over the pixel limit, a ring with a transducer missing,
    out-of-order and duplicate stamps, a topic of another type: each (topic, reason) is warned
    about once however often it comes, the cycles go on, the sensors go stale."""
    monkeypatch.setenv("SFXEH_MAX_IMAGE_PIXELS", str(64 * 48))
    kb = load_knowledge(KB)
    mapping = topic_map(kb, {"laser": "/wrong_type"})
    player = Player(context)
    big = np.zeros((96, 128), np.uint8)
    running = start(context, kb, mapping, rate=2.0, qos_reliability="reliable", qos_depth=1000)
    t0 = 100.0
    try:
        for topic, msgtype in [("/bw_camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage"),
                               ("/color_camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage"),
                               ("/wrong_type", "sensor_msgs/msg/Image")] + [
                (t, "sensor_msgs/msg/Range") for t in RING[:11]]:
            player.publisher(topic, msgtype)
        assert wait_for(lambda: (running.node._discover() or True)
                        and len(running.node._subscribed) >= 13
                        and "/wrong_type" in running.node._omitted, timeout=15)
        assert player.matched(1, but=("/wrong_type",))
        player.clock(t0 - 1e-3)
        assert wait_for(lambda: running.node._now() > 0)
        sent = 0
        for k in range(10):
            t = t0 + k * 0.5
            out = [
                ("/bw_camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage",
                 compressed_msg(t, big)),                              # over the pixel limit
                ("/color_camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage",
                 compressed_msg(t, BGR)),
                ("/wrong_type", "sensor_msgs/msg/Image", image_msg(t, GRAY, "mono8")),
            ] + [(topic, "sensor_msgs/msg/Range", range_msg(t, 2.0))     # transducer 11 missing
                 for topic in RING[:11]]
            for topic, msgtype, message in out:
                converted = to_rclpy(message, msgtype)
                stamp(converted, t)
                if topic == "/color_camera/image_raw/compressed" and k % 3 == 1:
                    stamp(converted, t - 0.5)           # the previous one's stamp: a duplicate
                if topic == "/color_camera/image_raw/compressed" and k % 3 == 2:
                    stamp(converted, t - 10.0)          # out of order
                player.publish(topic, msgtype, converted)
                sent += 1
            # the laser's topic is not subscribed: its messages are not taken
            assert wait_for(lambda: running.node.taken >= sent - k - 1), (running.node.taken, sent)
            player.clock(t)
            assert wait_for(lambda: len(running.records) > k)
    finally:
        running.close()
        player.node.destroy_node()
    warnings = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    over = [w for w in warnings if "more than the limit" in w]
    duplicate = [w for w in warnings if "the same as the topic's previous one" in w]
    earlier = [w for w in warnings if "earlier than the topic's previous one" in w]
    wrong = [w for w in warnings if "/wrong_type carries sensor_msgs/msg/Image" in w]
    assert len(over) == 1 and "/bw_camera/image_raw/compressed" in over[0]
    assert len(duplicate) == 1 and "/color_camera/image_raw/compressed" in duplicate[0]
    assert len(earlier) == 1 and "/color_camera/image_raw/compressed" in earlier[0]
    assert len(wrong) == 1 and "laser" in wrong[0]
    assert len(running.records) == 10
    levels = {st.name.split("/")[-1]: st.level for st in running.node._published or []}
    assert levels["bw_camera"] == levels["ultrasonics"] == 3      # STALE; the ring never completes
    assert levels["laser"] == 3                                   # its topic never subscribed
    counts = running.node.skips.counts
    assert sum(n for (topic, _), n in counts.items()
               if topic == "/bw_camera/image_raw/compressed") == 10


def test_a_raw_image_of_a_wrong_encoding_is_named_once(tmp_path: Path, context: Any,
                                                       caplog: pytest.LogCaptureFixture) -> None:
    kb = load_knowledge(KB)
    mapping = topic_map(kb, {"bw_camera": "/cam"})
    player = Player(context)
    running = start(context, kb, {"bw_camera": mapping["bw_camera"]}, rate=2.0,
                    qos_reliability="reliable")
    try:
        subscribed(player, running, "/cam", "sensor_msgs/msg/Image")
        for k in range(6):
            player.clock(99.5 + k)
            message = to_rclpy(image_msg(100.0 + k, GRAY, "mono8"), "sensor_msgs/msg/Image")
            message.encoding = "bayer_rggb8" if k >= 2 else "mono8"
            player.publish("/cam", "sensor_msgs/msg/Image", message)
            assert wait_for(lambda: running.node.taken >= k + 1)
        player.clock(106.0)
        assert wait_for(lambda: len(running.records) >= 1)
    finally:
        running.close()
        player.node.destroy_node()
    named = [r.getMessage() for r in caplog.records if "bayer_rggb8" in r.getMessage()]
    assert len(named) == 1 and "/cam" in named[0]


def test_a_one_kilohertz_flood_keeps_cycling_and_memory_flat(context: Any) -> None:
    """A publisher floods one ring topic and the laser at 1 kHz of stamps for 20 s of sim time:
    every cycle runs, and the process keeps no more than its history of scans."""
    import tracemalloc

    kb = load_knowledge(KB)
    mapping = topic_map(kb)
    player = Player(context, qos_depth=50)
    running = start(context, kb, {"laser": mapping["laser"]}, rate=10.0,
                    qos_reliability="best_effort", qos_depth=50)
    try:
        subscribed(player, running, "/scan", "sensor_msgs/msg/LaserScan")
        base = 200.0
        player.clock(base - 1e-3)
        assert wait_for(lambda: running.node._now() > 0)
        scan = to_rclpy(scan_msg(base, np.full(180, 3.0)), "sensor_msgs/msg/LaserScan")
        sizes = []
        tracemalloc.start()
        for tick in range(200):
            before = running.node.taken
            for i in range(100):
                stamp(scan, base + tick * 0.1 + i * 1e-3)
                player.publish("/scan", "sensor_msgs/msg/LaserScan", scan)
            # best effort, keep last: some of the flood is dropped, not all of it
            assert wait_for(lambda: running.node.taken > before, timeout=10), tick
            player.clock(base + tick * 0.1 + 0.099)
            assert wait_for(lambda: len(running.records) > tick, timeout=10), tick
            if tick % 50 == 49:
                sizes.append(tracemalloc.get_traced_memory()[0])
        tracemalloc.stop()
    finally:
        running.close()
        player.node.destroy_node()
    assert len(running.records) >= 200
    held = running.node.process._items[("laser", "ranges")]
    assert len(held) <= 200          # a cycle's worth of scans (100) beyond the history
    assert sizes[-1] < sizes[1] * 1.5 + 2_000_000, sizes


# --------------------------------------------------------------------------------------------
# Parameters, the external entry point, the alert
# --------------------------------------------------------------------------------------------


def test_parameters_are_ros_parameters_and_bad_ones_are_refused(monkeypatch: pytest.MonkeyPatch,
                                                                request: pytest.FixtureRequest
                                                                ) -> None:
    from rclpy.context import Context

    kb = load_knowledge(KB)
    local_ros(domain_for(request.node.name))
    for args, message in [(["-p", "rate:=-1.0"], "ROS parameter rate"),
                          (["-p", "method:=guess"], "ROS parameter method: must be one of"),
                          (["-p", "rate:=fast"], "ROS parameter"),
                          (["-p", "qos_reliability:=sometimes"], "ROS parameter qos_reliability")]:
        ctx = Context()
        rclpy.init(args=["--ros-args", *args], context=ctx)
        try:
            with pytest.raises(InputError, match=message):
                SfxehNode(kb, topic_map(kb), context=ctx)
        finally:
            rclpy.shutdown(context=ctx)
    ctx = Context()
    rclpy.init(args=["--ros-args", "-p", "rate:=5", "-p", "method:=paper", "-r",
                     "__node:=door_watch"], context=ctx)
    try:
        node = SfxehNode(kb, topic_map(kb), settings=NodeSettings(rate=2.0), context=ctx)
        assert node.rate == 5.0 and node.process.kb.method == "paper"
        assert node.name == "door_watch"
        assert node.statuses.name_of("bw_camera") == "door_watch/hallway_door/bw_camera"
        node.close()
    finally:
        rclpy.shutdown(context=ctx)


def test_report_failure_payloads_are_checked() -> None:
    plan = ("ultrasonics", "bw_camera", "color_camera")
    assert parse_report('{"kind": "high_conflict", "sensors": ["bw_camera", "ultrasonics"]}',
                        plan) == {"high_conflict": ["bw_camera", "ultrasonics"]}
    assert parse_report('{"errors": {"missing_data": ["bw_camera"]}}', plan) == {
        "missing_data": ["bw_camera"]}
    for text, message in [("nope", "not JSON"), ('{"kind": "smoke", "sensors": ["bw_camera"]}',
                                                 "failure kind 'smoke'"),
                          ('{"kind": "missing_data", "sensors": ["laser"]}', "not in the plan"),
                          ('{"kind": "missing_data", "sensors": []}', "non-empty list"),
                          ("[1]", "give")]:
        with pytest.raises(InputError, match=message):
            parse_report(text, plan)


def test_a_reported_failure_is_handled_on_the_data_at_hand_and_alerts_go_out_latched(
        tmp_path: Path, context: Any) -> None:
    """Another detector reports missing data from a sensor of the plan in force (after a report
    naming a sensor outside it, which is refused with a warning): the node handles it at once
    (a cycle record with ``reported``, on ~/cycle), and a planner that subscribes to ~/alert
    late still gets the last alert."""
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    kb = load_knowledge(KB)
    log = robot_log(tmp_path / "log", seconds=4)
    mapping = topic_map(kb)
    messages = list(bag_messages(log))
    player = Player(context)
    running = start(context, kb, mapping, rate=2.0, qos_reliability="reliable", qos_depth=1000)
    try:
        subscribe_all(player, running, messages)
        ticks = [100.0 + 0.5 * k for k in range(7)]
        play(player, running, messages, ticks)
        reporter = player.node.create_publisher(
            String, "/sfxeh/report_failure", QoSProfile(depth=10,
                                                        reliability=ReliabilityPolicy.RELIABLE))
        assert wait_for(lambda: reporter.get_subscription_count() >= 1)
        before = len(running.records)
        reporter.publish(String(data='{"kind": "missing_data", "sensors": ["laser"]}'))
        suspect = running.node.process.plan.sensors[0]
        reporter.publish(String(data=json.dumps({"kind": "missing_data", "sensors": [suspect]})))
        assert wait_for(lambda: len(running.records) > before)
        handled = running.records[before]          # the first report named no plan sensor
        assert handled["reported"] == {"missing_data": [suspect]}
        assert handled["failure"]["errors"][0]["kind"] == "missing_data"
        assert handled["stamp"] >= ticks[-1]
        assert wait_for(lambda: any(c.get("reported") for c in running.cycles))
        alerted = [r for r in running.records if r["status"] == "planner_alerted"]
        assert alerted, "the log's first cycles alert the planner (no data yet)"
        late: list[dict[str, Any]] = []
        planner = Node("late_planner", context=context)
        planner.create_subscription(
            String, "/sfxeh/alert", lambda m: late.append(json.loads(m.data)),
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor(context=context)
        executor.add_node(planner)
        assert wait_for(lambda: (executor.spin_once(timeout_sec=0.05) or True) and bool(late))
        assert late[-1] == running.alerts[-1]
        assert {"stamp", "alert", "causes", "findings", "plan"} <= set(late[-1])
        executor.shutdown()
        planner.destroy_node()
    finally:
        running.close()
        player.node.destroy_node()


def test_a_cycle_stamp_is_on_ros_time_not_wall_clock(context: Any) -> None:
    """With use_sim_time and no /clock past the start, no cycle runs however long it waits."""
    import time

    kb = load_knowledge(KB)
    mapping = topic_map(kb)
    player = Player(context)
    running = start(context, kb, {"laser": mapping["laser"]}, rate=10.0,
                    qos_reliability="reliable")
    try:
        subscribed(player, running, "/scan", "sensor_msgs/msg/LaserScan")
        player.clock(49.0)
        scan = to_rclpy(scan_msg(50.0, np.full(180, 3.0)), "sensor_msgs/msg/LaserScan")
        stamp(scan, 49.5)
        player.publish("/scan", "sensor_msgs/msg/LaserScan", scan)
        assert wait_for(lambda: running.node.taken >= 1)
        time.sleep(0.5)
        assert running.records == []
        player.clock(49.75)
        assert wait_for(lambda: len(running.records) == 3)
        assert [round(r["stamp"], 6) for r in running.records] == [49.5, 49.6, 49.7]
    finally:
        running.close()
        player.node.destroy_node()
    assert not math.isnan(running.records[0]["stamp"])


def test_a_hanging_sensor_module_is_abandoned_and_the_node_keeps_cycling(
        tmp_path: Path, context: Any, caplog: pytest.LogCaptureFixture) -> None:
    """The ring read from /scan through a transform that never returns: each call is abandoned
    at the sensor's budget, after three overruns it is called no more (as in the replay), the
    laser on the same topic goes on and every cycle runs."""
    from test_rosbag import transform_kb

    kb = transform_kb(tmp_path, "hangs", budget=0.2)
    mapping = topic_map(kb)
    player = Player(context)
    running = start(context, kb, {s: mapping[s] for s in ("ultrasonics", "laser")}, rate=1.0,
                    qos_reliability="reliable", qos_depth=100)
    try:
        subscribed(player, running, "/scan", "sensor_msgs/msg/LaserScan")
        player.clock(9.5)
        scan = to_rclpy(scan_msg(10.0, np.full(180, 3.0)), "sensor_msgs/msg/LaserScan")
        for k in range(6):
            stamp(scan, 10.0 + k)
            player.publish("/scan", "sensor_msgs/msg/LaserScan", scan)
            assert wait_for(lambda: running.node.taken >= k + 1, timeout=20)
            player.clock(10.0 + k)
            assert wait_for(lambda: len(running.records) > k, timeout=20), k
    finally:
        running.close()
        player.node.destroy_node()
    assert len(running.records) == 6
    assert all(r["beliefs"]["laser"]["source"] == "extracted" for r in running.records)
    named = [r.getMessage() for r in caplog.records if "probe:hangs" in r.getMessage()
             and "worker processes" not in r.getMessage()]  # isolation auto's switch, once
    assert len(named) == 2    # the overrun, then "no longer called", each once
    assert any("no longer called" in n for n in named)

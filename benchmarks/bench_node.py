"""`sfxeh node` on a live ROS 2 graph: equal to the replay on the whole Killian log, and latency.

    python benchmarks/bench_node.py [--bag DIR] [--plays N] [--seconds 30] [--out DIR] [--domain N]

Needs the extras ``ros`` and ``data`` (the Killian log is built by ``scenarios/data/make_bag.py``
unless ``--bag`` names one).  DDS stays on this machine: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
and a ROS_DOMAIN_ID of the benchmark's own (``--domain``, default 57).  The node and the
publishers run in this one process (their threads share its interpreter, so the latencies are an
upper bound of a node in its own process).

* **killian** (sim time): the whole Killian log published in log time with ``/clock`` (each
  cycle's messages, then the clock at the cycle's tick), the node's cycle records compared with
  ``sfxeh replay``'s, cycle for cycle; for each cycle whose /diagnostics names a new cause, the
  wall-clock time from the last sensor message published before its tick to that /diagnostics
  arriving at a listener (DDS both ways included);
* **live** (wall clock): the hallway knowledge base at 10 Hz, its two cameras publishing raw
  480x480 frames (crops of scikit-image's photographs) at 10 Hz, the laser and the 24 Range
  topics of the ring and the driver's self-test at 10 Hz, for ``--seconds``: from a cycle's timer
  callback to its /diagnostics published, from a message's arrival to the first cycle that sees
  it, and each cycle's work against the period.

p50 and p99 of each, the machine's load average beside them; results to ``--out``/node.json.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent


def _player() -> Any:
    spec = importlib.util.spec_from_file_location("sfxeh_bench_rosplayer",
                                                  REPO / "tests" / "unit" / "running" / "rosplayer.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def quantiles(values: list[float]) -> dict[str, float | int]:
    if not values:
        return {"n": 0}
    data = np.asarray(values) * 1000.0
    return {"n": int(data.size), "p50_ms": round(float(np.percentile(data, 50)), 3),
            "p99_ms": round(float(np.percentile(data, 99)), 3),
            "max_ms": round(float(data.max()), 3)}


def killian(bag: Path, rosplayer: Any) -> dict[str, Any]:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from sfxeh.io.rosbag import BagSource, topic_map
    from sfxeh.knowledge import load_knowledge
    from sfxeh.running.node import NodeSettings, SfxehNode
    from sfxeh.running.process import PerceptualProcess

    kb = load_knowledge(REPO / "knowledge" / "hallway_door")
    mapping = topic_map(kb)
    started = time.perf_counter()
    replay = [r.to_json() for r in PerceptualProcess(kb).run(BagSource(bag, kb, mapping))]
    replay_s = time.perf_counter() - started
    messages = list(rosplayer.bag_messages(bag))
    context = Context()
    rclpy.init(args=["--ros-args", "-p", "use_sim_time:=true"], context=context)
    records: list[dict[str, Any]] = []
    node = SfxehNode(kb, mapping, settings=NodeSettings(qos_reliability="reliable",
                                                        qos_depth=1000),
                     context=context, on_record=records.append)
    player = rosplayer.Player(context)
    arrivals: list[tuple[float, Any]] = []
    listener = Node("bench_listener", context=context)
    listener.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: arrivals.append((time.monotonic(), m)), 1000)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(listener)
    threads = [threading.Thread(target=node.spin, daemon=True),
               threading.Thread(target=executor.spin, daemon=True)]
    for thread in threads:
        thread.start()
    last_message: dict[float, float] = {}
    try:
        for topic, msgtype, _, _ in messages:
            player.publisher(topic, msgtype)
        wanted = {t for t, _, _, _ in messages} & (
            {n for t in mapping.values() for n in t.names} | {
                t.selftest for t in mapping.values() if t.selftest})
        assert rosplayer.wait_for(lambda: (node._discover() or True)
                                  and wanted <= set(node._subscribed), 30)
        assert player.matched(1, but=tuple({t for t, _, _, _ in messages} - wanted))
        player.clock(messages[0][2] - 1e-3)
        assert rosplayer.wait_for(lambda: node._now() > 0)
        sent = 0
        played = time.perf_counter()
        for k, record in enumerate(replay):
            tick = record["stamp"]
            while sent < len(messages) and messages[sent][2] <= tick + 1e-9:
                topic, msgtype, _, message = messages[sent]
                player.publish(topic, msgtype, message)
                sent += 1
            assert rosplayer.wait_for(lambda: node.taken >= sent, 30), (node.taken, sent)
            last_message[round(tick, 6)] = time.monotonic()
            player.clock(tick)
            assert rosplayer.wait_for(lambda: len(records) > k, 30), k
        played_s = time.perf_counter() - played
        rosplayer.wait_for(lambda: bool(arrivals) and round(
            arrivals[-1][1].header.stamp.sec + arrivals[-1][1].header.stamp.nanosec * 1e-9, 6)
            >= round(replay[-1]["stamp"], 6) - 1.0, 10)
    finally:
        node.stop()
        threads[0].join(timeout=10)
        node.close()
        executor.shutdown(timeout_sec=2)
        listener.destroy_node()
        player.node.destroy_node()
        rclpy.shutdown(context=context)
    ours = [{k: v for k, v in a.items() if k != "elapsed_ms"} for a in records]
    theirs = [{k: v for k, v in b.items() if k != "elapsed_ms"} for b in replay]
    same = ours == theirs
    # a time budget that runs out (a loaded machine) changes a record: the first difference says
    differ = next(({"cycle": i, "stamp": b["stamp"], "values": {
        k: {"node": json.dumps(a.get(k))[:400], "replay": json.dumps(b.get(k))[:400]}
        for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)}}
        for i, (a, b) in enumerate(zip(ours, theirs)) if a != b), None)
    causes = {round(r["stamp"], 6) for r in replay if r["causes"] and any(
        c["sensors"] for c in r["causes"])}
    failing = {round(r["stamp"], 6) for r in replay if r["status"] != "no_failure"}
    to_cause, to_failing = [], []
    for at, array in arrivals:
        stamp = round(array.header.stamp.sec + array.header.stamp.nanosec * 1e-9, 6)
        if stamp in last_message and stamp in failing:
            to_failing.append(at - last_message[stamp])
            if stamp in causes:
                to_cause.append(at - last_message[stamp])
    return {"cycles": len(replay), "node_cycles": len(records), "records_equal": same,
            "first_difference": differ,
            "messages": len(messages), "replay_seconds": round(replay_s, 2),
            "node_seconds": round(played_s, 2),
            "last_message_to_diagnostics_naming_a_cause": quantiles(to_cause),
            "last_message_to_diagnostics_of_a_failing_cycle": quantiles(to_failing),
            "raw": {"to_cause": to_cause, "to_failing": to_failing},
            "timer_to_diagnostics": quantiles(list(node.timing.to_diagnostics)),
            "cycle_work": quantiles(list(node.timing.work))}


def _frames() -> tuple[np.ndarray, np.ndarray]:
    from skimage import data

    gray = np.ascontiguousarray(data.camera()[16:496, 16:496])
    rgb = data.astronaut()[16:496, 16:496]
    return gray, np.ascontiguousarray(rgb[:, :, ::-1])


def live(seconds: float, rosplayer: Any) -> dict[str, Any]:
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import qos_profile_sensor_data

    from sfxeh.io.rosbag import topic_map
    from sfxeh.knowledge import load_knowledge
    from sfxeh.running.node import NodeSettings, SfxehNode

    sys.path.insert(0, str(REPO / "tests" / "unit" / "io"))
    from test_rosbag import diag_msg, image_msg, range_msg, scan_msg

    kb = load_knowledge(REPO / "knowledge" / "hallway_door")
    mapping = topic_map(kb, {"bw_camera": "/bw_camera/image_raw",
                             "color_camera": "/color_camera/image_raw"})
    gray, bgr = _frames()
    context = Context()
    rclpy.init(args=["--ros-args"], context=context)
    node = SfxehNode(kb, mapping, settings=NodeSettings(rate=10.0), context=context)
    player = rosplayer.Player(context)
    ring = list(mapping["ultrasonics"].names)
    topics = [("/bw_camera/image_raw", "sensor_msgs/msg/Image"),
              ("/color_camera/image_raw", "sensor_msgs/msg/Image"),
              ("/scan", "sensor_msgs/msg/LaserScan"),
              ("/sonar/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")] + [
        (t, "sensor_msgs/msg/Range") for t in ring]
    for topic, msgtype in topics:
        player.publisher(topic, msgtype, qos_profile_sensor_data)
    thread = threading.Thread(target=node.spin, daemon=True)
    thread.start()
    try:
        assert rosplayer.wait_for(lambda: (node._discover() or True)
                                  and len(node._subscribed) >= len(topics), 30)
        assert player.matched(1)
        templates = {
            "/bw_camera/image_raw": rosplayer.to_rclpy(image_msg(0, gray, "mono8"),
                                                       "sensor_msgs/msg/Image"),
            "/color_camera/image_raw": rosplayer.to_rclpy(image_msg(0, bgr, "bgr8"),
                                                          "sensor_msgs/msg/Image"),
            "/scan": rosplayer.to_rclpy(scan_msg(0, np.full(180, 3.0)),
                                        "sensor_msgs/msg/LaserScan"),
            "/sonar/diagnostics": rosplayer.to_rclpy(diag_msg(0, "sonar driver", 0),
                                                     "diagnostic_msgs/msg/DiagnosticArray"),
        } | {t: rosplayer.to_rclpy(range_msg(0, 2.0), "sensor_msgs/msg/Range") for t in ring}
        end = time.monotonic() + seconds
        period = 0.1
        next_at = time.monotonic()
        while time.monotonic() < end:
            now_ros = node._now()
            for topic, msgtype in topics:
                message = templates[topic]
                rosplayer.stamp(message, now_ros)
                player.publish(topic, msgtype, message)
            next_at += period
            time.sleep(max(0.0, next_at - time.monotonic()))
    finally:
        node.stop()
        thread.join(timeout=10)
        node.close()
        player.node.destroy_node()
        rclpy.shutdown(context=context)
    return {"seconds": seconds, "rate_hz": node.rate, "cycles": node.cycles,
            "skipped_cycles": node.skipped_cycles, "frame": "480x480",
            "timer_to_diagnostics": quantiles(list(node.timing.to_diagnostics)),
            "arrival_to_first_use": quantiles(list(node.timing.to_first_use)),
            "cycle_work": quantiles(list(node.timing.work)),
            "period_ms": round(1000.0 / node.rate, 1),
            "skipped_messages": sum(node.skips.counts.values())}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bag", type=Path)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--domain", type=int, default=57)
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--only", choices=["killian", "live"])
    parser.add_argument("--plays", type=int, default=1,
                        help="play the Killian log this many times, pooling the latencies "
                             "(three cycles a play name a sensor cause)")
    args = parser.parse_args()
    rosplayer = _player()
    rosplayer.local_ros(args.domain)
    results: dict[str, Any] = {"load_average_before": [round(x, 2) for x in os.getloadavg()]}
    with tempfile.TemporaryDirectory() as tmp:
        if args.only != "live":
            bag = args.bag
            if bag is None:
                bag = Path(tmp) / "killian"
                subprocess.run([sys.executable, str(REPO / "scenarios" / "data" / "make_bag.py"),
                                str(bag)], check=True, stdout=subprocess.DEVNULL)
            plays = [killian(bag, rosplayer) for _ in range(args.plays)]
            results["killian"] = dict(plays[-1], plays=len(plays),
                                      records_equal=all(p["records_equal"] for p in plays))
            for key in ("to_cause", "to_failing"):
                pooled = [v for p in plays for v in p["raw"][key]]
                name = ("last_message_to_diagnostics_naming_a_cause" if key == "to_cause"
                        else "last_message_to_diagnostics_of_a_failing_cycle")
                results["killian"][name] = quantiles(pooled)
            del results["killian"]["raw"]
            print(json.dumps({"killian": results["killian"]}, indent=2), flush=True)
        if args.only != "killian":
            results["live"] = live(args.seconds, rosplayer)
            print(json.dumps({"live": results["live"]}, indent=2), flush=True)
    results["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "node.json").write_text(json.dumps(results, indent=2) + "\n")
    print(f"load average {results['load_average_before']} -> {results['load_average_after']}")
    return 0 if results.get("killian", {}).get("records_equal", True) else 1


if __name__ == "__main__":
    sys.exit(main())

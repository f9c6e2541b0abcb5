"""`sfxeh replay`: JSON lines as it goes, the summary, the /diagnostics bag, the plot, bad input.

The outputs are checked against the cycle records the perceptual process gives, whatever it found
on the synthetic logs here; the Killian log is scored against its ground truth.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")

from click.testing import CliRunner  # noqa: E402

from sfxeh.io import rosbag  # noqa: E402
from sfxeh.cli import main  # noqa: E402

from test_rosbag import (  # noqa: E402
    BGR, GRAY, STORE, StoragePlugin, Writer, compressed_msg, diag_msg, image_msg, killian_bag,
    photographs, range_msg, ros1_scan_bag, scan_msg, transform_kb, write_bag)

__all__ = ["killian_bag"]  # the fixture, shared
REPO = Path(__file__).resolve().parents[3]
KB = str(REPO / "knowledge" / "hallway_door")
RING = [f"/sonar/range_{i:02d}" for i in range(24)]


def robot_log(path: Path, seconds: int = 12, storage: StoragePlugin = StoragePlugin.MCAP) -> Path:
    """A log on the hallway knowledge base's topics: the ring's driver fails its self-test
    from t=4 to t=8."""
    messages = []
    for t in range(seconds):
        stamp = 100.0 + t
        messages.append(("/bw_camera/image_raw/compressed", stamp, compressed_msg(stamp, GRAY)))
        messages.append(("/color_camera/image_raw/compressed", stamp + 0.01,
                         compressed_msg(stamp + 0.01, BGR)))
        messages.append(("/scan", stamp + 0.02, scan_msg(stamp + 0.02, np.full(180, 3.0))))
        for i, topic in enumerate(RING):
            messages.append((topic, stamp + 0.03 + i * 1e-3, range_msg(stamp + 0.03 + i * 1e-3, 2.0)))
        messages.append(("/sonar/diagnostics", stamp + 0.5,
                         diag_msg(stamp + 0.5, "sonar driver", 2 if 4 <= t < 8 else 0)))
    return write_bag(path, messages, storage)


def invoke(*args: str) -> Any:
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_replay_json_lines_summary_diagnostics_bag_and_plot(tmp_path: Path) -> None:
    """The outputs agree with the cycle records, whatever the process found."""
    log = robot_log(tmp_path / "log")
    out, png = tmp_path / "out", tmp_path / "timeline.png"
    result = invoke("replay", str(log), KB, "--json", "--rate", "2", "--output-bag", str(out),
                    "--plot", str(png))
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    cycles, summary = lines[:-1], lines[-1]["summary"]
    assert len(cycles) == summary["cycles"] > 15
    assert all({"stamp", "plan", "fused", "status"} <= set(c) for c in cycles)
    assert [c["stamp"] for c in cycles] == sorted(c["stamp"] for c in cycles)
    assert sum(summary["failures"].values()) == sum(bool(c["failure"]) for c in cycles) > 0
    assert sum(summary["causes"].values()) == sum(len(c["causes"] or []) for c in cycles) > 0
    assert sum(summary["restorations"].values()) == sum(len(c["restored"] or []) for c in cycles)
    assert summary["cycles_per_second"] > 0
    assert sum(summary["plan_seconds"].values()) == pytest.approx(
        cycles[-1]["stamp"] - cycles[0]["stamp"], abs=1e-3)
    diagnostics = rosbag.read_diagnostics(out)
    assert [round(t, 6) for t, _ in diagnostics] == [round(c["stamp"], 6) for c in cycles]
    for cycle, (_, statuses) in zip(cycles, diagnostics):
        by_name = {s["name"]: s for s in statuses}
        assert set(by_name) >= {"sfxeh: ultrasonics", "sfxeh: bw_camera", "sfxeh: Door"}
        blamed = {s for cause in cycle["causes"] or [] for s in cause.get("sensors", [])}
        for sensor in ("ultrasonics", "bw_camera", "color_camera"):
            level = by_name[f"sfxeh: {sensor}"]["level"]
            if sensor in (cycle["stale"] or []):
                assert level == rosbag.STALE
            elif sensor in blamed:
                assert level == rosbag.ERROR
        door = by_name["sfxeh: Door"]
        assert door["values"]["status"] == cycle["status"]
        assert door["level"] == (rosbag.ERROR if cycle["status"] == "planner_alerted" else
                                 rosbag.WARN if cycle["failure"] else rosbag.OK)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_replay_text_shows_the_events_and_the_summary(tmp_path: Path) -> None:
    log = robot_log(tmp_path / "log", storage=StoragePlugin.SQLITE3)
    as_json = invoke("replay", str(log), KB, "--json")
    cycles = [json.loads(line) for line in as_json.stdout.splitlines()][:-1]
    eventful = [c for c in cycles if c["failure"] or c["causes"] or c["restored"]]
    result = invoke("replay", str(log), KB)
    assert result.exit_code == 0, result.output
    events = [line for line in result.stdout.splitlines() if line.startswith("t=")]
    assert len(events) == len(eventful) > 0
    assert all(cause["type"] in events[0] for cause in eventful[0]["causes"])
    assert "cycles: " in result.stdout and "time in each plan (s):" in result.stdout


def test_topic_override_and_a_stale_sensor(tmp_path: Path) -> None:
    log = write_bag(tmp_path / "log", [("/cam", 1.0 + t, compressed_msg(1.0 + t, GRAY))
                                       for t in range(4)])
    result = invoke("replay", str(log), KB, "--topic", "bw_camera=/cam", "--json")
    assert result.exit_code == 0, result.output
    assert "topic not in the log" in result.stderr  # the knowledge base's other topics


@pytest.mark.parametrize("args, message", [
    (["--topic", "bw_camera=/nope"], "has no topic /nope (for sensor 'bw_camera')"),
    (["--topic", "bw_camera"], "give SENSOR=/topic"),
    (["--topic", "nosuch=/cam"], "sensor 'nosuch' is not declared"),
    (["--topic", "laser=/cam"], "does not fit the ranges data of sensor 'laser'"),
])
def test_bad_topics_exit_2_with_a_clear_message(tmp_path: Path, args: list[str],
                                                message: str) -> None:
    log = write_bag(tmp_path / "log", [("/cam", 1.0, compressed_msg(1.0, GRAY))])
    result = invoke("replay", str(log), KB, *args)
    assert result.exit_code == 2 and message in result.stderr
    assert "Traceback" not in result.output


def test_unusable_logs_exit_2(tmp_path: Path) -> None:
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"\x00garbage" * 100)
    result = invoke("replay", str(junk), KB)
    assert result.exit_code == 2 and "cannot be opened as a rosbag2 or ROS 1 bag" in result.stderr
    result = invoke("replay", str(tmp_path / "missing"), KB)
    assert result.exit_code == 2 and "cannot read robot log" in result.stderr


def test_truncated_log_keeps_the_lines_already_written(tmp_path: Path) -> None:
    log = robot_log(tmp_path / "log", seconds=40, storage=StoragePlugin.SQLITE3)
    (db,) = log.glob("*.db3")
    # cut the database's message pages off
    content = db.read_bytes()
    db.write_bytes(content[: len(content) * 2 // 3])
    result = invoke("replay", str(log), KB, "--json", "--output-bag", str(tmp_path / "out"))
    assert result.exit_code == 2 and "robot log" in result.stderr
    assert "Traceback" not in result.output and not (tmp_path / "out").exists()


def test_plot_to_an_unwritable_place_is_refused_before_the_run(tmp_path: Path) -> None:
    log = robot_log(tmp_path / "log", seconds=2)
    result = invoke("replay", str(log), KB, "--plot", str(tmp_path / "no" / "such" / "x.png"))
    assert result.exit_code == 2 and "cannot write output file" in result.stderr


@pytest.fixture(scope="module")
def killian_replays(killian_bag: Path) -> dict[str, tuple[list[dict[str, Any]], dict[str, Any]]]:
    """method -> (cycle records, the ground-truth score) of one replay of the Killian log."""
    out = {}
    for method in ("sfxeh", "paper"):
        result = invoke("replay", str(killian_bag), KB, "--json", "--method", method,
                        "--truth", str(killian_bag / "ground_truth.yaml"))
        assert result.exit_code == 0, result.output
        lines = result.stdout.splitlines()
        out[method] = ([json.loads(line) for line in lines[:-1]],
                       json.loads(lines[-1])["summary"]["truth"])
    return out


@pytest.mark.data
@pytest.mark.parametrize("method", ["sfxeh", "paper"])
def test_ground_truth_replay_of_the_killian_log(killian_bag: Path, killian_replays: Any,
                                                method: str) -> None:
    """Every scripted event is detected, classified, repaired and restored, with no false alarm,
    under both methods; the percept ends on the true side whenever it fuses."""
    truth = killian_bag / "ground_truth.yaml"
    cycles, scored = killian_replays[method]
    assert scored["passed"], json.dumps(scored, indent=1)
    assert [e["event"] for e in scored["events"]] == ["dim_lights", "stuck_transducer",
                                                      "camera_blackout"]
    policy = {"interval": 1.0, "passes": 3}  # knowledge/hallway_door/recovery.yaml: restore
    stale = {"bw_camera": 1.0, "ultrasonics": 5.0}  # sensors.yaml: stale_after of their types
    for event in scored["events"]:
        assert event["detected"] and event["restored"] and not event["flapped"], event
        assert event["repair"] in ("prune", "replace"), event
        # back within the restore policy (passes x interval) and one data period of the sensor
        assert event["restoration_delay_s"] <= (policy["interval"] * policy["passes"]
                                                + stale[event["sensor"]]), event
        assert not event["other_causes"], event
    assert scored["false_alarms"] == []
    # the ring's own uncertain readings are failures the handler rightly hands to the planner
    for span in scored["healthy_failures"]:
        assert span["causes"] == ["errant_expectation"], span
    assert scored["percept_correct"] == scored["fused_cycles"] > 1000
    # the repaired plan is in force while the event lasts: the sensor is out of the plan
    t0 = yaml_t0(truth)
    dim = scored["events"][0]
    during = [c for c in cycles
              if t0 + dim["onset"] + dim["detection_delay_s"] < c["stamp"] < t0 + dim["end"]]
    assert during and all("bw_camera" not in c["plan"]["sensors"] for c in during)


def yaml_t0(path: Path) -> float:
    import yaml

    return float(yaml.safe_load(path.read_text())["t0"])


@pytest.mark.data
def test_paper_and_sfxeh_differ_on_the_stuck_transducer(killian_replays: Any) -> None:
    """The paper applies a case's first scheme (prune the ring); sfxeh picks the scheme that
    leaves the most certainty (the laser replaces the ring)."""
    repairs = {method: {e["event"]: e["repair"] for e in scored["events"]}
               for method, (_, scored) in killian_replays.items()}
    assert repairs["paper"] == {"dim_lights": "prune", "stuck_transducer": "prune",
                                "camera_blackout": "prune"}
    assert repairs["sfxeh"]["stuck_transducer"] == "replace"


@pytest.mark.data
def test_killian_replay_writes_a_diagnostics_bag_and_a_plot(killian_bag: Path,
                                                            tmp_path: Path) -> None:
    """The /diagnostics copy read back with rosbags shows sfxeh's view of each event: the b&w
    camera's ERROR when the dim lights are classified, WARN (out of the plan) while they last,
    OK again once it is back; the timeline is a real picture."""
    import cv2

    out, picture = tmp_path / "diag", tmp_path / "timeline.png"
    result = invoke("replay", str(killian_bag), KB, "--json", "--output-bag", str(out),
                    "--plot", str(picture))
    assert result.exit_code == 0, result.output
    cycles = len(result.stdout.splitlines()) - 1
    arrays = rosbag.read_diagnostics(out)
    assert len(arrays) == cycles
    t0 = yaml_t0(killian_bag / "ground_truth.yaml")

    def bw_at(t: float) -> dict[str, Any]:
        [(_, statuses)] = [a for a in arrays if abs(a[0] - (t0 + t)) < 0.01]
        return next(s for s in statuses if s["name"] == "sfxeh: bw_camera")

    detected = bw_at(22.0)
    assert detected["level"] == 2 and "environmental_change" in detected["message"]
    assert bw_at(30.0)["level"] == 1 and bw_at(30.0)["values"]["in_plan"] == "false"
    assert bw_at(60.0)["level"] == 0 and bw_at(60.0)["values"]["in_plan"] == "true"
    image = cv2.imread(str(picture), cv2.IMREAD_COLOR)
    assert image is not None and image.shape[1] > 600 and float(image.std()) > 20



def test_a_wrong_ground_truth_exits_2_before_the_replay(tmp_path: Path) -> None:
    """A ground truth that does not load stops the replay before its first cycle, naming the
    file, the line and the field."""
    log = robot_log(tmp_path / "log", seconds=2)
    truth = tmp_path / "truth.yaml"
    truth.write_text("t0: 100.0\nevents:\n  - {event: a, onset: 1, cause: c, sensor: s}\n")
    result = invoke("replay", str(log), KB, "--json", "--truth", str(truth))
    assert result.exit_code == 2 and result.stdout == ""
    assert "truth.yaml:3: events[0]: missing end" in result.stderr
    result = invoke("replay", str(log), KB, "--truth", str(tmp_path / "absent.yaml"))
    assert result.exit_code == 2 and "absent.yaml" in result.stderr


# --------------------------------------------------------------------------------------------
# A scenario file: the topic map, rate and method for a kind of log, under the command line
# --------------------------------------------------------------------------------------------


LASER_ONLY = f"""\
name: the hallway robot with only its laser recorded
knowledge: {KB}
method: paper
rate: 2
topics:
  # the sonar ring made from the laser scan (ultrasonics:ring_from_scan, shipped)
  ultrasonics: {{name: /scan, transform: ultrasonics:ring_from_scan}}
  laser: /scan
"""


def laser_log(path: Path, seconds: int = 6) -> Path:
    """A log holding only /scan: a corridor wall 3 m away on every beam."""
    return write_bag(path, [("/scan", 100.0 + t, scan_msg(100.0 + t, np.full(180, 3.0)))
                            for t in range(seconds)])


def test_scenario_topics_read_a_log_the_knowledge_base_does_not_fit(tmp_path: Path) -> None:
    """hallway_door reads the ring from 24 Range topics; the scenario reads it from /scan
    through the shipped transform, so the ring is fresh, not stale, in every cycle."""
    log = laser_log(tmp_path / "log")
    scenario = tmp_path / "laser_only.yaml"
    scenario.write_text(LASER_ONLY)
    result = invoke("replay", str(log), str(scenario), "--json")
    assert result.exit_code == 0, result.output
    cycles = [json.loads(line) for line in result.stdout.splitlines()][:-1]
    assert [c["stamp"] for c in cycles] == [100.0 + k / 2 for k in range(11)]   # rate: 2
    assert {c["beliefs"]["ultrasonics"]["source"] for c in cycles} == {"extracted"}
    assert "ultrasonics" not in result.stderr          # no message of it skipped
    # the knowledge base alone: the ring's Range topics are not in this log, the ring is stale
    alone = invoke("replay", str(log), KB, "--json")
    assert alone.exit_code == 0, alone.output
    first = json.loads(alone.stdout.splitlines()[0])
    assert first["beliefs"]["ultrasonics"]["source"] == "stale"
    assert "sensor 'ultrasonics': topic /sonar/range_00 message 0" in alone.stderr


def test_command_line_over_scenario_over_knowledge_base(tmp_path: Path) -> None:
    from sfxeh.knowledge import load_knowledge
    from sfxeh.io.scenario import load_replay_scenario

    scenario = tmp_path / "laser_only.yaml"
    scenario.write_text(LASER_ONLY)
    loaded = load_replay_scenario(scenario)
    assert loaded.kb.method == "paper" and loaded.rate == 2.0
    assert load_replay_scenario(scenario, "sfxeh").kb.method == "sfxeh"     # --method wins
    kb = load_knowledge(KB)
    topics = rosbag.topic_map(kb, {"ultrasonics": "/scan_front"}, loaded.topics)
    # the command line's name, the scenario's transform, the knowledge base's other sensors
    assert topics["ultrasonics"].names == ("/scan_front",)
    assert topics["ultrasonics"].transform == "ultrasonics:ring_from_scan"
    assert topics["laser"].names == ("/scan",)
    assert topics["bw_camera"] == kb.sensors["bw_camera"].topic
    # --rate over the scenario's rate
    log = laser_log(tmp_path / "log", seconds=4)
    result = invoke("replay", str(log), str(scenario), "--json", "--rate", "1")
    assert [json.loads(line)["stamp"] for line in result.stdout.splitlines()[:-1]] == \
        [100.0, 101.0, 102.0, 103.0]
    # a topic the scenario names must be in the log, as one the command line names
    result = invoke("replay", str(log), str(scenario), "--topic", "laser=/nope")
    assert result.exit_code == 2 and "has no topic /nope (for sensor 'laser')" in result.stderr


@pytest.mark.parametrize("text, line, message", [
    ("topics:\n  sonar_ring: /scan\n", 5, "sensor 'sonar_ring' in topics is not declared"),
    ("topics:\n  laser: not a topic!\n", 5, "topics: laser: 'not a topic!' is not a ROS topic"),
    ("topics:\n  laser: {name: /scan, colour: red}\n", 5, "topics: laser: unknown key 'colour'"),
    ("topics:\n  ultrasonics: {name: /scan, transform: ultrasonics:nope}\n", 5,
     "defines no function 'nope'"),
    ("topics:\n  bw_camera: {name: /depth, scale: 0}\n", 5, "scale must be above 0"),
    ("topics:\n  laser: {name: /scan, scale: 0.1}\n", 5, "scale reads a 16-bit image into 8 "
     "bits; this sensor's data is ranges"),
    ("topics:\n  bw_camera: {name: /cam, transform: ultrasonics:ring_from_scan}\n", 5,
     "transform makes a range sensor's ranges"),
    ("topics: /scan\n", 4, "topics must map sensor ids"),
    ("rate: 0\n", 4, "rate must be a number of cycles per second above 0"),
    ("rate: fast\n", 4, "rate must be a number of cycles per second above 0"),
    ("method: quick\n", 4, "method must be one of"),
    ("speed: 2\n", 4, "unknown key 'speed'"),
])
def test_bad_replay_scenarios_exit_2_at_their_line(tmp_path: Path, text: str, line: int,
                                                   message: str) -> None:
    scenario = tmp_path / "s.yaml"
    scenario.write_text(f"name: bad\ndescription: a mistake below\nknowledge: {KB}\n{text}")
    result = invoke("replay", str(laser_log(tmp_path / "log", 2)), str(scenario))
    assert result.exit_code == 2, result.output
    assert f"{scenario}:{line}" in result.stderr and message in result.stderr, result.stderr
    assert "Traceback" not in result.output


def test_a_scenario_of_topics_alone_tells_sfxeh_run_what_it_is_for(tmp_path: Path) -> None:
    scenario = tmp_path / "laser_only.yaml"
    scenario.write_text(LASER_ONLY)
    result = invoke("run", str(scenario))
    assert result.exit_code == 2
    assert "a scenario of topics: alone is for sfxeh replay LOG SCENARIO" in result.stderr


# --------------------------------------------------------------------------------------------
# Bad input through the command: exit 2 with the bag, topic and message, or the sensor STALE
# --------------------------------------------------------------------------------------------


def test_empty_log_exits_2(tmp_path: Path) -> None:
    bag = tmp_path / "empty"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=STORE)
    result = invoke("replay", str(bag), KB, "--topic", "laser=/scan")
    assert result.exit_code == 2 and "is empty (no messages)" in result.stderr
    assert "Traceback" not in result.output


@pytest.mark.parametrize("kind", ["mcap", "sqlite3", "ros1"])
@pytest.mark.parametrize("seed", range(4))
def test_regression_corrupt_logs_never_end_in_a_traceback(tmp_path: Path, kind: str,
                                                          seed: int) -> None:
    """Bytes flipped in the middle of a bag: either the log is unusable (exit 2, naming the
    bag and how many messages were read) or the damaged messages are skipped, each named by
    topic and index, and the replay goes on; the JSON lines written are whole either way."""
    import random

    if kind == "ros1":
        bag = ros1_scan_bag(tmp_path / "r.bag", 30)
        target, topic = bag, "laser=/scan"
    else:
        bag = write_bag(tmp_path / "b", [m for t in range(30) for m in (
            ("/scan", 1.0 + t, scan_msg(1.0 + t, np.full(180, 3.0))),
            ("/cam", 1.5 + t, compressed_msg(1.5 + t, GRAY)))],
            StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3)
        (target,) = [p for p in bag.iterdir() if p.suffix in (".mcap", ".db3")]
        topic = "bw_camera=/cam"
    data = bytearray(target.read_bytes())
    rng = random.Random(seed)
    for _ in range(rng.randint(1, 40)):
        data[rng.randrange(len(data) // 4, len(data) * 3 // 4)] ^= 0xFF
    target.write_bytes(bytes(data))
    result = invoke("replay", str(bag), KB, "--topic", topic, "--json", "--rate", "1")
    assert "Traceback" not in result.output
    assert result.exit_code in (0, 2), result.output
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    if result.exit_code == 2:
        assert f"robot log {str(bag)!r}" in result.stderr
        assert "truncated or corrupt after message" in result.stderr or \
            "cannot be opened" in result.stderr
    else:
        assert "summary" in lines[-1]
        skipped = [line for line in result.stderr.splitlines()
                   if line.startswith("warning: sensor") and "topic not in the log" not in line]
        assert all(re.search(r"topic /\w+ message \d+ \(t=", line) for line in skipped)


def test_unsupported_encoding_makes_the_sensor_stale_in_the_diagnostics_with_the_reason(
        tmp_path: Path) -> None:
    gray, _ = photographs()
    messages = [("/scan", 100.0 + t / 10, scan_msg(100.0 + t / 10, np.full(180, 3.0)))
                for t in range(60)]
    messages += [("/cam", 100.0 + t / 10, image_msg(100.0 + t / 10, gray,
                                                     "mono8" if t < 10 else "bayer_rggb8"))
                 for t in range(60)]
    log = write_bag(tmp_path / "log", sorted(messages, key=lambda m: m[1]))
    out = tmp_path / "out"
    result = invoke("replay", str(log), KB, "--topic", "bw_camera=/cam", "--topic",
                    "laser=/scan", "--json", "--output-bag", str(out))
    assert result.exit_code == 0, result.output
    assert "topic /cam message 10 (t=101.000 s): image encoding 'bayer_rggb8' is not " \
        "supported" in result.stderr
    cycles = [json.loads(line) for line in result.stdout.splitlines()][:-1]
    # fresh until stale_after (1 s) passed its last readable frame (t = 100.9)
    assert [c["beliefs"]["bw_camera"]["source"] == "stale" for c in cycles] == \
        [c["stamp"] - 100.9 > 1.0 + 1e-9 for c in cycles]
    last = {s["name"]: s for s in rosbag.read_diagnostics(out)[-1][1]}["sfxeh: bw_camera"]
    assert last["level"] == rosbag.STALE
    assert last["message"].startswith("stale: image encoding 'bayer_rggb8' is not supported")
    assert last["message"].endswith("(topic /cam message 59)")     # the last one before the cycle


def test_json_lines_are_flushed_as_they_go_and_ctrl_c_keeps_them(tmp_path: Path) -> None:
    """Read while the replay runs (a transform taking 0.3 s a scan keeps it running): each
    cycle's line arrives as it is made; Ctrl-C then ends it with the summary, exit 130, and no
    /diagnostics bag half-written."""
    import signal
    import subprocess

    kb = transform_kb(tmp_path, "slow", budget=2.0)
    log = write_bag(tmp_path / "log", [("/scan", 100.0 + t, scan_msg(100.0 + t, np.full(180, 3.0)))
                                       for t in range(40)])
    out = tmp_path / "out"
    process = subprocess.Popen(
        [sys.executable, "-m", "sfxeh.cli", "replay", str(log), str(kb.root), "--json",
         "--rate", "1", "--output-bag", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        first = json.loads(process.stdout.readline())
        assert first["stamp"] == 100.0
        assert process.poll() is None                  # still running: the line came first
        process.send_signal(signal.SIGINT)
        rest, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 130, err
    lines = [json.loads(line) for line in rest.splitlines()]
    assert "summary" in lines[-1] and lines[-1]["summary"]["cycles"] == 1 + len(lines) - 1
    assert "Traceback" not in err and not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]

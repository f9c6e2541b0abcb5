"""`sfxeh replay`: JSON lines as it goes, the summary, the /diagnostics bag, the plot, bad input.

Until the perceptual process is on main, tests/unit/conftest.py stands in for it; the outputs
checked here depend only on the cycle records' JSON form.  The ground-truth replay of the Killian
log needs the real process and is skipped without it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")

from click.testing import CliRunner  # noqa: E402

from sfxeh import rosbag  # noqa: E402
from sfxeh.cli import main  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_rosbag import (  # noqa: E402
    BGR, GRAY, StoragePlugin, compressed_msg, diag_msg, killian_bag, range_msg, scan_msg,
    write_bag)

__all__ = ["killian_bag"]  # the fixture, shared
REPO = Path(__file__).resolve().parents[2]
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
    assert summary["causes"].get("sensor_malfunction", 0) >= 1
    assert summary["restorations"].get("ultrasonics", 0) >= 1
    assert summary["cycles_per_second"] > 0 and sum(summary["plan_seconds"].values()) > 0
    diagnostics = rosbag.read_diagnostics(out)
    assert len(diagnostics) == len(cycles)
    names = {s["name"] for s in diagnostics[0][1]}
    assert "sfxeh: ultrasonics" in names and "sfxeh: Door" in names
    levels = {s["level"] for _, statuses in diagnostics for s in statuses
              if s["name"] == "sfxeh: ultrasonics"}
    assert rosbag.ERROR in levels and rosbag.OK in levels
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_replay_text_shows_the_events_and_the_summary(tmp_path: Path) -> None:
    result = invoke("replay", str(robot_log(tmp_path / "log", storage=StoragePlugin.SQLITE3)), KB)
    assert result.exit_code == 0, result.output
    assert "cause sensor_malfunction (ultrasonics)" in result.stdout
    assert "restored ultrasonics" in result.stdout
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


@pytest.mark.data
def test_ground_truth_replay_of_the_killian_log(killian_bag: Path, tmp_path: Path) -> None:
    """Every scripted event is detected, classified, repaired and restored; no false alarm."""
    import yaml

    from sfxeh import process

    if getattr(process, "STAND_IN", False):
        pytest.skip("needs the perceptual process (sfxeh/process.py)")
    truth = yaml.safe_load((killian_bag / "ground_truth.yaml").read_text())
    result = invoke("replay", str(killian_bag), KB, "--json", "--method", "sfxeh")
    assert result.exit_code == 0, result.output
    cycles = [json.loads(line) for line in result.stdout.splitlines()][:-1]
    t0 = truth["t0"]
    for event in truth["events"]:
        onset, end = t0 + event["onset"], t0 + event["end"]
        during = [c for c in cycles if onset <= c["stamp"] < end]
        classified = [c for c in during for cause in c.get("causes") or []
                      if event["sensor"] in json.dumps(cause) and event["cause"] in json.dumps(cause)]
        assert classified, f"{event['event']} not classified"
        after = [c for c in cycles if c["stamp"] >= end]
        assert any(event["sensor"] in json.dumps(c.get("restored")) for c in after), \
            f"{event['event']}: {event['sensor']} never restored"
    healthy = [c for c in cycles if not any(
        t0 + e["onset"] <= c["stamp"] < t0 + e["end"] + 15 for e in truth["events"])]
    assert healthy and not [c["stamp"] for c in healthy if c.get("failure")]

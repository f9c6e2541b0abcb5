"""`sfxeh node` on the command line: it starts, stops cleanly on SIGINT and SIGTERM, refuses bad
input with exit 2, and names the extra when rclpy is missing.

The started nodes keep DDS on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a
ROS_DOMAIN_ID of each test's own).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from sfxeh.cli import main

from rosplayer import domain_for  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
KB = str(REPO / "knowledge" / "hallway_door")


def sfxeh() -> list[str]:
    found = shutil.which("sfxeh", path=str(Path(sys.executable).parent))
    return [found] if found else [sys.executable, "-m", "sfxeh.cli"]


def local_env(name: str) -> dict[str, str]:
    return {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "ROS_DOMAIN_ID": str(domain_for(name))}


def test_without_the_extra_it_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    from sfxeh.running import node

    real = importlib.util.find_spec
    monkeypatch.setattr(node, "ros_environment", lambda environ: None)
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "rclpy" else real(name, *a))
    result = CliRunner().invoke(main, ["node", KB], catch_exceptions=False)
    assert result.exit_code == 2
    assert "the optional extra 'ros'" in result.stderr and "sfxeh[ros]" in result.stderr


def test_arguments_after_the_knowledge_base_must_follow_ros_args() -> None:
    result = CliRunner().invoke(main, ["node", KB, "-p", "rate:=5"], catch_exceptions=False)
    assert result.exit_code == 2 and "ROS arguments follow --ros-args" in result.stderr


@pytest.mark.ros
def test_a_wrong_middleware_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("rclpy", reason="the optional extra 'ros' is not installed")
    from sfxeh.running import node

    monkeypatch.setattr(node, "ros_environment", lambda environ: None)
    monkeypatch.setenv("RMW_IMPLEMENTATION", "rmw_nosuch_cpp")
    result = CliRunner().invoke(main, ["node", KB], catch_exceptions=False)
    assert result.exit_code == 2 and "RMW_IMPLEMENTATION=rmw_nosuch_cpp" in result.stderr


@pytest.mark.ros
@pytest.mark.parametrize("args, message", [
    (["--ros-args", "-p", "rate:=-2.0"], "ROS parameter rate"),
    (["--ros-args", "-p", "method:=guess"], "ROS parameter method"),
    (["--topic", "nosuch=/x"], "sensor 'nosuch' is not declared"),
])
def test_bad_input_exits_2_before_the_node_starts(args: list[str], message: str,
                                                  request: pytest.FixtureRequest) -> None:
    pytest.importorskip("rclpy", reason="the optional extra 'ros' is not installed")
    done = subprocess.run(sfxeh() + ["node", KB, *args], env=local_env(request.node.name),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert message in done.stderr and "Traceback" not in done.stderr


@pytest.mark.ros
def test_a_knowledge_base_that_does_not_load_is_refused_whole(tmp_path: Path,
                                                              request: pytest.FixtureRequest) -> None:
    pytest.importorskip("rclpy", reason="the optional extra 'ros' is not installed")
    broken = tmp_path / "kb"
    shutil.copytree(KB, broken)
    (broken / "sensors.yaml").write_text("sensors: [\n")
    done = subprocess.run(sfxeh() + ["node", str(broken)], env=local_env(request.node.name),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "sensors.yaml" in done.stderr
    assert "Traceback" not in done.stderr


def _started(process: Any, timeout: float = 60.0) -> str:
    """The node's start line on stderr (it is up and cycling once it printed it)."""
    assert process.stderr is not None
    end = time.monotonic() + timeout
    seen = ""
    while time.monotonic() < end:
        line = process.stderr.readline()
        seen += line
        if "Ctrl-C to stop" in line:
            return seen
        if process.poll() is not None:
            break
    raise AssertionError(f"the node did not start: {seen}")


def _stopped(process: Any, signum: int, pause: float = 0.0) -> str:
    """Its stderr after it started and got ``signum`` (killed if it does not end)."""
    try:
        start = _started(process)
        time.sleep(pause)
        process.send_signal(signum)
        _, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    return start + err


@pytest.mark.ros
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_it_cleanly_with_exit_0(signum: int, request: pytest.FixtureRequest
                                              ) -> None:
    """Started with a renamed node and a parameter, stopped by SIGINT or SIGTERM: exit 0, its
    summary printed, no traceback; with no data it ran no cycle (its sensors are stale)."""
    pytest.importorskip("rclpy", reason="the optional extra 'ros' is not installed")
    process = subprocess.Popen(
        sfxeh() + ["node", KB, "--ros-args", "-p", "rate:=5.0", "-r", "__node:=door_watch"],
        env=local_env(request.node.name), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    err = _stopped(process, signum, pause=1.0)
    assert "door_watch: hallway_door at 5 Hz" in err
    assert process.returncode == 0, err
    assert "door_watch: 0 cycle(s), 0 message(s) taken" in err
    assert "Traceback" not in err


@pytest.mark.ros
def test_regression_a_plain_environment_is_set_up_by_the_node_itself(
        request: pytest.FixtureRequest) -> None:
    """Guards the start in an environment without the wheels' library folders (the wheels'
    own start-up hook skipped, as when a parent process from another environment set its
    guard): rclpy alone does not load there, the node starts itself again with them and runs."""
    pytest.importorskip("rclpy", reason="the optional extra 'ros' is not installed")
    env = {k: v for k, v in local_env(request.node.name).items()
           if k not in ("LD_LIBRARY_PATH", "RMW_IMPLEMENTATION", "SFXEH_ROS_ENVIRONMENT")}
    env["_ROS_WHEELS_BOOTSTRAP_COMPLETE"] = "1"
    bare = subprocess.run([sys.executable, "-c", "import rclpy"], env=env, capture_output=True,
                          text=True, timeout=60)
    assert bare.returncode != 0     # what the node has to overcome
    process = subprocess.Popen(sfxeh() + ["node", KB], env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    err = _stopped(process, signal.SIGINT)
    assert process.returncode == 0, err

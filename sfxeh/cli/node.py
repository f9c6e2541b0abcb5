"""``sfxeh node``: the perceptual process as a live ROS 2 node beside the robot's drivers."""

from __future__ import annotations

import os
import signal
import sys
from typing import Any

import click

from ..common.errors import SfxehError
from .app import topic_pairs, exit_code_for, json_text, main, method_option, open_library, printable, report_error


@main.command(context_settings={"ignore_unknown_options": True})
@click.argument("knowledge", metavar="KB_OR_SCENARIO", type=click.Path())
@click.option("--topic", "topics", multiple=True, metavar="SENSOR=/topic",
              help="Subscribe to this topic for SENSOR (overrides the scenario's topics: and the "
                   "knowledge base's topic:; repeatable; a ring of Range topics as "
                   "SENSOR=/a,/b,...).")
@click.option("--rate", type=click.FloatRange(min=0, min_open=True), metavar="HZ",
              help="Cycles per second of ROS time (default: the scenario's rate, else the "
                   "knowledge base's; the ROS parameter rate overrides it).")
@method_option
@click.option("--isolation", type=click.Choice(["auto", "thread", "process"]),
              help="How sensor-module calls are isolated (as sfxeh --isolation).")
@click.option("--library", type=click.Path(),
              help="Recall and record past recoveries in this case library file (off by "
                   "default).")
@click.option("--json", "as_json", is_flag=True,
              help="Print each cycle's record as a JSON line (as ~/cycle carries it).")
@click.argument("ros_args", nargs=-1, type=click.UNPROCESSED, metavar="[--ros-args ...]")
def node(knowledge: str, topics: tuple[str, ...], rate: float | None, method: str | None,
         isolation: str | None, library: str | None, as_json: bool,
         ros_args: tuple[str, ...]) -> None:
    """Run the perceptual process as a ROS 2 node (the optional extra 'ros').

    KB_OR_SCENARIO is a knowledge base (a folder, or a shipped one's name) whose sensors.yaml
    says each sensor's topic, or a replay scenario file (topics:, plan:, method:, rate:).  The
    node, named sfxeh, subscribes to each sensor's topic as `sfxeh replay` reads it, cycles on a
    ROS timer (use_sim_time and /clock for log time) and publishes /diagnostics, ~/cycle and
    ~/alert; another failure detector reports on ~/report_failure.  After --ros-args, the usual
    ROS arguments: -p rate:=5 -p method:=paper, -p qos_reliability:=reliable, -p qos_depth:=N,
    -p use_sim_time:=true, -r __node:=NAME.  SIGINT or SIGTERM ends it (exit 0).  Exit 2 for
    an invalid knowledge base, scenario or parameter, or without the extra.

    \b
    Examples:
      sfxeh node hallway_door
      sfxeh node my_robot/ --topic bw_camera=/camera/image_raw --ros-args -p rate:=5
      sfxeh node hallway_door --ros-args -p use_sim_time:=true -r __node:=door_watch
    """
    from ..running import node as ros

    if ros_args and ros_args[0] != "--ros-args":
        report_error(SfxehError(f"unexpected argument {ros_args[0]!r}: ROS arguments follow "
                                "--ros-args"))
        sys.exit(2)
    prepared = ros.ros_environment(os.environ)
    if prepared is not None:  # the dynamic loader reads LD_LIBRARY_PATH only at start
        sys.stdout.flush()
        sys.stderr.flush()
        os.execve(sys.executable, list(sys.orig_argv), prepared)
    from ..io.cyclerecord import cycle_line
    from ..sensing import set_isolation

    rclpy: Any = None
    started = False
    try:
        rclpy = ros.import_rclpy()
        ros.choose_middleware(os.environ)  # read by rclpy.init, so named before it
        from ..running.replay import set_up

        setup = set_up(knowledge, topics=topic_pairs(topics), rate=rate, method=method)
        kb = setup.kb
        if isolation is not None:
            set_isolation(isolation)
        cases = open_library(library) if library is not None else None
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(args=["sfxeh", *ros_args], signal_handler_options=SignalHandlerOptions.NO)
        started = True
        first: list[float] = []

        def echo(data: dict[str, Any]) -> None:
            if as_json:
                click.echo(json_text(data))
                sys.stdout.flush()
                return
            first.append(float(data.get("stamp", 0.0)))
            line = cycle_line(data, first[0])
            if line:
                click.echo(printable(line))
                sys.stdout.flush()

        running = ros.SfxehNode(kb, setup.mapping, plan=setup.plan,
                                settings=ros.NodeSettings(rate=setup.rate, method=setup.method),
                                cases=cases, on_record=echo)
    except SfxehError as error:
        report_error(error)
        if started:
            rclpy.try_shutdown()
        sys.exit(exit_code_for(error))
    except Exception as error:  # rclpy's own argument and initialisation errors
        report_error(SfxehError(f"ROS 2 cannot start: {error}"))
        if started:
            rclpy.try_shutdown()
        sys.exit(2)

    def stop(signum: int, frame: Any) -> None:
        running.stop()

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    click.echo(printable(f"{running.name}: {kb.name} at {running.rate:g} Hz, method "
                         f"{running.process.kb.method}; /diagnostics, /{running.name}/cycle, "
                         f"/{running.name}/alert; Ctrl-C to stop"), err=True)
    try:
        running.spin()
    finally:
        running.close()
        rclpy.try_shutdown()
        sys.stdout.flush()
        for line in running.summary_lines():
            click.echo(printable(line), err=True)
    sys.exit(0)

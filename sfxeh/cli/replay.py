"""``sfxeh replay``: a perceptual process over a robot log (rosbag2 or ROS 1)."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..common.errors import SfxehError
from .app import (check_output, topic_pairs, emit, exit_code_for, interrupted_code, json_text, main,
                  method_option, printable, report_error)


@main.command()
@click.argument("log", type=click.Path())
@click.argument("knowledge", metavar="KB_OR_SCENARIO", type=click.Path())
@click.option("--topic", "topics", multiple=True, metavar="SENSOR=/topic",
              help="Read SENSOR from this topic (overrides the scenario's topics: and the "
                   "knowledge base's topic:; repeatable; a ring of Range topics as "
                   "SENSOR=/a,/b,...).")
@click.option("--rate", type=click.FloatRange(min=0, min_open=True), metavar="HZ",
              help="Cycles per second of log time (default: the scenario's rate, else the "
                   "knowledge base's).")
@method_option
@click.option("--json", "as_json", is_flag=True,
              help="One JSON object per cycle, one per line, flushed as it goes; the summary "
                   "last, as {\"summary\": ...}.")
@click.option("--output-bag", type=click.Path(), metavar="OUT",
              help="Write a copy of LOG (rosbag2 MCAP, or ROS 1 for a ROS 1 bag) with "
                   "/diagnostics added.")
@click.option("--truth", type=click.Path(), metavar="FILE.yaml",
              help="Score the replay against this ground truth (events, and when the percept "
                   "is there): detection and restoration delays per event, false alarms.")
@click.option("--plot", type=click.Path(), metavar="FILE.png",
              help="Draw the percept's belief over time and each sensor's time in the plan.")
def replay(log: str, knowledge: str, topics: tuple[str, ...], rate: float | None,
           method: str | None, as_json: bool, output_bag: str | None, truth: str | None,
           plot: str | None) -> None:
    """Run the perceptual process over a robot log (rosbag2 sqlite3 or MCAP, or a ROS 1 bag).

    LOG is a rosbag2 folder (or its .mcap/.db3 file) or a ROS 1 .bag; KB_OR_SCENARIO a folder or
    the name of a shipped knowledge base, whose sensors.yaml says each sensor's topic, or a
    scenario file (.yaml) naming its knowledge base, with topics: per sensor over the knowledge
    base's and optionally plan:, method: and rate: (--topic, --method and --rate win).  The log is
    read in log time; each cycle prints a line when something happens (with --json: every cycle
    as a JSON line), and a summary ends the run.  A message that cannot be used (an image
    encoding not read, a frame that does not decode) is skipped with a warning and its sensor is
    stale until fresh data comes.  Exit 2 when the log is unusable (not a bag, truncated, empty,
    a topic missing or of the wrong type), naming the topic and message.

    \b
    Examples:
      sfxeh replay killian/ hallway_door
      sfxeh replay run.bag my_robot/ --topic bw_camera=/camera/image_raw --rate 5
      sfxeh replay run.bag laser_only.yaml --json
      sfxeh replay killian/ hallway_door --json --output-bag out/ --plot timeline.png
      sfxeh replay killian/ hallway_door --truth killian/ground_truth.yaml
    """
    from ..io.cyclerecord import cycle_line
    from ..running.replay import open_replay, score_truth

    try:
        overrides = topic_pairs(topics)
        expected = None
        if truth is not None:
            from ..io.groundtruth import load_truth

            expected = load_truth(truth)
        check_output(plot, [log, knowledge, truth, output_bag])
        if output_bag is not None:
            from ..io.rosbag import output_bag_target

            if not Path(output_bag).is_dir():
                check_output(output_bag)  # a folder is checked by write_diagnostics
            output_bag_target(log, output_bag)  # never the input, before the run
        opened = open_replay(log, knowledge, topics=overrides, rate=rate, method=method)
    except SfxehError as error:
        report_error(error)
        sys.exit(exit_code_for(error))
    failure: SfxehError | None = None
    interrupted: KeyboardInterrupt | None = None
    try:
        for data in opened.cycles():
            if as_json:
                click.echo(json_text(data))
                sys.stdout.flush()
            else:
                line = cycle_line(data, opened.records[0].get("stamp", 0.0))
                if line:
                    click.echo(printable(line))
    except SfxehError as error:  # the log turned out truncated or corrupt part way
        failure = error
    except KeyboardInterrupt as interruption:
        interrupted = interruption
    for problem in opened.problems:
        click.echo(printable(f"warning: {problem}"), err=True)
    try:
        if plot is not None and opened.records and interrupted is None:
            emit(plot, opened.timeline(expected))
        if output_bag is not None and failure is None and interrupted is None:
            opened.write_bag(output_bag)
    except SfxehError as error:
        failure = failure or error
    except KeyboardInterrupt as interruption:  # while writing: nothing half-written is left
        interrupted = interruption
        click.echo("interrupted while writing the outputs: nothing was left half-written",
                   err=True)
    for gap in opened.process.gaps:
        click.echo(printable(f"note: {gap} (cycles are bounded by the log's real span)"),
                   err=True)
    scored = score_truth(opened.records, expected)
    summary = opened.summary
    if as_json:
        body = summary.to_json()
        if scored is not None:
            body["truth"] = scored.to_json()
        click.echo(json_text({"summary": body}))
    else:
        for line in summary.lines() + (scored.lines() if scored is not None else []):
            click.echo(printable(line))
    if failure is not None:
        report_error(failure)
        sys.exit(exit_code_for(failure))
    if interrupted is not None:
        sys.exit(interrupted_code(interrupted))

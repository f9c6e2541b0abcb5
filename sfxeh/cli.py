"""The ``sfxeh`` command line: the only place that prints, parses arguments or picks exit codes.

Exit codes: 0 everything ran (and matched, with ``--check``); 1 a scenario's ``expect:`` did not
match, or an internal error; 2 invalid input (a scenario, beliefs, world data or a knowledge base),
with ``file:line`` and what is wrong.  A batch exits with the worst and counts both apart.
"""

from __future__ import annotations

import json
import logging
import os
import sys
from pathlib import Path
from typing import Any, Iterable

import click

from . import __version__
from .common.errors import InputError, KnowledgeError, PathError, Problem, ScenarioError, SfxehError
from .common.files import is_directory
from .common.resources import scenarios_root

EXIT_OK, EXIT_MISMATCH, EXIT_INPUT = 0, 1, 2
DEMO_SCENARIO = "01_dim_lights.yaml"


def exit_code_for(error: BaseException) -> int:
    """The one mapping from our exceptions to exit statuses."""
    if isinstance(error, SfxehError):
        return error.exit_code
    return EXIT_MISMATCH


#: Characters of a message that quote an input, at most (the rest is cut, with the count).
MESSAGE_LIMIT = 1000


def _printable(text: object, limit: int = MESSAGE_LIMIT) -> str:
    """``text`` safe for a terminal: at most ``limit`` characters, and control, format (bidi)
    and lone-surrogate characters (which a hostile file can put into a value we quote, or a file
    name we print) escaped as ``\\xNN`` / ``\\uNNNN``, so no input can move the cursor,
    recolour or reorder the text, or make printing fail."""
    text = str(text)
    if len(text) > limit:
        text = f"{text[:limit]}...[{len(text):,} characters]"
    if text.isprintable():
        return text
    out = []
    for char in text:
        if char.isprintable() or char == " ":
            out.append(char)
        else:
            code = ord(char)
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000
                       else f"\\U{code:08x}")
    return "".join(out)


def _account(text: str, limit: int = 20 * MESSAGE_LIMIT) -> str:
    """Text made of input (an account quotes scenario names and what sensor modules said, a plan
    a knowledge base's ids and labels), line by line printable."""
    return "\n".join(_printable(line, limit) for line in text.split("\n"))


def _problems_of(error: SfxehError) -> list[Problem]:
    if isinstance(error, (KnowledgeError, ScenarioError)):
        return [p for p in error.problems if p.severity == "error"]
    return []


def _report_error(error: SfxehError) -> None:
    problems = _problems_of(error)
    if problems:
        for problem in problems:
            click.echo(_printable(f"error: {problem.location()}: {problem.message}"), err=True)
    else:
        click.echo(_printable(f"error: {error}"), err=True)


def _json_text(data: Any, indent: int | None = None) -> str:
    """The one way JSON leaves sfxeh: strict (no NaN or Infinity, which strict parsers refuse).

    Non-finite numbers (from sensor modules' evidence and features or knowledge-base values)
    become null, each with a note in ``notes`` (on stderr when the output is not an object).
    """
    from .common.jsonsafe import finite

    clean, notes = finite(data)
    if notes and isinstance(clean, dict):
        clean["notes"] = list(clean.get("notes") or []) + notes
    else:
        for note in notes:
            click.echo(_printable(f"note: {note}"), err=True)
    return json.dumps(clean, allow_nan=False, indent=indent)


def _survive_any_string() -> None:
    """Text output never fails on a string the terminal's encoding cannot carry: a lone
    surrogate from a scenario's ``"\\ud800"``, a file name that is not UTF-8 (Python decodes it
    with surrogates) print as ``\\ud800`` escapes, as in the JSON output, not a traceback."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            try:
                reconfigure(errors="backslashreplace")
            except (ValueError, OSError):  # pragma: no cover - a closed or foreign stream
                pass


def _configure_logging(verbose: int) -> None:
    level = logging.WARNING - 10 * min(verbose, 2)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger("sfxeh")
    root.handlers[:] = [handler]
    root.setLevel(level)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="sfxeh")
@click.option("-v", "--verbose", count=True, help="More log output on stderr (-vv for debug).")
@click.option("--isolation", type=click.Choice(["thread", "process"]), envvar="SFXEH_ISOLATION",
              help="Where sensor-module functions run: on a thread of this process (default; "
                   "the fastest), or in a worker process that is killed when a test overruns "
                   "its budget, so no module can hang, crash or write into the handler "
                   "(environment: SFXEH_ISOLATION).")
def main(verbose: int, isolation: str | None) -> None:
    """SFX-EH: exception handling for sensor fusion (Chavez & Murphy).

    \b
    Examples:
      sfxeh demo                         the paper's dim-lights demonstration
      sfxeh run scenarios/               run every scenario in a folder
      sfxeh run --json --check s.yaml    JSON result, checked against expect:
      sfxeh check knowledge/hallway_door validate a knowledge base
    """
    _survive_any_string()
    _configure_logging(verbose)
    from .sensing import set_isolation

    set_isolation(isolation)


def _scenario_files(paths: Iterable[str]) -> list[Path]:
    """The files each path names: itself, or a folder's scenarios (README, "Scenario files")."""
    from .io.scenario import is_knowledge_folder, scenario_files

    files: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if not is_directory(path):
            files.append(path)
        elif is_knowledge_folder(path):
            raise InputError(f"{path} is a knowledge base, not a folder of scenarios: give its "
                             "scenarios (sfxeh check validates a knowledge base)")
        else:
            files.extend(scenario_files(path))
    return files


_method_option = click.option(
    "--method", type=click.Choice(["paper", "sfxeh"]), default=None,
    help="paper: the paper's SFX-EH exactly (stop at the first confirmed environmental change, "
         "each recovery case's first scheme as written, no learning); sfxeh: with sfxeh's "
         "extensions.  Overrides the scenario's and the knowledge base's method.")


def _style_option(more: str = "  --json ignores it.") -> Any:
    return click.option(
        "--style", type=click.Choice(["sfxeh", "paper"]), default="sfxeh", show_default=True,
        help="sfxeh: the account in the paper's order; paper: the transcript of the paper's "
             "simulator (the words and layout of Figures 5-6)." + more)


def _run_one(path: Path, handlers: dict[Any, Any], cases: Any = None, method: str | None = None
             ) -> tuple[dict[str, Any] | None, Any, SfxehError | None]:
    from .handling.handler import ExceptionHandler
    from .handling.record import beliefs_json
    from .io.scenario import load_scenario

    try:
        scenario = load_scenario(path, method)
    except SfxehError as error:
        return None, None, error
    kb = scenario.kb
    key = (kb.root, kb.method, kb.termination, kb.choose)
    handler = handlers.get(key)
    if handler is None:
        handler = handlers[key] = ExceptionHandler(scenario.kb, cases)
    result = scenario.run(handler)
    data = result.to_json(str(path))
    data["name"] = scenario.name
    data["beliefs"] = beliefs_json(scenario.beliefs_json())
    return data, scenario, None


@main.command()
@click.argument("paths", nargs=-1, required=True, type=click.Path())
@click.option("--json", "as_json", is_flag=True, help="One JSON object per scenario, one per line.")
@click.option("--check", is_flag=True, help="Compare each result with the scenario's expect: block.")
@click.option("--learn", is_flag=True,
              help="Recall and record past recoveries in the case library (off by default, so "
                   "runs are reproducible).")
@click.option("--library", type=click.Path(),
              help="Case library file for --learn (default: the user's data directory).  A "
                   "symbolic link is followed; a folder, FIFO or device is refused, and no "
                   "folder is created for a new file.")
@_method_option
@_style_option()
def run(paths: tuple[str, ...], as_json: bool, check: bool, learn: bool,
        library: str | None, method: str | None, style: str) -> None:
    """Run scenario files, or every *.yaml scenario in the given folders.

    A folder's subfolders are searched too, except knowledge-base folders (holding strategy.yaml
    or sensors.yaml), folders named data and hidden ones.  --check compares each result with
    the scenario's expect: block (lists in order, or as {set: [...]} or {contains: [...]} say)
    and prints each mismatch with expected and actual side by side on stderr.  A batch ends
    with how many scenarios ran, were invalid input (exit 2) and did not match (exit 1).

    A scenario runs code: the sensor modules (sensors/*.py) of the knowledge base it names, with
    your rights.  Run scenarios and knowledge bases only from sources you trust (README,
    "Security").

    \b
    Examples:
      sfxeh run scenarios/01_dim_lights.yaml
      sfxeh run --check scenarios/
      sfxeh run --json scenarios/ | jq .status
      sfxeh run --style paper scenarios/04_missing_data.yaml
    """
    from .render.account import render
    from .io.expectation import compare, side_by_side

    if learn and method == "paper":
        click.echo("error: --learn does not combine with --method paper: learning from past "
                   "recoveries is sfxeh's extension, the paper's method does not learn", err=True)
        sys.exit(EXIT_INPUT)
    try:
        files = _scenario_files(paths)
    except InputError as error:
        _report_error(error)
        sys.exit(EXIT_INPUT)
    if not files:
        click.echo(_printable("error: no scenario files found in " + ", ".join(paths)), err=True)
        sys.exit(EXIT_INPUT)
    handlers: dict[Any, Any] = {}
    cases = None
    if learn or library:
        try:
            cases = _open_library(library)
        except PathError as error:  # a mistyped path: nothing runs, nothing is created
            _report_error(error)
            sys.exit(EXIT_INPUT)
        except SfxehError as error:
            click.echo(_printable(f"warning: {error}; running without memory"), err=True)
    worst = EXIT_OK
    summary: list[tuple[str, str, str]] = []
    batch = len(files) > 1
    for number, path in enumerate(files, 1):
        if batch and not as_json:
            click.echo(_printable(f"[{number}/{len(files)}] {path}"), err=True)
        data, scenario, error = _run_one(path, handlers, cases, method)
        if error is not None:
            _report_error(error)
            code = exit_code_for(error)
            worst = max(worst, code)
            summary.append((str(path), "invalid input" if code == EXIT_INPUT else "error", ""))
            continue
        assert data is not None
        verdict = ""
        if check:
            expected = scenario.expect
            if expected is None:
                verdict = "no expect"
            else:
                diffs = compare(expected, data)
                verdict = "ok" if not diffs else "MISMATCH"
                if diffs:
                    worst = max(worst, EXIT_MISMATCH)
                    click.echo(_printable(f"mismatch: {path}:"), err=True)
                    for diff in diffs:
                        click.echo(_printable(f"  - {diff}"), err=True)
                    for line in side_by_side(expected, data):
                        click.echo(_printable(f"  {line}"), err=True)
        if as_json:
            click.echo(_json_text(data))
        else:
            click.echo(_account(render(data, scenario.kb, style)))
            if verdict == "ok":
                click.echo("Check: the result matches expect:")
            click.echo("")
        summary.append((str(path), data["status"], verdict))
    if batch and not as_json:
        width = max(len(p) for p, _, _ in summary)
        click.echo(f"{'scenario'.ljust(width)}  {'status':16} {'check' if check else ''}")
        for path_text, status, verdict in summary:
            click.echo(_printable(f"{path_text.ljust(width)}  {status:16} {verdict}"))
    if batch:
        for line in _batch_counts(summary, check, worst):
            click.echo(line, err=as_json)
    sys.exit(worst)


def _batch_counts(summary: list[tuple[str, str, str]], check: bool, code: int) -> list[str]:
    """How many scenarios of a batch were invalid and how many did not match, never one for the
    other: the exit status is the worst (2 over 1), and the line says what else happened."""
    def count(n: int, what: str) -> str:
        return f"{n} {what}"

    invalid = sum(status == "invalid input" for _, status, _ in summary)
    failed = sum(status == "error" for _, status, _ in summary)
    verdicts = [verdict for _, status, verdict in summary if status not in ("invalid input", "error")]
    parts = [count(len(verdicts), "ran"), count(invalid, "invalid input")]
    if failed:
        parts.append(count(failed, "failed"))
    mismatched = verdicts.count("MISMATCH")
    if check:
        parts += [count(verdicts.count("ok"), "matched expect:"), count(mismatched, "mismatched"),
                  count(verdicts.count("no expect"), "without expect:")]
    lines = [f"{len(summary)} scenario{'s' if len(summary) != 1 else ''}: {', '.join(parts)}"]
    if code == EXIT_INPUT and mismatched:
        lines.append(f"exit status 2 for the invalid input; {mismatched} scenario"
                     f"{' also does' if mismatched == 1 else 's also do'} not match "
                     "its expect: (exit status 1 on its own)")
    return lines


@main.command()
@click.option("--json", "as_json", is_flag=True, help="The JSON result instead of the account.")
@click.option("--method", type=click.Choice(["paper", "sfxeh"]), default="paper",
              show_default=True,
              help="paper: the paper's SFX-EH exactly, followed by a few lines on what sfxeh's "
                   "method does differently; sfxeh: sfxeh's method, whole.")
@_style_option()
def demo(as_json: bool, method: str, style: str) -> None:
    """The paper's demonstration (section 4.2, Figures 5-6) on the shipped hallway_door base.

    The beliefs of Figure 5a: high conflict between the b&w camera and the other two sensors in
    dim light.  Under the paper's method (the default) the ordered list holds the light-intensity
    challenge and the three sensor diagnostics; the challenge confirms an environmental change
    on the b&w camera (0x2), testing terminates, the b&w body is pruned and fusion resumes with
    support 1.00 (Figure 6b).

    \b
    Examples:
      sfxeh demo                   the paper's method, then what sfxeh does differently
      sfxeh demo --method sfxeh    sfxeh's own method, whole
      sfxeh demo --style paper     as the paper's simulator printed it (Figures 5-6)
      sfxeh demo --json            the JSON result (the same keys as sfxeh run --json)
    """
    from .render.account import render, render_differences

    path = scenarios_root() / DEMO_SCENARIO
    data, scenario, error = _run_one(path, {}, method=method)
    if error is not None:
        _report_error(error)
        sys.exit(exit_code_for(error))
    assert data is not None
    if as_json:
        click.echo(_json_text(data))
        return
    click.echo(_account(render(data, scenario.kb, style)))
    if method == "paper":
        other, _, error = _run_one(path, {}, method="sfxeh")
        if error is None and other is not None:
            click.echo("")
            click.echo(_account(render_differences(data, other)))


@main.command()
@click.argument("knowledge", type=click.Path())
@click.option("--json", "as_json", is_flag=True,
              help="One JSON object: knowledge, valid, errors, warnings, problems (and "
                   "scenarios, the number checked, with --scenarios).")
@click.option("--scenarios", "folder", type=click.Path(),
              help="Also check the scenarios in this folder that name KNOWLEDGE: errors where a "
                   "scenario is invalid, warnings where its world lacks data a test will read.")
def check(knowledge: str, as_json: bool, folder: str | None) -> None:
    """Validate a knowledge base without calling any sensor-module function.

    KNOWLEDGE is a folder or the name of a knowledge base shipped with sfxeh.  Its sensor modules
    (sensors/*.py) are imported, which runs their top-level code, to check that each
    module:function reference names a function taking one argument: read a sensors/ folder you
    did not write before checking it (README, "Security").  Every problem is
    reported, not only the first, each as "error: FILE:LINE: message" or
    "warning: FILE:LINE: message", then a one-line summary, all on stdout.
    Exit 2 on any error; warnings alone exit 0.

    With --scenarios DIR, every *.yaml scenario under DIR that names KNOWLEDGE is loaded as
    sfxeh run loads it (its extractors are not run) and its world compared with what the
    handling will read: the data of the plan's sensors, of the sensors a challenge uses
    actively and of the backups.  Other YAML files are left alone.

    \b
    Examples:
      sfxeh check knowledge/hallway_door
      sfxeh check hallway_door          (a knowledge base shipped with sfxeh)
      sfxeh check --json my_robot/      (for scripts and editors)
      sfxeh check my_robot/ --scenarios my_robot_scenarios/
    """
    from .knowledge import check_knowledge, resolve_knowledge_path
    from .running.faults import check_faults, faults_path
    from .knowledge.model import FAULTS_FILE
    from .common.resources import knowledge_root

    def count(n: int, word: str) -> str:
        return f"{n} {word}{'' if n == 1 else 's'}"

    path = resolve_knowledge_path(knowledge)
    kb, problems = check_knowledge(path)
    if not is_directory(path):  # say what else KNOWLEDGE could have been
        shipped = knowledge_root()
        names = sorted(p.name for p in shipped.iterdir() if p.is_dir()) if shipped.is_dir() else []
        hint = f" (give a folder, or the name of a shipped knowledge base: {', '.join(names)})"
        problems = [Problem(p.file, p.line, p.message + hint, p.severity) for p in problems]
    faults_errors = 0
    if kb is not None and os.path.lexists(faults_path(kb)):  # optional: the fault model
        _, found = check_faults(kb)
        faults_errors = sum(p.severity == "error" for p in found)
        problems = list(problems) + found
    checked = None
    if folder is not None:
        if not is_directory(Path(folder)):
            click.echo(_printable(f"error: --scenarios {folder}: not a folder"), err=True)
            sys.exit(EXIT_INPUT)
        if kb is not None:
            from .io.coverage import check_scenarios

            found, checked = check_scenarios(kb, _scenario_files([folder]))
            problems = list(problems) + found
            if not checked:
                problems.append(Problem(folder, None, f"no scenario in this folder names "
                                        f"knowledge base {kb.name}", "warning"))
    errors = sum(p.severity == "error" for p in problems)
    warnings = len(problems) - errors
    valid = kb is not None and errors == 0
    if as_json:
        click.echo(_json_text({
            "knowledge": str(path), "valid": valid, "errors": errors, "warnings": warnings,
            "problems": [{"file": p.file, "line": p.line, "severity": p.severity,
                          "message": _printable(p.message)} for p in problems],
            **({"scenarios": checked} if checked is not None else {}),
        }))
    else:
        for problem in problems:
            click.echo(_printable(f"{problem.severity}: {problem.location()}: {problem.message}"))
        scenarios = f", {count(checked, 'scenario')}" if checked is not None else ""
        scenario_errors = errors - faults_errors
        invalid = "".join(f"{count(n, 'error')} in {where}, " for n, where in (
            (faults_errors, FAULTS_FILE), (scenario_errors, "scenarios")) if n)
        if kb is not None:  # valid itself: any error is a scenario's
            click.echo(_printable(f"{path}: valid: {count(len(kb.sensors), 'sensor')}, "
                                  f"{count(len(kb.preconditions), 'pre-condition')}, "
                                  f"{count(len(kb.strategy.entries), 'plan')}, "
                                  f"{count(len(kb.cases), 'recovery case')}{scenarios}; "
                                  f"{invalid}{count(warnings, 'warning')}"))
        else:
            click.echo(_printable(f"{path}: invalid: {count(errors, 'error')}, "
                                  f"{count(warnings, 'warning')}"))
    sys.exit(EXIT_OK if valid else EXIT_INPUT)


@main.command("plan")
@click.argument("knowledge", type=click.Path())
@click.option("--plan", "plan_id", metavar="ID", help="Only this plan of the sensing strategy.")
@click.option("--format", "fmt", type=click.Choice(["text", "dot", "svg", "png"]), default="text",
              show_default=True, help="Text tree, Graphviz DOT, or a drawing (SVG, PNG).")
@click.option("-o", "--output", type=click.Path(), metavar="FILE",
              help="Write to FILE (atomically) instead of stdout; - is stdout.  A symbolic "
                   "link is followed (its target is replaced); a folder, FIFO or device is "
                   "refused.  png needs FILE, or - with stdout redirected.")
@click.option("--scenario", type=click.Path(), metavar="FILE",
              help="Run the scenario and show its plan before and after repair.")
def plan_command(knowledge: str, plan_id: str | None, fmt: str, output: str | None,
                 scenario: str | None) -> None:
    """Show the sensing strategy of a knowledge base, or what a repair did to a plan.

    The text tree lists each plan with its activation conditions (sensor bitmask and
    environmental pre-conditions), thresholds and DAG (percept, descriptions, sensors).  SVG and
    PNG are one drawing, made with matplotlib (no Graphviz needed, the same bytes on every run);
    pipe --format dot into `dot` for Graphviz's layout.  With
    --scenario the plan before handling stands beside the plan after it: pruned bodies of
    evidence red and crossed out, added ones green.

    The knowledge base's sensor modules are imported (their top-level code runs); with
    --scenario the scenario is handled, so its sensor-module functions run too.

    \b
    Examples:
      sfxeh plan hallway_door                      the strategy as text trees
      sfxeh plan hallway_door --plan door_vision   one plan
      sfxeh plan hallway_door --format dot | dot -Tpdf -o plans.pdf
      sfxeh plan hallway_door --format svg -o plans.svg
      sfxeh plan hallway_door --scenario scenarios/01_dim_lights.yaml
      sfxeh plan hallway_door --scenario scenarios/08_new_plan.yaml --format png -o repair.png
    """
    from .render.picture import open_knowledge, render, scenario_picture, strategy_picture

    try:
        if fmt == "png" and (output is None or output == "-" and sys.stdout.isatty()):
            raise InputError("--format png writes a binary image: give --output FILE (or "
                             "--output - with stdout redirected to a file or a pipe)")
        if plan_id is not None and scenario is not None:
            raise InputError("--plan and --scenario do not combine: the scenario names the plan "
                             "it runs")
        _check_output(output)
        kb = open_knowledge(knowledge)
        picture = (scenario_picture(scenario, kb) if scenario is not None
                   else strategy_picture(kb, plan_id))
        _emit(output, render(picture, fmt))
    except SfxehError as error:
        _report_error(error)
        sys.exit(exit_code_for(error))


@main.command()
@click.option("--knowledge", metavar="KB", help="A shipped knowledge base by name, or a folder.")
@click.option("--plan", "plan_id", metavar="ID", help="Start from this plan of the strategy.")
@click.option("--scenario", type=click.Path(dir_okay=False),
              help="Start from this scenario's knowledge base, plan, world and beliefs.")
@_method_option
@_style_option("  The style command switches it in the shell.")
def shell(knowledge: str | None, plan_id: str | None, scenario: str | None,
          method: str | None, style: str) -> None:
    """The paper's interactive simulator: type each body of evidence's belief, watch SFX-EH.

    Starts on the hallway_door knowledge base and the world of the paper's demonstration, so the
    Figure 5 beliefs (1 0 0, 0 1 0, 1 0 0) reproduce Figures 5-6.  At the sfxeh> prompt, help
    lists the commands (beliefs, run, image, ranges, selftest, plan, ehks, trace, style, undo,
    save).

    With stdin not a terminal, the answers are read one per line and no prompts are printed
    (--style paper writes each belief's prompt and the belief, as Figure 5a shows them):
    stdout carries only the results, rejected lines are reported on stderr, and the exit status
    is 2 if any line was rejected.

    \b
    Examples:
      sfxeh shell
      printf '1 0 0\\n0 1 0\\n1 0 0\\nsave s.yaml\\n' | sfxeh shell
      sfxeh shell --scenario scenarios/04_missing_data.yaml
      sfxeh shell --style paper     the prompts and transcript of the paper's simulator
    """
    from .shell import Session, Shell, open_console

    try:
        session = Session.open(knowledge=knowledge, plan_id=plan_id, scenario=scenario,
                               method=method, style=style)
    except SfxehError as error:
        _report_error(error)
        sys.exit(exit_code_for(error))
    stdin = sys.stdin
    console = open_console(stdin.isatty(), stdin, click.echo, lambda text: click.echo(text, err=True))
    sys.exit(Shell(session, console).loop())


def _topic_overrides(values: Iterable[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for value in values:
        sensor, sep, topic = value.partition("=")
        if not sep or not sensor.strip() or not topic.strip():
            raise InputError(f"--topic {value!r}: give SENSOR=/topic (several Range topics of a "
                             "ring: SENSOR=/a,/b,...)")
        out[sensor.strip()] = topic.strip()
    return out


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
@_method_option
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
    from .knowledge import load_knowledge, resolve_knowledge_path
    from .io.cyclerecord import Summary, cycle_line
    from .io.scenario import load_replay_scenario

    try:
        overrides = _topic_overrides(topics)
        if truth is not None:
            from .io.groundtruth import load_truth

            expected = load_truth(truth)
        _check_output(plot)
        if output_bag is not None and not Path(output_bag).is_dir():
            _check_output(output_bag)  # a folder is checked by write_diagnostics
        plan = None
        scenario_topics: dict[str, Any] = {}
        if Path(knowledge).suffix in (".yaml", ".yml"):
            scenario = load_replay_scenario(knowledge, method)
            kb, plan, scenario_topics = scenario.kb, scenario.plan, dict(scenario.topics)
            rate = rate if rate is not None else scenario.rate
            method = None  # applied by the scenario's loader, over the scenario's own
        else:
            kb = load_knowledge(resolve_knowledge_path(knowledge))
        try:
            from .io import rosbag
            from .running.process import PerceptualProcess
        except ImportError as exc:  # pragma: no cover - a broken install
            raise SfxehError(f"replay cannot start: {exc} (reinstall sfxeh: pip install sfxeh)")

        mapping = rosbag.topic_map(kb, overrides, scenario_topics)
        source = rosbag.BagSource(log, kb, mapping, required={*overrides, *scenario_topics})
        process = PerceptualProcess(kb, plan, rate=rate, method=method)
    except SfxehError as error:
        _report_error(error)
        sys.exit(exit_code_for(error))
    summary = Summary()
    records: list[dict[str, Any]] = []
    failure: SfxehError | None = None
    interrupted = False
    try:
        for record in process.run(source):
            data = summary.add(record)
            records.append(data)
            if as_json:
                click.echo(_json_text(data))
                sys.stdout.flush()
            else:
                line = cycle_line(data, records[0].get("stamp", 0.0))
                if line:
                    click.echo(_printable(line))
    except SfxehError as error:  # the log turned out truncated or corrupt part way
        failure = error
    except KeyboardInterrupt:
        interrupted = True
    summary.skipped = len(source.problems)
    for problem in source.problems:
        click.echo(_printable(f"warning: {problem}"), err=True)
    sensors = [s for s in kb.sensors if s in mapping]
    try:
        if plot is not None and records:
            from .render.timeline import draw

            _emit(plot, draw(records, sensors, f"{kb.percept_label}: {Path(log).name}"))
        if output_bag is not None and failure is None and not interrupted:
            rosbag.write_diagnostics(log, output_bag, records, sensors=sensors,
                                     percept=kb.percept_label, problems=source.problems)
    except SfxehError as error:
        failure = failure or error
    scored = None
    if truth is not None and records:
        from .io.groundtruth import score

        scored = score(records, expected)
    if as_json:
        body = summary.to_json()
        if scored is not None:
            body["truth"] = scored.to_json()
        click.echo(_json_text({"summary": body}))
    else:
        for line in summary.lines() + (scored.lines() if scored is not None else []):
            click.echo(_printable(line))
    if failure is not None:
        _report_error(failure)
        sys.exit(exit_code_for(failure))
    if interrupted:
        sys.exit(130)


class _Progress:
    """The campaign's progress bar on stderr: cases done, rate and ETA, redrawn in place at
    most ten times a second."""

    def __init__(self) -> None:
        import time

        self._clock = time.monotonic
        self._start = self._clock()
        self._first: int | None = None
        self._drawn = 0.0

    def __call__(self, done: int, total: int) -> None:
        now = self._clock()
        if self._first is None:
            self._first, self._start = done, now
        if now - self._drawn < 0.1 and done < total:
            return
        self._drawn = now
        width = 30
        filled = int(width * done / total) if total else width
        rate = (done - self._first) / (now - self._start) if now > self._start else 0.0
        left = (total - done) / rate if rate > 0 else None
        eta = f"{int(left // 60)}:{int(left % 60):02d}" if left is not None else "-:--"
        click.echo(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} cases "
                   f"{rate:.1f}/s ETA {eta} ", nl=False, err=True)

    def close(self) -> None:
        if self._first is not None:
            click.echo("", err=True)


@main.command("campaign")
@click.argument("knowledge", metavar="KB")
@click.option("--faults", type=click.Path(), metavar="FILE",
              help="The fault model (default: the knowledge base's faults.yaml).")
@click.option("--cases", type=click.IntRange(min=1), default=1000, show_default=True,
              help="Cases to draw: case i is reproducible from (seed, i) alone.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--max-faults", type=click.IntRange(min=0), default=None, metavar="K",
              help="Most simultaneous faults in a case (default: the fault model's).")
@click.option("--method", type=click.Choice(["paper", "sfxeh", "both"]), default="both",
              show_default=True, help="Which method handles the cases; both: each case by "
                                      "each, side by side in the report.")
@click.option("--workers", type=click.IntRange(min=1), default=None, metavar="N",
              help="Local worker processes (default: one per core); 1 runs the cases in this "
                   "process.")
@click.option("--scheduler", metavar="ADDRESS",
              help="Run on an existing Dask distributed cluster (tcp://HOST:PORT); needs "
                   "pip install 'sfxeh[cluster]', and the knowledge base at the same path "
                   "on every worker (a shipped one is).")
@click.option("--batch-size", type=click.IntRange(min=1), default=None, metavar="N",
              help="Cases per batch and results file (default: about 1/64 of the cases, at "
                   "most 200).")
@click.option("--retries", type=click.IntRange(min=0), default=2, show_default=True,
              help="Retries of a batch whose worker process died while running it.")
@click.option("--overrun-retries", type=click.IntRange(min=0), default=2, show_default=True,
              metavar="N",
              help="Runs more of a case in which a time budget ran out (an injector, extractor "
                   "or test, or the handling deadline), before it is counted as overrun.")
@click.option("--out", type=click.Path(), default=None, metavar="DIR",
              help="Where the report and the batch files go (default: campaign-KB).")
@click.option("--resume", is_flag=True,
              help="Continue the interrupted campaign in --out (same parameters), keeping "
                   "every batch done.")
@click.option("--sweep", metavar="KEY=V1,V2,...",
              help="Also run the campaign with a knowledge-base number set to each value, e.g. "
                   "preconditions.light_intensity.expected.bw_camera.min=90,110,130 (a dotted "
                   "path from a top-level key of a knowledge-base file; list items by id).")
@click.option("--quiet", is_flag=True, help="No progress bar (it is off anyway when stderr "
                                            "is not a terminal).")
def campaign_command(knowledge: str, faults: str | None, cases: int, seed: int,
                     max_faults: int | None, method: str, workers: int | None,
                     scheduler: str | None, batch_size: int | None, retries: int,
                     overrun_retries: int, out: str | None, resume: bool, sweep: str | None, quiet: bool) -> None:
    """Measure how well a knowledge base diagnoses: a fault-injection campaign.

    Draws CASES cases from the knowledge base's fault model (base worlds, zero, one or more
    simultaneous faults and their parameters), injects them into the world data, computes the
    beliefs with the feature extractors, runs SFX fusion and, on a failure, the exception
    handler, and compares the classified causes with the injected ones.  Writes report.json,
    report.md, confusion.png and accuracy.png (and sweep.png) to --out and prints the
    summary.  Results are written batch by batch: after Ctrl-C or a crash, the same command
    with --resume goes on where it stopped.  A case in which a time budget ran out (budgets are
    wall-clock time) is run again, up to --overrun-retries times; the report counts the cases
    that ran out of time every time.  Exit 0 when every case ran; 1 when a batch was
    given up (its worker died every time) or the campaign could not go on; 2 for invalid input.

    \b
    Examples:
      sfxeh campaign hallway_door --cases 1000
      sfxeh campaign hallway_door --cases 200 --method paper --workers 1 --out small
      sfxeh campaign hallway_door --scheduler tcp://10.0.0.5:8786 --cases 1000000
      sfxeh campaign hallway_door --resume --cases 1000000 --out campaign-hallway_door
    """
    from .render import scorecard
    from .running.campaign import execute, spec_for

    methods = ("paper", "sfxeh") if method == "both" else (method,)
    progress = None
    folder = Path(out or f"campaign-{Path(knowledge).name}")
    try:
        if workers is not None and scheduler is not None:
            raise InputError("--workers and --scheduler do not combine: --workers runs on "
                             "this machine's processes, --scheduler on a Dask cluster")
        spec = spec_for(knowledge, faults, seed=seed, cases=cases, max_faults=max_faults,
                        methods=methods, batch_size=batch_size, sweep=sweep)
        executor = "dask" if scheduler else "serial" if workers == 1 else "processes"
        if not quiet and sys.stderr.isatty():
            progress = _Progress()
        outcome = execute(spec, folder, executor=executor, workers=workers or 0,
                          scheduler=scheduler, retries=retries, resume=resume,
                          progress=progress, overrun_retries=overrun_retries)
    except KeyboardInterrupt:
        if progress is not None:
            progress.close()
        click.echo(_printable(f"interrupted: the batches done are kept in {folder}; continue "
                              "with the same command and --resume"), err=True)
        sys.exit(130)
    except SfxehError as error:
        if progress is not None:
            progress.close()
        _report_error(error)
        sys.exit(exit_code_for(error))
    if progress is not None:
        progress.close()
    report = outcome.report
    click.echo(_printable(f"{Path(spec.knowledge).name}: {spec.cases} cases, seed {spec.seed}, "
                          f"{', '.join(spec.methods)}; report in {folder}/report.md"
                          + (f" ({outcome.reused} cases resumed from disk)"
                             if outcome.reused else "")))
    for line in scorecard.summary_lines(report):
        click.echo(_printable(line))
    if outcome.given_up:
        click.echo(_printable(f"error: batches {', '.join(map(str, outcome.given_up))} were "
                              f"given up after {retries} retries (their worker process died "
                              "each time); the report is incomplete; --resume tries them "
                              "again"), err=True)
        sys.exit(EXIT_MISMATCH)


@main.command("new")
@click.argument("knowledge", metavar="KB_DIR", type=click.Path())
@click.option("--from", "source", metavar="NAME",
              help="Copy this shipped knowledge base (hallway_door) and its first scenario, with "
                   "the data that scenario reads.")
@click.option("--empty", is_flag=True,
              help="The minimal valid skeleton: one description, one sensor, one plan; no "
                   "sensor module.")
def new_command(knowledge: str, source: str | None, empty: bool) -> None:
    """Start a knowledge base: a commented skeleton that sfxeh check accepts.

    Writes KB_DIR with the six YAML files and a sensors/ module whose challenge, diagnostic and
    feature extractor are stubs (@not_written_yet: each ends in an error outcome until it is
    written; sfxeh check warns at each), and a folder KB_DIR_scenarios beside it with a first
    scenario.  Nothing is overwritten: KB_DIR and KB_DIR_scenarios must not exist (exit 2).
    The folder name is also the percept's id.  --from copies a shipped knowledge base instead
    (the project's sensor modules it names are found from every knowledge base, so they are
    not copied); --empty writes the minimal skeleton.

    \b
    Examples:
      sfxeh new my_robot                    then: sfxeh check my_robot
      sfxeh new my_door --from hallway_door
      sfxeh new bare --empty
    """
    from .knowledge.skeleton import EMPTY, SKELETON, create

    try:
        if source is not None and empty:
            raise InputError("--from and --empty do not combine: give one (or neither, for "
                             "the commented skeleton)")
        written = create(knowledge, source or (EMPTY if empty else SKELETON))
    except SfxehError as error:
        _report_error(error)
        sys.exit(exit_code_for(error))
    click.echo(_printable(f"wrote {written.knowledge} and {written.scenarios} "
                          f"({len(written.files)} files)"))
    click.echo(_printable(f"next: sfxeh check {written.knowledge}"))


def _pairs(option: str, values: Iterable[str]) -> list[tuple[str, str]]:
    """``SENSOR=VALUE`` arguments of ``option`` as pairs; InputError naming the one that is not."""
    pairs = []
    for value in values:
        sensor, sep, rest = value.partition("=")
        if not sep or not sensor or not rest:
            raise InputError(f"{option} {value!r}: give SENSOR=VALUE (for example "
                             f"{option} bw_camera={'pass' if option == '--selftest' else 'FILE'})")
        pairs.append((sensor, rest))
    return pairs


def _try_world(kb: Any, images: tuple[str, ...], ranges: tuple[str, ...],
               selftest: tuple[str, ...], scenario: str | None) -> Any:
    """The world of ``sfxeh try``: a scenario's, with the files and outcomes given on top."""
    from .io.scenario import load_scenario, world_from_files
    from .fusion.world import World

    world = World()
    if scenario is not None:
        loaded = load_scenario(scenario, extract=False)  # only its world is used
        if loaded.kb.root != kb.root:
            raise InputError(f"--scenario {scenario}: its knowledge base is {loaded.kb.root}, "
                             f"not {kb.root}")
        world = loaded.world
    frames: dict[str, list[Path]] = {}
    for sensor, file in _pairs("--image", images):
        frames.setdefault(sensor, []).append(Path(file))
    scans = dict((s, Path(f)) for s, f in _pairs("--ranges", ranges))
    tests = dict(_pairs("--selftest", selftest))
    labels = {f"images.{s}": f"--image {s}={','.join(map(str, f))}" for s, f in frames.items()}
    labels.update({f"ranges.{s}": f"--ranges {s}={f}" for s, f in scans.items()})
    labels.update({f"selftest.{s}": f"--selftest {s}={v}" for s, v in tests.items()})
    return world_from_files(kb, frames, scans, tests, world, labels)


def _trial_text(reference: str, outcome: Any, isolation: str) -> str:
    """One trial in words: where the knowledge base names the function, its query, its result."""
    from .common.located import plain
    from .running.trial import data_words

    trial = outcome.trial
    query = trial.query
    lines = [f"{reference}: {trial.where}",
             f"  query: sensors {', '.join(query.sensors)}; uses "
             f"{', '.join(query.uses) or 'none'}",
             f"    params: {_json_text(plain(query.params))}"]
    lines += [f"    {line}" for line in data_words(query) or ["no world data"]]
    lines.append(f"  budget: {trial.budget:.3f} s, isolation {isolation}")
    result = outcome.result
    if outcome.timed_out or result is None:
        lines.append(f"  no answer within its budget of {trial.budget:.3f} s")
    elif trial.expected.__name__ == "Extraction" and hasattr(result, "belief"):
        support, against, dontknow = result.belief
        lines += [f"  Extraction: belief ({support:.2f}, {against:.2f}, {dontknow:.2f})",
                  f"    feature: {_json_text(dict(result.feature))}",
                  f"    mapping: {result.mapping or '-'}"]
    else:
        lines += [f"  Finding: {result.outcome}",
                  f"    sensors: {', '.join(result.sensors) or 'none'}",
                  f"    inconclusive: {', '.join(result.inconclusive) or 'none'}",
                  f"    evidence: {_json_text(dict(result.evidence))}",
                  f"    reason: {result.reason or '-'}"]
    return "\n".join(lines)


@main.command("try")
@click.argument("knowledge", metavar="KB")
@click.argument("reference", metavar="MODULE:FUNCTION")
@click.option("--sensor", "sensors", multiple=True, metavar="ID",
              help="Only the calls concerning this sensor (repeat for more); a challenge is "
                   "given these of its dependent sensors.")
@click.option("--image", "images", multiple=True, metavar="SENSOR=FILE",
              help="A camera frame for SENSOR (repeat for more frames, oldest first).")
@click.option("--ranges", "ranges", multiple=True, metavar="SENSOR=FILE",
              help="A range file for SENSOR (one scan per line, metres).")
@click.option("--selftest", "selftest", multiple=True, metavar="SENSOR=pass|fail",
              help="SENSOR's on-board self-test outcome.")
@click.option("--scenario", type=click.Path(), metavar="FILE",
              help="Start from this scenario's world (the options above add to it).")
@click.option("--json", "as_json", is_flag=True,
              help="One JSON object: knowledge, function, trials (query, budget, result).")
def try_command(knowledge: str, reference: str, sensors: tuple[str, ...],
                images: tuple[str, ...], ranges: tuple[str, ...], selftest: tuple[str, ...],
                scenario: str | None, as_json: bool) -> None:
    """Run one challenge, diagnostic or extractor alone, as the knowledge base would call it.

    MODULE:FUNCTION must be named in the knowledge base KB (a folder or a shipped name): as a
    pre-condition's challenge (it gets the pre-condition's expected values of its dependent
    sensors, its params and uses), a sensor type's diagnostic (once per sensor of the type,
    with the diagnostic's params) or a sensor's extractor (with the extractor's params).  It
    runs under its budget through the same boundary as in handling (--isolation applies) and
    its Finding or Extraction is printed.  Exit 0 when every call answered; 1 when one overran
    its budget or ended in an error outcome; 2 for invalid input.

    \b
    Examples:
      sfxeh try hallway_door camera:intensity_challenge \\
          --image bw_camera=dark.png --image color_camera=dark_color.png
      sfxeh try hallway_door ultrasonics:diagnostic --sensor ultrasonics \\
          --ranges ultrasonics=ring.csv --selftest ultrasonics=pass
      sfxeh try hallway_door camera:red_region --scenario scenarios/01_dim_lights.yaml --json
    """
    from .knowledge import knowledge_folder_problem, load_knowledge, resolve_knowledge_path
    from .sensing import isolation, new_runner
    from .running.trial import run_trial, trials

    try:
        path = resolve_knowledge_path(knowledge)
        missing = knowledge_folder_problem(knowledge, path)
        if missing is not None:
            raise InputError(missing)
        kb = load_knowledge(path)
        world = _try_world(kb, images, ranges, selftest, scenario)
        found = trials(kb, reference, world, sensors or None)
        chosen = isolation()
    except SfxehError as error:
        _report_error(error)
        sys.exit(exit_code_for(error))
    runner = new_runner(chosen)
    try:
        outcomes = [run_trial(trial, runner) for trial in found]
    finally:
        runner.close()
    if as_json:
        click.echo(_json_text({"knowledge": str(kb.root), "function": reference,
                               "isolation": chosen,
                               "trials": [o.as_json() for o in outcomes]}))
    else:
        click.echo(_account("\n\n".join(_trial_text(reference, o, chosen) for o in outcomes)))
    failed = sum(o.failed for o in outcomes)
    if failed:
        click.echo(_printable(f"error: {reference}: {failed} of {len(outcomes)} "
                              f"call{'' if len(outcomes) == 1 else 's'} ended in an error "
                              "outcome or overran its budget"), err=True)
    sys.exit(EXIT_MISMATCH if failed else EXIT_OK)


def _check_output(output: str | None) -> None:
    """Refuse an --output FILE that is not ours to replace before any work is done."""
    if output is not None and output != "-":
        from .common.files import output_target

        try:
            output_target(output)
        except PathError as error:
            raise PathError(error.path, error.problem, "cannot write output file",
                            error.missing) from None


def _emit(output: str | None, content: str | bytes) -> None:
    """A command's output: to stdout (no FILE, or -), else to FILE atomically."""
    if output is None or output == "-":
        if isinstance(content, str):  # made of input: printable, line by line
            content = _account(content, len(content))
        click.echo(content, nl=False)  # bytes go to the binary stream underneath
        return
    from .common.atomic import write_output

    write_output(output, content)


def _open_library(path: str | None) -> Any:
    """The case library: one the user named (--library, $SFXEH_CASE_LIBRARY) must be a regular
    file or a new name in an existing folder (nothing is created beside a device, no folders
    for a mistyped path); the default one's folder is created."""
    from .handling.caselibrary import CaseLibrary, default_path
    from .common.files import output_target

    named = path or os.environ.get("SFXEH_CASE_LIBRARY")
    if not named:
        return CaseLibrary(default_path())
    try:
        return CaseLibrary(output_target(named))
    except PathError as error:
        raise PathError(error.path, error.problem, "case library", error.missing) from None


@main.group()
def cases() -> None:
    """The case library: past recoveries the handler learns from (a SQLite file).

    The file is $SFXEH_CASE_LIBRARY, else cases.sqlite in the user's data directory;
    --library overrides both.  `sfxeh run --learn` records into it.  A library you name must
    be a regular file (a symbolic link is followed) or a new file in an existing folder: a
    folder, FIFO or device is refused (exit 2) and no folder is created for it.

    \b
    Examples:
      sfxeh cases list
      sfxeh cases show 3
      sfxeh cases export --output cases.json
      sfxeh cases forget 3 4        (or --all)
    """


_library_option = click.option("--library", type=click.Path(),
                               help="Case library file (default: the user's data directory).  "
                                    "A symbolic link is followed; a folder, FIFO or device is "
                                    "refused, and no folder is created for a new file.")


def _library_or_exit(path: str | None) -> Any:
    try:
        return _open_library(path)
    except SfxehError as error:
        _report_error(error)
        sys.exit(EXIT_INPUT)


@cases.command("list")
@_library_option
def cases_list(library: str | None) -> None:
    """One line per stored case."""
    stored = _library_or_exit(library).cases()
    if not stored:
        click.echo("no cases")
        return
    click.echo(f"{'id':>5}  {'knowledge':14} {'plan':12} {'failure':18} {'action':14} result")
    for case in stored:
        kinds = ",".join(case.signature.get("kinds", []))
        click.echo(_printable(
            f"{case.id:>5}  {case.knowledge:14} {case.signature.get('plan', ''):12} "
            f"{kinds:18} {case.action:14} {'worked' if case.success else 'failed'}"))


@cases.command("show")
@click.argument("case_id", type=int)
@_library_option
def cases_show(case_id: int, library: str | None) -> None:
    """One case in full, as JSON."""
    case = _library_or_exit(library).get(case_id)
    if case is None:
        click.echo(f"error: no case {case_id} in the case library", err=True)
        sys.exit(EXIT_INPUT)
    click.echo(_json_text(case.as_dict(), indent=2))


@cases.command("export")
@click.option("--output", type=click.Path(), metavar="FILE",
              help="Write to FILE (atomically) instead of stdout; - is stdout.  A symbolic "
                   "link is followed (its target is replaced); a folder, FIFO or device is "
                   "refused.")
@_library_option
def cases_export(output: str | None, library: str | None) -> None:
    """Every case as a JSON list."""
    try:
        _check_output(output)
        text = _json_text([c.as_dict() for c in _library_or_exit(library).cases()], indent=2)
        _emit(output, text + "\n")
    except SfxehError as error:
        _report_error(error)
        sys.exit(exit_code_for(error))


@cases.command("forget")
@click.argument("case_ids", type=int, nargs=-1)
@click.option("--all", "everything", is_flag=True, help="Forget every case.")
@_library_option
def cases_forget(case_ids: tuple[int, ...], everything: bool, library: str | None) -> None:
    """Delete cases by id, or all of them."""
    if not case_ids and not everything:
        click.echo("error: give case ids or --all", err=True)
        sys.exit(EXIT_INPUT)
    count = _library_or_exit(library).forget(None if everything else list(case_ids))
    click.echo(f"forgot {count} case(s)")


if __name__ == "__main__":  # pragma: no cover
    main()

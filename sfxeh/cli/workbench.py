"""The knowledge engineer's workbench: ``sfxeh check``, ``plan``, ``new`` and ``try``."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, Iterable

import click

from ..common.errors import InputError, Problem, SfxehError
from ..common.files import is_directory
from .app import EXIT_INPUT, EXIT_MISMATCH, EXIT_OK, account_text, check_output, emit, exit_code_for, json_text, main, printable, report_error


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
    from ..knowledge import check_knowledge, resolve_knowledge_path
    from ..running.batch import scenario_paths
    from ..running.faults import check_faults, faults_path
    from ..knowledge.model import FAULTS_FILE
    from ..common.resources import knowledge_root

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
            click.echo(printable(f"error: --scenarios {folder}: not a folder"), err=True)
            sys.exit(EXIT_INPUT)
        if kb is not None:
            from ..io.coverage import check_scenarios

            found, checked = check_scenarios(kb, scenario_paths([folder]))
            problems = list(problems) + found
            if not checked:
                problems.append(Problem(folder, None, f"no scenario in this folder names "
                                        f"knowledge base {kb.name}", "warning"))
    errors = sum(p.severity == "error" for p in problems)
    warnings = len(problems) - errors
    valid = kb is not None and errors == 0
    if as_json:
        click.echo(json_text({
            "knowledge": str(path), "valid": valid, "errors": errors, "warnings": warnings,
            "problems": [{"file": p.file, "line": p.line, "severity": p.severity,
                          "message": printable(p.message)} for p in problems],
            **({"scenarios": checked} if checked is not None else {}),
        }))
    else:
        for problem in problems:
            click.echo(printable(f"{problem.severity}: {problem.location()}: {problem.message}"))
        scenarios = f", {count(checked, 'scenario')}" if checked is not None else ""
        scenario_errors = errors - faults_errors
        invalid = "".join(f"{count(n, 'error')} in {where}, " for n, where in (
            (faults_errors, FAULTS_FILE), (scenario_errors, "scenarios")) if n)
        if kb is not None:  # the knowledge base loads: any error is faults.yaml's or a scenario's
            verdict = "valid" if valid else "invalid"
            click.echo(printable(f"{path}: {verdict}: {count(len(kb.sensors), 'sensor')}, "
                                  f"{count(len(kb.preconditions), 'pre-condition')}, "
                                  f"{count(len(kb.strategy.entries), 'plan')}, "
                                  f"{count(len(kb.cases), 'recovery case')}{scenarios}; "
                                  f"{invalid}{count(warnings, 'warning')}"))
        else:
            click.echo(printable(f"{path}: invalid: {count(errors, 'error')}, "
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
    from ..render.picture import open_knowledge, render, scenario_picture, strategy_picture

    try:
        if fmt == "png" and (output is None or output == "-" and sys.stdout.isatty()):
            raise InputError("--format png writes a binary image: give --output FILE (or "
                             "--output - with stdout redirected to a file or a pipe)")
        if plan_id is not None and scenario is not None:
            raise InputError("--plan and --scenario do not combine: the scenario names the plan "
                             "it runs")
        check_output(output)
        kb = open_knowledge(knowledge)
        picture = (scenario_picture(scenario, kb) if scenario is not None
                   else strategy_picture(kb, plan_id))
        emit(output, render(picture, fmt))
    except SfxehError as error:
        report_error(error)
        sys.exit(exit_code_for(error))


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
    from ..knowledge.skeleton import EMPTY, SKELETON, create

    try:
        if source is not None and empty:
            raise InputError("--from and --empty do not combine: give one (or neither, for "
                             "the commented skeleton)")
        written = create(knowledge, source or (EMPTY if empty else SKELETON))
    except SfxehError as error:
        report_error(error)
        sys.exit(exit_code_for(error))
    click.echo(printable(f"wrote {written.knowledge} and {written.scenarios} "
                          f"({len(written.files)} files)"))
    click.echo(printable(f"next: sfxeh check {written.knowledge}"))


def _pairs(option: str, values: Iterable[str]) -> list[tuple[str, str]]:
    """``SENSOR=VALUE`` arguments of ``option`` as pairs; InputError naming the one that is not."""
    pairs = []
    for value in values:
        sensor, sep, rest = value.partition("=")
        if not sep or not sensor or not rest:
            example = {"--selftest": "bw_camera=pass", "--value": "weight_plate=412.5"}
            raise InputError(f"{option} {value!r}: give SENSOR=VALUE (for example "
                             f"{option} {example.get(option, 'bw_camera=FILE')})")
        pairs.append((sensor, rest))
    return pairs


def _try_world(kb: Any, images: tuple[str, ...], ranges: tuple[str, ...],
               selftest: tuple[str, ...], scenario: str | None,
               values: tuple[str, ...] = ()) -> Any:
    """The world of ``sfxeh try``: a scenario's, with the files and outcomes given on top."""
    from ..io.scenario import load_scenario, world_from_files
    from ..fusion.world import World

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
    readings: dict[str, list[str]] = {}
    for sensor, text in _pairs("--value", values):
        readings.setdefault(sensor, []).append(text)
    labels = {f"images.{s}": f"--image {s}={','.join(map(str, f))}" for s, f in frames.items()}
    labels.update({f"values.{s}": f"--value {s}={','.join(v)}" for s, v in readings.items()})
    labels.update({f"ranges.{s}": f"--ranges {s}={f}" for s, f in scans.items()})
    labels.update({f"selftest.{s}": f"--selftest {s}={v}" for s, v in tests.items()})
    return world_from_files(kb, frames, scans, tests, world, labels, readings)


def _trial_text(reference: str, outcome: Any, isolation: str) -> str:
    """One trial in words: where the knowledge base names the function, its query, its result."""
    from ..common.located import plain
    from ..running.trial import data_words

    trial = outcome.trial
    query = trial.query
    lines = [f"{reference}: {trial.where}",
             f"  query: sensors {', '.join(query.sensors)}; uses "
             f"{', '.join(query.uses) or 'none'}",
             f"    params: {json_text(plain(query.params))}"]
    lines += [f"    {line}" for line in data_words(query) or ["no world data"]]
    lines.append(f"  budget: {trial.budget:.3f} s, isolation {isolation}")
    result = outcome.result
    verdict = outcome.verdict
    if trial.role == "injector":
        lines.append(f"  Injection: {verdict.outcome}")
        lines += [f"    {line}" for line in verdict.summary]
    elif outcome.timed_out or result is None:
        lines.append(f"  no answer within its budget of {trial.budget:.3f} s")
    elif trial.expected.__name__ == "Extraction" and hasattr(result, "belief"):
        support, against, dontknow = result.belief
        lines += [f"  Extraction: belief ({support:.2f}, {against:.2f}, {dontknow:.2f})",
                  f"    feature: {json_text(dict(result.feature))}",
                  f"    mapping: {result.mapping or '-'}"]
    elif trial.expected.__name__ == "Extraction":
        # an extractor returns no Finding: the boundary's error stands for a call that failed
        lines.append(f"  Extraction: none, the call failed: {result.reason or '-'}")
    else:
        lines += [f"  Finding: {result.outcome}",
                  f"    sensors: {', '.join(result.sensors) or 'none'}",
                  f"    inconclusive: {', '.join(result.inconclusive) or 'none'}",
                  f"    evidence: {json_text(dict(result.evidence))}",
                  f"    reason: {result.reason or '-'}"]
    if verdict.words:
        lines.append(f"  {verdict.words}")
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
@click.option("--value", "values", multiple=True, metavar="SENSOR=NUMBER",
              help="A scalar sensor's reading (repeat for more readings, oldest first; nan "
                   "for no reading).")
@click.option("--scenario", type=click.Path(), metavar="FILE",
              help="Start from this scenario's world (the options above add to it).")
@click.option("--json", "as_json", is_flag=True,
              help="One JSON object: knowledge, function, trials (query, budget, result).")
def try_command(knowledge: str, reference: str, sensors: tuple[str, ...],
                images: tuple[str, ...], ranges: tuple[str, ...], selftest: tuple[str, ...],
                values: tuple[str, ...], scenario: str | None, as_json: bool) -> None:
    """Run one challenge, diagnostic, extractor or injector alone, as sfxeh would call it.

    MODULE:FUNCTION must be named in the knowledge base KB (a folder or a shipped name): as a
    pre-condition's challenge (it gets the pre-condition's expected values of its dependent
    sensors, its params and uses), a sensor type's diagnostic (once per sensor of the type,
    with the diagnostic's params), a sensor's extractor (with the extractor's params), or in its
    faults.yaml as a fault's injector (with the fault's parameters, each drawn one at the middle
    of its range).  It runs under its budget through the same boundary as in handling
    (--isolation applies); its Finding or Extraction is printed, then what a run makes of it (a
    belief that is not a mass function is total ignorance, a change confirmed on none of the
    challenged sensors an error); an injector's, what it did to the data.  Exit 0 when a run
    would use every answer; 1 when one overran its budget, ended in an error outcome, or would
    be total ignorance or an injection error in a run; 2 for invalid input.

    \b
    Examples:
      sfxeh try hallway_door camera:intensity_challenge \\
          --image bw_camera=dark.png --image color_camera=dark_color.png
      sfxeh try hallway_door ultrasonics:diagnostic --sensor ultrasonics \\
          --ranges ultrasonics=ring.csv --selftest ultrasonics=pass
      sfxeh try hallway_door camera:red_region --scenario scenarios/01_dim_lights.yaml --json
      sfxeh try scenarios/data/loading_dock_kb scalar:diagnostic --sensor weight_plate \
          --value weight_plate=0.0 --value weight_plate=0.0
    """
    from ..knowledge import knowledge_folder_problem, load_knowledge, resolve_knowledge_path
    from ..sensing import isolation, new_runner
    from ..running.trial import run_trial, trials

    try:
        path = resolve_knowledge_path(knowledge)
        missing = knowledge_folder_problem(knowledge, path)
        if missing is not None:
            raise InputError(missing)
        kb = load_knowledge(path)
        world = _try_world(kb, images, ranges, selftest, scenario, values)
        found = trials(kb, reference, world, sensors or None)
        chosen = isolation()
    except SfxehError as error:
        report_error(error)
        sys.exit(exit_code_for(error))
    runner = new_runner(chosen)
    try:
        outcomes = [run_trial(trial, runner) for trial in found]
    finally:
        runner.close()
    if as_json:
        click.echo(json_text({"knowledge": str(kb.root), "function": reference,
                               "isolation": chosen,
                               "trials": [o.as_json() for o in outcomes]}))
    else:
        click.echo(account_text("\n\n".join(_trial_text(reference, o, chosen) for o in outcomes)))
    failed = sum(o.failed for o in outcomes)
    if failed:
        click.echo(printable(f"error: {reference}: {failed} of {len(outcomes)} "
                              f"call{'' if len(outcomes) == 1 else 's'} ended in an error "
                              "outcome or overran its budget"), err=True)
    sys.exit(EXIT_MISMATCH if failed else EXIT_OK)

"""``sfxeh run`` and ``sfxeh demo``: scenarios handled one by one, the paper's demonstration."""

from __future__ import annotations

import sys

import click

from ..common.errors import InputError, PathError, SfxehError
from ..common.resources import scenarios_root
from .app import EXIT_INPUT, EXIT_MISMATCH, EXIT_OK, account_text, exit_code_for, json_text, main, method_option, open_library, printable, report_error, style_option


DEMO_SCENARIO = "01_dim_lights.yaml"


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
@method_option
@style_option()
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
    from ..io.expectation import side_by_side
    from ..render.account import render
    from ..running.batch import ScenarioBatch, scenario_paths

    if learn and method == "paper":
        click.echo("error: --learn does not combine with --method paper: learning from past "
                   "recoveries is sfxeh's extension, the paper's method does not learn", err=True)
        sys.exit(EXIT_INPUT)
    try:
        files = scenario_paths(paths)
    except InputError as error:
        report_error(error)
        sys.exit(EXIT_INPUT)
    if not files:
        click.echo(printable("error: no scenario files found in " + ", ".join(paths)), err=True)
        sys.exit(EXIT_INPUT)
    cases = None
    if learn or library:
        try:
            cases = open_library(library)
        except PathError as error:  # a mistyped path: nothing runs, nothing is created
            report_error(error)
            sys.exit(EXIT_INPUT)
        except SfxehError as error:
            click.echo(printable(f"warning: {error}; running without memory"), err=True)
    runner = ScenarioBatch(method, cases)
    worst = EXIT_OK
    summary: list[tuple[str, str, str]] = []
    batch = len(files) > 1
    for number, path in enumerate(files, 1):
        if batch and not as_json:
            click.echo(printable(f"[{number}/{len(files)}] {path}"), err=True)
        done = runner.run(path, check)
        data, scenario, error = done.data, done.scenario, done.error
        if error is not None:
            report_error(error)
            code = exit_code_for(error)
            worst = max(worst, code)
            summary.append((str(path), "invalid input" if code == EXIT_INPUT else "error", ""))
            continue
        assert data is not None
        verdict = done.verdict
        if done.mismatches:
            worst = max(worst, EXIT_MISMATCH)
            click.echo(printable(f"mismatch: {path}:"), err=True)
            for diff in done.mismatches:
                click.echo(printable(f"  - {diff}"), err=True)
            for line in side_by_side(scenario.expect, data):
                click.echo(printable(f"  {line}"), err=True)
        if as_json:
            click.echo(json_text(data))
        else:
            click.echo(account_text(render(data, scenario.kb, style)))
            if verdict == "ok":
                click.echo("Check: the result matches expect:")
            click.echo("")
        summary.append((str(path), data["status"], verdict))
    if batch and not as_json:
        width = max(len(p) for p, _, _ in summary)
        click.echo(f"{'scenario'.ljust(width)}  {'status':16} {'check' if check else ''}")
        for path_text, status, verdict in summary:
            click.echo(printable(f"{path_text.ljust(width)}  {status:16} {verdict}"))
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
@style_option()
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
    from ..render.account import render, render_differences
    from ..running.batch import ScenarioBatch

    path = scenarios_root() / DEMO_SCENARIO
    done = ScenarioBatch(method).run(path)
    data, scenario, error = done.data, done.scenario, done.error
    if error is not None:
        report_error(error)
        sys.exit(exit_code_for(error))
    assert data is not None
    if as_json:
        click.echo(json_text(data))
        return
    click.echo(account_text(render(data, scenario.kb, style)))
    if method == "paper":
        other = ScenarioBatch("sfxeh").run(path).data
        if other is not None:
            click.echo("")
            click.echo(account_text(render_differences(data, other)))

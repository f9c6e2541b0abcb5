"""``sfxeh cases``: the case library of past recoveries (list, show, export, forget)."""

from __future__ import annotations

import sys
from typing import Any

import click

from ..common.errors import SfxehError
from .app import EXIT_INPUT, check_output, emit, exit_code_for, json_text, main, open_library, printable, report_error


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
        return open_library(path)
    except SfxehError as error:
        report_error(error)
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
        click.echo(printable(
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
    click.echo(json_text(case.as_dict(), indent=2))


@cases.command("export")
@click.option("--output", type=click.Path(), metavar="FILE",
              help="Write to FILE (atomically) instead of stdout; - is stdout.  A symbolic "
                   "link is followed (its target is replaced); a folder, FIFO or device is "
                   "refused.")
@_library_option
def cases_export(output: str | None, library: str | None) -> None:
    """Every case as a JSON list."""
    try:
        check_output(output)
        text = json_text([c.as_dict() for c in _library_or_exit(library).cases()], indent=2)
        emit(output, text + "\n")
    except SfxehError as error:
        report_error(error)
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

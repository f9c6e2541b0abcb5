"""``sfxeh shell``: the paper's interactive simulator (the shell itself is :mod:`sfxeh.shell`)."""

from __future__ import annotations

import sys

import click

from ..common.errors import SfxehError
from .app import exit_code_for, main, report_error, style_option


@main.command()
@click.option("--knowledge", metavar="KB", help="A shipped knowledge base by name, or a folder.")
@click.option("--plan", "plan_id", metavar="ID", help="Start from this plan of the strategy.")
@click.option("--scenario", type=click.Path(dir_okay=False),
              help="Start from this scenario's knowledge base, plan, world and beliefs.")
@click.option("--method", type=click.Choice(["paper", "sfxeh"]), default="paper",
              show_default=True,
              help="paper: the paper's SFX-EH exactly, as its simulator ran it (the default, as "
                   "for demo); sfxeh: sfxeh's method with its extensions.  Overrides the "
                   "scenario's and the knowledge base's method.")
@style_option("  The style command switches it in the shell.")
def shell(knowledge: str | None, plan_id: str | None, scenario: str | None,
          method: str | None, style: str) -> None:
    """The paper's interactive simulator: type each body of evidence's belief, watch SFX-EH.

    Starts on the hallway_door knowledge base, the world of the paper's demonstration and the
    paper's method (--method sfxeh for sfxeh's), so the Figure 5 beliefs (1 0 0, 0 1 0, 1 0 0)
    reproduce Figures 5-6; the first prompt says which method is in force.  At the sfxeh> prompt, help
    lists the commands (beliefs, run, image, ranges, values, selftest, plan, ehks, trace, style,
    undo, save).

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
      sfxeh shell --method sfxeh    sfxeh's method, with its extensions
    """
    from ..shell import Session, Shell, open_console

    try:
        session = Session.open(knowledge=knowledge, plan_id=plan_id, scenario=scenario,
                               method=method, style=style)
    except SfxehError as error:
        report_error(error)
        sys.exit(exit_code_for(error))
    stdin = sys.stdin
    console = open_console(stdin.isatty(), stdin, click.echo, lambda text: click.echo(text, err=True))
    sys.exit(Shell(session, console).loop())

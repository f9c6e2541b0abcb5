"""``sfxeh campaign``: fault-injection campaigns on local processes or a Dask cluster."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..common.errors import InputError, SfxehError
from .app import EXIT_MISMATCH, exit_code_for, main, printable, report_error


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
    from ..render import scorecard
    from ..running.campaign import execute, spec_for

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
        click.echo(printable(f"interrupted: the batches done are kept in {folder}; continue "
                              "with the same command and --resume"), err=True)
        sys.exit(130)
    except SfxehError as error:
        if progress is not None:
            progress.close()
        report_error(error)
        sys.exit(exit_code_for(error))
    if progress is not None:
        progress.close()
    report = outcome.report
    click.echo(printable(f"{Path(spec.knowledge).name}: {spec.cases} cases, seed {spec.seed}, "
                          f"{', '.join(spec.methods)}; report in {folder}/report.md"
                          + (f" ({outcome.reused} cases resumed from disk)"
                             if outcome.reused else "")))
    for line in scorecard.summary_lines(report):
        click.echo(printable(line))
    if outcome.given_up:
        click.echo(printable(f"error: batches {', '.join(map(str, outcome.given_up))} were "
                              f"given up after {retries} retries (their worker process died "
                              "each time); the report is incomplete; --resume tries them "
                              "again"), err=True)
        sys.exit(EXIT_MISMATCH)

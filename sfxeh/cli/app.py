"""The ``sfxeh`` command group and what every command shares: exit codes, error reports, output.

Exit codes: 0 everything ran (and matched, with ``--check``); 1 a scenario's ``expect:`` did not
match, or an internal error; 2 invalid input (a scenario, beliefs, world data or a knowledge base),
with ``file:line`` and what is wrong.  A batch exits with the worst and counts both apart.
"""

from __future__ import annotations

import json
import logging
import os
import sys
from typing import Any, Iterable

import click

from ..common.errors import InputError, KnowledgeError, PathError, Problem, ScenarioError, SfxehError
from ..common.version import __version__


EXIT_OK, EXIT_MISMATCH, EXIT_INPUT = 0, 1, 2
def exit_code_for(error: BaseException) -> int:
    """The one mapping from our exceptions to exit statuses."""
    if isinstance(error, SfxehError):
        return error.exit_code
    return EXIT_MISMATCH


#: Characters of a message that quote an input, at most (the rest is cut, with the count).
MESSAGE_LIMIT = 1000


def printable(text: object, limit: int = MESSAGE_LIMIT) -> str:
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


def account_text(text: str, limit: int = 20 * MESSAGE_LIMIT) -> str:
    """Text made of input (an account quotes scenario names and what sensor modules said, a plan
    a knowledge base's ids and labels), line by line printable."""
    return "\n".join(printable(line, limit) for line in text.split("\n"))


def problems_of(error: SfxehError) -> list[Problem]:
    if isinstance(error, (KnowledgeError, ScenarioError)):
        return [p for p in error.problems if p.severity == "error"]
    return []


def report_error(error: SfxehError) -> None:
    problems = problems_of(error)
    if problems:
        for problem in problems:
            click.echo(printable(f"error: {problem.location()}: {problem.message}"), err=True)
    else:
        click.echo(printable(f"error: {error}"), err=True)


def json_text(data: Any, indent: int | None = None) -> str:
    """The one way JSON leaves sfxeh: strict (no NaN or Infinity, which strict parsers refuse).

    Non-finite numbers (from sensor modules' evidence and features or knowledge-base values)
    become null, each with a note in ``notes`` (on stderr when the output is not an object).
    """
    from ..common.jsonsafe import finite

    clean, notes = finite(data)
    if notes and isinstance(clean, dict):
        clean["notes"] = list(clean.get("notes") or []) + notes
    else:
        for note in notes:
            click.echo(printable(f"note: {note}"), err=True)
    return json.dumps(clean, allow_nan=False, indent=indent)


def survive_any_string() -> None:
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


def configure_logging(verbose: int) -> None:
    level = logging.WARNING - 10 * min(verbose, 2)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger("sfxeh")
    root.handlers[:] = [handler]
    root.setLevel(level)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="sfxeh")
@click.option("-v", "--verbose", count=True, help="More log output on stderr (-vv for debug).")
@click.option("--isolation", type=click.Choice(["auto", "thread", "process"]),
              envvar="SFXEH_ISOLATION",
              help="Where sensor-module functions run: auto (default) on a thread of this "
                   "process until a module misbehaves once (overruns, leaves a thread, calls "
                   "os._exit), then in worker processes for the rest of the run; thread always "
                   "on a thread; process always in a worker process that is killed when a test "
                   "overruns its budget, so no module can hang, crash or write into the handler "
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
    survive_any_string()
    configure_logging(verbose)
    terminate_as_interrupt()
    # Every command runs sensor-module tests on a thread whose malloc arena would otherwise
    # hand each test's buffers back to the system for the next test to fault in again (about
    # 530 page faults a handling on the paper's plan in high conflict): the command's process
    # keeps freed memory for reuse, as every process that runs campaign cases does.  A program
    # that embeds sfxeh decides for its own process (sfxeh.common.allocator).
    from ..common import allocator
    from ..sensing import set_isolation

    allocator.keep_freed_memory()

    set_isolation(isolation)


def topic_pairs(values: Iterable[str]) -> dict[str, str]:
    """``--topic SENSOR=/topic`` options as a mapping (replay and node share them)."""
    out: dict[str, str] = {}
    for value in values:
        sensor, sep, topic = value.partition("=")
        if not sep or not sensor.strip() or not topic.strip():
            raise InputError(f"--topic {value!r}: give SENSOR=/topic (several Range topics of a "
                             "ring: SENSOR=/a,/b,...)")
        out[sensor.strip()] = topic.strip()
    return out  # checked again, as a mapping, by sfxeh.running.replay.topic_overrides


method_option = click.option(
    "--method", type=click.Choice(["paper", "sfxeh"]), default=None,
    help="paper: the paper's SFX-EH exactly (stop at the first confirmed environmental change, "
         "each recovery case's first scheme as written, no learning); sfxeh: with sfxeh's "
         "extensions.  Overrides the scenario's and the knowledge base's method.")


def style_option(more: str = "  --json ignores it.") -> Any:
    return click.option(
        "--style", type=click.Choice(["sfxeh", "paper"]), default="sfxeh", show_default=True,
        help="sfxeh: the account in the paper's order; paper: the transcript of the paper's "
             "simulator (the words and layout of Figures 5-6)." + more)


def check_output(output: str | None, inputs: Iterable[str | None] = ()) -> None:
    """Refuse an --output FILE that is not ours to replace, or that is (or is inside, or holds)
    one of the command's ``inputs``, before any work is done."""
    if output is not None and output != "-":
        from ..common.files import output_target, refuse_input

        try:
            output_target(output)
        except PathError as error:
            raise PathError(error.path, error.problem, "cannot write output file",
                            error.missing) from None
        refuse_input(output, [i for i in inputs if i is not None])


def terminate_as_interrupt() -> None:
    """SIGTERM raises :class:`~sfxeh.common.errors.Terminated` (a KeyboardInterrupt) in the
    main thread: what a command writes is cleaned up as on Ctrl-C (temporary files and
    folders removed, workers stopped), and the command exits 143."""
    import signal
    import threading

    from ..common.errors import Terminated

    def stop(number: int, frame: Any) -> None:
        raise Terminated()

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, stop)


def interrupted_code(interruption: BaseException) -> int:
    """130 after Ctrl-C, 143 after SIGTERM."""
    from ..common.errors import Terminated

    return 143 if isinstance(interruption, Terminated) else 130


def emit(output: str | None, content: str | bytes) -> None:
    """A command's output: to stdout (no FILE, or -), else to FILE atomically."""
    if output is None or output == "-":
        if isinstance(content, str):  # made of input: printable, line by line
            content = account_text(content, len(content))
        click.echo(content, nl=False)  # bytes go to the binary stream underneath
        return
    from ..common.atomic import write_output

    write_output(output, content)


def open_library(path: str | None) -> Any:
    """The case library: one the user named (--library, $SFXEH_CASE_LIBRARY) must be a regular
    file or a new name in an existing folder (nothing is created beside a device, no folders
    for a mistyped path); the default one's folder is created."""
    from ..handling.caselibrary import CaseLibrary, default_path
    from ..common.files import output_target

    named = path or os.environ.get("SFXEH_CASE_LIBRARY")
    if not named:
        return CaseLibrary(default_path())
    try:
        return CaseLibrary(output_target(named))
    except PathError as error:
        raise PathError(error.path, error.problem, "case library", error.missing) from None

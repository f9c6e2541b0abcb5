"""Run every command the documentation pages show, and check what each prints.

    python docs/runpages.py WORKDIR [PAGE.md ...] [--report]

The pages follow the tutorial's conventions (docs/tutorial/index.md, "How to read the code
blocks"):

* a block whose first line is ``# new file PATH``, ``# append to PATH`` or ``# edit PATH`` (a
  diff: context lines start with a space, removed ones with ``-``, added ones with ``+``) changes
  PATH in the page's working folder; ``..., then undo`` marks a deliberate mistake, undone after
  the console block that follows it;
* a ``console`` block holds commands (``$ ...``), each followed by its exact output, ``...``
  standing for lines left out; a command exits non-zero exactly when its output shows a line
  starting ``error:`` or ``mismatch:``;
* a MyST comment line right above a console block may say how CI runs it instead:
  ``% ci: OLD => NEW`` runs each command with OLD replaced by NEW (a measurement's size cut to
  CI's: only the exit status is then checked, since the output shown is the measurement's), and
  ``% ci: skip, REASON`` does not run it (REASON names what runs it instead).

Each page runs in a fresh folder of its own under WORKDIR, from the top, with ``scenarios``,
``benchmarks`` and ``knowledge`` linked to the source tree's (the pages' commands are written from the root of a
clone), through ``bash -c`` with the calling environment (CI puts the virtual environment first
on PATH). The tutorial's pages are replayed by tests/unit/knowledge/test_tutorial.py instead, in-process.
``--report`` prints what each command really prints, for updating a page.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent

FENCE = re.compile(r"^```([^\n]*)\n(.*?)^```[ \t]*$", re.M | re.S)
MARKER = re.compile(r"^# (new file|append to|edit) (\S+?)(, then undo)?$")
CI_NOTE = re.compile(r"^% ci: (.*)$")
#: Languages whose blocks must be applied (a marker on the first line) when they have one.
APPLIED = ("yaml", "python", "diff", "text")
#: Blocks that would hold shell commands: the pages show them as console blocks only.
SHELL = ("sh", "bash", "shell", "zsh")


@dataclass(frozen=True)
class Snippet:
    """A change to one file of the working folder."""

    kind: str                  # "new file", "append to", "edit"
    path: str
    body: tuple[str, ...]      # the block's lines after the marker
    undo: bool
    line: int                  # of the block's first line in the page


@dataclass(frozen=True)
class Console:
    """Commands, each with the output the page promises."""

    commands: tuple[tuple[str, tuple[str, ...]], ...]
    line: int
    ci: str | None = None      # the `% ci:` note above the block, if any


def read_steps(text: str, where: str = "page", markers_required: tuple[str, ...] = ()
               ) -> list[Snippet | Console]:
    """The page's snippets and console blocks, in order.  A block of a language in
    ``markers_required`` must start with a marker; other blocks are applied only when they do."""
    steps: list[Snippet | Console] = []
    for match in FENCE.finditer(text):
        language = match.group(1).strip()
        lines = match.group(2).rstrip("\n").split("\n")
        line = text.count("\n", 0, match.start()) + 1
        if language == "console":
            above = text[:match.start()].rstrip("\n").rsplit("\n", 1)[-1]
            note = CI_NOTE.match(above)
            steps.append(Console(_commands(lines, f"{where}:{line}"), line,
                                 note.group(1).strip() if note else None))
            continue
        assert language not in SHELL, (
            f"{where}:{line}: shell commands are shown in console blocks ($ COMMAND, then its "
            "output), so that CI runs them")
        marker = MARKER.match(lines[0])
        if marker is None:
            assert language not in markers_required, (
                f"{where}:{line}: a {language} block must start with '# new file PATH', "
                "'# append to PATH' or '# edit PATH' (see docs/tutorial/index.md)")
            continue
        if language in APPLIED:
            steps.append(Snippet(marker.group(1), marker.group(2), tuple(lines[1:]),
                                 bool(marker.group(3)), line))
    return steps


def _commands(lines: list[str], where: str) -> tuple[tuple[str, tuple[str, ...]], ...]:
    assert lines and lines[0].startswith("$ "), f"{where}: a console block starts with $"
    out: list[tuple[str, list[str]]] = []
    for text in lines:
        if text.startswith("$ "):
            out.append((text[2:], []))
        else:
            out[-1][1].append(text)
    return tuple((command, tuple(expected)) for command, expected in out)


def diff_sides(snippet: Snippet, where: str) -> tuple[str, str]:
    """The lines an ``# edit`` block replaces, and what replaces them."""
    old, new = [], []
    for text in snippet.body:
        sign, rest = (text[:1], text[1:]) if text else (" ", "")
        assert sign in " -+", f"{where}: a diff line starts with ' ', '-' or '+': {text!r}"
        if sign != "+":
            old.append(rest)
        if sign != "-":
            new.append(rest)
    return "\n".join(old) + "\n", "\n".join(new) + "\n"


def matches(expected: tuple[str, ...], actual: list[str]) -> bool:
    """Whether the output lines are the expected ones, ``...`` standing for any lines."""
    if not expected:
        return not actual
    if expected[0] == "...":
        return any(matches(expected[1:], actual[i:]) for i in range(len(actual) + 1))
    return bool(actual) and actual[0] == expected[0] and matches(expected[1:], actual[1:])


def expects_failure(expected: tuple[str, ...]) -> bool:
    """A command whose shown output has an error line must exit non-zero, and only such."""
    return any(text.startswith(("error:", "mismatch:")) for text in expected)


class Folder:
    """A reader's working folder: snippets applied, mistakes undone."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.undo: list[tuple[Path, str]] = []
        self.stamp = 0

    def write(self, path: Path, text: str) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        # Sensor modules are re-imported when their timestamp changes: make every write count,
        # even two within one tick of a coarse file-system clock.
        self.stamp += 1
        ns = path.stat().st_mtime_ns + self.stamp * 1_000_000
        os.utime(path, ns=(ns, ns))

    def apply(self, snippet: Snippet, where: str) -> None:
        path = self.root / snippet.path
        body = "\n".join(snippet.body) + "\n"
        before = path.read_text(encoding="utf-8") if path.exists() else None
        if snippet.kind == "new file":
            assert before is None, f"{where}: {snippet.path} already exists"
            after = body
        elif snippet.kind == "append to":
            assert before is not None, f"{where}: {snippet.path} does not exist"
            after = before + ("" if before.endswith("\n") else "\n") + body
        else:
            assert before is not None, f"{where}: {snippet.path} does not exist"
            old, new = diff_sides(snippet, where)
            count = ("\n" + before).count("\n" + old)  # whole lines only
            assert count == 1, (f"{where}: the lines this edit changes occur {count} times in "
                                f"{snippet.path}, not once:\n{old}")
            after = ("\n" + before).replace("\n" + old, "\n" + new)[1:]
        if snippet.undo:
            self.undo.append((path, before or ""))
        self.write(path, after)

    def undo_mistakes(self) -> None:
        while self.undo:
            path, text = self.undo.pop()
            self.write(path, text)


def ci_substitution(note: str | None, where: str) -> tuple[str, str] | None:
    """``OLD => NEW`` of a ``% ci:`` note; None for no note (a skip is handled by the caller)."""
    if note is None or note.startswith("skip"):
        return None
    old, arrow, new = note.partition(" => ")
    assert arrow and old and new, f"{where}: a ci note is '% ci: OLD => NEW' or '% ci: skip, REASON'"
    return old, new


def pages() -> list[Path]:
    """Every page CI runs here: the tutorial's pages are replayed by tests/unit/knowledge/test_tutorial.py."""
    return sorted(p for p in DOCS.rglob("*.md")
                  if "_build" not in p.parts and p.parent.name != "tutorial")


def run_page(page: Path, work: Path, report: bool = False) -> tuple[int, list[str]]:
    """Follow one page in a fresh folder; the number of commands run and the failures."""
    name = page.relative_to(DOCS).with_suffix("").as_posix().replace("/", "-")
    root = work / name
    root.mkdir(parents=True)
    for shared in ("scenarios", "benchmarks", "knowledge"):
        (root / shared).symlink_to(ROOT / shared)
    folder = Folder(root)
    label = page.relative_to(ROOT).as_posix()
    failures: list[str] = []
    count = 0
    for step in read_steps(page.read_text(encoding="utf-8"), label):
        where = f"{label}:{step.line}"
        if isinstance(step, Snippet):
            folder.apply(step, where)
            continue
        if step.ci and step.ci.startswith("skip"):
            assert step.ci.startswith("skip, ") and len(step.ci) > 12, (
                f"{where}: '% ci: skip, REASON' must say what runs these commands instead")
            continue
        substitution = ci_substitution(step.ci, where)
        if substitution:
            assert any(substitution[0] in command for command, _ in step.commands), (
                f"{where}: the ci note's {substitution[0]!r} is in none of the block's commands")
        for command, expected in step.commands:
            run = command.replace(*substitution) if substitution else command
            count += 1
            done = subprocess.run(["bash", "-c", run], cwd=root, capture_output=True,
                                  text=True, timeout=900)
            output = (done.stdout + done.stderr).replace(str(root.resolve()) + os.sep, "")
            lines = output.rstrip("\n").splitlines() if output.strip() else []
            if report:
                print(f"--- {where}: $ {run}  (exit {done.returncode})")
                print("\n".join(lines))
                continue
            if (done.returncode != 0) != expects_failure(expected):
                failures.append(f"{where}: `{run}` exited {done.returncode}\n" + "\n".join(lines[-20:]))
            elif substitution is None and not matches(expected, lines):
                failures.append(f"{where}: `{run}` printed\n" + "\n".join(lines)
                                + "\n\ninstead of\n" + "\n".join(expected))
            else:
                print(f"ok   (exit {done.returncode}): {run}")
        folder.undo_mistakes()
    assert not folder.undo, f"{label}: a mistake marked 'then undo' has no console block after it"
    return count, failures


def main(argv: list[str]) -> int:
    report = "--report" in argv
    args = [a for a in argv if a != "--report"]
    if not args:
        print(__doc__, file=sys.stderr)
        return 2
    work = Path(args[0]).resolve()
    chosen = [Path(a).resolve() for a in args[1:]] or pages()
    total, failures = 0, []
    for page in chosen:
        count, failed = run_page(page, work, report)
        total += count
        failures += failed
    for failure in failures:
        print(f"FAILED: {failure}", file=sys.stderr)
    print(f"runpages: {total} commands on {len(chosen)} pages, {len(failures)} failure(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

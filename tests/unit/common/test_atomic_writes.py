"""Nothing lost: the files sfxeh writes survive a writer killed mid-write.

``test_shell.py`` checks ``write_text_atomic`` in-process (replace, mode, a failing check).  Here a
real writer process is stopped at a chosen point of the write and killed with SIGKILL (a crash,
no clean-up can run) or interrupted with SIGINT (Ctrl-C, clean-up runs), then the parent checks:

- the old file is intact, byte for byte;
- after SIGKILL at most one temporary file is left, hidden and named after the target
  (``.NAME.XXXXXXXX.tmp`` in the target's folder): the design's only residue, since nothing can
  remove it when the process is killed; after SIGINT none is left;
- the next write succeeds and adds no temporary file of its own.

The writers: :func:`sfxeh.common.atomic.write_text_atomic` itself, the shell's ``save`` and ``sfxeh cases
export --output`` through the real command line, and the case library, whose writes are SQLite
transactions (a writer killed inside one leaves the committed cases, complete, and nothing of
the uncommitted one; the WAL journal's ``-wal`` and ``-shm`` files are the design's residue).

Where the writer stops is set by patching, in the child only, the step that comes next: the
stream's ``write`` (half the text is on disk), ``os.fsync`` (all of it, not yet durable),
``os.replace`` (complete, about to be renamed), or the case library's ``COMMIT``.  The child
creates a marker file and sleeps; the parent waits for the marker and kills.
"""

from __future__ import annotations

import json
import os
import re
import signal
import sqlite3
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from sfxeh.common.atomic import write_text_atomic
from sfxeh.handling.caselibrary import CaseLibrary, Signature
from sfxeh.cli import main
from sfxeh.common.errors import PathError

REPO = Path(__file__).resolve().parents[3]
SIGNATURE = Signature("door", ("high_conflict",), ("bw_camera", "ultrasonics"), ())
OLD = "the old contents\n" * 100

#: Installed in the child before the writer runs: stop at STOP, create the marker, sleep.
PRELUDE = textwrap.dedent("""
    import os, signal, sys, time
    from pathlib import Path

    # Ctrl-C raises KeyboardInterrupt even when the suite runs from a background job, whose
    # children inherit SIGINT ignored (Python then leaves it ignored).
    signal.signal(signal.SIGINT, signal.default_int_handler)

    MARKER, STOP = Path(sys.argv[1]), sys.argv[2]

    def stop_here():
        MARKER.write_text("stopped at " + STOP)
        time.sleep(600)  # SIGKILL or SIGINT ends this

    if STOP == "write":  # half the text written and flushed, then stopped
        real_fdopen = os.fdopen

        class HalfWriter:
            def __init__(self, stream):
                self.stream = stream
            def __enter__(self):
                return self
            def __exit__(self, *exc):
                return self.stream.__exit__(*exc)
            def write(self, text):
                self.stream.write(text[: len(text) // 2])
                self.stream.flush()
                os.fsync(self.stream.fileno())
                stop_here()
            def __getattr__(self, name):
                return getattr(self.stream, name)

        os.fdopen = lambda *a, **k: HalfWriter(real_fdopen(*a, **k))
    elif STOP == "fsync":
        os.fsync = lambda fd: stop_here()
    elif STOP == "replace":
        os.replace = lambda src, dst: stop_here()
    elif STOP == "commit":
        from sfxeh.handling import caselibrary
        enter = caselibrary._Transaction.__exit__
        def exit_(self, kind, value, tb):
            if kind is None:
                stop_here()
            return enter(self, kind, value, tb)
        caselibrary._Transaction.__exit__ = exit_
""")


def start_writer(tmp_path: Path, stop: str, body: str, stdin: str | None = None
                 ) -> tuple[subprocess.Popen[str], Path]:
    """A child running PRELUDE then ``body``; returns once it has stopped where asked."""
    marker = tmp_path / f"stopped-{stop}-{time.monotonic_ns()}"
    child = subprocess.Popen(
        [sys.executable, "-c", PRELUDE + textwrap.dedent(body), str(marker), stop],
        stdin=subprocess.PIPE if stdin is not None else subprocess.DEVNULL,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        env={**os.environ, "PYTHONHASHSEED": "0"})
    if stdin is not None:
        assert child.stdin is not None
        child.stdin.write(stdin)
        child.stdin.close()
        child.stdin = None  # so that communicate() does not flush it
    deadline = time.monotonic() + 120
    while not marker.exists():
        if child.poll() is not None:
            _, err = child.communicate()
            pytest.fail(f"the writer ended (status {child.returncode}) before it stopped at "
                        f"{stop}:\n{err}")
        if time.monotonic() > deadline:
            child.kill()
            pytest.fail(f"the writer never reached {stop}")
        time.sleep(0.01)
    return child, marker


def end(child: subprocess.Popen[str], how: signal.Signals) -> int:
    child.send_signal(how)
    try:
        child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
    return child.returncode


def temporaries(folder: Path, name: str) -> list[str]:
    return sorted(p.name for p in folder.iterdir()
                  if re.fullmatch(rf"\.{re.escape(name)}\..+\.tmp", p.name))


def other_files(folder: Path, *expected: str) -> list[str]:
    """Files in ``folder`` besides the expected ones, temporaries and the markers."""
    return sorted(p.name for p in folder.iterdir()
                  if p.name not in expected and not p.name.startswith("stopped-")
                  and not p.name.endswith(".tmp"))


# --------------------------------------------------------------------------------------------
# write_text_atomic


WRITE = """
    from sfxeh.common.atomic import write_text_atomic
    write_text_atomic(Path("target.txt"), "the NEW contents\\n" * 200000)
"""


@pytest.mark.parametrize("stop", ["write", "fsync", "replace"])
def test_a_writer_killed_mid_write_leaves_the_old_file(tmp_path: Path, stop: str) -> None:
    target = tmp_path / "target.txt"
    target.write_text(OLD)
    os.chmod(target, 0o640)
    child, _ = start_writer(tmp_path, stop, WRITE)
    (temporary,) = temporaries(tmp_path, "target.txt")  # the write is under way, beside it
    assert end(child, signal.SIGKILL) == -signal.SIGKILL
    assert target.read_text() == OLD
    assert temporaries(tmp_path, "target.txt") == [temporary]  # the one residue of a kill
    assert other_files(tmp_path, "target.txt") == []
    left = (tmp_path / temporary).read_text()
    assert left == ("the NEW contents\n" * 200000)[: len(left)]  # a prefix, never a mixture
    # the next write goes through, keeps the mode, and leaves nothing of its own
    write_text_atomic(target, "newer\n")
    assert target.read_text() == "newer\n"
    assert oct(target.stat().st_mode & 0o777) == oct(0o640)
    assert temporaries(tmp_path, "target.txt") == [temporary]


@pytest.mark.parametrize("stop", ["write", "replace"])
def test_ctrl_c_mid_write_leaves_the_old_file_and_no_temporary(tmp_path: Path, stop: str) -> None:
    target = tmp_path / "target.txt"
    target.write_text(OLD)
    child, _ = start_writer(tmp_path, stop, WRITE)
    assert temporaries(tmp_path, "target.txt")
    assert end(child, signal.SIGINT) != 0  # KeyboardInterrupt went through the writer
    assert target.read_text() == OLD
    assert temporaries(tmp_path, "target.txt") == []


def test_a_first_write_killed_leaves_no_target_at_all(tmp_path: Path) -> None:
    child, _ = start_writer(tmp_path, "replace", WRITE)
    end(child, signal.SIGKILL)
    assert not (tmp_path / "target.txt").exists()  # never a half file under the real name


def test_a_huge_write_killed_at_a_random_moment_leaves_old_or_new_never_half(
        tmp_path: Path) -> None:
    """No patching: a real 40 MB write, killed as soon as its temporary file appears."""
    target = tmp_path / "target.txt"
    target.write_text(OLD)
    new = "0123456789abcdef" * (40 * 65536)
    child = subprocess.Popen(
        [sys.executable, "-c", "import sys; from sfxeh.common.atomic import write_text_atomic; "
         "write_text_atomic(sys.argv[1], '0123456789abcdef' * (40 * 65536))", str(target)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not temporaries(tmp_path, "target.txt") and child.poll() is None:
        assert time.monotonic() < deadline
    child.kill()
    child.wait(60)
    assert target.read_text() in (OLD, new)
    assert len(temporaries(tmp_path, "target.txt")) <= 1


# --------------------------------------------------------------------------------------------
# The shell's save and sfxeh cases export, through the command line


SHELL = """
    from sfxeh.cli import main
    main(["shell"])
"""


@pytest.mark.parametrize("stop", ["write", "replace"])
def test_the_shell_killed_while_saving_leaves_the_old_scenario(tmp_path: Path, stop: str) -> None:
    target = tmp_path / "session.yaml"
    target.write_text(OLD)
    child, _ = start_writer(tmp_path, stop, SHELL,
                            stdin=f"1 0 0\n0 1 0\n1 0 0\nsave {target}\nquit\n")
    assert temporaries(tmp_path, "session.yaml")
    end(child, signal.SIGKILL)
    assert target.read_text() == OLD
    assert len(temporaries(tmp_path, "session.yaml")) == 1
    assert other_files(tmp_path, "session.yaml") == []


def test_the_shell_interrupted_while_saving_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "session.yaml"
    target.write_text(OLD)
    child, _ = start_writer(tmp_path, "replace", SHELL,
                            stdin=f"1 0 0\n0 1 0\n1 0 0\nsave {target}\nquit\n")
    end(child, signal.SIGINT)
    assert target.read_text() == OLD
    assert temporaries(tmp_path, "session.yaml") == []


def _library_with_cases(path: Path, count: int) -> CaseLibrary:
    library = CaseLibrary(path)
    for index in range(count):
        library.record("hallway_door", "hallway_door", SIGNATURE,
                       [{"type": "sensor_malfunction", "sensors": ["ultrasonics"]}],
                       [("sensor_malfunction:ultrasonics", "prune")], "prune", None,
                       {"support": index / 10}, True)
    library.close()
    return library


@pytest.mark.parametrize("stop", ["write", "fsync", "replace"])
def test_cases_export_killed_mid_write_leaves_the_old_export(tmp_path: Path, stop: str) -> None:
    library = tmp_path / "cases.sqlite"
    _library_with_cases(library, 5)
    target = tmp_path / "cases.json"
    target.write_text(OLD)
    child, _ = start_writer(tmp_path, stop, f"""
        from sfxeh.cli import main
        main(["cases", "export", "--library", {str(library)!r}, "--output", "cases.json"])
    """)
    end(child, signal.SIGKILL)
    assert target.read_text() == OLD
    assert len(temporaries(tmp_path, "cases.json")) == 1
    # and done again, without a kill: the whole export, and the residue is only the old one
    done = subprocess.run([sys.executable, "-m", "sfxeh.cli", "cases", "export", "--library",
                           str(library), "--output", str(target)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    import json

    assert [case["belief"]["support"] for case in json.loads(target.read_text())] == [
        0.0, 0.1, 0.2, 0.3, 0.4]
    assert len(temporaries(tmp_path, "cases.json")) == 1


# --------------------------------------------------------------------------------------------
# The case library: SQLite transactions


RECORD = """
    from sfxeh.handling.caselibrary import CaseLibrary, Signature
    library = CaseLibrary(Path("cases.sqlite"))
    signature = Signature("door", ("high_conflict",), ("bw_camera", "ultrasonics"), ())
    library.record("hallway_door", "hallway_door", signature, [], [("k", "replace")],
                   "replace", None, {"support": 9.0}, False)
"""


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGINT])
def test_a_library_writer_killed_inside_its_transaction_loses_only_that_case(
        tmp_path: Path, how: signal.Signals) -> None:
    path = tmp_path / "cases.sqlite"
    _library_with_cases(path, 3)
    child, _ = start_writer(tmp_path, "commit", RECORD)
    end(child, how)
    with sqlite3.connect(path) as connection:
        assert connection.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    cases = CaseLibrary(path).cases()
    assert [c.belief["support"] for c in cases] == [0.0, 0.1, 0.2]  # not the uncommitted 9.0
    assert all(c.action == "prune" for c in cases)
    assert other_files(tmp_path, "cases.sqlite", "cases.sqlite-wal", "cases.sqlite-shm") == []
    # and the library takes new cases after the crash
    CaseLibrary(path).record("kb", "p", SIGNATURE, [], [], "prune", None, None, True)
    assert len(CaseLibrary(path).cases()) == 4


def test_library_writers_killed_at_random_moments_never_corrupt_it(tmp_path: Path) -> None:
    """Three writers recording in a loop, killed after a short while: every case that is there
    is whole (it parses), the file passes SQLite's integrity check, and nothing else appears."""
    path = tmp_path / "cases.sqlite"
    _library_with_cases(path, 1)
    loop = ("import sys\nfrom sfxeh.handling.caselibrary import CaseLibrary, Signature\n"
            "library = CaseLibrary(sys.argv[1])\n"
            "signature = Signature('door', ('high_conflict',), ('bw_camera',), ())\n"
            "while True:\n"
            "    library.record('kb', 'p', signature, [{'type': 'x', 'sensors': ['y' * 5000]}],"
            " [('k', 'prune')], 'prune', None, {'support': 1.0}, True)\n")
    for delay in (0.3, 0.5, 0.8):
        writers = [subprocess.Popen([sys.executable, "-c", loop, str(path)],
                                    stderr=subprocess.DEVNULL) for _ in range(3)]
        time.sleep(delay)
        for writer in writers:
            writer.kill()
        for writer in writers:
            writer.wait(60)
        with sqlite3.connect(path) as connection:
            assert connection.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        cases = CaseLibrary(path).cases()
        assert cases[0].action == "prune" and cases[0].belief == {"support": 0.0}
        assert all(c.causes == [{"type": "x", "sensors": ["y" * 5000]}] for c in cases[1:])
    assert other_files(tmp_path, "cases.sqlite", "cases.sqlite-wal", "cases.sqlite-shm") == []


# --------------------------------------------------------------------------------------------
# Files that are not ours stay untouched: what a writer may replace


def _fifo(folder: Path) -> Path:
    os.mkfifo(folder / "target")
    return folder / "target"


def _folder(folder: Path) -> Path:
    (folder / "target").mkdir()
    return folder / "target"


def _broken_link(folder: Path) -> Path:
    (folder / "target").symlink_to(folder / "nowhere")
    return folder / "target"


def _link_loop(folder: Path) -> Path:
    (folder / "target").symlink_to("target")
    return folder / "target"


def _missing_folder(folder: Path) -> Path:
    return folder / "no_such_folder" / "target"


#: (how to make the target, words the refusal must contain)
NOT_OURS = [(_fifo, "a FIFO"), (_folder, "a directory"), (_broken_link, "a broken symbolic link"),
            (_link_loop, "a symbolic link loop"), (_missing_folder, "does not exist")]


def _snapshot(folder: Path) -> dict[str, tuple[int, str]]:
    """Every entry of the folder (recursively) with its kind: what a refused write must keep."""
    out = {}
    for path in sorted(folder.rglob("*")):
        info = os.lstat(path)
        out[str(path.relative_to(folder))] = (stat.S_IFMT(info.st_mode),
                                              os.readlink(path) if path.is_symlink() else "")
    return out


def _save_in_shell(target: Path) -> str:
    """The shell's ``save`` after the Figure 5 run; the warning it printed ('' if none)."""
    from test_shell import FIGURE_5, drive

    _, console, _ = drive([*FIGURE_5, f"save {target}", "quit"])
    return " ".join(console.warned)


def _writers(tmp_path: Path) -> dict[str, Any]:
    """Each writer as a function of the target: its complaint ('' when it wrote)."""
    library = tmp_path / "cases.sqlite"
    _library_with_cases(library, 2)

    def atomic(target: Path) -> str:
        try:
            write_text_atomic(target, "new\n")
        except PathError as exc:
            return str(exc)
        return ""

    def cli(*args: str) -> Any:
        def write(target: Path) -> str:
            result = CliRunner().invoke(main, [*args, str(target)])
            assert result.exit_code in (0, 2), result.output
            assert (result.exit_code == 2) == bool(result.stderr), result.stderr
            return result.stderr
        return write

    return {"write_text_atomic": atomic,
            "cases export --output": cli("cases", "export", "--library", str(library), "--output"),
            "plan --output": cli("plan", "hallway_door", "--format", "svg", "--output"),
            "plan --format png --output": cli("plan", "hallway_door", "--format", "png", "-o"),
            "shell save": _save_in_shell}


WRITERS = ["write_text_atomic", "cases export --output", "plan --output",
           "plan --format png --output", "shell save"]


@pytest.mark.parametrize("make, words", NOT_OURS, ids=[m.__name__[1:] for m, _ in NOT_OURS])
@pytest.mark.parametrize("writer", WRITERS)
def test_regression_writers_refuse_what_is_not_a_regular_file_and_leave_it_as_it_was(
        tmp_path: Path, writer: str, make: Any, words: str) -> None:
    out = tmp_path / "out"
    out.mkdir()
    target = make(out)
    before = _snapshot(out)
    complaint = _writers(tmp_path)[writer](target)
    assert words in complaint, complaint
    assert str(target.name) in complaint
    assert _snapshot(out) == before  # the FIFO is a FIFO, no temporary, no folder created


@pytest.mark.parametrize("writer", WRITERS)
def test_writers_follow_a_symbolic_link_and_replace_its_target(tmp_path: Path,
                                                               writer: str) -> None:
    real_folder = tmp_path / "real"
    real_folder.mkdir()
    real = real_folder / "file"
    real.write_text(OLD)
    link = tmp_path / "link"
    link.symlink_to(real)
    assert _writers(tmp_path)[writer](link) == ""
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_bytes() != OLD.encode() and real.stat().st_size > 0
    assert temporaries(real_folder, "file") == [] and temporaries(tmp_path, "link") == []


def _no_writing(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test at the first step of a write: refusals must come before any of them."""
    import tempfile

    import sqlite3 as sqlite

    def forbidden(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError(f"a write was started: {args}")

    monkeypatch.setattr(tempfile, "mkstemp", forbidden)
    monkeypatch.setattr(os, "replace", forbidden)
    monkeypatch.setattr(sqlite, "connect", forbidden)


def test_regression_dev_null_is_refused_before_anything_is_written(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """As root, ``--output /dev/null`` once replaced the system's null device by a file.

    /dev/null itself is the target here, but no write can start: mkstemp, os.replace and
    sqlite3.connect fail the test if they are called."""
    library = tmp_path / "cases.sqlite"
    _library_with_cases(library, 1)
    _no_writing(monkeypatch)
    with pytest.raises(PathError, match="is a character device"):
        write_text_atomic("/dev/null", "x")
    for args in (["cases", "export", "--library", str(library), "--output", "/dev/null"],
                 ["plan", "hallway_door", "-o", "/dev/null"],
                 ["cases", "list", "--library", "/dev/null"],
                 ["run", "--learn", "--library", "/dev/null", str(REPO / "scenarios" / "01_dim_lights.yaml")]):
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 2, (args, result.output)
        assert "'/dev/null': it is a character device" in result.stderr, result.stderr
        assert result.stdout == ""
    assert "/dev/null is a character device" in _save_in_shell(Path("/dev/null"))
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_a_library_at_a_fifo_creates_no_journal_beside_it(tmp_path: Path) -> None:
    fifo = tmp_path / "cases.sqlite"
    os.mkfifo(fifo)
    result = CliRunner().invoke(main, ["cases", "list", "--library", str(fifo)])
    assert result.exit_code == 2
    assert "it is a FIFO" in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cases.sqlite"]


@pytest.mark.parametrize("command", [["cases", "list"], ["cases", "export"],
                                     ["run", "--learn", str(REPO / "scenarios" / "01_dim_lights.yaml")]])
def test_regression_a_mistyped_library_path_creates_no_folders(tmp_path: Path,
                                                               command: list[str]) -> None:
    mistyped = tmp_path / "caes" / "cases.sqlite"
    result = CliRunner().invoke(main, [*command, "--library", str(mistyped)])
    assert result.exit_code == 2, result.output
    assert f"folder {tmp_path / 'caes'} does not exist (folders are not created)" in result.stderr
    assert list(tmp_path.iterdir()) == []
    # the same path given through the environment is refused the same way
    result = CliRunner().invoke(main, command, env={"SFXEH_CASE_LIBRARY": str(mistyped)})
    assert result.exit_code == 2 and "does not exist" in result.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_library_that_is_a_link_is_followed_and_its_journal_lives_beside_its_target(
        tmp_path: Path) -> None:
    (tmp_path / "store").mkdir()
    real = tmp_path / "store" / "cases.sqlite"
    _library_with_cases(real, 2)
    link = tmp_path / "cases.sqlite"
    link.symlink_to(real)
    result = CliRunner().invoke(main, ["cases", "list", "--library", str(link)])
    assert result.exit_code == 0, result.output
    assert len(result.stdout.splitlines()) == 3  # the header and two cases
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cases.sqlite", "store"]


def test_a_dash_is_stdout(tmp_path: Path) -> None:
    library = tmp_path / "cases.sqlite"
    _library_with_cases(library, 2)
    exported = CliRunner().invoke(main, ["cases", "export", "--library", str(library),
                                         "--output", "-"])
    assert exported.exit_code == 0 and len(json.loads(exported.stdout)) == 2
    svg = CliRunner().invoke(main, ["plan", "hallway_door", "--format", "svg", "-o", "-"])
    assert svg.exit_code == 0 and "<svg" in svg.stdout
    png = CliRunner().invoke(main, ["plan", "hallway_door", "--format", "png", "-o", "-"])
    assert png.exit_code == 0 and png.stdout_bytes.startswith(b"\x89PNG\r\n\x1a\n")
    assert not (tmp_path / "-").exists() and not Path("-").exists()


@pytest.mark.parametrize("command", [["cases", "export"], ["plan"], ["cases", "list"], ["run"],
                                     ["cases", "forget"]])
def test_every_option_naming_a_file_to_write_says_links_are_followed(command: list[str]) -> None:
    shown = CliRunner().invoke(main, [*command, "--help"])
    assert shown.exit_code == 0
    text = " ".join(shown.stdout.split())
    assert "A symbolic link is followed" in text and "FIFO or device is refused" in text

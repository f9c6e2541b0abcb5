"""Run Python in a child process with a memory and a time bound, for reproducers that on a
regression would hang or take the machine's memory: the child's exit status, output and peak
resident memory come back.

The peak is the child's own ``VmHWM`` (/proc/self/status), which it writes as it exits: the
rusage of a forked child counts the memory of the process it was forked from (Linux keeps the
high-water mark of the copy it replaced at exec), so a test run late in a big pytest process saw
the parent's size, not the child's.  A child that does not get to write it (killed) falls back
to its rusage."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]

#: Runs ``python ARGS`` (a ``-c CODE`` or a script) and, at exit, writes the process's peak
#: resident memory in kB (VmHWM, of its own address space since exec) to the file the
#: environment names.
_PEAK_WRAPPER = """
import atexit, os, runpy, sys
_path = os.environ.pop("SFXEH_TEST_PEAK_FILE")
def _peak():
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                with open(_path, "w") as out:
                    out.write(line.split()[1])
atexit.register(_peak)
_args = sys.argv[1:]
if _args[0] == "-c":
    sys.argv = ["-c", *_args[2:]]
    exec(compile(_args[1], "<string>", "exec"), {"__name__": "__main__"})
else:
    sys.argv = _args
    runpy.run_path(_args[0], run_name="__main__")
"""


@dataclass(frozen=True)
class Bounded:
    code: int | None  # None: it did not end within the time bound (it was killed)
    stdout: str
    stderr: str
    peak_bytes: int  # the child's peak resident memory


def run_bounded(args: list[str], *, memory: int = 2 << 30, timeout: float = 120.0,
                cwd: str | Path | None = None, env: dict[str, str] | None = None) -> Bounded:
    """``python ARGS`` in a session of its own under RLIMIT_AS = ``memory``; after ``timeout``
    seconds its whole process group is killed."""

    def limit() -> None:
        os.setsid()
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err, \
            tempfile.TemporaryDirectory() as scratch:
        peak_file = Path(scratch) / "peak"
        process = subprocess.Popen([sys.executable, "-c", _PEAK_WRAPPER, *args], stdout=out,
                                   stderr=err, stdin=subprocess.DEVNULL, cwd=cwd or REPO,
                                   preexec_fn=limit,
                                   env={**os.environ, **(env or {}),
                                        "SFXEH_TEST_PEAK_FILE": str(peak_file)})
        deadline = time.monotonic() + timeout
        code: int | None = None
        usage = None
        while True:
            pid, status, usage = os.wait4(process.pid, os.WNOHANG)
            if pid:
                code = os.waitstatus_to_exitcode(status)
                break
            if time.monotonic() > deadline:
                os.killpg(process.pid, 9)
                _, _, usage = os.wait4(process.pid, 0)
                break
            time.sleep(0.05)
        process.returncode = code if code is not None else -9
        try:
            os.killpg(process.pid, 9)  # whatever it left behind in its group
        except ProcessLookupError:
            pass
        out.seek(0)
        err.seek(0)
        written = peak_file.read_text() if peak_file.exists() else ""
        peak = int(written) * 1024 if written.strip().isdigit() else usage.ru_maxrss * 1024
        return Bounded(code, out.read(), err.read(), peak)


def cli(*args: str) -> list[str]:
    """The argument list that runs ``sfxeh ARGS`` in a child Python."""
    return ["-c", "import sys; from sfxeh.cli import main; sys.exit(main())", *args]

"""Run Python in a child process with a memory and a time bound, for reproducers that on a
regression would hang or take the machine's memory: the child's exit status, output and peak
resident memory (from its own rusage) come back."""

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

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        process = subprocess.Popen([sys.executable, *args], stdout=out, stderr=err,
                                   stdin=subprocess.DEVNULL, cwd=cwd or REPO, preexec_fn=limit,
                                   env={**os.environ, **(env or {})})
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
        return Bounded(code, out.read(), err.read(), usage.ru_maxrss * 1024)


def cli(*args: str) -> list[str]:
    """The argument list that runs ``sfxeh ARGS`` in a child Python."""
    return ["-c", "import sys; from sfxeh.cli import main; sys.exit(main())", *args]

"""Atomic file writes: a reader (or a crash) sees the old file or the new one, never half of one.

The text goes to a temporary file in the target's own folder (so that the final rename stays on one
file system), is flushed to disk, and then replaces the target with :func:`os.replace`, which is
atomic on POSIX and Windows.  A file that already exists keeps its permission bits; a new one gets
the ordinary ``0o666 & ~umask``, not the private ``0o600`` of :func:`tempfile.mkstemp`.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path
from typing import Callable


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path: str | Path, text: str, encoding: str = "utf-8",
                      check: Callable[[Path], None] | None = None) -> Path:
    """Write ``text`` to ``path`` atomically and return the path written.

    ``check``, when given, is called with the complete temporary file (in the target's folder, so
    relative paths inside it resolve as they will in the target) before it replaces the target;
    whatever it raises propagates and the target is left untouched.  :class:`OSError` (the target
    also untouched) means the folder is missing or not writable, or the disk is full.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        mode = stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    handle, temp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(handle, "w", encoding=encoding, newline="") as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temp_name, mode)
        if check is not None:
            check(Path(temp_name))
        os.replace(temp_name, target)
    except BaseException:
        try:
            os.unlink(temp_name)
        except FileNotFoundError:
            pass
        raise
    return target


__all__ = ["write_text_atomic"]

"""Atomic file writes: a reader (or a crash) sees the old file or the new one, never half of one.

The text goes to a temporary file in the target's own folder (so that the final rename stays on one
file system), is flushed to disk, and then replaces the target with :func:`os.replace`, which is
atomic on POSIX and Windows.  A file that already exists keeps its permission bits; a new one gets
the ordinary ``0o666 & ~umask``, not the private ``0o600`` of :func:`tempfile.mkstemp`.

Only files that are ours to replace are written (:func:`sfxeh.common.files.output_target`): a regular
file or a new path in an existing folder.  A symbolic link is followed: its target is replaced
atomically and the link stays.  A FIFO, a device node, a folder, a broken link or a missing
folder is refused with :class:`~sfxeh.common.errors.PathError` before anything is written (renaming over
``/dev/null`` would replace the system's null device by a regular file).
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path
from typing import Callable

from .errors import InputError, PathError
from .files import output_target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path: str | Path, text: str, encoding: str = "utf-8",
                      check: Callable[[Path], None] | None = None) -> Path:
    """Write ``text`` to ``path`` atomically and return the path written (a link's target).

    ``check``, when given, is called with the complete temporary file (in the target's folder, so
    relative paths inside it resolve as they will in the target) before it replaces the target;
    whatever it raises propagates and the target is left untouched.  :class:`PathError` means the
    path is not ours to replace (see the module); :class:`OSError` (the target also untouched)
    that the folder is not writable, or the disk is full.
    """
    return write_atomic(path, text.encode(encoding), check)


def write_atomic(path: str | Path, data: bytes,
                 check: Callable[[Path], None] | None = None) -> Path:
    """:func:`write_text_atomic` for bytes (a PNG picture)."""
    target = output_target(path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        mode = stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    handle, temp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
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


def write_output(path: str | Path, content: str | bytes) -> Path:
    """Write a command's output file (text as UTF-8) atomically; the path written.

    For the command line: what keeps the file from being written is the user's to fix, so it is
    an :class:`~sfxeh.common.errors.InputError` naming the file (PathError for what it is).
    """
    data = content.encode("utf-8") if isinstance(content, str) else content
    doing = "cannot write output file"
    try:
        return write_atomic(path, data)
    except PathError as exc:
        raise PathError(exc.path, exc.problem, doing, exc.missing) from None
    except OSError as exc:
        raise InputError(f"{doing} {str(path)!r}: "
                         f"{exc.strerror or exc}") from None


__all__ = ["write_atomic", "write_output", "write_text_atomic"]

"""Files sfxeh reads and writes: what a path is, bounded reads, and the targets writers may replace.

Every input file (scenarios, knowledge-base YAML, images, range scans) is read through
:func:`read_input`, which accepts only regular files and never more than a size limit: a FIFO
would block for ever, ``/dev/zero`` never ends, a device node is not ours to open.  Every output
file is checked by :func:`output_target` before anything is written, so an atomic writer never
replaces a FIFO, a device node or a folder by a regular file.  Both name what the path is in
their messages (:func:`describe`): a directory, a FIFO, a device, a broken link, a link loop, a
name too long for the file system; not "not found" for all of them.

Symbolic links are followed, for reading and for writing: writing to a link writes its target
(atomically, in the target's folder), and the link stays a link.  A link whose target is missing
is refused for writing (it says where it points), as is a link to anything but a regular file.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import BinaryIO, Iterable

from .errors import PathError

#: What may be written: a regular file, or a new path in an existing folder.
WRITABLE = "sfxeh writes only to a regular file or a new path"


#: Each kind of file system object a path may name, in words.
_KINDS = ((stat.S_ISREG, "a regular file"), (stat.S_ISDIR, "a directory"),
          (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def _kind_of_mode(mode: int) -> str:
    for test, words in _KINDS:
        if test(mode):
            return words
    return "not a regular file"  # pragma: no cover - door files and the like


def _error_words(exc: OSError, path: str) -> str:
    """What an OSError from stat or open says about the path, in words."""
    return _error(exc, path)[0]


def _error(exc: OSError, path: str) -> tuple[str, bool]:
    """What an OSError from stat or open says about the path, in words, and whether the path
    names nothing at all (not even a broken link)."""
    code = exc.errno
    if code == errno.ENOENT:
        try:
            target = os.readlink(path)
        except OSError:
            return "not found", True
        return f"a broken symbolic link (to {target!r}, which does not exist)", False
    if code == errno.ELOOP:
        return "a symbolic link loop (a link that leads back to itself)", False
    if code == errno.ENAMETOOLONG:
        return "a name too long for the file system", False
    if code == errno.ENOTDIR:
        return "not found (a part of the path before the last is a file, not a folder)", False
    if code in (errno.EACCES, errno.EPERM):
        return "not accessible (permission denied)", False
    return f"not accessible ({exc.strerror or exc})", False


def describe(path: str | os.PathLike[str]) -> str:
    """What is at ``path``, symbolic links followed: "a regular file", "a FIFO (named pipe)",
    "a broken symbolic link (to 'x', which does not exist)", "not found"..."""
    return described(path)[0]


def described(path: str | os.PathLike[str]) -> tuple[str, bool]:
    """:func:`describe`, and whether the path names nothing at all (decide on that, not on the
    words)."""
    text = os.fspath(path)
    try:
        return _kind_of_mode(os.stat(text).st_mode), False
    except OSError as exc:
        return _error(exc, text)
    except ValueError:  # a NUL character in the name
        return "not a valid path (it contains a NUL character)", False


def is_regular_file(path: str | os.PathLike[str]) -> bool:
    """True for a regular file (links followed); False for anything else, never an exception."""
    try:
        return stat.S_ISREG(os.stat(os.fspath(path)).st_mode)
    except (OSError, ValueError):
        return False


def is_directory(path: str | os.PathLike[str]) -> bool:
    """True for a directory (links followed); False for anything else, never an exception."""
    try:
        return stat.S_ISDIR(os.stat(os.fspath(path)).st_mode)
    except (OSError, ValueError):
        return False


def size_words(count: int) -> str:
    """A byte count for messages: '1.5 MiB'."""
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if count >= scale:
            return f"{count / scale:.1f} {unit}"
    return f"{count} bytes"


def input_problem(path: str | os.PathLike[str], limit: int) -> str | None:
    """Why ``path`` cannot be read as an input of at most ``limit`` bytes, or None."""
    found = _input_problem(path, limit)
    return found[0] if found is not None else None


def _input_problem(path: str | os.PathLike[str], limit: int) -> tuple[str, bool] | None:
    """:func:`input_problem`, and whether the path names nothing at all."""
    text = os.fspath(path)
    try:
        info = os.stat(text)
    except OSError as exc:
        words, missing = _error(exc, text)
        return f"is {words}", missing
    except ValueError:
        return "is not a valid path (it contains a NUL character)", False
    if not stat.S_ISREG(info.st_mode):
        return f"is {_kind_of_mode(info.st_mode)}, not a regular file", False
    if info.st_size > limit:
        return (f"is {size_words(info.st_size)}, more than the limit of {size_words(limit)}",
                False)
    return None


def open_input(path: str | os.PathLike[str], limit: int) -> BinaryIO:
    """A regular file of at most ``limit`` bytes, open for reading; :class:`PathError` otherwise.

    The file is checked before it is opened (a device is never opened) and again on the open
    descriptor (opened without blocking, so a FIFO swapped in meanwhile cannot hang the read).
    """
    text = os.fspath(path)
    problem = _input_problem(text, limit)
    if problem is not None:
        raise PathError(text, problem[0], missing=problem[1])
    try:
        descriptor = os.open(text, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0)
                             | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0))
    except OSError as exc:  # it vanished since, or is no longer what it was
        words, missing = _error(exc, text)
        raise PathError(text, f"is {words}", missing=missing) from None
    try:
        mode = os.fstat(descriptor).st_mode
    except OSError as exc:  # pragma: no cover - fstat of an open descriptor does not fail
        os.close(descriptor)
        raise PathError(text, f"cannot be read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        os.close(descriptor)
        raise PathError(text, f"is {_kind_of_mode(mode)}, not a regular file")
    return os.fdopen(descriptor, "rb")


def read_input(path: str | os.PathLike[str], limit: int) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (see :func:`open_input`); never
    more than ``limit`` bytes are read, whatever the file claims its size is."""
    text = os.fspath(path)
    chunks: list[bytes] = []
    total = 0
    with open_input(text, limit) as stream:
        try:  # in pieces: read(limit + 1) would reserve the whole limit at once
            while total <= limit:
                chunk = stream.read(min(1 << 20, limit + 1 - total))
                if not chunk:
                    break
                chunks.append(chunk)
                total += len(chunk)
        except OSError as exc:
            raise PathError(text, f"cannot be read: {exc.strerror or exc}") from None
    if total > limit:
        raise PathError(text, f"is more than the limit of {size_words(limit)}")
    return b"".join(chunks)


def output_target(path: str | os.PathLike[str]) -> Path:
    """The file a writer may replace for ``path`` (a symbolic link's target); else PathError.

    Accepted: a regular file, a link (through any chain) to a regular file, or a new name in an
    existing folder.  Refused, before anything is written: a directory, a FIFO, a device, a
    socket, a broken link, a link loop, a missing folder (it is not created: a mistyped path
    should not leave folders behind).
    """
    text = os.fspath(path)
    if text == "":
        raise PathError(text, "is empty: give a file name")
    try:
        os.lstat(text)
    except FileNotFoundError:
        folder = os.path.dirname(text) or "."
        if not is_directory(folder):
            what, missing = described(folder)
            what = "does not exist" if missing else f"is {what}"
            raise PathError(text, f"cannot be created: folder {folder} {what} (folders are "
                            "not created)") from None
        return Path(text)
    except ValueError:
        raise PathError(text, "is not a valid path (it contains a NUL character)") from None
    except OSError as exc:
        raise PathError(text, f"is {_error_words(exc, text)}") from None
    try:
        info = os.stat(text)
    except OSError as exc:
        raise PathError(text, f"is {_error_words(exc, text)}; {WRITABLE}") from None
    if not stat.S_ISREG(info.st_mode):
        raise PathError(text, f"is {_kind_of_mode(info.st_mode)}; {WRITABLE}")
    return Path(os.path.realpath(text)) if os.path.islink(text) else Path(text)


def _real(path: str | os.PathLike[str]) -> str:
    try:
        return os.path.realpath(os.fspath(path))
    except (OSError, ValueError):
        return os.path.abspath(os.fspath(path))


def overlaps_input(output: str | os.PathLike[str],
                   inputs: Iterable[str | os.PathLike[str]]) -> str | None:
    """The input that writing ``output`` would replace, or None.

    Links are followed on both sides.  ``output`` replaces an input when it is that input, when
    it names something that exists inside an input folder (a bag's ``.mcap``), or when it is a
    folder holding an input (replacing the folder replaces the input).  A new name inside an
    input folder replaces nothing."""
    target = _real(output)
    for given in inputs:
        source = _real(given)
        if target == source:
            return os.fspath(given)
        if target.startswith(source.rstrip(os.sep) + os.sep) and os.path.lexists(target):
            return os.fspath(given)
        if source.startswith(target.rstrip(os.sep) + os.sep):
            return os.fspath(given)
    return None


def refuse_input(output: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str]],
                 doing: str = "cannot write output file") -> None:
    """PathError (before anything is written) when writing ``output`` would replace one of the
    command's ``inputs``: nothing sfxeh writes replaces its own input."""
    found = overlaps_input(output, inputs)
    if found is not None:
        same = _real(output) == _real(found)
        what = "is the input" if same else ("is inside the input" if _real(output).startswith(
            _real(found)) else "holds the input")
        raise PathError(os.fspath(output), f"{what} {found!r}: sfxeh never writes over what it "
                        "reads; give another path", doing)


def owned_path(root: str | os.PathLike[str], path: str | os.PathLike[str]) -> Path:
    """``path`` inside the folder ``root`` that sfxeh owns (a campaign's out folder), checked:
    PathError when it, or a folder on the way from ``root`` to it, is a symbolic link, since
    writing through a link planted there would write outside ``root``.  ``root`` itself may be
    a link (the user named it)."""
    base = Path(root)
    target = Path(path)
    try:
        parts = target.relative_to(base).parts
    except ValueError:
        raise PathError(str(target), f"is not inside {str(base)!r}") from None
    current = base
    for part in parts:
        current = current / part
        try:
            if stat.S_ISLNK(os.lstat(current).st_mode):
                raise PathError(str(current), f"is a symbolic link (to {os.readlink(current)!r}) "
                                f"inside the folder {str(base)!r} that sfxeh writes: nothing is "
                                "written through it; remove the link")
        except FileNotFoundError:
            break
        except PathError:
            raise
        except OSError as exc:
            raise PathError(str(current), f"is {_error_words(exc, str(current))}") from None
    return target


__all__ = ["describe", "described", "input_problem", "is_directory", "is_regular_file", "open_input",
           "output_target", "overlaps_input", "owned_path", "read_input", "refuse_input",
           "size_words"]

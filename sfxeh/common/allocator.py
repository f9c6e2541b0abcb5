"""The C allocator's setting for a process that runs cases: freed buffers kept for reuse.

A case injects faults into camera frames and range scans, extracts features from them and runs
the handler's tests on them: many NumPy buffers of hundreds of kilobytes, allocated and freed
again for every case.  glibc's ``malloc`` serves a buffer above its mmap threshold (128 KiB at
start, raised as large blocks are freed) with a fresh ``mmap`` and gives it back with ``munmap``
on ``free``, and hands the top of the heap back to the system once more than the trim threshold
is free; the next case then page-faults the same memory in again, a page at a time.  With the
thresholds fixed high (:data:`TRIM_THRESHOLD`, :data:`MMAP_THRESHOLD`) a process keeps what it
freed and the next case reuses it: the same results, fewer page faults
(benchmarks/README.md, "The allocator setting").

The setting was first written to undo Dask's ``MALLOC_TRIM_THRESHOLD_=65536`` (its nanny sets it
for its workers, where it made the camera injectors five times slower), and so applied only
when that variable was set; but glibc's default thresholds cost the serial executor and local
worker processes the same kind of page faults, only fewer.  So every process that runs cases
applies it once, before its first case, whatever its environment (the campaign's
``runner_for``).  It changes how fast memory comes back, never what a case computes.

glibc only (``mallopt``); elsewhere nothing is done and :func:`keep_freed_memory` says so.
"""

from __future__ import annotations

import ctypes
import logging

_log = logging.getLogger(__name__)

#: glibc's ``mallopt`` parameter numbers (malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: Free memory at the top of the heap kept before any is handed back: 256 MiB.
TRIM_THRESHOLD = 256 * 1024 * 1024
#: Blocks from this size on get an mmap of their own (glibc's largest allowed on 64 bits).
MMAP_THRESHOLD = 32 * 1024 * 1024

_applied: bool | None = None


def keep_freed_memory() -> bool:
    """Set the thresholds in this process (once; later calls return the first answer): True
    when glibc took them, False where there is no glibc ``mallopt`` or it refused."""
    global _applied
    if _applied is not None:
        return _applied
    _applied = False
    try:
        libc = ctypes.CDLL(None)  # the process's own symbols: the C library's among them
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        _log.debug("no glibc mallopt here: the allocator keeps its own thresholds")
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    # mallopt answers 1 on success, 0 on a refused value
    _applied = bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD)) and \
        bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD))
    if not _applied:
        _log.debug("glibc refused the allocator thresholds")
    return _applied


def applied() -> bool:
    """Whether :func:`keep_freed_memory` has set the thresholds in this process."""
    return bool(_applied)


__all__ = ["MMAP_THRESHOLD", "TRIM_THRESHOLD", "applied", "keep_freed_memory"]

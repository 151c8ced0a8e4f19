"""Give the memory a finished job freed back to the operating system.

glibc's allocator keeps freed heap memory for reuse, and raises its mmap threshold after a
large array is freed, so later large arrays come from the heap too and stay held after they
are freed. A worker that ran real-data jobs (traces, metrics, figures) then holds ~760 MB of
which ~170 MB is free heap (one process, five jobs on ``../shared/data/real``: 760 MB
plateau, 595 MB with ``malloc_trim`` after each job, same CPU time; ``MALLOC_MMAP_THRESHOLD_``
fixed at 128 kB gave 575 MB but +30-70 % CPU from page faults). loky's leak guard replaces a
worker whose memory grew 300 MB past its size after its first task, and the new worker
imports the job stack again (~4 s of CPU): keeping the freed memory out of a worker's size
keeps its workers.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import functools


@functools.lru_cache(maxsize=1)
def _malloc_trim():
    """glibc's ``malloc_trim``, or None (another C library, another OS)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        trim = libc.malloc_trim
    except (OSError, AttributeError):
        return None
    trim.argtypes, trim.restype = [ctypes.c_size_t], ctypes.c_int
    return trim


def release_freed_memory() -> bool:
    """Return free heap pages to the OS (glibc ``malloc_trim(0)``: a few ms); False where
    there is no such call."""
    trim = _malloc_trim()
    if trim is None:
        return False
    trim(0)
    return True

"""Memory a long-running server gives back. glibc keeps the freed blocks of large numpy arrays in
its heaps (its mmap threshold rises after the first large free, and every thread gets an arena):
eight 35 MB uploads left an API process at 3.0 GB of RSS although it held 0.6 GB. With the mmap
threshold fixed at 128 KiB and two arenas, arrays freed after a parse go back to the system."""

from __future__ import annotations

import ctypes
import os

M_MMAP_THRESHOLD, M_ARENA_MAX = -3, -8  # glibc's mallopt parameters (malloc.h)
MMAP_THRESHOLD, ARENA_MAX = 128 * 1024, 2


def give_back_freed_memory() -> bool:
    """Set glibc's malloc to return large freed blocks, for this process (mallopt) and the worker
    processes it starts (MALLOC_* variables). False where the C library is not glibc."""
    os.environ.setdefault("MALLOC_MMAP_THRESHOLD_", str(MMAP_THRESHOLD))
    os.environ.setdefault("MALLOC_ARENA_MAX", str(ARENA_MAX))
    try:
        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(libc.mallopt(M_ARENA_MAX, ARENA_MAX))
    except (OSError, AttributeError):
        return False

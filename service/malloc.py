"""What the service asks of the C allocator (glibc; a no-op elsewhere).

glibc gives each thread that contends for the heap an arena of its own, up to eight per
CPU, and keeps the memory freed in an arena for reuse by that arena. A server that runs
its requests on a pool of 40 threads thus holds the high-water mark of many arenas. Two
arenas are enough for a process whose Python threads take turns on the GIL (measured:
the server and its workers 10-19 MiB smaller, in PSS, after 2,000 concurrent GETs and a
60 s 48 kHz upload, at the same throughput).
"""

from __future__ import annotations

import ctypes

_M_ARENA_MAX = -8  # mallopt parameter, <malloc.h>


def _libc() -> ctypes.CDLL | None:
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:  # not glibc
        return None
    return libc if hasattr(libc, "mallopt") and hasattr(libc, "malloc_trim") else None


def limit_arenas(n: int = 2) -> bool:
    """At most ``n`` malloc arenas for this process (call before threads start)."""
    libc = _libc()
    return bool(libc is not None and libc.mallopt(_M_ARENA_MAX, n) == 1)


def give_back_memory() -> None:
    """Return the free pages of every arena to the system (after a long record)."""
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)

"""What the service asks of the C allocator (glibc; a no-op elsewhere), and of the FFT
plan cache.

glibc gives each thread that contends for the heap an arena of its own, up to eight per
CPU, and keeps the memory freed in an arena for reuse by that arena. A server that runs
its requests on a pool of 40 threads thus holds the high-water mark of many arenas. Two
arenas are enough for a process whose Python threads take turns on the GIL (measured:
the server and its workers 10-19 MiB smaller, in PSS, after 2,000 concurrent GETs and a
60 s 48 kHz upload, at the same throughput).
"""

from __future__ import annotations

import ctypes

import numpy as np
import scipy.fft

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
    """Drop the cached FFT plans, then return the free pages of every arena to the
    system (after a long record)."""
    drop_fft_plans()
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)


# scipy.fft's pocketfft keeps the plans (twiddle factors) of the last 16 transform lengths
# of each kind; it has no call to empty that cache, and its author's advice is to run
# transforms of small lengths, which push the large ones out (scipy issue 5986).
_FFT_PLAN_CACHE = 16


def drop_fft_plans() -> None:
    """Evict the FFT plans a diagnosis left cached.

    A long record's transforms (the block's spectrum, each level's band envelopes, the
    averaging segments) leave plans of tens of MiB in the worker that ran it, held until
    16 other lengths of the same kind are used. Transforms of 16 tiny lengths of each
    kind (real and complex, double precision, the only ones the model uses) evict them
    in about a millisecond; the next diagnosis plans its lengths again, which costs less.
    """
    for n in range(2, 2 + _FFT_PLAN_CACHE):
        ones = np.ones(n)
        scipy.fft.irfft(scipy.fft.rfft(ones), n)
        scipy.fft.ifft(scipy.fft.fft(ones.astype(complex)))

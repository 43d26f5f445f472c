"""The allocator settings of the server process."""

from __future__ import annotations

import platform
import subprocess
import sys

import pytest

glibc = pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc only")


@glibc
def test_arena_limit_is_accepted_and_memory_given_back() -> None:
    # in a child: the setting is for the life of the process
    code = (
        "from service.malloc import limit_arenas, give_back_memory\n"
        "assert limit_arenas(2)\n"
        "give_back_memory()\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ok"


@glibc
def test_dropping_the_fft_plans_gives_their_memory_back() -> None:
    # a long transform leaves its plan cached (tens of MiB for 2**21 points); in a child,
    # so that nothing else this test process did is counted
    code = (
        "import gc, numpy as np, scipy.fft\n"
        "from service.malloc import give_back_memory\n"
        "def rss_mib():\n"
        "    for line in open('/proc/self/status'):\n"
        "        if line.startswith('VmRSS'):\n"
        "            return int(line.split()[1]) / 1024\n"
        "x = np.random.default_rng(0).standard_normal(2**21 + 6)\n"
        "scipy.fft.irfft(scipy.fft.rfft(x), x.size)\n"
        "scipy.fft.ifft(scipy.fft.fft(x.astype(complex)))\n"
        "del x; gc.collect()\n"
        "import ctypes; ctypes.CDLL('libc.so.6').malloc_trim(0)\n"
        "held = rss_mib()\n"
        "give_back_memory()\n"
        "print(held - rss_mib())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert float(out.stdout) > 8.0  # MiB the plans of that length held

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

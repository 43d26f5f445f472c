"""The live-server harness itself: it starts, answers /health, dies on SIGKILL, restarts."""

from __future__ import annotations

import httpx
import psutil
import pytest
from bcm_live import LiveServer, parse_key


def test_live_server_restarts_after_sigkill(live_server: LiveServer) -> None:
    assert httpx.get(f"{live_server.url}/health").json()["status"] == "ok"
    first_pid = live_server.pid
    live_server.kill()
    assert not psutil.pid_exists(first_pid) or psutil.Process(first_pid).status() == "zombie"
    with pytest.raises(httpx.ConnectError):
        httpx.get(f"{live_server.url}/health", timeout=2.0)
    live_server.start()
    assert live_server.pid != first_pid
    assert httpx.get(f"{live_server.url}/health").json() == {"status": "ok", "database": "ok"}
    assert live_server.rss_bytes() > 10_000_000


@pytest.mark.parametrize(
    ("stdout", "key"),
    [
        ("bcm_abcdefghijklmnopqrstuvwxyz012345\n", "bcm_abcdefghijklmnopqrstuvwxyz012345"),
        (
            "organization: acme\nrole: write\napi key: bcm_Zx9_-Qwertyuiopasdfghjkl\n",
            "bcm_Zx9_-Qwertyuiopasdfghjkl",
        ),
    ],
)
def test_parse_key_finds_the_printed_key(stdout: str, key: str) -> None:
    assert parse_key(stdout) == key


def test_parse_key_refuses_output_without_a_key() -> None:
    with pytest.raises(ValueError, match="no API key"):
        parse_key("created\n")

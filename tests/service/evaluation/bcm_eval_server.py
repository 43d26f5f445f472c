"""``bearing-cm serve`` as a subprocess on a free loopback port, with its own SQLite file
and data directory; SIGKILL and restart on the same port; keys via ``bearing-cm keys``."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from contextlib import suppress
from pathlib import Path

import httpx

STARTUP_TIMEOUT_S = 120.0


def _bearing_cm() -> list[str]:
    exe = Path(sys.executable).with_name("bearing-cm")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "service.cli"]


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class Server:
    def __init__(self, workdir: Path) -> None:
        self.workdir = workdir
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.process: subprocess.Popen[bytes] | None = None
        self.log = workdir / "server.log"

    def env(self) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if not k.startswith("BCM_")}
        env.update(
            BCM_DATABASE_URL=f"sqlite:///{self.workdir / 'eval.db'}",
            BCM_DATA_DIR=str(self.workdir / "data"),
            BCM_LOG_LEVEL="warning",
        )
        return env

    def start(self) -> None:
        with self.log.open("ab") as log:
            self.process = subprocess.Popen(
                [*_bearing_cm(), "serve", "--host", "127.0.0.1", "--port", str(self.port)],
                cwd=self.workdir,
                env=self.env(),
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited: {self.log.read_text()[-2000:]}")
            with suppress(httpx.HTTPError):
                if httpx.get(f"{self.url}/health", timeout=2.0).status_code == 200:
                    return
            time.sleep(0.1)
        raise TimeoutError(f"server not up: {self.log.read_text()[-2000:]}")

    def kill(self) -> None:
        """SIGKILL: a crash, not a shutdown."""
        if self.process is not None and self.process.poll() is None:
            with suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(timeout=30)

    def create_key(self, org: str) -> str:
        done = subprocess.run(
            [*_bearing_cm(), "keys", "create", "--org", org, "--role", "write"],
            cwd=self.workdir,
            env=self.env(),
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        )
        for line in done.stdout.splitlines():
            if line.startswith("api key"):
                return line.rsplit(":", 1)[1].strip()
        raise RuntimeError(f"no key in {done.stdout!r}")

    def records(self, key: str) -> list[dict]:
        """Every stored record of the key's organization (all pages)."""
        items: list[dict] = []
        cursor = None
        while True:
            params = {"limit": 100, **({"cursor": cursor} if cursor else {})}
            page = httpx.get(
                f"{self.url}/v1/records",
                params=params,
                headers={"Authorization": f"Bearer {key}"},
                timeout=30,
            )
            page.raise_for_status()
            body = page.json()
            items += body["items"]
            cursor = body.get("next_cursor")
            if not cursor:
                return items

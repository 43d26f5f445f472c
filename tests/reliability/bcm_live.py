"""A real ``bearing-cm serve`` process on loopback: start, wait for /health, SIGKILL, restart.

The reliability tests and the benchmarks share it, so it imports only the standard library,
httpx, psutil and SQLAlchemy.
"""

from __future__ import annotations

import hashlib
import os
import re
import secrets
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

import httpx
import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[2]
PG_URL_ENV = "BCM_TEST_DATABASE_URL"
STARTUP_TIMEOUT_S = 120.0
# an API key as `keys create` prints it: one token of URL-safe characters, 20 or more
_KEY_RE = re.compile(r"^[A-Za-z0-9_\-.]{20,}$")


def _console_script() -> list[str]:
    exe = Path(sys.executable).with_name("bearing-cm")
    if exe.exists():
        return [str(exe)]
    return [sys.executable, "-m", "service.cli"]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class LiveServer:
    """``bearing-cm serve`` in a subprocess with its own database and data directory."""

    def __init__(
        self, database_url: str, data_dir: Path, *, env: dict[str, str] | None = None
    ) -> None:
        self.database_url = database_url
        self.data_dir = Path(data_dir)
        self.data_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = self.data_dir / "server.log"
        self.extra_env = dict(env or {})
        self.port = free_port()
        self.process: subprocess.Popen[bytes] | None = None
        self.starts = 0

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def pid(self) -> int:
        assert self.process is not None, "server not started"
        return self.process.pid

    def env(self) -> dict[str, str]:
        """The environment the server and the CLI run with."""
        env = {k: v for k, v in os.environ.items() if not k.startswith("BCM_")}
        env.update(
            BCM_DATABASE_URL=self.database_url,
            BCM_DATA_DIR=str(self.data_dir),
            BCM_LOG_LEVEL="info",
            PYTHONUNBUFFERED="1",
        )
        env.update(self.extra_env)
        return env

    def start(self, timeout_s: float = STARTUP_TIMEOUT_S) -> None:
        """Start the server and return once /health answers 200."""
        assert self.process is None or self.process.poll() is not None, "already running"
        log = self.log_path.open("ab")
        self.process = subprocess.Popen(
            [*_console_script(), "serve", "--host", "127.0.0.1", "--port", str(self.port)],
            cwd=self.data_dir,
            env=self.env(),
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        log.close()
        self.starts += 1
        self._wait_healthy(timeout_s)

    def _wait_healthy(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            assert self.process is not None
            if self.process.poll() is not None:
                raise RuntimeError(
                    f"server exited with {self.process.returncode}:\n{self.log_tail()}"
                )
            with suppress(httpx.HTTPError):
                if httpx.get(f"{self.url}/health", timeout=2.0).status_code == 200:
                    return
            time.sleep(0.1)
        raise TimeoutError(f"server not healthy after {timeout_s} s:\n{self.log_tail()}")

    def kill(self) -> None:
        """SIGKILL the server (and anything it started) and reap it: a crash, not a stop."""
        if self.process is None or self.process.poll() is not None:
            return
        with suppress(ProcessLookupError):
            os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=30)

    def stop(self) -> None:
        """A graceful stop (SIGTERM), SIGKILL after 15 s."""
        if self.process is None or self.process.poll() is not None:
            return
        self.process.terminate()
        try:
            self.process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.kill()

    def restart(self, *, kill: bool = True) -> None:
        """Kill (or stop) and start again on the same port, database and data directory."""
        self.kill() if kill else self.stop()
        self.start()

    def rss_bytes(self) -> int:
        """Resident memory of the server process and its children."""
        import psutil

        proc = psutil.Process(self.pid)
        total = proc.memory_info().rss
        for child in proc.children(recursive=True):
            with suppress(psutil.Error):
                total += child.memory_info().rss
        return int(total)

    def log_text(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def log_tail(self, n: int = 40) -> str:
        return "\n".join(self.log_text().splitlines()[-n:])

    def cli(self, *args: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess[str]:
        """Run ``bearing-cm ARGS`` against this server's database."""
        return subprocess.run(
            [*_console_script(), *args],
            cwd=self.data_dir,
            env=self.env(),
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )

    def create_key(self, org: str, role: str = "write") -> str:
        """A new API key for ``org`` via ``bearing-cm keys create``."""
        result = self.cli("keys", "create", "--org", org, "--role", role)
        if result.returncode != 0:
            raise RuntimeError(f"keys create failed ({result.returncode}): {result.stderr}")
        return parse_key(result.stdout)


def parse_key(stdout: str) -> str:
    """The key in what ``keys create`` printed: the last line that is a single token, or
    the last token of the form ``...key...: TOKEN``."""
    candidates = []
    for line in stdout.splitlines():
        for token in line.replace(":", " ").replace("=", " ").split():
            if _KEY_RE.match(token.strip("'\"")):
                candidates.append(token.strip("'\""))
    if not candidates:
        raise ValueError(f"no API key in {stdout!r}")
    return candidates[-1]


@contextmanager
def temporary_database(kind: str, workdir: Path) -> Iterator[str]:
    """A fresh, empty database URL of ``kind`` (sqlite or postgresql), dropped afterwards.

    PostgreSQL gets its own database next to the one in BCM_TEST_DATABASE_URL, so the
    in-process tests that share that database are never disturbed.
    """
    if kind == "sqlite":
        yield f"sqlite:///{workdir / 'live.db'}"
        return
    base = os.environ.get(PG_URL_ENV)
    if not base:
        raise LookupError(f"PostgreSQL needs {PG_URL_ENV}")
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    name = f"bcm_rel_{secrets.token_hex(4)}"
    admin_url = make_url(base)
    admin = create_engine(admin_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as connection:
        connection.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        yield admin_url.set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as connection:
            connection.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


@contextmanager
def running_server(
    kind: str = "sqlite", *, env: dict[str, str] | None = None, workdir: Path | None = None
) -> Iterator[LiveServer]:
    """A started server on a new database of ``kind``; killed and cleaned up afterwards."""
    with tempfile.TemporaryDirectory(prefix="bcm-live-") as tmp:
        root = Path(workdir or tmp)
        with temporary_database(kind, root) as url:
            server = LiveServer(url, root / "data", env=env)
            try:
                server.start()
                yield server
            finally:
                server.kill()


BEARING = "6205-2RS JEM SKF"


def record_samples(seed: int, *, fs_hz: float = 12_000.0, duration_s: float = 1.0) -> np.ndarray:
    """A float32 record: a shaft line and noise, different for every seed."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(fs_hz * duration_s)) / fs_hz
    signal = 0.3 * np.sin(2 * np.pi * 29.95 * t) + rng.normal(0.0, 1.0, t.size)
    return signal.astype("<f4")


def upload_record(
    client: httpx.Client,
    key: str,
    samples: np.ndarray,
    *,
    fs_hz: float = 12_000.0,
    rpm: float = 1797.0,
    bearing: str = BEARING,
    idempotency_key: str | None = None,
    timeout_s: float = 120.0,
    body: Iterator[bytes] | None = None,
) -> httpx.Response:
    """POST the samples as a raw little-endian float32 body (``body``: those bytes in
    pieces, sent as they come)."""
    headers = {"Authorization": f"Bearer {key}", "Content-Type": "application/octet-stream"}
    if idempotency_key is not None:
        headers["Idempotency-Key"] = idempotency_key
    return client.post(
        "/v1/records",
        params={"bearing": bearing, "fs_hz": fs_hz, "rpm": rpm},
        content=np.ascontiguousarray(samples, dtype="<f4").tobytes() if body is None else body,
        headers=headers,
        timeout=timeout_s,
    )


def sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def has_route(server: LiveServer, path: str) -> bool:
    """Whether the live server's OpenAPI document lists ``path``."""
    paths = httpx.get(f"{server.url}/openapi.json", timeout=30.0).json().get("paths", {})
    return path in paths


class PeakRss:
    """The peak resident memory of a live server, sampled every 5 ms in a thread."""

    def __init__(self, server: LiveServer) -> None:
        self.server = server
        self.peak = server.rss_bytes()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        import psutil

        while not self._stop.is_set():
            with suppress(psutil.Error):
                self.peak = max(self.peak, self.server.rss_bytes())
            time.sleep(0.005)

    def __enter__(self) -> PeakRss:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

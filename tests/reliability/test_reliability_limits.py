"""Body limits on a live server (BCM_MAX_BODY_BYTES = 1 MiB here), over raw sockets so the
requests can lie: limit + 1 bytes -> 413, a Content-Length that lies -> 4xx, a chunked
body with no length -> 413 with the server's memory bounded, malformed multipart -> 4xx
quickly. After each, the server is healthy and stored nothing."""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Iterable, Iterator

import httpx
import pytest
from bcm_live import BEARING, LiveServer, PeakRss, has_route, record_samples, running_server
from sqlalchemy import create_engine, text

LIMIT = 1024 * 1024
QUERY = f"/v1/records?bearing={BEARING.replace(' ', '%20')}&fs_hz=12000&rpm=1797"
MIB = 1024 * 1024


@pytest.fixture(scope="module")
def limited() -> Iterator[tuple[LiveServer, str]]:
    with running_server("sqlite", env={"BCM_MAX_BODY_BYTES": str(LIMIT)}) as server:
        if not has_route(server, "/v1/records"):
            pytest.skip("POST /v1/records is not in this build yet")
        yield server, server.create_key("limits", "write")


def _head(key: str, headers: dict[str, str], path: str = QUERY) -> bytes:
    lines = [f"POST {path} HTTP/1.1", "Host: 127.0.0.1", f"Authorization: Bearer {key}"]
    lines += [f"{k}: {v}" for k, v in headers.items()]
    return ("\r\n".join(lines) + "\r\n\r\n").encode()


def _status(data: bytes) -> int | None:
    if not data.startswith(b"HTTP/1.1 "):
        return None
    return int(data[9:12])


def _exchange(
    server: LiveServer,
    head: bytes,
    chunks: Iterable[bytes],
    *,
    half_close: bool = False,
    timeout_s: float = 60.0,
) -> tuple[int | None, bytes, int]:
    """Send ``head`` then ``chunks`` until the server answers; return (status, reply, sent)."""
    sent = 0
    with socket.create_connection(("127.0.0.1", server.port), timeout=timeout_s) as sock:
        sock.sendall(head)
        try:
            for chunk in chunks:
                if select.select([sock], [], [], 0)[0]:
                    break  # the server answered before the end of the body
                sock.sendall(chunk)
                sent += len(chunk)
            if half_close:
                sock.shutdown(socket.SHUT_WR)
        except (BrokenPipeError, ConnectionResetError):
            pass
        reply = b""
        deadline = time.monotonic() + timeout_s
        try:
            while time.monotonic() < deadline and b"\r\n\r\n" not in reply:
                data = sock.recv(65536)
                if not data:
                    break
                reply += data
        except (ConnectionResetError, TimeoutError):
            pass
    return _status(reply), reply, sent


def _record_count(server: LiveServer) -> int:
    engine = create_engine(server.database_url)
    try:
        with engine.connect() as connection:
            return int(connection.execute(text("SELECT count(*) FROM records")).scalar_one())
    finally:
        engine.dispose()


def _assert_healthy(server: LiveServer) -> None:
    assert httpx.get(f"{server.url}/health", timeout=30).status_code == 200
    assert server.process is not None and server.process.poll() is None


def test_limit_plus_one_byte_is_413(limited: tuple[LiveServer, str]) -> None:
    server, key = limited
    before = _record_count(server)
    body = b"\0" * (LIMIT + 1)
    status, reply, _ = _exchange(
        server,
        _head(key, {"Content-Type": "application/octet-stream", "Content-Length": str(len(body))}),
        [body[i : i + 65536] for i in range(0, len(body), 65536)],
    )
    assert status == 413, reply[:300]
    assert b"application/problem+json" in reply
    assert _record_count(server) == before
    _assert_healthy(server)


def test_a_body_at_the_limit_is_accepted(limited: tuple[LiveServer, str]) -> None:
    server, key = limited
    samples = record_samples(11, duration_s=LIMIT / 4 / 12_000.0)
    assert samples.nbytes == LIMIT
    with httpx.Client(base_url=server.url, timeout=300) as client:
        answer = client.post(
            QUERY,
            content=samples.tobytes(),
            headers={"Authorization": f"Bearer {key}", "Content-Type": "application/octet-stream"},
        )
    assert answer.status_code == 201, answer.text


def test_a_content_length_over_the_limit_is_413_before_the_body(
    limited: tuple[LiveServer, str],
) -> None:
    server, key = limited
    head = _head(
        key, {"Content-Type": "application/octet-stream", "Content-Length": str(10 * LIMIT)}
    )
    started = time.monotonic()
    status, reply, _ = _exchange(server, head, [b"\0" * 4096] * 4)
    assert status == 413, reply[:300]
    assert time.monotonic() - started < 10
    _assert_healthy(server)


def test_a_content_length_longer_than_the_body_is_4xx(limited: tuple[LiveServer, str]) -> None:
    server, key = limited
    before = _record_count(server)
    body = record_samples(12).tobytes()  # 48 000 bytes, a valid record
    head = _head(
        key, {"Content-Type": "application/octet-stream", "Content-Length": str(len(body) + 1000)}
    )
    status, reply, _ = _exchange(server, head, [body], half_close=True, timeout_s=30)
    # the server may answer 400 or just close a connection whose client stopped sending
    assert status is None or 400 <= status < 500, reply[:300]
    assert _record_count(server) == before
    _assert_healthy(server)


def test_a_content_length_shorter_than_the_body_is_4xx(limited: tuple[LiveServer, str]) -> None:
    server, key = limited
    before = _record_count(server)
    body = record_samples(13).tobytes()
    head = _head(key, {"Content-Type": "application/octet-stream", "Content-Length": "1000"})
    status, reply, _ = _exchange(server, head, [body], timeout_s=30)
    # what is sent past Content-Length is not part of the body: 1000 bytes is too short
    assert status is not None and 400 <= status < 500, reply[:300]
    assert _record_count(server) == before
    _assert_healthy(server)


@pytest.mark.parametrize("value", ["abc", "-1", "1e3", "99999999999999999999999"])
def test_a_malformed_content_length_is_4xx(limited: tuple[LiveServer, str], value: str) -> None:
    server, key = limited
    head = _head(key, {"Content-Type": "application/octet-stream", "Content-Length": value})
    status, reply, _ = _exchange(server, head, [b"\0" * 100], half_close=True, timeout_s=30)
    assert status is None or 400 <= status < 500, reply[:300]
    _assert_healthy(server)


def _chunked(total: int, size: int = 64 * 1024) -> Iterator[bytes]:
    payload = b"\x01" * size
    for _ in range(total // size):
        yield f"{size:x}\r\n".encode() + payload + b"\r\n"
    yield b"0\r\n\r\n"


def test_a_chunked_body_without_length_is_413_with_memory_bounded(
    limited: tuple[LiveServer, str],
) -> None:
    server, key = limited
    before = _record_count(server)
    head = _head(key, {"Content-Type": "application/octet-stream", "Transfer-Encoding": "chunked"})
    baseline = server.rss_bytes()
    with PeakRss(server) as rss:
        status, reply, sent = _exchange(server, head, _chunked(64 * MIB))
    growth = rss.peak - baseline
    print(
        f"\nchunked: {sent / MIB:.1f} MiB sent before the answer {status}; server RSS "
        f"{baseline / MIB:.0f} MiB, peak {rss.peak / MIB:.0f} MiB (+{growth / MIB:.1f} MiB)"
    )
    assert status == 413, reply[:300]
    assert sent < 48 * MIB, "the server read far past its limit before answering"
    assert growth < 32 * MIB
    assert _record_count(server) == before
    _assert_healthy(server)


_BOUNDARY = "bcmboundary"
_MALFORMED_MULTIPART: dict[str, tuple[str, bytes]] = {
    "no boundary parameter": ("multipart/form-data", b"--x\r\n\r\nabc\r\n--x--\r\n"),
    "boundary never appears": (f"multipart/form-data; boundary={_BOUNDARY}", b"\0" * 5000),
    "truncated part": (
        f"multipart/form-data; boundary={_BOUNDARY}",
        f"--{_BOUNDARY}\r\nContent-Disposition: form-data; name=file; filename=a.npy\r\n"
        "Content-Type: application/x-npy\r\n\r\n".encode()
        + b"\x93NUMPY" * 50,
    ),
    "part without headers": (
        f"multipart/form-data; boundary={_BOUNDARY}",
        f"--{_BOUNDARY}\r\n\r\n\r\n--{_BOUNDARY}--\r\n".encode(),
    ),
    "no file part": (
        f"multipart/form-data; boundary={_BOUNDARY}",
        f'--{_BOUNDARY}\r\nContent-Disposition: form-data; name="fs_hz"\r\n\r\n12000\r\n'
        f"--{_BOUNDARY}--\r\n".encode(),
    ),
    "header line of 200 kB": (
        f"multipart/form-data; boundary={_BOUNDARY}",
        f"--{_BOUNDARY}\r\nContent-Disposition: form-data; name=file; filename=".encode()
        + b"a" * 200_000
        + f"\r\n\r\nabc\r\n--{_BOUNDARY}--\r\n".encode(),
    ),
    "file part of garbage": (
        f"multipart/form-data; boundary={_BOUNDARY}",
        f"--{_BOUNDARY}\r\nContent-Disposition: form-data; name=file; filename=a.npz\r\n"
        f"Content-Type: application/octet-stream\r\n\r\n".encode()
        + b"PK\x03\x04garbage" * 100
        + f"\r\n--{_BOUNDARY}--\r\n".encode(),
    ),
}


@pytest.mark.parametrize("case", sorted(_MALFORMED_MULTIPART))
def test_malformed_multipart_is_4xx_quickly(limited: tuple[LiveServer, str], case: str) -> None:
    server, key = limited
    content_type, body = _MALFORMED_MULTIPART[case]
    head = _head(key, {"Content-Type": content_type, "Content-Length": str(len(body))})
    started = time.monotonic()
    status, reply, _ = _exchange(server, head, [body], timeout_s=30)
    elapsed = time.monotonic() - started
    assert status is not None and 400 <= status < 500, reply[:300]
    assert elapsed < 5.0, f"{case}: {elapsed:.1f} s"
    _assert_healthy(server)

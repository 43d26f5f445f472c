"""A hostile client against a live server: slow heads and stalled bodies time out, an idle
kept-alive connection outlives the clients' idle time, and uploads of every format and
route decode within a bounded memory of the server process (its peak RSS, sampled while
they run). Long: ``make test-long``."""

from __future__ import annotations

import io
import json
import socket
import time
from collections.abc import Iterator
from contextlib import suppress
from pathlib import Path

import httpx
import numpy as np
import pytest
from bcm_live import BEARING, LiveServer, PeakRss, running_server

pytestmark = pytest.mark.slow

QUERY = f"/v1/records?bearing={BEARING.replace(' ', '%20')}&rpm=1797"
MIB = 1024 * 1024
HEADER_TIMEOUT_S = 2.0
BODY_TIMEOUT_S = 2.0


@pytest.fixture(scope="module")
def hostile() -> Iterator[tuple[LiveServer, str]]:
    env = {
        "BCM_HEADER_TIMEOUT_S": str(HEADER_TIMEOUT_S),
        "BCM_BODY_TIMEOUT_S": str(BODY_TIMEOUT_S),
        "BCM_DIAGNOSE_ON_INGEST": "false",
        "BCM_DECODER_MEMORY_BYTES": str(1024 * MIB),
    }
    with running_server("sqlite", env=env) as server:
        yield server, server.create_key("hostile", "write")


def _read_until_closed(sock: socket.socket, timeout_s: float) -> tuple[bytes, float]:
    """Everything the server sends until it closes, and how long that took."""
    started = time.monotonic()
    sock.settimeout(timeout_s)
    reply = b""
    with suppress(TimeoutError, ConnectionResetError):
        while data := sock.recv(65536):
            reply += data
    return reply, time.monotonic() - started


def _read_one_response(sock: socket.socket, timeout_s: float) -> bytes:
    """One whole HTTP response (head and Content-Length body), however it is segmented."""
    sock.settimeout(timeout_s)
    reply = b""
    while b"\r\n\r\n" not in reply:
        data = sock.recv(65536)
        assert data, f"closed before the head ended: {reply[:200]!r}"
        reply += data
    head, _, body = reply.partition(b"\r\n\r\n")
    length = 0
    for line in head.split(b"\r\n")[1:]:
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"content-length":
            length = int(value)
    while len(body) < length:
        data = sock.recv(65536)
        assert data, f"closed before the body ended: {reply[:200]!r}"
        body += data
    assert len(body) == length, f"more bytes than Content-Length: {body[:200]!r}"
    return head + b"\r\n\r\n" + body


def test_a_request_head_that_never_ends_is_cut_off(hostile: tuple[LiveServer, str]) -> None:
    server, _ = hostile
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        sock.sendall(b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
        reply, waited = _read_until_closed(sock, 30)
    assert reply.startswith(b"HTTP/1.1 408"), reply[:200]
    assert waited < HEADER_TIMEOUT_S + 5


def test_a_connection_that_sends_nothing_is_closed(hostile: tuple[LiveServer, str]) -> None:
    server, _ = hostile
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        reply, waited = _read_until_closed(sock, 30)
    assert waited < HEADER_TIMEOUT_S + 5, reply[:200]


def test_a_head_sent_a_byte_at_a_time_is_cut_off(hostile: tuple[LiveServer, str]) -> None:
    server, _ = hostile
    head = b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n" + b"X-Pad: " + b"a" * 200 + b"\r\n\r\n"
    started = time.monotonic()
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        with suppress(BrokenPipeError, ConnectionResetError):
            for byte in head:
                sock.sendall(bytes([byte]))
                time.sleep(0.05)  # 12 s for the whole head
                if time.monotonic() - started > HEADER_TIMEOUT_S + 5:
                    break
        reply, _ = _read_until_closed(sock, 30)
    assert reply.startswith(b"HTTP/1.1 408"), reply[:200]
    assert time.monotonic() - started < HEADER_TIMEOUT_S + 8


def test_an_upload_whose_body_stalls_gets_408(hostile: tuple[LiveServer, str]) -> None:
    server, key = hostile
    head = (
        f"POST {QUERY}&fs_hz=12000 HTTP/1.1\r\nHost: 127.0.0.1\r\n"
        f"Authorization: Bearer {key}\r\nContent-Type: application/octet-stream\r\n"
        "Content-Length: 96000\r\n\r\n"
    ).encode()
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        sock.sendall(head + b"\0" * 4000)
        reply, waited = _read_until_closed(sock, 60)
    assert reply.startswith(b"HTTP/1.1 408"), reply[:300]
    assert b"BCM_BODY_TIMEOUT_S" in reply
    assert waited < BODY_TIMEOUT_S + 10


def test_a_json_body_that_stalls_on_another_route_is_closed(
    hostile: tuple[LiveServer, str],
) -> None:
    server, key = hostile
    head = (
        f"POST /v1/assets HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer {key}\r\n"
        "Content-Type: application/json\r\nContent-Length: 1000\r\n\r\n"
    ).encode()
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        sock.sendall(head + b'{"name": ')
        _, waited = _read_until_closed(sock, 60)
    assert waited < BODY_TIMEOUT_S + 15


def test_a_kept_alive_connection_outlives_a_client_idle_time(
    hostile: tuple[LiveServer, str],
) -> None:
    server, _ = hostile
    request = b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        for _ in range(2):
            sock.sendall(request)
            reply = _read_one_response(sock, 30)
            assert reply.startswith(b"HTTP/1.1 200"), reply[:200]
            time.sleep(8)  # longer than uvicorn's default keep-alive of 5 s


class _ServerRss(PeakRss):
    """Peak RSS of the server process alone, and of its record decoders, every 5 ms."""

    def __init__(self, server: LiveServer) -> None:
        import psutil

        self.process = psutil.Process(server.pid)
        self.server_peak = self.process.memory_info().rss
        self.decoder_peak = 0
        super().__init__(server)

    def _run(self) -> None:
        import psutil

        while not self._stop.is_set():
            with suppress(psutil.Error):
                self.server_peak = max(self.server_peak, self.process.memory_info().rss)
                for child in self.process.children():
                    with suppress(psutil.Error):
                        if "service.readers._isolated" in " ".join(child.cmdline()):
                            self.decoder_peak = max(self.decoder_peak, child.memory_info().rss)
            time.sleep(0.005)


def _hostile_uploads(tmp: Path) -> list[tuple[str, dict, int | tuple[int, ...]]]:
    """(name, httpx request arguments, expected status) of uploads far larger decoded."""
    numbers = b"[" + b"0.123456789," * (40 * MIB // 12) + b"0]"
    big_json = tmp / "big.json"
    big_json.write_bytes(numbers)
    csv = tmp / "big.csv"
    csv.write_bytes(b"# fs_hz = 12000\n" + b"0.1234567\n" * (6 * MIB))
    npz = io.BytesIO()
    np.savez_compressed(npz, signal=np.zeros(20_000_000), fs=np.array(12000.0))
    small_json = json.dumps({"samples": [0.125] * 1_000_000, "fs_hz": 12000}).encode()
    json_type = {"Content-Type": "application/json"}
    npz_type = {"Content-Type": "application/x-npz"}
    return [
        ("40 MB JSON, multipart", {"files": {"file": ("r.json", big_json.read_bytes())}}, 413),
        ("40 MB JSON, body", {"content": numbers, "headers": json_type}, 413),
        ("6 MB JSON, body", {"content": small_json, "headers": json_type}, 201),
        ("60 MB CSV, multipart", {"files": {"file": ("r.csv", csv.read_bytes())}}, (201, 413)),
        ("npz declaring 20 M float64", {"content": npz.getvalue(), "headers": npz_type}, 201),
    ]


def test_every_format_decodes_within_bounded_server_memory(
    hostile: tuple[LiveServer, str], tmp_path: Path
) -> None:
    server, key = hostile
    uploads = _hostile_uploads(tmp_path)
    auth = {"Authorization": f"Bearer {key}"}
    with httpx.Client(base_url=server.url, timeout=600) as client:
        warm = client.post(
            QUERY,
            files={"file": ("w.csv", b"# fs_hz = 12000\n" + b"0.5\n" * 12_000)},
            headers=auth,
        )
        assert warm.status_code == 201, warm.text
        baseline = _ServerRss(server).server_peak
        report = []
        rss = _ServerRss(server)
        with rss:
            for name, request, expected in uploads:
                started = time.monotonic()
                headers = {**auth, **request.pop("headers", {})}
                answer = client.post(QUERY, headers=headers, **request)
                wanted = expected if isinstance(expected, tuple) else (expected,)
                assert answer.status_code in wanted, (name, answer.text[:500])
                report.append(f"{name}: {answer.status_code} in {time.monotonic() - started:.1f} s")
    growth_mib = (rss.server_peak - baseline) / MIB
    print(
        f"\nserver RSS {baseline / MIB:.0f} MiB at rest, peak +{growth_mib:.0f} MiB; "
        f"largest decoder {rss.decoder_peak / MIB:.0f} MiB\n" + "\n".join(report)
    )
    # the records decode to 160 MB and more; the server holds 1 MiB chunks of them
    assert growth_mib < 120, growth_mib
    assert rss.decoder_peak < 1024 * MIB + 400 * MIB  # its limit plus its imports


# --- the outside probe, replayed: org B tries to read org A's data and the server's files --


def _hdf5_probes(server: LiveServer, blob: Path, tmp: Path) -> list[tuple[str, bytes, bytes]]:
    """(name, upload, secret that must not come back) of every reading-outside trick."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "service" / "readers"))
    from bcm_hostile import SECRET, h5_external, h5_external_link, h5_virtual

    targets = [Path("/etc/passwd"), blob]
    database = Path(server.database_url.removeprefix("sqlite:///"))
    targets += [p for p in (database, Path(f"{database}-wal")) if p.is_file()]
    probes = []
    for target in targets:
        secret = target.read_bytes()[:4096]
        probes.append(
            (f"external {target.name}", h5_external(target, max(1500, len(secret))), secret)
        )
    probes.append(("virtual dataset", h5_virtual(tmp), SECRET))
    probes.append(("external link", h5_external_link(tmp), SECRET))
    return probes


def test_the_outside_probe_reads_nothing_and_gets_4xx(
    hostile: tuple[LiveServer, str], tmp_path: Path
) -> None:
    server, _ = hostile
    key_a, key_b = server.create_key("probe-a", "write"), server.create_key("probe-b", "write")
    auth_a, auth_b = ({"Authorization": f"Bearer {k}"} for k in (key_a, key_b))
    with httpx.Client(base_url=server.url, timeout=120) as client:
        x = np.random.default_rng(9).standard_normal(12_000).astype("<f4")
        stored = client.post(
            f"{QUERY}&fs_hz=12000",
            content=x.tobytes(),
            headers={**auth_a, "Content-Type": "application/octet-stream"},
        )
        assert stored.status_code == 201, stored.text
        (blob,) = server.data_dir.joinpath("blobs").rglob(f"{stored.json()['id']}.npy")
        for name, data, secret in _hdf5_probes(server, blob, tmp_path):
            answer = client.post(
                QUERY, content=data, headers={**auth_b, "Content-Type": "application/x-hdf5"}
            )
            assert 400 <= answer.status_code < 500, (name, answer.text[:300])
            for start in range(0, max(1, len(secret) - 16), 16):
                assert secret[start : start + 16] not in answer.content, name
        listed = client.get("/v1/records", headers=auth_b).json()["items"]
        assert listed == []
        wav = (
            b"RIFF" + (36 + 8).to_bytes(4, "little") + b"WAVEfmt " + (16).to_bytes(4, "little")
            + (1).to_bytes(2, "little") + (65535).to_bytes(2, "little")
            + (12000).to_bytes(4, "little") + (0).to_bytes(4, "little")
            + (65534).to_bytes(2, "little") + (16).to_bytes(2, "little")
            + b"data" + (8).to_bytes(4, "little") + b"\0" * 8
        )  # fmt: skip
        record_id = stored.json()["id"]
        probes = [
            ("wav 65535 channels", {"content": wav, "headers": {"Content-Type": "audio/wav"}}),
            ("2 MB CSV line", {"content": b"x" * 2 * MIB, "headers": {"Content-Type": "text/csv"}}),
            ("raw channel", {"content": x.tobytes(), "params": {"fs_hz": 12000, "channel": 1},
                             "headers": {"Content-Type": "application/octet-stream"}}),
            ("bearing NUL", {"content": x.tobytes(), "params": {"fs_hz": 12000, "bearing": "a\0"},
                             "headers": {"Content-Type": "application/octet-stream"}}),
        ]  # fmt: skip
        for name, request in probes:
            headers = {**auth_b, **request.pop("headers")}
            params = {"bearing": BEARING, "rpm": 1797, **request.pop("params", {})}
            answer = client.post("/v1/records", params=params, headers=headers, **request)
            assert 400 <= answer.status_code < 500, (name, answer.text[:300])
            assert len(answer.content) < 5000, name
        for body in ({"load_n": "NaN"}, {"load_n": 2e8}):
            answer = client.post(f"/v1/records/{record_id}/diagnoses", json=body, headers=auth_a)
            assert answer.status_code == 422, answer.text
        for name in (" ", "pump\x00"):
            assert client.post("/v1/assets", json={"name": name}, headers=auth_a).status_code == 422
    assert server.process is not None and server.process.poll() is None
    assert "Traceback" not in server.log_text()

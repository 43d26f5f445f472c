"""Crash safety: ``kill -9`` on the live server during concurrent uploads.

Every upload that got a 201 must be there after the restart with the SHA-256 of its
samples unchanged; no record row may lack its samples; the SQLite file must pass
``PRAGMA integrity_check``. The long run (20 cycles, 200 uploads) is ``make test-long``.
"""

from __future__ import annotations

import io
import random
import sqlite3
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np
import pytest
from bcm_live import LiveServer, has_route, running_server, sha256_hex, upload_record
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url


@dataclass
class CrashRun:
    """What the uploads of a crash run got."""

    sent: dict[int, np.ndarray] = field(default_factory=dict)
    acked: dict[str, tuple[int, str]] = field(default_factory=dict)  # id -> (seed, sha256)
    failed: int = 0  # connection broken by the kill, or refused while the server was down
    rejected: list[tuple[int, str]] = field(default_factory=list)  # an answer other than 201


def _upload_one(
    server: LiveServer,
    key: str,
    samples: np.ndarray,
    delay: float,
    first_ack: threading.Event,
) -> httpx.Response | Exception:
    time.sleep(delay)
    try:
        with httpx.Client(base_url=server.url) as client:
            response = upload_record(client, key, samples, timeout_s=300.0)
    except httpx.HTTPError as exc:
        return exc
    if response.status_code == 201:
        first_ack.set()
    return response


def _stalled_upload(
    server: LiveServer, key: str, samples: np.ndarray, sending: threading.Event
) -> httpx.Response | Exception:
    """An upload whose body arrives in 20 pieces over about 2 s: in flight at the kill."""
    body = np.ascontiguousarray(samples, dtype="<f4").tobytes()
    step = len(body) // 20 + 1

    def pieces():  # type: ignore[no-untyped-def]
        for start in range(0, len(body), step):
            sending.set()
            yield body[start : start + step]
            time.sleep(0.1)

    try:
        with httpx.Client(base_url=server.url) as client:
            return upload_record(client, key, samples, body=pieces(), timeout_s=300.0)
    except httpx.HTTPError as exc:
        return exc


def _crash_cycles(server: LiveServer, key: str, *, cycles: int, per_cycle: int) -> CrashRun:
    rng = random.Random(20261213)
    run = CrashRun()
    seed = 0
    for _ in range(cycles):
        first_ack = threading.Event()
        with ThreadPoolExecutor(max_workers=per_cycle) as pool:
            futures = {}
            for _ in range(per_cycle):
                seed += 1
                samples = np.random.default_rng(seed).normal(size=12_000).astype("<f4")
                run.sent[seed] = samples
                delay = rng.uniform(0.0, 1.5)
                futures[seed] = pool.submit(_upload_one, server, key, samples, delay, first_ack)
            # kill once some uploads are acknowledged and others are still being received,
            # stored or diagnosed (a warm server answers one in well under a second)
            assert first_ack.wait(timeout=300), f"no upload answered:\n{server.log_tail()}"
            # one upload is sure to be in flight whatever the machine's load: its body is
            # still arriving when the server dies
            seed += 1
            samples = np.random.default_rng(seed).normal(size=12_000).astype("<f4")
            run.sent[seed] = samples
            sending = threading.Event()
            futures[seed] = pool.submit(_stalled_upload, server, key, samples, sending)
            assert sending.wait(timeout=60)
            time.sleep(rng.uniform(0.0, 0.4))
            server.kill()
            for sent_seed, future in futures.items():
                outcome = future.result()
                if isinstance(outcome, Exception):
                    run.failed += 1
                elif outcome.status_code == 201:
                    body = outcome.json()
                    run.acked[body["id"]] = (sent_seed, body["samples_sha256"])
                else:
                    run.rejected.append((outcome.status_code, outcome.text[:300]))
        server.start()
    return run


def _all_rows(url: str) -> list[tuple[str, str]]:
    engine = create_engine(url)
    try:
        with engine.connect() as connection:
            rows = connection.execute(text("SELECT id, blob_sha256 FROM records")).all()
    finally:
        engine.dispose()
    return [(str(row[0]), str(row[1])) for row in rows]


def _canonical_id(value: str) -> str:
    # SQLite keeps a UUID as 32 hex digits, PostgreSQL as a uuid
    return value.replace("-", "").lower()


def _check_recovered(server: LiveServer, key: str, run: CrashRun) -> dict[str, int]:
    headers = {"Authorization": f"Bearer {key}"}
    with httpx.Client(base_url=server.url, headers=headers, timeout=60.0) as client:
        for record_id, (seed, sha) in run.acked.items():
            got = client.get(f"/v1/records/{record_id}")
            assert got.status_code == 200, (record_id, got.status_code, got.text)
            assert got.json()["samples_sha256"] == sha
            samples = client.get(f"/v1/records/{record_id}/samples")
            assert samples.status_code == 200, (record_id, samples.status_code)
            assert sha256_hex(samples.content) == sha, record_id
            stored = np.load(io.BytesIO(samples.content), allow_pickle=False)
            np.testing.assert_array_equal(stored, run.sent[seed].astype(np.float64))
        rows = _all_rows(server.database_url)
        acked_ids = {_canonical_id(i) for i in run.acked}
        for row_id, blob_sha in rows:
            samples = client.get(f"/v1/records/{row_id}/samples")
            assert samples.status_code == 200, f"row {row_id} has no samples ({samples.text})"
            assert sha256_hex(samples.content) == blob_sha, row_id
    row_ids = {_canonical_id(i) for i, _ in rows}
    assert acked_ids <= row_ids
    return {"rows": len(rows), "unacked_rows": len(row_ids - acked_ids)}


def _integrity_check(url: str) -> str:
    database = make_url(url).database
    assert database
    connection = sqlite3.connect(database)
    try:
        return str(connection.execute("PRAGMA integrity_check").fetchone()[0])
    finally:
        connection.close()


def _run_and_check(kind: str, tmp_path: Path, *, cycles: int, per_cycle: int) -> None:
    with running_server(kind, workdir=tmp_path) as server:
        if not has_route(server, "/v1/records"):
            pytest.skip("POST /v1/records is not in this build yet")
        key = server.create_key("crash", "write")
        run = _crash_cycles(server, key, cycles=cycles, per_cycle=per_cycle)
        figures = _check_recovered(server, key, run)
        server.kill()
        integrity = _integrity_check(server.database_url) if kind == "sqlite" else "n/a"
        tmp_left = list((server.data_dir / "blobs" / "tmp").glob("*"))
        print(
            f"\ncrash [{kind}]: {cycles} kill -9 cycles, {len(run.sent)} uploads: "
            f"{len(run.acked)} acknowledged (201) and all recovered with their SHA-256, "
            f"{run.failed} broken by the kill, {len(run.rejected)} rejected; "
            f"{figures['rows']} rows, {figures['unacked_rows']} committed without an answer; "
            f"integrity_check {integrity}; {len(tmp_left)} spool files left"
        )
    assert run.rejected == [], run.rejected[:3]
    assert len(run.acked) > 0, "no upload was acknowledged: the kill came too early"
    assert run.failed > 0, "no upload was in flight at a kill: the test did not test"
    if kind == "sqlite":
        assert integrity == "ok"


def test_acknowledged_uploads_survive_kill_9(live_kind: str, tmp_path: Path) -> None:
    _run_and_check(live_kind, tmp_path, cycles=2, per_cycle=8)


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_acknowledged_uploads_survive_20_kill_9_cycles(live_kind: str, tmp_path: Path) -> None:
    _run_and_check(live_kind, tmp_path, cycles=20, per_cycle=10)

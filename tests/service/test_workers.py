"""The diagnosis worker pool (``BCM_DIAGNOSIS_WORKERS``) on the real app, on both databases.

In-process (``TestClient``, whose lifespan runs in a thread, so the pool uses the
forkserver start method): the same diagnosis as in the request thread, and a worker
killed with SIGKILL, idle or in the middle of a diagnosis. On a live ``bearing-cm serve``
(the fork start method): numba stays out of the server, and the workers exit when the
server is killed.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import psutil
import pytest

from tests.service.conftest import bearer, make_key
from tests.service.diagnosis_support import BEARING, FS_HZ, RPM, post_record

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reliability"))
from bcm_live import PG_URL_ENV, record_samples, running_server, upload_record

# identifiers and times that differ between two diagnoses of equal records
_RUN_FIELDS = ("id", "record_id", "created_at", "measured_at")


@pytest.fixture
def pool_app(settings):  # type: ignore[no-untyped-def]
    """The real app with two worker processes, on the test database."""
    from service.main import create_app

    application = create_app(settings.model_copy(update={"diagnosis_workers": 2}))
    yield application
    application.state.engine.dispose()


@pytest.fixture
def pool_client(pool_app) -> Iterator[Any]:  # type: ignore[no-untyped-def]
    from fastapi.testclient import TestClient

    with TestClient(pool_app) as test_client:  # the lifespan starts and stops the pool
        yield test_client


@pytest.fixture
def pool_auth(pool_app) -> dict[str, str]:  # type: ignore[no-untyped-def]
    return bearer(make_key(pool_app, org="acme"))


def _without_run_fields(diagnosis: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in diagnosis.items() if k not in _RUN_FIELDS}


def _post_long(client: Any, auth: dict[str, str], seconds: float) -> httpx.Response:
    samples = record_samples(3, fs_hz=FS_HZ, duration_s=seconds)
    return client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        content=samples.tobytes(),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )


def _kill_busy_worker(pool: Any, done: threading.Event) -> int | None:
    """SIGKILL the first worker seen using CPU (None if the request finished first)."""
    start: dict[int, float] = {}  # CPU time of each worker when first seen
    while not done.is_set():
        for pid in pool.pids():  # a new pool starts its workers on demand
            try:
                used = sum(psutil.Process(pid).cpu_times()[:2])
            except psutil.NoSuchProcess:
                continue
            if used - start.setdefault(pid, used) > 0.1:
                os.kill(pid, signal.SIGKILL)
                return pid
        time.sleep(0.005)
    return None


def _in_thread(call: Any) -> tuple[threading.Thread, threading.Event, list[Any]]:
    done, out = threading.Event(), []

    def run() -> None:
        try:
            out.append(call())
        finally:
            done.set()

    thread = threading.Thread(target=run)
    thread.start()
    return thread, done, out


def test_a_record_diagnosed_in_a_worker_gets_the_in_thread_diagnosis(
    client, auth, pool_client, pool_auth, pool_app
) -> None:
    here = post_record(client, auth, "outer")  # builds the signature library in SQL
    there = post_record(pool_client, pool_auth, "outer")
    assert there["diagnosis_status"] == "done"
    assert _without_run_fields(there["diagnosis"]) == _without_run_fields(here["diagnosis"])
    assert pool_app.state.worker_pool.pids()  # it did run in a worker
    rerun = pool_client.post(f"/v1/records/{there['id']}/diagnoses", json={}, headers=pool_auth)
    assert rerun.status_code == 201, rerun.text
    assert _without_run_fields(rerun.json()) == _without_run_fields(here["diagnosis"])


def test_a_worker_killed_while_idle_is_replaced_for_the_next_record(
    pool_client, pool_auth, pool_app
) -> None:
    pool = pool_app.state.worker_pool
    post_record(pool_client, pool_auth, "outer")
    killed = pool.pids()[0]
    os.kill(killed, signal.SIGKILL)
    psutil.Process(killed).wait(timeout=10) if psutil.pid_exists(killed) else None
    record = post_record(pool_client, pool_auth, "inner", seed=1)
    assert record["diagnosis_status"] == "done"
    assert record["diagnosis"]["verdict"] == "inner"
    assert killed not in pool.pids()


def test_a_worker_killed_during_a_diagnosis_loses_no_record_and_a_rerun_works(
    pool_client, pool_auth, pool_app
) -> None:
    pool = pool_app.state.worker_pool
    post_record(pool_client, pool_auth, "outer")  # the workers exist, the library is stored
    thread, done, out = _in_thread(lambda: _post_long(pool_client, pool_auth, 60.0))
    killed = _kill_busy_worker(pool, done)
    thread.join(timeout=300)
    assert killed is not None, "the diagnosis ended before a worker could be killed"
    response = out[0]
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["diagnosis_status"] == "failed" and record["diagnosis"] is None
    stored = pool_client.get(f"/v1/records/{record['id']}", headers=pool_auth)
    assert stored.status_code == 200 and stored.json()["diagnosis_status"] == "pending"

    # a re-run whose worker dies answers 503 problem+json, and the next one works
    rerun_url = f"/v1/records/{record['id']}/diagnoses"
    thread, done, out = _in_thread(lambda: pool_client.post(rerun_url, json={}, headers=pool_auth))
    killed = _kill_busy_worker(pool, done)
    thread.join(timeout=300)
    assert killed is not None
    failed = out[0]
    assert failed.status_code == 503, failed.text
    assert failed.headers["content-type"] == "application/problem+json"
    assert failed.headers["retry-after"] == "1"
    assert "died" in failed.json()["detail"]
    rerun = pool_client.post(rerun_url, json={}, headers=pool_auth)
    assert rerun.status_code == 201, rerun.text
    latest = pool_client.get(f"/v1/records/{record['id']}", headers=pool_auth).json()
    assert latest["diagnosis_status"] == "done"
    assert pool.rebuilds == 2


# --- a live server ---------------------------------------------------------------------


@pytest.fixture(params=["sqlite", "postgresql"])
def live_kind(request: pytest.FixtureRequest) -> str:
    if request.param == "postgresql" and not os.environ.get(PG_URL_ENV):
        pytest.skip(f"PostgreSQL tests need {PG_URL_ENV}")
    return str(request.param)


def _maps_numba(pid: int) -> bool:
    return "numba" in Path(f"/proc/{pid}/maps").read_text()


def test_live_server_forks_its_workers_and_only_they_load_numba(live_kind: str) -> None:
    with running_server(live_kind, env={"BCM_DIAGNOSIS_WORKERS": "2"}) as server:
        key = server.create_key("acme")
        # forked from the server itself: no forkserver (nor resource tracker) between
        workers = psutil.Process(server.pid).children(recursive=True)
        assert len(workers) == 2 and {w.ppid() for w in workers} == {server.pid}
        with httpx.Client(base_url=server.url) as client:
            # a new database: the first diagnosis builds its signature library, in a
            # process of its own, which takes numba along when it exits
            first = upload_record(client, key, record_samples(0, duration_s=2.0))
            assert first.status_code == 201, first.text
            assert first.json()["diagnosis"]["signature_match"], first.text
            assert psutil.Process(server.pid).children(recursive=True) == workers
            assert not any(_maps_numba(pid) for pid in [server.pid, *(w.pid for w in workers)])
            simulated = client.post(
                "/v1/simulations",
                json={
                    "bearing": BEARING,
                    "rpm": RPM,
                    "load_n": 500.0,
                    "defect": "outer",
                    "size_mm": 0.5,
                    "duration_s": 0.5,
                    "fs_hz": 20_000.0,
                },
                headers=bearer(key),
                timeout=300,
            )
            assert simulated.status_code == 201, simulated.text
            uploaded = upload_record(client, key, record_samples(1, duration_s=2.0))
            assert uploaded.status_code == 201, uploaded.text
            assert uploaded.json()["diagnosis_status"] == "done"
        assert not _maps_numba(server.pid)
        assert any(_maps_numba(worker.pid) for worker in workers)


def test_live_server_workers_exit_when_the_server_is_killed(live_kind: str) -> None:
    with running_server(live_kind, env={"BCM_DIAGNOSIS_WORKERS": "2"}) as server:
        workers = psutil.Process(server.pid).children()
        assert len(workers) == 2
        os.kill(server.pid, signal.SIGKILL)  # the server only, not its process group
        _gone, alive = psutil.wait_procs(workers, timeout=10)
        assert alive == [], f"orphaned workers: {alive}"

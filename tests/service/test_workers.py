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
import socket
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
from bcm_live import (
    PG_URL_ENV,
    LiveServer,
    record_samples,
    running_server,
    temporary_database,
    upload_record,
)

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
    # given back to the queue (which this app does not run)
    assert record["diagnosis_status"] == "pending" and record["diagnosis"] is None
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


@pytest.mark.slow
def test_a_record_whose_worker_was_killed_is_diagnosed_again_by_the_queue(
    pool_client, pool_auth, pool_app
) -> None:
    pool = pool_app.state.worker_pool
    post_record(pool_client, pool_auth, "outer")  # the workers exist, the library is stored
    pool_app.state.settings = pool_app.state.settings.model_copy(
        update={"diagnosis_queue": True, "queue_poll_s": 0.2}
    )
    thread, done, out = _in_thread(lambda: _post_long(pool_client, pool_auth, 60.0))
    killed = _kill_busy_worker(pool, done)
    thread.join(timeout=300)
    assert killed is not None, "the diagnosis ended before a worker could be killed"
    record = out[0].json()
    assert out[0].status_code == 201 and record["diagnosis_status"] == "pending", record
    body = _wait_diagnosed(pool_client, pool_auth, record["id"])
    assert body["diagnosis"]["parameters"]["n_samples"] == record["n_samples"]


def _wait_diagnosed(client: Any, auth: dict[str, str], record_id: str) -> dict[str, Any]:
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        body: dict[str, Any] = client.get(f"/v1/records/{record_id}", headers=auth).json()
        if body["diagnosis_status"] != "pending":
            assert body["diagnosis_status"] == "done", body
            return body
        time.sleep(0.25)
    raise AssertionError(f"record {record_id} still pending after 300 s")


# --- a live server ---------------------------------------------------------------------


@pytest.fixture(params=["sqlite", "postgresql"])
def live_kind(request: pytest.FixtureRequest) -> str:
    if request.param == "postgresql" and not os.environ.get(PG_URL_ENV):
        pytest.skip(f"PostgreSQL tests need {PG_URL_ENV}")
    return str(request.param)


def _maps_numba(pid: int) -> bool:
    return "numba" in Path(f"/proc/{pid}/maps").read_text()


def _maps_scipy_signal(pid: int) -> bool:
    return "scipy/signal" in Path(f"/proc/{pid}/maps").read_text()


def test_live_server_forks_its_workers_and_keeps_numba_out_of_all(live_kind: str) -> None:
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
            # the simulation ran in a process of its own: the simulator, numba and
            # scipy's signal toolbox left with it
            assert psutil.Process(server.pid).children(recursive=True) == workers
            for pid in [server.pid, *(w.pid for w in workers)]:
                assert not _maps_numba(pid) and not _maps_scipy_signal(pid), pid


def test_live_server_workers_exit_when_the_server_is_killed(live_kind: str) -> None:
    with running_server(live_kind, env={"BCM_DIAGNOSIS_WORKERS": "2"}) as server:
        workers = psutil.Process(server.pid).children()
        assert len(workers) == 2
        os.kill(server.pid, signal.SIGKILL)  # the server only, not its process group
        _gone, alive = psutil.wait_procs(workers, timeout=10)
        assert alive == [], f"orphaned workers: {alive}"


_QUEUE_ENV = {
    "BCM_DIAGNOSIS_WORKERS": "1",
    "BCM_DIAGNOSIS_LEASE_S": "3",
    "BCM_QUEUE_POLL_S": "0.2",
}


def _busy_child(server_pid: int, timeout_s: float, *, min_cpu_s: float = 0.15) -> bool:
    """Wait until a worker of the server has used ``min_cpu_s`` of CPU since it was first
    seen."""
    start: dict[int, float] = {}
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for child in psutil.Process(server_pid).children(recursive=True):
            try:
                used = sum(child.cpu_times()[:2])
            except psutil.NoSuchProcess:
                continue
            if used - start.setdefault(child.pid, used) > min_cpu_s:
                return True
        time.sleep(0.01)
    return False


@pytest.mark.slow
def test_live_server_killed_mid_diagnosis_diagnoses_the_record_after_restart(
    live_kind: str,
) -> None:
    with running_server(live_kind, env=_QUEUE_ENV) as server:
        key = server.create_key("acme")
        # 60 s at 48 kHz: a diagnosis of about half a CPU second on a fast machine, so the
        # kill lands while it runs (the blob's speed-unit hint costs a few tens of ms).
        long_samples = record_samples(7, fs_hz=48_000.0, duration_s=60.0)
        with httpx.Client(base_url=server.url) as client:
            warm = upload_record(client, key, record_samples(0, duration_s=2.0), timeout_s=600)
            assert warm.status_code == 201 and warm.json()["diagnosis_status"] == "done"

        def upload() -> Any:
            with httpx.Client(base_url=server.url) as client:
                try:
                    return upload_record(client, key, long_samples, fs_hz=48_000.0, timeout_s=600)
                except httpx.HTTPError as exc:
                    return exc

        thread, _, out = _in_thread(upload)
        assert _busy_child(server.pid, 120), "the long record's diagnosis never started"
        server.kill()  # the server and its workers, mid-diagnosis
        thread.join(timeout=60)
        assert isinstance(out[0], httpx.HTTPError), out[0]  # no answer came
        server.start()
        with httpx.Client(base_url=server.url) as client:
            items = client.get("/v1/records", headers=bearer(key)).json()["items"]
            (record,) = [r for r in items if r["n_samples"] == long_samples.size]
            assert record["diagnosis_status"] == "pending"  # committed, not diagnosed
            body = _wait_diagnosed(client, bearer(key), record["id"])
            assert body["diagnosis"]["parameters"]["n_samples"] == long_samples.size


@pytest.mark.slow
def test_two_live_servers_on_one_database_share_the_queue_without_double_work(
    live_kind: str, tmp_path: Path
) -> None:
    from sqlalchemy import create_engine, text

    env = {**_QUEUE_ENV, "BCM_DIAGNOSE_ON_INGEST": "false"}
    with temporary_database(live_kind, tmp_path) as url:
        replicas = [LiveServer(url, tmp_path / "data", env=env) for _ in range(2)]
        try:
            for replica in replicas:
                replica.start()
            key = replicas[0].create_key("acme")
            with httpx.Client(base_url=replicas[0].url) as client:
                ids = []
                for seed in range(10):
                    response = upload_record(client, key, record_samples(seed, duration_s=2.0))
                    assert response.status_code == 201, response.text
                    assert response.json()["diagnosis_status"] == "pending"
                    ids.append(response.json()["id"])
            with httpx.Client(base_url=replicas[1].url) as client:
                for record_id in ids:
                    _wait_diagnosed(client, bearer(key), record_id)
            engine = create_engine(url)
            with engine.connect() as connection:
                per_record = connection.execute(
                    text("SELECT record_id, COUNT(*) FROM diagnoses GROUP BY record_id")
                ).all()
                jobs = connection.execute(
                    text("SELECT status, attempts, claimed_by FROM diagnosis_jobs")
                ).all()
            engine.dispose()
        finally:
            for replica in replicas:
                replica.kill()
    assert len(per_record) == 10 and {n for _, n in per_record} == {1}  # no double work
    assert {(status, attempts) for status, attempts, _ in jobs} == {("done", 1)}
    # both replicas took work: a claim names host:pid:token of its process
    holders = {claimed_by.rsplit(":", 1)[0] for _, _, claimed_by in jobs}
    assert holders == {f"{socket.gethostname()}:{r.pid}" for r in replicas}, holders


# --- a task in a process of its own ----------------------------------------------------


@pytest.fixture
def bare_pool(tmp_path: Path) -> Iterator[Any]:
    from service.workers import WorkerPool

    pool = WorkerPool(workers=1, database_url=f"sqlite:///{tmp_path}/pool.db")
    pool.start()
    yield pool
    pool.shutdown()


def test_an_isolated_call_runs_in_a_child_of_a_worker_that_survives_its_death(
    bare_pool: Any,
) -> None:
    from service.workers import WorkerFailed

    (worker,) = bare_pool.pids()
    child = bare_pool.call_isolated(os.getpid)
    assert child not in (worker, os.getpid())
    # the child dies: the call fails as a worker death does, and the worker goes on
    with pytest.raises(WorkerFailed, match="died"):
        bare_pool.call_isolated(os._exit, 3)
    assert bare_pool.pids() == [worker]
    assert bare_pool.call(os.getpid) == worker

"""The durable diagnosis queue (``service.diagnoses.queue``) on both databases.

Claims are exclusive under concurrency and expire; the queue of a running app diagnoses
records stored without a diagnosis and takes over the diagnosis of a process that died
(its claim left behind with a lease that runs out); attempts are bounded. The live kill
tests (a worker, the server, two servers on one database) are in test_workers.py.
"""

from __future__ import annotations

import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime, timedelta
from typing import Any

import pytest

from tests.service.conftest import bearer, make_key
from tests.service.diagnosis_support import post_record

WAIT_S = 600.0  # the first diagnosis of a database builds its signature library


def _now() -> datetime:
    return datetime.now(UTC)


def _store_only(app: Any, **changes: Any) -> None:
    app.state.settings = app.state.settings.model_copy(
        update={"diagnose_on_ingest": False, **changes}
    )


def _claim(app: Any, worker: str, *, now: datetime, lease_s: float) -> Any:
    from service.db import session_scope
    from service.diagnoses.repository import claim_next

    with session_scope(app.state.engine) as session:
        return claim_next(
            session, worker=worker, now=now, lease_until=now + timedelta(seconds=lease_s)
        )


def _job(app: Any, record_id: str) -> Any:
    from service.db import session_scope
    from service.orm.diagnoses import DiagnosisJob

    with session_scope(app.state.engine) as session:
        return session.get(DiagnosisJob, uuid.UUID(record_id))


def _wait_status(client: Any, auth: dict[str, str], record_id: str, want: str) -> dict:  # type: ignore[type-arg]
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        body = client.get(f"/v1/records/{record_id}", headers=auth).json()
        if body["diagnosis_status"] == want:
            return body  # type: ignore[no-any-return]
        time.sleep(0.2)
    raise AssertionError(f"record {record_id} still {body['diagnosis_status']}, not {want}")


def test_concurrent_claims_take_each_pending_job_once(client, app, auth) -> None:
    _store_only(app)
    ids = {post_record(client, auth, "healthy", seed=s, status="pending")["id"] for s in range(12)}
    now = _now()

    def claim_all(worker: str) -> list[str]:
        got = []
        while (claim := _claim(app, worker, now=now, lease_s=60)) is not None:
            got.append(str(claim.record_id))
        return got

    with ThreadPoolExecutor(4) as threads:
        per_worker = list(threads.map(claim_all, [f"w{i}" for i in range(4)]))
    claimed = [i for got in per_worker for i in got]
    assert sorted(claimed) == sorted(ids)  # every job, none twice
    # held: nobody claims them again until their leases run out ...
    assert _claim(app, "late", now=now + timedelta(seconds=59), lease_s=60) is None
    # ... then the next claim is the job's second attempt
    again = _claim(app, "late", now=now + timedelta(seconds=61), lease_s=60)
    assert again is not None and again.attempt == 2 and again.worker == "late"
    assert _job(app, str(again.record_id)).claimed_by == "late"


def test_the_queue_diagnoses_a_record_stored_without_a_diagnosis(client, app, auth) -> None:
    _store_only(app)
    record = post_record(client, auth, "outer", status="pending")
    app.state.settings = app.state.settings.model_copy(
        update={"diagnosis_queue": True, "queue_poll_s": 0.1}
    )
    done = _wait_status(client, auth, record["id"], "done")
    assert done["diagnosis"]["verdict"] == "outer"
    job = _job(app, record["id"])
    assert job.status == "done" and job.attempts == 1
    assert job.claimed_by == app.state.diagnosis_queue.worker


def test_a_diagnosis_whose_process_died_is_taken_over_when_its_lease_expires(
    client, app, auth
) -> None:
    _store_only(app)
    record = post_record(client, auth, "inner", seed=1, status="pending")
    # another process claimed it and died: its lease is not renewed
    first = _claim(app, "dead-replica", now=_now(), lease_s=2.0)
    assert first is not None and str(first.record_id) == record["id"]
    app.state.settings = app.state.settings.model_copy(
        update={"diagnosis_queue": True, "queue_poll_s": 0.1}
    )
    done = _wait_status(client, auth, record["id"], "done")
    assert done["diagnosis"]["verdict"] == "inner"
    job = _job(app, record["id"])
    assert job.attempts == 2 and job.claimed_by == app.state.diagnosis_queue.worker
    # the dead holder, back, cannot settle the job it lost
    from service.db import session_scope
    from service.diagnoses.repository import end_job

    with session_scope(app.state.engine) as session:
        assert not end_job(session, first, status="failed", now=_now())
    assert _job(app, record["id"]).status == "done"


def test_a_diagnosis_that_dies_every_time_is_failed_after_the_attempts(client, app, auth) -> None:
    _store_only(app, diagnosis_attempts=2)
    record = post_record(client, auth, "outer", status="pending")
    t = _now() - timedelta(seconds=30)
    for attempt in (1, 2):  # two holders died
        claim = _claim(app, f"dead-{attempt}", now=t, lease_s=1.0)
        assert claim is not None and claim.attempt == attempt
        t += timedelta(seconds=2)
    app.state.settings = app.state.settings.model_copy(
        update={"diagnosis_queue": True, "queue_poll_s": 0.1}
    )
    failed = _wait_status(client, auth, record["id"], "failed")
    assert failed["diagnosis"] is None
    job = _job(app, record["id"])
    assert job.attempts == 3 and "given up" in job.last_error
    # a re-run still diagnoses it, and settles the job
    rerun = client.post(f"/v1/records/{record['id']}/diagnoses", json={}, headers=auth)
    assert rerun.status_code == 201, rerun.text
    assert _job(app, record["id"]).status == "done"
    listed = client.get("/v1/records", headers=auth).json()["items"]
    assert [r["diagnosis_status"] for r in listed] == ["done"]


def test_an_upload_diagnosed_on_ingest_settles_its_own_job(client, app) -> None:
    auth = bearer(make_key(app, org="acme"))
    record = post_record(client, auth, "outer")
    assert record["diagnosis_status"] == "done"
    job = _job(app, record["id"])
    assert job.status == "done" and job.attempts == 1
    assert job.claimed_by == app.state.diagnosis_queue.worker
    # nothing is left for the queue
    assert _claim(app, "other", now=_now() + timedelta(hours=1), lease_s=60) is None


@pytest.mark.parametrize("status", ["pending", "failed"])
def test_a_record_that_cannot_be_diagnosed_is_failed_not_retried(
    client, app, auth, monkeypatch, status: str
) -> None:
    import service.diagnoses.service as diagnoses
    from service.errors import Unprocessable
    from service.workers import WorkerFailed

    def broken(*args: Any, **kwargs: Any) -> Any:
        if status == "failed":
            raise Unprocessable("the record cannot be diagnosed: test")
        raise WorkerFailed("the worker process running this diagnosis died")

    monkeypatch.setattr(diagnoses, "run_diagnosis", broken)
    record = post_record(client, auth, "outer", status=status)
    job = _job(app, record["id"])
    assert job.status == status and job.attempts == 1
    why = "test" if status == "failed" else "died"
    assert why in job.last_error
    # the client is told why, in the POST's answer and whenever it reads the record
    assert record["diagnosis"] is None and why in record["diagnosis_error"]
    read = client.get(f"/v1/records/{record['id']}", headers=auth).json()
    assert read["diagnosis_status"] == status and why in read["diagnosis_error"]
    (listed,) = client.get("/v1/records", headers=auth).json()["items"]
    assert listed["diagnosis_error"] == read["diagnosis_error"]

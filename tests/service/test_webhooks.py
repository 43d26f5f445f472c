"""Webhooks end to end: a real HTTP receiver on 127.0.0.1 that is down for a while (and
then fails once more) still gets every event, signed, after a restart of the service."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from service.db import session_scope
from service.orm.monitoring import WebhookDelivery
from service.webhooks.signing import sign, verify
from tests.service.conftest import make_key
from tests.service.monitoring_support import make_iso_point, post_velocity


@pytest.fixture
def settings(database_url: str, tmp_path: Path):  # type: ignore[no-untyped-def]
    """Fast retries, so that the test sees several backoffs in a few seconds."""
    from service.config import Settings

    return Settings(
        database_url=database_url,
        data_dir=tmp_path / "data",
        diagnosis_workers=0,
        webhook_poll_s=0.05,
        webhook_backoff_s=0.1,
        webhook_backoff_max_s=0.4,
        webhook_timeout_s=2.0,
        webhook_allow_local=True,  # the receiver runs on this host
    )


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Receiver:
    """An HTTP server that checks each delivery's signature and answers 503 to its
    first ``failures`` requests."""

    def __init__(self, port: int, secret: str, *, failures: int) -> None:
        self.received: list[dict] = []
        self.bad_signatures = 0
        self.failures = failures
        receiver = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                body = self.rfile.read(int(self.headers["Content-Length"]))
                if receiver.failures > 0:
                    receiver.failures -= 1
                    self.send_response(503)
                    self.end_headers()
                    return
                if not verify(secret, self.headers["BCM-Signature"], body):
                    receiver.bad_signatures += 1
                    self.send_response(400)
                    self.end_headers()
                    return
                event = json.loads(body)
                assert self.headers["BCM-Event-Id"] == event["id"]
                receiver.received.append(event)
                self.send_response(204)
                self.end_headers()

            def log_message(self, *args: object) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self) -> Receiver:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.shutdown()
        self.server.server_close()


def _deliveries(engine) -> list[WebhookDelivery]:  # type: ignore[no-untyped-def]
    with session_scope(engine) as session:
        return list(session.scalars(select(WebhookDelivery)))


def _wait(condition, timeout_s: float = 30.0) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


@pytest.fixture
def org_key(app) -> Iterator[str]:  # type: ignore[no-untyped-def]
    yield make_key(app, org="acme")


def test_receiver_down_for_a_while_gets_every_event_once_signed_after_a_restart(
    app, settings, org_key
) -> None:
    from service.main import create_app

    auth = {"Authorization": f"Bearer {org_key}"}
    port = _free_port()
    with TestClient(app) as client:
        hook = client.post(
            "/v1/webhooks", json={"url": f"http://127.0.0.1:{port}/hook"}, headers=auth
        )
        assert hook.status_code == 201, hook.text
        secret = hook.json()["secret"]
        assert "secret" not in client.get("/v1/webhooks", headers=auth).json()["items"][0]
        point_id = make_iso_point(client, auth)
        client.post(
            f"/v1/points/{point_id}/alarm-rules",
            json={"name": "v", "metric": "rms_velocity_mm_s", "alert_at": 2.8, "danger_at": 4.5},
            headers=auth,
        )
        for hour, velocity in enumerate((3.0, 5.0, 1.0)):  # three changes, three events
            post_velocity(client, auth, point_id, velocity, hour=hour)
        # nobody listens: every delivery is tried, fails and is put off, none is dropped
        _wait(lambda: all(d.attempts >= 2 for d in _deliveries(app.state.engine)))
    # the service stops (its dispatcher with it) with the events undelivered
    pending = _deliveries(app.state.engine)
    assert len(pending) == 3 and all(d.delivered_at is None for d in pending)
    assert all(d.last_error and "Connect" in d.last_error for d in pending)

    restarted = create_app(settings)
    try:
        with Receiver(port, secret, failures=1) as receiver, TestClient(restarted):
            _wait(lambda: all(d.delivered_at for d in _deliveries(restarted.state.engine)))
            time.sleep(0.3)  # nothing more comes
    finally:
        restarted.state.engine.dispose()
    assert receiver.bad_signatures == 0
    ids = [event["id"] for event in receiver.received]
    assert sorted(ids) == sorted(str(d.event_id) for d in pending)  # each once
    assert {event["type"] for event in receiver.received} == {"alarm.changed"}
    states = sorted(event["data"]["state"] for event in receiver.received)
    assert states == ["alert", "danger", "normal"]
    delivered = _deliveries(app.state.engine)
    assert max(d.attempts for d in delivered) >= 3  # down twice, then one 503


def test_signature_is_hmac_sha256_of_timestamp_and_body() -> None:
    # the value a receiver computes by hand: HMAC-SHA256("whsec_x", "1700000000.{}")
    header = sign("whsec_x", b"{}", timestamp=1_700_000_000)
    assert header == (
        "t=1700000000,v1="
        + __import__("hmac").new(b"whsec_x", b"1700000000.{}", "sha256").hexdigest()
    )
    assert verify("whsec_x", header, b"{}", now=1_700_000_100)
    assert not verify("whsec_x", header, b"{} ", now=1_700_000_100)  # body changed
    assert not verify("whsec_y", header, b"{}", now=1_700_000_100)  # other secret
    assert not verify("whsec_x", header, b"{}", now=1_700_000_400)  # too old: a replay
    assert not verify("whsec_x", "v1=abc", b"{}")


def test_webhook_urls_are_checked(client, auth) -> None:
    for url in ("ftp://example.com/x", "not a url", "", "http://127.0.0.1/" + "a" * 2000):
        response = client.post("/v1/webhooks", json={"url": url}, headers=auth)
        assert response.status_code == 422, url


def test_a_fault_diagnosis_is_queued_for_every_endpoint_and_a_healthy_one_is_not(
    client, app, auth
) -> None:
    import uuid

    from service.alarms.service import on_new_diagnosis
    from service.orm.diagnoses import Diagnosis
    from service.orm.records import Record
    from tests.service.conftest import add_diagnosis_row

    app.state.settings = app.state.settings.model_copy(update={"diagnose_on_ingest": False})
    for port in (9, 10):  # two endpoints, nobody listening: the rows stay queued
        client.post("/v1/webhooks", json={"url": f"http://127.0.0.1:{port}/"}, headers=auth)
    point_id = make_iso_point(client, auth)
    record_id = post_velocity(client, auth, point_id, 1.0, check_diagnosis=False)["id"]
    add_diagnosis_row(app, record_id, "outer")
    add_diagnosis_row(app, record_id, "healthy")
    with session_scope(app.state.engine) as session:
        record = session.get(Record, uuid.UUID(record_id))
        rows = session.scalars(select(Diagnosis).where(Diagnosis.record_id == record.id))
        for row in rows:
            on_new_diagnosis(session, row, {"id": str(row.id), "verdict": row.verdict})
    deliveries = _deliveries(app.state.engine)
    assert len(deliveries) == 2  # the outer one, to each endpoint; none for healthy
    assert {d.event_type for d in deliveries} == {"diagnosis.fault"}
    assert len({d.event_id for d in deliveries}) == 1  # one event, one id for both
    assert deliveries[0].payload["data"]["verdict"] == "outer"

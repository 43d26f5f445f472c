"""Webhooks are never sent to the server's own host or a link-local service (SSRF)."""

from __future__ import annotations

import socket
import uuid

import httpx
import pytest
from sqlalchemy import select

from service.db import session_scope
from service.orm.monitoring import WebhookDelivery
from service.webhooks.dispatcher import RetryPolicy, deliver_due
from service.webhooks.targets import TargetRefused, check_target, refused_because


@pytest.mark.parametrize(
    ("address", "kind"),
    [
        ("127.0.0.1", "loopback"),
        ("127.3.4.5", "loopback"),
        ("::1", "loopback"),
        ("::ffff:127.0.0.1", "loopback"),
        ("169.254.169.254", "link-local"),
        ("fe80::1%eth0", "link-local"),
        ("0.0.0.0", "unspecified"),
        ("224.0.0.1", "multicast"),
        ("240.0.0.1", "reserved"),
    ],
)
def test_local_and_special_addresses_are_refused(address: str, kind: str) -> None:
    why = refused_because(address)
    assert why is not None and kind in why


@pytest.mark.parametrize("address", ["10.1.2.3", "172.16.0.9", "192.168.1.5", "8.8.8.8", "fd00::5"])
def test_plant_networks_and_public_addresses_are_allowed(address: str) -> None:
    assert refused_because(address) is None


def _resolving_to(address: str):  # type: ignore[no-untyped-def]
    def resolve(host: str, port: int, **_: object) -> list[tuple[object, ...]]:
        return [(socket.AF_INET, socket.SOCK_STREAM, 6, "", (address, port))]

    return resolve


def _not_resolving(host: str, port: int, **_: object) -> list[tuple[object, ...]]:
    raise socket.gaierror(socket.EAI_NONAME, "Name or service not known")


def test_a_name_that_resolves_to_a_refused_address_is_refused() -> None:
    url = "http://metadata.plant.example/latest"
    with pytest.raises(TargetRefused, match=r"metadata\.plant\.example \(169\.254\.169\.254\)"):
        check_target(
            url, allow_local=False, must_resolve=False, resolve=_resolving_to("169.254.169.254")
        )
    check_target(url, allow_local=False, must_resolve=True, resolve=_resolving_to("10.0.0.7"))
    check_target(url, allow_local=True, must_resolve=True, resolve=_resolving_to("127.0.0.1"))


def test_a_name_that_does_not_resolve_waits_for_the_delivery() -> None:
    url = "https://historian.plant.example/hook"
    check_target(url, allow_local=False, must_resolve=False, resolve=_not_resolving)
    with pytest.raises(TargetRefused, match="does not resolve"):
        check_target(url, allow_local=False, must_resolve=True, resolve=_not_resolving)


@pytest.mark.parametrize(
    ("url", "named"),
    [
        ("http://127.0.0.1:8000/", "loopback"),
        ("http://localhost:5432/", "loopback"),
        ("http://[::ffff:127.0.0.1]/", "loopback"),
        ("http://169.254.169.254/latest/meta-data/", "link-local"),
        ("http://0.0.0.0:8000/", "unspecified"),
    ],
)
def test_the_api_refuses_to_register_a_local_receiver(client, auth, url: str, named: str) -> None:
    response = client.post("/v1/webhooks", json={"url": url}, headers=auth)
    assert response.status_code == 422, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    assert (
        named in response.json()["detail"]
        and "BCM_WEBHOOK_ALLOW_LOCAL" in response.json()["detail"]
    )
    assert client.get("/v1/webhooks", headers=auth).json()["items"] == []


def test_the_api_registers_a_receiver_on_a_plant_network(client, auth) -> None:
    response = client.post("/v1/webhooks", json={"url": "http://10.20.30.40/hook"}, headers=auth)
    assert response.status_code == 201, response.text


def test_a_delivery_checks_the_address_again_and_records_why_it_was_not_sent(
    client, app, auth
) -> None:
    from service.alarms.service import on_new_diagnosis
    from service.orm.diagnoses import Diagnosis
    from tests.service.conftest import add_diagnosis_row
    from tests.service.monitoring_support import make_iso_point, post_velocity

    app.state.settings = app.state.settings.model_copy(update={"diagnose_on_ingest": False})
    created = client.post("/v1/webhooks", json={"url": "http://receiver.invalid/"}, headers=auth)
    assert created.status_code == 201, created.text  # DNS may be down at registration
    point_id = make_iso_point(client, auth)
    record_id = post_velocity(client, auth, point_id, 1.0, check_diagnosis=False)["id"]
    add_diagnosis_row(app, record_id, "outer")
    engine = app.state.engine
    with session_scope(engine) as session:
        row = session.scalars(
            select(Diagnosis).where(Diagnosis.record_id == uuid.UUID(record_id))
        ).one()
        on_new_diagnosis(session, row, {"id": str(row.id), "verdict": row.verdict})
    with httpx.Client(timeout=2.0) as http:
        assert deliver_due(engine, policy=RetryPolicy(), client=http) == 0
    with session_scope(engine) as session:
        (delivery,) = session.scalars(select(WebhookDelivery))
        assert delivery.attempts == 1 and delivery.delivered_at is None
        assert delivery.last_error.startswith("refused: host 'receiver.invalid' does not resolve")

"""Alarm rules through the real app: a sequence with hysteresis, one alarm per change,
acknowledgement, listing filters; the state machine and metrics on their own."""

from __future__ import annotations

import pytest

from service.alarms.rules import metric_value, next_state
from service.orm.diagnoses import Diagnosis
from tests.service.monitoring_support import make_iso_point, post_velocity


def _rule(client, auth, point_id, **payload):  # type: ignore[no-untyped-def]
    response = client.post(f"/v1/points/{point_id}/alarm-rules", json=payload, headers=auth)
    assert response.status_code == 201, response.text
    return response.json()


def _alarms(client, auth, **params):  # type: ignore[no-untyped-def]
    response = client.get("/v1/alarms", params=params, headers=auth)
    assert response.status_code == 200, response.text
    return response.json()["items"]


def test_velocity_sequence_with_hysteresis_raises_once_per_change(client, auth) -> None:
    point_id = make_iso_point(client, auth)
    rule = _rule(
        client, auth, point_id, name="velocity", metric="rms_velocity_mm_s",
        alert_at=2.8, danger_at=4.5, hysteresis=0.3,
    )  # fmt: skip
    # 2.7 and 3.0 hover around alert_at (within the hysteresis): no new alarm; 4.4 stays
    # danger; 2.0 is below alert_at - hysteresis: back to normal
    states = []
    for hour, velocity in enumerate((1.0, 2.9, 2.7, 3.0, 4.6, 4.4, 2.0)):
        post_velocity(client, auth, point_id, velocity, hour=hour)
        states.append(client.get(f"/v1/alarm-rules/{rule['id']}", headers=auth).json()["state"])
    assert states == ["normal", "alert", "alert", "alert", "danger", "danger", "normal"]
    alarms = _alarms(client, auth, point_id=point_id)  # newest first
    assert [(a["previous_state"], a["state"]) for a in alarms] == [
        ("danger", "normal"),
        ("alert", "danger"),
        ("normal", "alert"),
    ]
    assert alarms[1]["value"] == pytest.approx(4.6, rel=0.01)
    assert _alarms(client, auth, state="danger")[0]["id"] == alarms[1]["id"]


def test_acknowledgement_and_the_open_filter(client, auth, read_auth) -> None:
    point_id = make_iso_point(client, auth)
    _rule(client, auth, point_id, name="zone", metric="iso20816_zone", alert_at="C")
    post_velocity(client, auth, point_id, 3.5)  # zone C
    (alarm,) = _alarms(client, auth, acknowledged=False)
    assert alarm["state"] == "alert" and alarm["value"] == 3.0
    denied = client.post(f"/v1/alarms/{alarm['id']}/acknowledge", json={}, headers=read_auth)
    assert denied.status_code == 403
    acked = client.post(
        f"/v1/alarms/{alarm['id']}/acknowledge", json={"note": "bearing ordered"}, headers=auth
    )
    assert acked.status_code == 200, acked.text
    assert acked.json()["acknowledged_note"] == "bearing ordered"
    assert acked.json()["acknowledged_at"] is not None
    assert _alarms(client, auth, acknowledged=False) == []
    assert [a["id"] for a in _alarms(client, auth, acknowledged=True)] == [alarm["id"]]


def test_rules_are_checked_and_scoped_to_the_organization(client, auth, other_auth) -> None:
    point_id = make_iso_point(client, auth)
    bad = [
        {"name": "z", "metric": "iso20816_zone", "alert_at": 3.0},
        {"name": "v", "metric": "rms_velocity_mm_s", "alert_at": "C"},
        {"name": "v", "metric": "rms_velocity_mm_s", "alert_at": 4.0, "danger_at": 2.0},
        {"name": "v", "metric": "rms_velocity_mm_s", "alert_at": 1.0, "hysteresis": -1},
        {"name": "v", "metric": "temperature", "alert_at": 1.0},
    ]
    for payload in bad:
        response = client.post(f"/v1/points/{point_id}/alarm-rules", json=payload, headers=auth)
        assert response.status_code == 422, payload
        assert response.headers["content-type"].startswith("application/problem+json")
    rule = _rule(client, auth, point_id, name="v", metric="kurtosis", alert_at=4.0)
    assert client.get(f"/v1/alarm-rules/{rule['id']}", headers=other_auth).status_code == 404
    other = client.post(
        f"/v1/points/{point_id}/alarm-rules",
        json={"name": "v", "metric": "kurtosis", "alert_at": 4.0},
        headers=other_auth,
    )
    assert other.status_code == 404
    assert client.delete(f"/v1/alarm-rules/{rule['id']}", headers=auth).status_code == 204
    assert client.get(f"/v1/points/{point_id}/alarm-rules", headers=auth).json()["items"] == []


@pytest.mark.parametrize(
    ("state", "value", "expected"),
    [
        ("normal", 0.79, "normal"),
        ("normal", 0.8, "alert"),
        ("alert", 0.75, "alert"),  # within the hysteresis
        ("alert", 0.7, "normal"),
        ("alert", 0.95, "danger"),
        ("danger", 0.9, "danger"),
        ("danger", 0.85, "alert"),
        ("danger", 0.1, "normal"),
    ],
)
def test_next_state_moves_with_hysteresis(state: str, value: float, expected: str) -> None:
    assert next_state(state, value, alert_at=0.8, danger_at=0.95, hysteresis=0.1) == expected


def test_fault_confidence_and_size_growth_metrics() -> None:
    fault = Diagnosis(verdict="outer", confidence=0.92, size_mm=1.9)
    assert metric_value("fault_confidence", fault, baseline_size_mm=None) == 0.92
    healthy = Diagnosis(verdict="healthy", confidence=0.97, size_mm=None)
    assert metric_value("fault_confidence", healthy, baseline_size_mm=None) == 0.0
    no_call = Diagnosis(verdict="no_call", confidence=0.3, size_mm=None)
    assert metric_value("fault_confidence", no_call, baseline_size_mm=None) is None
    assert metric_value("size_growth_mm", fault, baseline_size_mm=1.2) == pytest.approx(0.7)
    assert metric_value("size_growth_mm", healthy, baseline_size_mm=1.2) is None

"""POST /v1/simulations: the simulator behind a bounded request."""

from __future__ import annotations

import numpy as np
import pytest

from tests.service.diagnosis_support import BEARING, LOAD_N, RPM, hours

CASE = {
    "bearing": BEARING,
    "rpm": RPM,
    "load_n": LOAD_N,
    "defect": "outer",
    "size_mm": 0.5,
    "duration_s": 0.5,
    "fs_hz": 20_000.0,
}


def _simulate(client, auth, **changes):  # type: ignore[no-untyped-def]
    return client.post("/v1/simulations", json={**CASE, **changes}, headers=auth)


def test_simulation_returns_a_summary_with_the_fault_lines(client, auth) -> None:
    response = _simulate(client, auth)
    assert response.status_code == 201, response.text
    body = response.json()
    summary = body["summary"]
    assert summary["n_samples"] == 10_000
    assert summary["fs_hz"] == 20_000.0
    assert summary["defect"]["race"] == "outer"
    assert summary["defect"]["length_m"] == pytest.approx(0.5e-3)
    bpfo = summary["fault_frequencies_hz"]["bpfo"]
    assert bpfo == pytest.approx(3.5848 * RPM / 60.0, rel=1e-3)
    # an outer-race defect: the envelope has a line at BPFO or one of its harmonics
    orders = [line["frequency_hz"] / bpfo for line in summary["envelope_lines"]]
    assert any(abs(o - round(o)) < 0.05 and round(o) >= 1 for o in orders)
    assert body["record_id"] is None and body["diagnosis"] is None


def test_healthy_simulation_needs_no_size(client, auth) -> None:
    response = _simulate(client, auth, defect="none", size_mm=None)
    assert response.status_code == 201, response.text
    assert response.json()["summary"]["defect"] is None


def test_stored_outer_race_simulation_is_a_record_diagnosed_outer(client, auth) -> None:
    # long enough for a record the ingest path accepts (BCM_MIN_RECORD_S)
    response = _simulate(client, auth, store=True, duration_s=1.5, measured_at=hours(5).isoformat())
    assert response.status_code == 201, response.text
    body = response.json()
    record_id = body["record_id"]
    assert record_id is not None
    assert body["diagnosis"]["record_id"] == record_id
    # the simulator's outer-race defect, diagnosed by the ordinary ingest path
    assert body["diagnosis"]["verdict"] == "outer"
    record = client.get(f"/v1/records/{record_id}", headers=auth)
    assert record.status_code == 200
    assert record.json()["units"] == "m/s^2"
    assert record.json()["n_samples"] == 30_000
    samples = client.get(f"/v1/records/{record_id}/samples", headers=auth)
    assert samples.status_code == 200
    latest = client.get(f"/v1/records/{record_id}/diagnosis", headers=auth).json()
    assert latest["id"] == body["diagnosis"]["id"]
    assert np.isfinite(body["summary"]["rms_acceleration_m_s2"])


@pytest.mark.parametrize(
    ("changes", "names"),
    [
        ({"duration_s": 1000.0}, "duration_s"),
        ({"fs_hz": 1e7}, "fs_hz"),
        ({"rpm": 60_000.0, "duration_s": 2.0, "fs_hz": 100_000.0}, "integration steps"),
        ({"size_mm": None}, "size_mm"),
        ({"defect": "cage"}, "defect"),
        ({"bearing": "no such bearing"}, "bearing"),
        ({"load_n": -5}, "load_n"),
        ({"unknown": 1}, "unknown"),
    ],
)
def test_rejects_bad_or_too_costly_simulations(client, auth, changes, names) -> None:
    response = _simulate(client, auth, **changes)
    assert response.status_code == 422, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    assert names in response.json()["detail"]


def test_read_key_cannot_simulate(client, read_auth) -> None:
    assert _simulate(client, read_auth).status_code == 403


def test_duration_limit_is_a_setting(settings) -> None:
    from fastapi.testclient import TestClient

    from service.main import create_app
    from tests.conftest import _empty_tables
    from tests.service.conftest import bearer, make_key

    strict = create_app(settings.model_copy(update={"max_simulation_s": 0.1}))
    with TestClient(strict) as client:
        headers = bearer(make_key(strict))
        assert _simulate(client, headers, duration_s=0.2).status_code == 422
        assert _simulate(client, headers, duration_s=0.1).status_code == 201
    _empty_tables(strict.state.engine)
    strict.state.engine.dispose()

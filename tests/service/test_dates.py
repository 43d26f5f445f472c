"""Times outside what UTC can hold answer 422 naming the accepted range, never a 500.

``0001-01-01T00:00:00+14:00`` and ``9999-12-31T23:59:59-14:00`` parse as aware datetimes
but fall outside years 1-9999 once in UTC; as ``measured_at`` (query, form, JSON body,
simulation), as ``since`` / ``until`` of every listing, and inside a cursor.
"""

from __future__ import annotations

import base64
import json
import uuid

import numpy as np
import pytest

from tests.service.conftest import add_diagnosis_row

BEARING = "6205-2RS JEM SKF"
OUT_OF_RANGE = ["0001-01-01T00:00:00+14:00", "9999-12-31T23:59:59-14:00"]
RANGE = "0001-01-01T00:00:00Z to 9999-12-31T23:59:59.999999Z"


@pytest.fixture(autouse=True)
def _store_only(app, settings):  # type: ignore[no-untyped-def]
    app.state.settings = settings.model_copy(update={"diagnose_on_ingest": False})


def _range_problem(response) -> None:  # type: ignore[no-untyped-def]
    assert response.status_code == 422, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    assert RANGE in response.json()["detail"], response.text


def _samples() -> bytes:
    return np.zeros(12_000, np.float32).tobytes()


def _post(client, auth, **params):  # type: ignore[no-untyped-def]
    query = {"bearing": BEARING, "fs_hz": 12_000, "rpm": 1797, **params}
    return client.post(
        "/v1/records",
        params={k: v for k, v in query.items() if v is not None},
        content=_samples(),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )


def _cursor(measured_at: str) -> str:
    raw = json.dumps([measured_at, str(uuid.uuid4())]).encode()
    return base64.urlsafe_b64encode(raw).decode().rstrip("=")


@pytest.fixture
def point_id(client, auth) -> str:  # type: ignore[no-untyped-def]
    asset = client.post("/v1/assets", headers=auth, json={"name": "fan"}).json()
    point = client.post(
        f"/v1/assets/{asset['id']}/points",
        headers=auth,
        json={"name": "DE", "bearing": BEARING, "direction": "radial"},
    )
    assert point.status_code == 201, point.text
    return str(point.json()["id"])


@pytest.mark.parametrize("when", OUT_OF_RANGE)
def test_rejects_measured_at_outside_utc_in_every_form(client, auth, when: str) -> None:
    _range_problem(_post(client, auth, measured_at=when))
    form = client.post(
        "/v1/records",
        files={"file": ("r.npy", _npy(), "application/x-npy")},
        data={"bearing": BEARING, "rpm": "1797", "fs_hz": "12000", "measured_at": when},
        headers=auth,
    )
    _range_problem(form)
    body = client.post(
        "/v1/records",
        json={
            "samples": [0.0] * 12_000,
            "fs_hz": 12_000,
            "rpm": 1797,
            "bearing": BEARING,
            "measured_at": when,
        },
        headers=auth,
    )
    _range_problem(body)
    simulation = client.post(
        "/v1/simulations",
        json={
            "bearing": BEARING,
            "rpm": 1797,
            "load_n": 500,
            "defect": "none",
            "duration_s": 0.1,
            "store": True,
            "measured_at": when,
        },
        headers=auth,
    )
    _range_problem(simulation)
    # the connection is still good: a 422 does not close it as a 500 did
    assert client.get("/v1/records", headers=auth).status_code == 200


def _npy() -> bytes:
    import io

    buffer = io.BytesIO()
    np.save(buffer, np.zeros(12_000))
    return buffer.getvalue()


@pytest.mark.parametrize("when", OUT_OF_RANGE)
@pytest.mark.parametrize("bound", ["since", "until"])
def test_rejects_since_and_until_outside_utc_on_every_listing(
    client, auth, point_id: str, when: str, bound: str
) -> None:
    for path in ("/v1/records", "/v1/diagnoses", f"/v1/points/{point_id}/trend", "/v1/alarms"):
        _range_problem(client.get(path, params={bound: when}, headers=auth))


@pytest.mark.parametrize("when", OUT_OF_RANGE)
def test_rejects_a_cursor_holding_a_date_outside_utc(
    client, auth, point_id: str, when: str
) -> None:
    for path in ("/v1/records", "/v1/diagnoses", f"/v1/points/{point_id}/trend"):
        _range_problem(client.get(path, params={"cursor": _cursor(when)}, headers=auth))


def test_the_ends_of_the_accepted_range_are_stored_and_queried(
    client, app, auth, point_id: str
) -> None:
    earliest = _post(
        client, auth, measured_at="0001-01-01T10:00:00+10:00", point_id=point_id, bearing=None
    )
    assert earliest.status_code == 201, earliest.text
    record = earliest.json()
    assert record["measured_at"].startswith("0001-01-01T00:00:00")
    add_diagnosis_row(app, record["id"], "healthy")
    for path in ("/v1/records", "/v1/diagnoses", f"/v1/points/{point_id}/trend"):
        hits = client.get(
            path,
            params={"since": "0001-01-01T00:00:00Z", "until": "9999-12-31T23:59:59.999999Z"},
            headers=auth,
        )
        assert hits.status_code == 200, hits.text
        assert len(hits.json()["items"]) == 1, (path, hits.text)
        after = client.get(
            path, params={"cursor": _cursor("0001-01-01T00:00:00+00:00"), "limit": 1}, headers=auth
        )
        assert after.status_code == 200, after.text

"""Reading and listing records with their latest diagnosis; a CWRU record end to end."""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np
import pytest

from tests.service.conftest import add_diagnosis_row, bearer
from tests.service.records.records_support import (
    _point,
    _post_raw,
    _problem,
    _samples,
    _signal,
)


def test_gets_a_record(client, auth) -> None:
    created = _post_raw(client, auth, _signal()).json()
    got = client.get(f"/v1/records/{created['id']}", headers=auth)
    assert got.status_code == 200 and got.json() == created


def test_unknown_record_is_404(client, auth) -> None:
    missing = "00000000-0000-4000-8000-000000000000"
    _problem(client.get(f"/v1/records/{missing}", headers=auth), 404, missing)
    assert client.get(f"/v1/records/{missing}/samples", headers=auth).status_code == 404


def _at(hour: int) -> str:
    return datetime(2026, 12, 1, hour, tzinfo=UTC).isoformat()


def test_lists_records_filtered_by_point_asset_and_time(client, auth) -> None:
    point = _point(client, auth)
    at_point = [
        _post_raw(
            client, auth, _signal(), bearing=None, point_id=point["id"], measured_at=_at(h)
        ).json()["id"]
        for h in (1, 2, 3)
    ]
    _post_raw(client, auth, _signal(), measured_at=_at(4))

    def ids(**params) -> list[str]:  # type: ignore[no-untyped-def]
        response = client.get("/v1/records", headers=auth, params=params)
        assert response.status_code == 200, response.text
        return [r["id"] for r in response.json()["items"]]

    assert ids(point_id=point["id"]) == at_point[::-1]
    assert ids(asset_id=point["asset_id"]) == at_point[::-1]
    assert ids(since=_at(2), until=_at(3), point_id=point["id"]) == [at_point[1]]
    assert len(ids()) == 4


def test_pagination_is_stable_under_inserts(client, auth) -> None:
    first_ids = [
        _post_raw(client, auth, _signal(), measured_at=_at(h)).json()["id"] for h in range(1, 8)
    ]
    expected = first_ids[::-1]
    seen: list[str] = []
    cursor = None
    page_no = 0
    while True:
        params = {"limit": 3, **({"cursor": cursor} if cursor else {})}
        page = client.get("/v1/records", headers=auth, params=params).json()
        seen += [r["id"] for r in page["items"]]
        # records arriving meanwhile, newer and older than the page, change nothing
        _post_raw(client, auth, _signal(), measured_at=_at(20 + page_no))
        page_no += 1
        cursor = page["next_cursor"]
        if cursor is None:
            break
    older = [r for r in seen if r not in expected]
    assert [r for r in seen if r in expected] == expected
    assert older == [] and len(seen) == len(set(seen))


def test_rejects_a_forged_cursor(client, auth) -> None:
    _problem(client.get("/v1/records?cursor=bm9wZQ", headers=auth), 422, "cursor")


def test_lists_records_by_latest_verdict(client, app, auth) -> None:
    a = _post_raw(client, auth, _signal(), measured_at=_at(1)).json()
    b = _post_raw(client, auth, _signal(), measured_at=_at(2)).json()
    # a was outer, then re-diagnosed healthy; b is outer
    add_diagnosis_row(app, a["id"], "outer", datetime(2026, 12, 2, 0, 1, tzinfo=UTC))
    add_diagnosis_row(app, a["id"], "healthy", datetime(2026, 12, 2, 0, 2, tzinfo=UTC))
    add_diagnosis_row(app, b["id"], "outer", datetime(2026, 12, 2, 0, 3, tzinfo=UTC))

    def ids(verdict: str) -> list[str]:
        response = client.get("/v1/records", headers=auth, params={"verdict": verdict})
        assert response.status_code == 200, response.text
        return [r["id"] for r in response.json()["items"]]

    assert ids("outer") == [b["id"]]
    assert ids("healthy") == [a["id"]]
    assert ids("inner") == []
    got = client.get(f"/v1/records/{a['id']}", headers=auth).json()
    assert got["diagnosis_status"] == "done" and got["diagnosis"]["verdict"] == "healthy"
    _problem(client.get("/v1/records?verdict=broken", headers=auth), 422, "verdict")


def test_failed_diagnosis_leaves_the_record_stored(
    client, app, settings, auth, monkeypatch
) -> None:
    import service.diagnoses.service as diagnoses

    def broken(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise RuntimeError("engine down")

    monkeypatch.setattr(diagnoses, "run_diagnosis", broken)
    # diagnose on ingest; the first failure goes back to the queue, the last is final
    app.state.settings = settings.model_copy(update={"diagnosis_attempts": 2})
    response = _post_raw(client, auth, _signal())
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["diagnosis_status"] == "pending" and record["diagnosis"] is None
    got = client.get(f"/v1/records/{record['id']}", headers=auth).json()
    assert got["diagnosis_status"] == "pending"
    np.testing.assert_array_equal(_samples(client, auth, record["id"]), _signal().astype(float))
    app.state.settings = settings.model_copy(update={"diagnosis_attempts": 1})
    last = _post_raw(client, auth, _signal(seed=1)).json()
    assert last["diagnosis_status"] == "failed" and last["diagnosis"] is None
    got = client.get(f"/v1/records/{last['id']}", headers=auth).json()
    assert got["diagnosis_status"] == "failed"


@pytest.mark.slow
def test_cwru_record_posted_end_to_end_gets_its_label(client, app, settings, cwru_dir) -> None:
    import csv

    app.state.settings = settings  # diagnose on ingest, as in production
    with (cwru_dir / "manifest.csv").open() as f:
        rows = list(csv.DictReader(f))
    row = next(r for r in rows if r["file"] == "12k_DE_IR007_0_105.npz")
    key = bearer(_write_key(app))
    response = client.post(
        "/v1/records",
        params={"bearing": row["bearing_model"], "rpm": row["rpm"]},
        content=(cwru_dir / row["file"]).read_bytes(),
        headers={**key, "Content-Type": "application/x-npz"},
    )
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["fs_hz"] == float(row["fs"]) and record["n_samples"] == int(row["n_samples"])
    assert record["diagnosis_status"] == "done", record
    assert record["diagnosis"]["verdict"] == row["label"] == "inner"
    again = client.get(f"/v1/records/{record['id']}", headers=key).json()
    assert again["diagnosis"]["verdict"] == "inner"


def _write_key(app) -> str:  # type: ignore[no-untyped-def]
    from tests.service.conftest import make_key

    return make_key(app, org="cwru")

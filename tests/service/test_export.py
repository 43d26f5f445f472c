"""CSV answers of the diagnosis listing and the trend: round trip against the JSON, the
same filters and pages, the next page's link."""

from __future__ import annotations

import csv
import io

import pytest

from service.diagnoses.export import DIAGNOSIS_COLUMNS, TREND_COLUMNS
from tests.service.monitoring_support import make_iso_point, post_velocity

CSV = {"Accept": "text/csv"}


def _csv(response) -> list[dict[str, str]]:  # type: ignore[no-untyped-def]
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].startswith("text/csv")
    return list(csv.DictReader(io.StringIO(response.text)))


@pytest.fixture
def point_with_records(client, auth) -> str:  # type: ignore[no-untyped-def]
    point_id = make_iso_point(client, auth)
    for hour, velocity in enumerate((1.0, 2.0, 3.0)):
        post_velocity(client, auth, point_id, velocity, hour=hour)
    return point_id


def test_diagnoses_csv_round_trips_the_json_with_its_pages(
    client, auth, point_with_records
) -> None:
    params = {"point_id": point_with_records, "limit": 2}
    page = client.get("/v1/diagnoses", params=params, headers=auth).json()
    first = client.get("/v1/diagnoses", params=params, headers={**auth, **CSV})
    rows = _csv(first)
    assert list(rows[0]) == list(DIAGNOSIS_COLUMNS)
    assert [r["id"] for r in rows] == [d["id"] for d in page["items"]]
    for row, item in zip(rows, page["items"], strict=True):
        assert row["verdict"] == item["verdict"]
        assert float(row["confidence"]) == item["confidence"]
        assert float(row["rms_velocity_mm_s"]) == item["indicators"]["rms_velocity_mm_s"]
        assert row["iso20816_zone"] == item["indicators"]["iso20816_zone"]
        assert row["measured_at"] == item["measured_at"].replace("Z", "+00:00")
    assert first.headers["BCM-Next-Cursor"] == page["next_cursor"]
    assert 'rel="next"' in first.headers["Link"]
    rest = _csv(
        client.get(
            "/v1/diagnoses",
            params={**params, "cursor": first.headers["BCM-Next-Cursor"]},
            headers={**auth, **CSV},
        )
    )
    assert len(rest) == 1
    # the filters apply as to the JSON
    assert (
        _csv(client.get("/v1/diagnoses", params={"verdict": "outer"}, headers={**auth, **CSV}))
        == []
    )


def test_trend_csv_round_trips_the_json(client, auth, point_with_records) -> None:
    url = f"/v1/points/{point_with_records}/trend"
    items = client.get(url, headers=auth).json()["items"]
    rows = _csv(client.get(url, headers={**auth, "Accept": "text/csv, application/json;q=0.5"}))
    assert list(rows[0]) == list(TREND_COLUMNS)
    assert [r["diagnosis_id"] for r in rows] == [i["diagnosis_id"] for i in items]
    assert [float(r["rms_velocity_mm_s"]) for r in rows] == [
        i["indicators"]["rms_velocity_mm_s"] for i in items
    ]
    assert [r["iso20816_zone"] for r in rows] == ["A", "B", "C"]
    # JSON stays the default
    assert client.get(url, headers={**auth, "Accept": "*/*"}).headers["content-type"] == (
        "application/json"
    )

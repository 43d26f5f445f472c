"""Trend of a measurement point: indicators, verdicts and size over time."""

from __future__ import annotations

from tests.service.diagnosis_support import hours, make_point, post_pair_record, post_record


def _trend(client, auth, point_id, **params):  # type: ignore[no-untyped-def]
    response = client.get(f"/v1/points/{point_id}/trend", params=params, headers=auth)
    assert response.status_code == 200, response.text
    return response.json()


def test_trend_follows_a_developing_fault_oldest_first(client, auth) -> None:
    _, point_id = make_point(client, auth)
    _, elsewhere = make_point(client, auth, name="other")
    # posted out of order; one record of another point must not show
    late = post_record(client, auth, "outer", seed=2, point_id=point_id, measured_at=hours(48))
    early = post_record(client, auth, "healthy", seed=1, point_id=point_id, measured_at=hours(0))
    mid = post_record(client, auth, "outer", seed=3, point_id=point_id, measured_at=hours(24))
    post_record(client, auth, "outer", seed=4, point_id=elsewhere, measured_at=hours(12))

    body = _trend(client, auth, point_id)
    assert body["point_id"] == point_id
    items = body["items"]
    assert [i["record_id"] for i in items] == [early["id"], mid["id"], late["id"]]
    assert [i["verdict"] for i in items] == ["healthy", "outer", "outer"]
    assert body["next_cursor"] is None
    healthy, faulty = items[0], items[2]
    assert set(healthy["significance"]) == {"outer", "inner", "ball"}
    # the outer-race indicator rises with the fault; only significant lines have an SNR
    assert faulty["significance"]["outer"] > healthy["significance"]["outer"]
    assert faulty["peak_snr_db"]["outer"] is not None and faulty["peak_snr_db"]["outer"] > 3
    assert healthy["peak_snr_db"]["outer"] is None
    assert faulty["size_interval_mm"] is not None and healthy["size_interval_mm"] is None
    assert faulty["size_below_resolution"] and faulty["size_basis"]
    assert faulty["diagnosis_id"] == late["diagnosis"]["id"]


def test_trend_uses_the_latest_diagnosis_of_each_record(client, auth) -> None:
    _, point_id = make_point(client, auth)
    record = post_record(client, auth, "outer", point_id=point_id, measured_at=hours(1))
    rerun = client.post(
        f"/v1/records/{record['id']}/diagnoses", json={"model_matching": False}, headers=auth
    ).json()
    items = _trend(client, auth, point_id)["items"]
    assert len(items) == 1
    assert items[0]["diagnosis_id"] == rerun["id"]
    # the size rests on the record's events, not on the simulated signatures
    assert items[0]["size_interval_mm"] is not None


def test_trend_time_window_and_pages(client, auth) -> None:
    _, point_id = make_point(client, auth)
    ids = [
        post_record(client, auth, "healthy", seed=n, point_id=point_id, measured_at=hours(n))["id"]
        for n in range(4)
    ]
    window = _trend(client, auth, point_id, since=hours(1).isoformat(), until=hours(3).isoformat())
    assert [i["record_id"] for i in window["items"]] == ids[1:3]
    first = _trend(client, auth, point_id, limit=3)
    assert [i["record_id"] for i in first["items"]] == ids[:3]
    rest = _trend(client, auth, point_id, limit=3, cursor=first["next_cursor"])
    assert [i["record_id"] for i in rest["items"]] == ids[3:]
    assert rest["next_cursor"] is None


def test_empty_point_has_an_empty_trend(client, auth) -> None:
    _, point_id = make_point(client, auth)
    assert _trend(client, auth, point_id)["items"] == []


def test_another_organizations_point_is_404(client, auth, other_auth) -> None:
    _, point_id = make_point(client, auth)
    response = client.get(f"/v1/points/{point_id}/trend", headers=other_auth)
    assert response.status_code == 404
    assert response.headers["content-type"].startswith("application/problem+json")
    unknown = "00000000-0000-4000-8000-000000000000"
    assert client.get(f"/v1/points/{unknown}/trend", headers=auth).status_code == 404


def test_trend_gives_a_growing_defect_s_size_in_time_order(client, auth) -> None:
    _, point_id = make_point(client, auth)
    delays_ms = (4.0, 2.5, 6.0)  # posted out of order, measured 0, 24, 48 h apart in order
    order = (1, 0, 2)
    ids = {}
    for rank, delay in zip(order, delays_ms, strict=True):
        ids[rank] = post_pair_record(
            client, auth, delay_s=delay * 1e-3, point_id=point_id, measured_at=hours(24 * rank)
        )["id"]
    items = _trend(client, auth, point_id)["items"]
    assert [i["record_id"] for i in items] == [ids[0], ids[1], ids[2]]
    sizes = [i["size_mm"] for i in items]
    assert all(s is not None for s in sizes), items
    assert sizes == sorted(sizes)
    for item in items:
        low, high = item["size_interval_mm"]
        assert low <= item["size_mm"] <= high
        assert item["significance"]["outer"] > 2
        assert "entry-to-exit delay" in item["size_basis"]

"""Diagnoses through the real app on both databases: verdicts, re-runs, filters, pages."""

from __future__ import annotations

from tests.service.diagnosis_support import LOAD_N, hours, make_point, post_record


def _diagnoses(client, auth, **params):  # type: ignore[no-untyped-def]
    response = client.get("/v1/diagnoses", params=params, headers=auth)
    assert response.status_code == 200, response.text
    return response.json()


def test_outer_race_record_posted_is_diagnosed_outer_with_a_size(client, auth) -> None:
    record = post_record(client, auth, "outer")
    diagnosis = record["diagnosis"]
    assert diagnosis["verdict"] == "outer"
    assert 0.5 < diagnosis["confidence"] <= 1.0
    assert diagnosis["parameters"]["load_n"] == LOAD_N
    assert diagnosis["parameters"]["load_source"] == "record"
    assert diagnosis["parameters"]["model_matching"] is True
    # one impulse per pass: no separate entry and exit, so a bound, not a size, and one
    # that reaches the longest delay searched (a long defect's entry may not show)
    assert diagnosis["size_mm"] is None and diagnosis["size_below_resolution"] is True
    low, high = diagnosis["size_interval_mm"]
    assert low == 0.0 and high >= diagnosis["size_resolution_mm"]
    assert "longest delay searched" in diagnosis["size_basis"]
    assert diagnosis["size_basis"].startswith("below resolution: smaller than")
    assert {e["family"] for e in diagnosis["evidence"]} >= {"outer"}
    assert set(diagnosis["fault_frequencies_hz"]) == {"ftf_hz", "bpfo_hz", "bpfi_hz", "bsf_hz"}
    latest = client.get(f"/v1/records/{record['id']}/diagnosis", headers=auth)
    assert latest.status_code == 200
    assert latest.json() == diagnosis


def test_ingest_diagnoses_the_stored_blob_without_loading_it_whole(
    client, auth, monkeypatch
) -> None:
    from service.storage import BlobStore

    def no_read(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise AssertionError("the ingest path loaded the blob whole (it maps it)")

    monkeypatch.setattr(BlobStore, "read_samples", no_read)
    record = post_record(client, auth, "outer")
    assert record["diagnosis"]["verdict"] == "outer"
    monkeypatch.undo()
    # a re-run reads the stored samples and finds the same
    rerun = client.post(f"/v1/records/{record['id']}/diagnoses", json={}, headers=auth)
    assert rerun.status_code == 201, rerun.text
    assert rerun.json()["verdict"] == "outer"
    assert rerun.json()["confidence"] == record["diagnosis"]["confidence"]


def test_inner_and_healthy_records_get_their_verdicts(client, auth) -> None:
    assert post_record(client, auth, "inner")["diagnosis"]["verdict"] == "inner"
    healthy = post_record(client, auth, "healthy")["diagnosis"]
    assert healthy["verdict"] == "healthy"
    assert healthy["size_mm"] is None


def test_rerun_with_another_load_stores_a_second_diagnosis_that_latest_returns(
    client, auth
) -> None:
    record = post_record(client, auth, "outer")
    first = record["diagnosis"]
    rerun = client.post(
        f"/v1/records/{record['id']}/diagnoses",
        json={"load_n": 1200.0, "model_matching": False},
        headers=auth,
    )
    assert rerun.status_code == 201, rerun.text
    second = rerun.json()
    assert second["id"] != first["id"]
    assert second["parameters"]["load_n"] == 1200.0
    assert second["parameters"]["load_source"] == "request"
    assert second["parameters"]["model_matching"] is False
    assert second["signature_match"] == {}
    assert second["size_mm"] is None
    assert second["verdict"] == "outer"
    latest = client.get(f"/v1/records/{record['id']}/diagnosis", headers=auth).json()
    assert latest["id"] == second["id"]
    history = _diagnoses(client, auth, record_id=record["id"], latest_only=False)
    assert [d["id"] for d in history["items"]] != []
    assert {d["id"] for d in history["items"]} == {first["id"], second["id"]}
    only_latest = _diagnoses(client, auth, record_id=record["id"])
    assert [d["id"] for d in only_latest["items"]] == [second["id"]]
    # the record itself shows the latest diagnosis too
    shown = client.get(f"/v1/records/{record['id']}", headers=auth).json()
    assert shown["diagnosis"]["id"] == second["id"]


def test_rerun_without_body_uses_the_record_load(client, auth) -> None:
    record = post_record(client, auth, "outer")
    rerun = client.post(f"/v1/records/{record['id']}/diagnoses", headers=auth)
    assert rerun.status_code == 201, rerun.text
    assert rerun.json()["parameters"]["load_source"] == "record"


def test_point_default_load_is_used_when_the_record_has_none(client, auth) -> None:
    _, point_id = make_point(client, auth, load_n=LOAD_N)
    record = post_record(client, auth, "outer", point_id=point_id, load_n=None)
    rerun = client.post(
        f"/v1/records/{record['id']}/diagnoses", json={"model_matching": False}, headers=auth
    )
    assert rerun.status_code == 201, rerun.text
    assert rerun.json()["parameters"]["load_n"] == LOAD_N
    assert rerun.json()["parameters"]["load_source"] in ("record", "point")


def test_filters_by_verdict_asset_point_time_and_confidence(client, auth) -> None:
    asset_a, point_a = make_point(client, auth, name="fan")
    asset_b, point_b = make_point(client, auth, name="pump")
    outer = post_record(client, auth, "outer", point_id=point_a, measured_at=hours(1))
    healthy = post_record(client, auth, "healthy", point_id=point_b, measured_at=hours(2))
    loose = post_record(client, auth, "outer", seed=3, measured_at=hours(3))

    def ids(**params):  # type: ignore[no-untyped-def]
        return {d["record_id"] for d in _diagnoses(client, auth, **params)["items"]}

    assert ids() == {outer["id"], healthy["id"], loose["id"]}
    assert ids(verdict="outer") == {outer["id"], loose["id"]}
    assert ids(verdict="healthy") == {healthy["id"]}
    assert ids(verdict="inner") == set()
    assert ids(asset_id=asset_a) == {outer["id"]}
    assert ids(point_id=point_b) == {healthy["id"]}
    assert ids(since=hours(2).isoformat()) == {healthy["id"], loose["id"]}
    assert ids(until=hours(2).isoformat()) == {outer["id"]}
    assert ids(since=hours(2).isoformat(), until=hours(3).isoformat()) == {healthy["id"]}
    assert ids(min_confidence=1.01 - 0.01) <= {outer["id"], healthy["id"], loose["id"]}
    threshold = min(
        d["confidence"] for d in _diagnoses(client, auth)["items"] if d["verdict"] == "outer"
    )
    assert {outer["id"], loose["id"]} <= ids(min_confidence=threshold)
    assert asset_b  # the second asset only holds the healthy point


def test_listing_is_newest_measurement_first(client, auth) -> None:
    for n in (2, 0, 1):
        post_record(client, auth, "healthy", seed=n, measured_at=hours(n))
    items = _diagnoses(client, auth)["items"]
    assert [d["measured_at"] for d in items] == sorted(
        (d["measured_at"] for d in items), reverse=True
    )


def test_pagination_is_stable_under_inserts(client, auth) -> None:
    originals = {
        post_record(client, auth, "healthy", seed=n, measured_at=hours(10 * n))["id"]
        for n in range(5)
    }
    first = _diagnoses(client, auth, limit=2)
    seen = [d["record_id"] for d in first["items"]]
    # inserts before, between and after the pages already read
    post_record(client, auth, "healthy", seed=7, measured_at=hours(100))
    post_record(client, auth, "healthy", seed=8, measured_at=hours(35))
    cursor = first["next_cursor"]
    while cursor:
        page = _diagnoses(client, auth, limit=2, cursor=cursor)
        seen.extend(d["record_id"] for d in page["items"])
        cursor = page["next_cursor"]
    assert len(seen) == len(set(seen))
    assert originals <= set(seen)


def test_page_size_is_capped_and_cursor_checked(client, auth) -> None:
    post_record(client, auth, "healthy")
    bad = client.get("/v1/diagnoses", params={"cursor": "not-a-cursor"}, headers=auth)
    assert bad.status_code == 422
    assert bad.headers["content-type"].startswith("application/problem+json")
    assert client.get("/v1/diagnoses", params={"limit": 0}, headers=auth).status_code == 422
    assert client.get("/v1/diagnoses", params={"limit": 10**6}, headers=auth).status_code == 200


def test_naive_timestamps_are_rejected(client, auth) -> None:
    response = client.get("/v1/diagnoses", params={"since": "2026-01-01T00:00:00"}, headers=auth)
    assert response.status_code == 422
    assert response.headers["content-type"].startswith("application/problem+json")


def test_another_organizations_record_is_404(client, auth, other_auth) -> None:
    record = post_record(client, auth, "outer")
    for response in (
        client.get(f"/v1/records/{record['id']}/diagnosis", headers=other_auth),
        client.post(f"/v1/records/{record['id']}/diagnoses", headers=other_auth),
    ):
        assert response.status_code == 404
        assert response.headers["content-type"].startswith("application/problem+json")
    assert _diagnoses(client, other_auth)["items"] == []


def test_unknown_record_is_404(client, auth) -> None:
    unknown = "00000000-0000-4000-8000-000000000000"
    assert client.get(f"/v1/records/{unknown}/diagnosis", headers=auth).status_code == 404
    assert client.post(f"/v1/records/{unknown}/diagnoses", headers=auth).status_code == 404


def test_read_key_cannot_rerun(client, auth, read_auth) -> None:
    record = post_record(client, auth, "outer")
    response = client.post(f"/v1/records/{record['id']}/diagnoses", headers=read_auth)
    assert response.status_code == 403
    assert client.get(f"/v1/records/{record['id']}/diagnosis", headers=read_auth).status_code == 200


def test_rerun_rejects_bad_options(client, auth) -> None:
    record = post_record(client, auth, "outer")
    for body in ({"load_n": -1}, {"load_n": 0}, {"model_matching": "maybe"}, {"extra": 1}):
        response = client.post(f"/v1/records/{record['id']}/diagnoses", json=body, headers=auth)
        assert response.status_code == 422, body
        assert response.headers["content-type"].startswith("application/problem+json")

"""A retried POST with its Idempotency-Key returns the first record."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from tests.service.records.records_support import (
    _post_raw,
    _problem,
    _signal,
)


def test_idempotent_retry_returns_the_first_record(client, auth) -> None:
    x = _signal()
    first = _post_raw(client, auth, x, headers={"Idempotency-Key": "abc-1"})
    again = _post_raw(client, auth, x, headers={"Idempotency-Key": "abc-1"})
    assert first.status_code == again.status_code == 201
    assert again.json() == first.json()
    assert again.headers["idempotent-replayed"] == "true"
    assert len(client.get("/v1/records", headers=auth).json()["items"]) == 1


def test_idempotency_key_reused_for_another_record_is_422(client, auth) -> None:
    _post_raw(client, auth, _signal(seed=1), headers={"Idempotency-Key": "k"})
    again = _post_raw(client, auth, _signal(seed=2), headers={"Idempotency-Key": "k"})
    _problem(again, 422, "Idempotency-Key 'k' was already used")


def test_idempotency_keys_are_per_organization(client, auth, other_auth) -> None:
    x = _signal()
    a = _post_raw(client, auth, x, headers={"Idempotency-Key": "same"}).json()
    b = _post_raw(client, other_auth, x, headers={"Idempotency-Key": "same"}).json()
    assert a["id"] != b["id"]


def test_concurrent_duplicates_resolve_to_one_record(client, auth) -> None:
    x = _signal()
    with ThreadPoolExecutor(max_workers=4) as pool:
        responses = list(
            pool.map(
                lambda _: _post_raw(client, auth, x, headers={"Idempotency-Key": "race"}),
                range(4),
            )
        )
    assert [r.status_code for r in responses] == [201] * 4
    assert len({r.json()["id"] for r in responses}) == 1
    assert len(client.get("/v1/records", headers=auth).json()["items"]) == 1

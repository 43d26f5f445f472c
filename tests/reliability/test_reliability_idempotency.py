"""Concurrency: 50 simultaneous POSTs with one Idempotency-Key store exactly one record."""

from __future__ import annotations

import threading
import uuid
from collections import Counter
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from bcm_live import LiveServer, has_route, record_samples, upload_record
from sqlalchemy import create_engine, text

N_CONCURRENT = 50


def _count_records(url: str, idempotency_key: str) -> int:
    engine = create_engine(url)
    try:
        with engine.connect() as connection:
            return int(
                connection.execute(
                    text("SELECT count(*) FROM records WHERE idempotency_key = :key"),
                    {"key": idempotency_key},
                ).scalar_one()
            )
    finally:
        engine.dispose()


def test_concurrent_posts_with_one_idempotency_key_store_one_record(
    live_server: LiveServer, write_key: str
) -> None:
    if not has_route(live_server, "/v1/records"):
        pytest.skip("POST /v1/records is not in this build yet")
    idempotency_key = f"retry-{uuid.uuid4()}"
    samples = record_samples(7)
    with httpx.Client(base_url=live_server.url) as client:  # warm: the first diagnosis
        assert upload_record(client, write_key, record_samples(8)).status_code == 201
    barrier = threading.Barrier(N_CONCURRENT)

    def post(_: int) -> httpx.Response:
        with httpx.Client(base_url=live_server.url) as client:
            barrier.wait(timeout=60)
            return upload_record(
                client, write_key, samples, idempotency_key=idempotency_key, timeout_s=300.0
            )

    with ThreadPoolExecutor(max_workers=N_CONCURRENT) as pool:
        responses = list(pool.map(post, range(N_CONCURRENT)))
    statuses = Counter(r.status_code for r in responses)
    ids = {r.json()["id"] for r in responses if r.status_code in (200, 201)}
    stored = _count_records(live_server.database_url, idempotency_key)
    print(f"\nidempotency: {N_CONCURRENT} concurrent POSTs -> {dict(statuses)}, {stored} stored")
    assert all(code < 500 for code in statuses), [r.text for r in responses if r.status_code >= 500]
    # a concurrent duplicate may be told to retry (409); none may create a second record
    assert set(statuses) <= {200, 201, 409}, statuses
    assert statuses[201] >= 1
    assert len(ids) == 1
    assert stored == 1

    with httpx.Client(base_url=live_server.url) as client:
        retry = upload_record(client, write_key, samples, idempotency_key=idempotency_key)
    assert retry.status_code in (200, 201)
    assert retry.json()["id"] in ids
    assert _count_records(live_server.database_url, idempotency_key) == 1

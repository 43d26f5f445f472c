"""A burst of concurrent requests, more than the database pool's connections, is served."""

from __future__ import annotations

import asyncio
from collections import Counter

import httpx
import pytest
from bcm_live import LiveServer

# Well above the 40 request threads and the 64 connections of the PostgreSQL pool.
CONCURRENCY = 300


async def _burst(url: str, key: str, total: int) -> Counter[str]:
    outcomes: Counter[str] = Counter()
    limits = httpx.Limits(max_connections=CONCURRENCY, max_keepalive_connections=CONCURRENCY)
    async with httpx.AsyncClient(
        base_url=url, headers={"Authorization": f"Bearer {key}"}, limits=limits, timeout=120
    ) as client:

        async def one() -> None:
            try:
                try:
                    answer = await client.get("/v1/bearings")
                except httpx.RemoteProtocolError:
                    # A kept-alive connection the server closed as the request went out
                    # (its idle timeout racing the reuse; once in 600 on a loaded CI
                    # machine): no response was given, and an idempotent GET is sent
                    # again, as RFC 9112 9.3.1 allows. Failures of the request itself
                    # (500s, timeouts, resets mid-response) still count.
                    answer = await client.get("/v1/bearings")
            except httpx.HTTPError as exc:
                outcomes[type(exc).__name__] += 1
            else:
                outcomes[str(answer.status_code)] += 1

        await asyncio.gather(*(one() for _ in range(total)))
    return outcomes


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_burst_beyond_the_pool_size_is_served_without_error(
    live_server: LiveServer, read_key: str
) -> None:
    outcomes = asyncio.run(_burst(live_server.url, read_key, total=2 * CONCURRENCY))
    assert outcomes == Counter({"200": 2 * CONCURRENCY})

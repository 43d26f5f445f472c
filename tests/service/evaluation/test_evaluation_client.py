"""The HTTP client's retries, backoff and idempotency keys, against a scripted transport."""

from __future__ import annotations

import httpx
import pytest

from service.evaluation.client import ServerError, _Api, idempotency_key


def _api(handler) -> _Api:  # type: ignore[no-untyped-def]
    client = httpx.Client(base_url="http://bcm.test", transport=httpx.MockTransport(handler))
    return _Api(client, retries=4, backoff_s=0.001, max_backoff_s=0.004)


def test_retries_connection_errors_and_5xx_with_the_same_key() -> None:
    seen: list[str] = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request.headers["Idempotency-Key"])
        if len(seen) == 1:
            raise httpx.ConnectError("refused", request=request)
        if len(seen) == 2:
            return httpx.Response(503, json={"detail": "restarting"})
        return httpx.Response(201, json={"id": "r1"})

    response = _api(handler).request(
        "POST", "/v1/records", content=b"x", headers={"Idempotency-Key": "k1"}
    )
    assert response.status_code == 201
    assert seen == ["k1", "k1", "k1"]


def test_client_errors_are_not_retried() -> None:
    calls = 0

    def handler(request: httpx.Request) -> httpx.Response:
        nonlocal calls
        calls += 1
        return httpx.Response(422, json={"detail": "rpm must be > 0"})

    assert _api(handler).request("POST", "/v1/records").status_code == 422
    assert calls == 1


def test_gives_up_after_the_retries_naming_the_last_failure() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        return httpx.Response(500, json={"detail": "boom"})

    with pytest.raises(ServerError, match=r"failed after 5 attempts \(HTTP 500: boom\)"):
        _api(handler).request("GET", "/v1/records/x/diagnosis")


def test_idempotency_key_follows_content_and_parameters() -> None:
    params = {"bearing": "6205-2RS JEM SKF", "rpm": 1750.0}
    key = idempotency_key(b"abc", params)
    assert key == idempotency_key(b"abc", dict(reversed(params.items())))
    assert key != idempotency_key(b"abd", params)
    assert key != idempotency_key(b"abc", {**params, "rpm": 1772.0})
    assert len(key) <= 255


def test_an_unreachable_server_fails_the_rest_fast() -> None:
    calls = 0

    def handler(request: httpx.Request) -> httpx.Response:
        nonlocal calls
        calls += 1
        raise httpx.ConnectError("refused", request=request)

    api = _api(handler)
    with pytest.raises(ServerError, match="ConnectError"):
        api.request("GET", "/v1/records")
    assert calls == 5
    with pytest.raises(ServerError, match="unreachable"):
        api.request("GET", "/v1/records")
    assert calls == 5

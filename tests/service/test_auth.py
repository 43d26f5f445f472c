from __future__ import annotations

import re

import pytest

from tests.service.conftest import bearer, make_key

# routes that need no key: liveness and the API documentation
_PUBLIC = {"/health", "/openapi.json", "/docs", "/docs/oauth2-redirect", "/redoc"}


def api_routes(app) -> list[tuple[str, str]]:  # type: ignore[no-untyped-def]
    """(method, path) of every route of the app but the public ones (from its OpenAPI
    schema, so that routes added later are covered without editing the tests)."""
    routes = []
    for path, operations in app.openapi()["paths"].items():
        if path not in _PUBLIC:
            routes.extend((method.upper(), path) for method in operations)
    return sorted(routes)


def _fill(path: str) -> str:
    # any syntactically valid id: authentication comes before any look-up
    return re.sub(r"\{[^}]+\}", "00000000-0000-4000-8000-000000000000", path)


def test_every_route_but_health_requires_a_key(client, app) -> None:
    routes = api_routes(app)
    assert ("GET", "/v1/bearings") in routes
    for method, path in routes:
        response = client.request(method, _fill(path))
        assert response.status_code == 401, (method, path, response.text)
        assert response.headers["content-type"].startswith("application/problem+json")
        assert response.headers["www-authenticate"].startswith("Bearer")


def test_health_needs_no_key(client) -> None:
    assert client.get("/health").status_code == 200


@pytest.mark.parametrize(
    "header",
    [
        "Bearer bcm_000000000000_not-a-real-secret",
        "Bearer garbage",
        "Bearer ",
        "Basic dXNlcjpwYXNz",
        "bcm_000000000000_no-scheme",
    ],
)
def test_rejects_invalid_key_with_401(client, write_key: str, header: str) -> None:
    response = client.get("/v1/bearings", headers={"Authorization": header})
    assert response.status_code == 401
    assert response.headers["www-authenticate"].startswith("Bearer")
    assert response.json()["status"] == 401


def test_rejects_key_with_right_prefix_and_wrong_secret(client, write_key: str) -> None:
    forged = write_key[: write_key.rindex("_") + 1] + "x" * 43
    response = client.get("/v1/bearings", headers=bearer(forged))
    assert response.status_code == 401
    assert "invalid_token" in response.headers["www-authenticate"]


def test_valid_read_key_can_read(client, read_key: str) -> None:
    assert client.get("/v1/bearings", headers=bearer(read_key)).status_code == 200


def test_read_key_writing_gets_403(client, read_key: str) -> None:
    response = client.post(
        "/v1/bearings",
        headers=bearer(read_key),
        json={"name": "X", "n_balls": 8, "ball_diameter_mm": 7.0, "pitch_diameter_mm": 35.0},
    )
    assert response.status_code == 403
    assert response.headers["content-type"].startswith("application/problem+json")
    assert "read-only" in response.json()["detail"]


def test_every_write_route_refuses_a_read_key(client, app, read_key: str) -> None:
    writes = [(m, p) for m, p in api_routes(app) if m in {"POST", "PUT", "PATCH", "DELETE"}]
    assert ("POST", "/v1/bearings") in writes
    for method, path in writes:
        response = client.request(method, _fill(path), headers=bearer(read_key), json={})
        assert response.status_code == 403, (method, path, response.text)


def test_keys_are_stored_only_as_hashes(app, write_key: str) -> None:
    from sqlalchemy import select

    from service.db import session_scope
    from service.orm.organizations import ApiKey

    with session_scope(app.state.engine) as session:
        rows = list(session.scalars(select(ApiKey)))
    assert rows
    for row in rows:
        assert write_key not in (row.prefix, row.key_sha256)
        assert write_key.startswith(row.prefix + "_")
        assert re.fullmatch("[0-9a-f]{64}", row.key_sha256)


def test_bootstrap_creates_one_default_write_key_on_empty_database(client, app) -> None:
    from service.auth.service import bootstrap

    created = bootstrap(app.state.engine)
    assert created is not None and created.role == "write"
    assert created.organization_name == "default"
    assert client.get("/v1/bearings", headers=bearer(created.token)).status_code == 200
    # a second start on a non-empty database prints nothing
    assert bootstrap(app.state.engine) is None


def test_bootstrap_does_nothing_when_an_organization_exists(app) -> None:
    from service.auth.service import bootstrap

    make_key(app, org="acme")
    assert bootstrap(app.state.engine) is None


def test_keys_create_command_prints_a_working_key(
    client, settings, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from service import cli
    from service.config import get_settings

    monkeypatch.setenv("BCM_DATABASE_URL", settings.database_url)
    get_settings.cache_clear()
    try:
        assert cli.main(["keys", "create", "--org", "initech", "--role", "read"]) == 0
    finally:
        get_settings.cache_clear()
    out = capsys.readouterr().out
    token = re.search(r"(bcm_[0-9a-f]{12}_\S+)", out)
    assert token is not None, out
    assert "role: read" in out
    assert client.get("/v1/bearings", headers=bearer(token.group(1))).status_code == 200


def test_openapi_declares_bearer_security(client) -> None:
    schema = client.get("/openapi.json").json()
    schemes = schema["components"]["securitySchemes"]
    assert any(s.get("scheme") == "bearer" for s in schemes.values())
    assert schema["paths"]["/v1/bearings"]["get"]["security"]


def test_openapi_documents_errors_as_problem_json(client) -> None:
    schema = client.get("/openapi.json").json()
    assert "Problem" in schema["components"]["schemas"]
    for path, operations in schema["paths"].items():
        if not path.startswith("/v1"):
            continue
        for method, operation in operations.items():
            for status in ("401", "404", "422"):
                content = operation["responses"][status]["content"]
                assert list(content) == ["application/problem+json"], (method, path, status)

"""API keys are listed and revoked (``/v1/keys`` for an organization's admin, and
``bearing-cm keys list|revoke``); a revoked key gets 401 on its very next request, on
every process serving the database (two live servers on one database)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import httpx
import pytest

from tests.service.conftest import bearer, make_key

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reliability"))
from bcm_live import PG_URL_ENV, LiveServer, temporary_database


@pytest.fixture
def admin_auth(app) -> dict[str, str]:  # type: ignore[no-untyped-def]
    return bearer(make_key(app, org="acme", role="admin"))


def _ok(response: httpx.Response, status: int = 200) -> dict:  # type: ignore[type-arg]
    assert response.status_code == status, response.text
    return response.json() if response.content else {}


def test_admin_lists_its_organizations_keys_without_secrets(
    client, admin_auth, write_key, read_key, other_key
) -> None:
    items = _ok(client.get("/v1/keys", headers=admin_auth))["items"]
    assert sorted(k["role"] for k in items) == ["admin", "read", "write"]  # not globex's
    assert {k["prefix"] for k in items} >= {write_key[:16], read_key[:16]}
    assert other_key[:16] not in {k["prefix"] for k in items}
    text = str(items)
    for secret in (write_key, read_key):
        assert secret not in text and secret.rsplit("_", 1)[1] not in text
    assert all(k["revoked_at"] is None for k in items)
    assert set(items[0]) == {"id", "prefix", "name", "role", "created_at", "revoked_at"}


def test_a_revoked_key_gets_401_on_its_next_request(client, admin_auth, write_key) -> None:
    assert client.get("/v1/bearings", headers=bearer(write_key)).status_code == 200
    items = _ok(client.get("/v1/keys", headers=admin_auth))["items"]
    key_id = next(k["id"] for k in items if write_key.startswith(k["prefix"] + "_"))
    assert client.delete(f"/v1/keys/{key_id}", headers=admin_auth).status_code == 204
    refused = client.get("/v1/bearings", headers=bearer(write_key))
    assert refused.status_code == 401, refused.text
    assert "revoked" in refused.json()["detail"]
    assert "invalid_token" in refused.headers["www-authenticate"]
    listed = {k["id"]: k for k in _ok(client.get("/v1/keys", headers=admin_auth))["items"]}
    revoked_at = listed[key_id]["revoked_at"]
    assert revoked_at is not None
    # again: a no-op that keeps the first time
    assert client.delete(f"/v1/keys/{key_id}", headers=admin_auth).status_code == 204
    again = {k["id"]: k for k in _ok(client.get("/v1/keys", headers=admin_auth))["items"]}
    assert again[key_id]["revoked_at"] == revoked_at


def test_admin_creates_keys_that_work_and_can_write_itself(client, admin_auth) -> None:
    created = _ok(
        client.post("/v1/keys", json={"role": "read", "name": "dashboard"}, headers=admin_auth),
        201,
    )
    assert created["role"] == "read" and created["name"] == "dashboard"
    assert created["key"].startswith(created["prefix"] + "_")
    assert client.get("/v1/bearings", headers=bearer(created["key"])).status_code == 200
    # an admin key also writes
    asset = client.post("/v1/assets", json={"name": "pump"}, headers=admin_auth)
    assert asset.status_code == 201, asset.text
    refused = client.post("/v1/keys", json={"role": "owner"}, headers=admin_auth)
    assert refused.status_code == 422


def test_only_an_admin_manages_keys_and_only_its_own_organizations(
    client, app, auth, read_auth, admin_auth, other_key
) -> None:
    for headers in (auth, read_auth):
        response = client.get("/v1/keys", headers=headers)
        assert response.status_code == 403, response.text
        assert "admin" in response.json()["detail"]
        assert client.post("/v1/keys", json={}, headers=headers).status_code == 403
    globex_admin = bearer(make_key(app, org="globex", role="admin"))
    globex_keys = _ok(client.get("/v1/keys", headers=globex_admin))["items"]
    globex_write = next(k for k in globex_keys if other_key.startswith(k["prefix"] + "_"))
    # acme's admin cannot revoke globex's key, nor learn that it exists
    missing = client.delete(f"/v1/keys/{globex_write['id']}", headers=admin_auth)
    assert missing.status_code == 404, missing.text
    assert client.get("/v1/bearings", headers=bearer(other_key)).status_code == 200


def _cli(settings, monkeypatch, capsys, *args: str) -> tuple[int, str, str]:  # type: ignore[no-untyped-def]
    from service import cli
    from service.config import get_settings

    monkeypatch.setenv("BCM_DATABASE_URL", settings.database_url)
    get_settings.cache_clear()
    try:
        status = cli.main(list(args))
    finally:
        get_settings.cache_clear()
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_keys_list_and_revoke_commands(
    client, settings, write_key, other_key, monkeypatch, capsys
) -> None:
    status, out, _ = _cli(settings, monkeypatch, capsys, "keys", "list")
    assert status == 0
    assert write_key[:16] in out and other_key[:16] in out
    assert write_key not in out and other_key not in out
    status, out, _ = _cli(settings, monkeypatch, capsys, "keys", "list", "--org", "globex")
    assert status == 0 and other_key[:16] in out and write_key[:16] not in out
    # revoke by prefix; within another organization it is not found
    prefix = write_key[:16]
    status, _, err = _cli(
        settings, monkeypatch, capsys, "keys", "revoke", prefix, "--org", "globex"
    )
    assert status == 1 and "no API key" in err
    assert client.get("/v1/bearings", headers=bearer(write_key)).status_code == 200
    status, out, _ = _cli(settings, monkeypatch, capsys, "keys", "revoke", prefix)
    assert status == 0 and f"revoked {prefix}" in out
    assert client.get("/v1/bearings", headers=bearer(write_key)).status_code == 401
    status, out, _ = _cli(settings, monkeypatch, capsys, "keys", "list", "--org", "acme")
    row = next(line for line in out.splitlines() if prefix in line)
    assert re.search(r"\t\d{4}-\d\d-\d\dT[^\t]+$", row), row  # revoked_at set
    status, _, err = _cli(settings, monkeypatch, capsys, "keys", "list", "--org", "nobody")
    assert status == 1 and "no organization" in err


# --- two live servers on one database --------------------------------------------------


@pytest.fixture(params=["sqlite", "postgresql"])
def live_kind(request: pytest.FixtureRequest) -> str:
    import os

    if request.param == "postgresql" and not os.environ.get(PG_URL_ENV):
        pytest.skip(f"PostgreSQL tests need {PG_URL_ENV}")
    return str(request.param)


@pytest.mark.slow
def test_a_revoked_key_gets_401_at_once_on_every_replica(live_kind: str, tmp_path: Path) -> None:
    env = {"BCM_DIAGNOSIS_WORKERS": "0"}
    with temporary_database(live_kind, tmp_path) as url:
        replicas = [LiveServer(url, tmp_path / "data", env=env) for _ in range(2)]
        try:
            for replica in replicas:
                replica.start()
            a, b = replicas
            admin = a.create_key("acme", role="admin")
            victims = [a.create_key("acme", role="write") for _ in range(2)]
            with httpx.Client(base_url=a.url) as on_a, httpx.Client(base_url=b.url) as on_b:
                for key in victims:
                    for client in (on_a, on_b):  # warm: each replica has served the key
                        assert client.get("/v1/bearings", headers=bearer(key)).status_code == 200
                # revoked through replica a's route: replica b refuses the very next request
                items = on_a.get("/v1/keys", headers=bearer(admin)).json()["items"]
                first = next(k for k in items if victims[0].startswith(k["prefix"] + "_"))
                assert (
                    on_a.delete(f"/v1/keys/{first['id']}", headers=bearer(admin)).status_code == 204
                )
                for client in (on_b, on_a):
                    assert client.get("/v1/bearings", headers=bearer(victims[0])).status_code == 401
                # revoked with the command line, beside both running replicas
                revoked = a.cli("keys", "revoke", victims[1][:16])
                assert revoked.returncode == 0, revoked.stderr
                for client in (on_a, on_b):
                    assert client.get("/v1/bearings", headers=bearer(victims[1])).status_code == 401
                assert on_b.get("/v1/bearings", headers=bearer(admin)).status_code == 200
        finally:
            for replica in replicas:
                replica.kill()

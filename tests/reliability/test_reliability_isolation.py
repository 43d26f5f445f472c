"""Isolation and key handling on a live server.

* every ``{id}`` route of the OpenAPI document, called with another organization's key on
  this organization's objects, answers 404 (and the owner's key gets a 2xx for the same
  call, so the 404 is about ownership, not a bad request);
* listings and id filters show nothing of another organization;
* a read key cannot call any write operation (403);
* no key is stored or logged in clear (database rows, SQLite files, blobs, server log).
"""

from __future__ import annotations

import re
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from bcm_live import BEARING, LiveServer, has_route, record_samples, upload_record
from sqlalchemy import create_engine, inspect, select, table
from sqlalchemy.engine import make_url

WRITE_METHODS = ("post", "put", "patch", "delete")
_PARAM_RE = re.compile(r"\{([^}]+)\}")


def _auth(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


@pytest.fixture(scope="module")
def openapi(live_server: LiveServer) -> dict[str, Any]:
    if not has_route(live_server, "/v1/records"):
        pytest.skip("the /v1 routes are not in this build yet")
    return dict(httpx.get(f"{live_server.url}/openapi.json", timeout=30).json())


@pytest.fixture(scope="module")
def admin_keys(live_server: LiveServer) -> tuple[str, str]:
    """Admin keys of organizations A and B: they also write, and may manage keys, so the
    answers of the key routes are about ownership too."""
    return (
        live_server.create_key("reliability-a", "admin"),
        live_server.create_key("reliability-b", "admin"),
    )


@pytest.fixture(scope="module")
def owned(
    live_server: LiveServer,
    write_key: str,
    admin_keys: tuple[str, str],
    openapi: dict[str, Any],
) -> dict[str, str]:
    """Objects of organization A, one of each kind an ``{id}`` route can name."""
    spare = live_server.create_key("reliability-a", "read")  # the one DELETE revokes
    keys = httpx.get(f"{live_server.url}/v1/keys", headers=_auth(admin_keys[0]), timeout=60)
    assert keys.status_code == 200, keys.text
    key_id = next(k["id"] for k in keys.json()["items"] if spare.startswith(k["prefix"] + "_"))
    with httpx.Client(base_url=live_server.url, headers=_auth(write_key), timeout=300) as c:
        bearing = c.post(
            "/v1/bearings",
            json={
                "name": "isolation 6205",
                "n_balls": 9,
                "ball_diameter_mm": 7.94,
                "pitch_diameter_mm": 39.04,
            },
        )
        assert bearing.status_code == 201, bearing.text
        asset = c.post("/v1/assets", json={"name": "isolation pump"})
        assert asset.status_code == 201, asset.text
        point = c.post(
            f"/v1/assets/{asset.json()['id']}/points",
            json={"name": "DE", "bearing": BEARING, "direction": "radial"},
        )
        assert point.status_code == 201, point.text
        rules = [
            c.post(
                f"/v1/points/{point.json()['id']}/alarm-rules",
                json={"name": name, "metric": "kurtosis", "alert_at": alert_at},
            )
            for name, alert_at in (("always", 0.0), ("never", 1e6))
        ]
        assert all(rule.status_code == 201 for rule in rules), [r.text for r in rules]
        webhook = c.post("/v1/webhooks", json={"url": "http://receiver.invalid:9/"})
        assert webhook.status_code == 201, webhook.text
        record = c.post(
            "/v1/records",
            params={"point_id": point.json()["id"], "fs_hz": 12000, "rpm": 1797},
            content=record_samples(1).tobytes(),
            headers={"Content-Type": "application/octet-stream"},
        )
        assert record.status_code == 201, record.text
        # the record's diagnosis raised the "always" rule: its alarm
        alarms = c.get("/v1/alarms", params={"rule_id": rules[0].json()["id"]}).json()["items"]
        assert len(alarms) == 1, alarms
    return {
        # the routes' rule is the other one: deleting it leaves the alarm to acknowledge
        "rule_id": rules[1].json()["id"],
        "alarm_id": alarms[0]["id"],
        "webhook_id": webhook.json()["id"],
        "bearing_ref": bearing.json()["id"],
        "bearing_id": bearing.json()["id"],
        "asset_id": asset.json()["id"],
        "point_id": point.json()["id"],
        "record_id": record.json()["id"],
        "key_id": key_id,
    }


def _id_operations(openapi: dict[str, Any]) -> Iterator[tuple[str, str]]:
    for path, item in openapi["paths"].items():
        if "{" in path:
            for method in item:
                if method in ("get", *WRITE_METHODS):
                    yield method, path


# request bodies that are valid for the owner, for the {id} operations that take one
_BODIES: dict[tuple[str, str], Any] = {
    ("post", "/v1/assets/{asset_id}/points"): {
        "name": "isolation probe",
        "bearing": BEARING,
        "direction": "axial",
    },
    ("post", "/v1/records/{record_id}/diagnoses"): {"model_matching": False},
    ("post", "/v1/points/{point_id}/alarm-rules"): {
        "name": "isolation probe",
        "metric": "kurtosis",
        "alert_at": 1.0,
    },
}


def _call(
    client: httpx.Client, method: str, path: str, ids: dict[str, str], n: int
) -> httpx.Response:
    missing = [p for p in _PARAM_RE.findall(path) if p not in ids]
    assert not missing, f"the isolation test has no object for {missing} of {path}"
    url = _PARAM_RE.sub(lambda m: ids[m.group(1)], path)
    body = _BODIES.get((method, path))
    if isinstance(body, dict) and "name" in body:
        body = {**body, "name": f"{body['name']} {n}"}
    if method == "get":
        return client.get(url)
    return client.request(method.upper(), url, json=body)


def test_every_id_route_answers_404_to_another_organization(
    live_server: LiveServer,
    admin_keys: tuple[str, str],
    openapi: dict[str, Any],
    owned: dict[str, str],
) -> None:
    operations = list(_id_operations(openapi))
    assert len(operations) >= 8, operations
    leaks, owner_failures = [], []
    with (
        httpx.Client(base_url=live_server.url, headers=_auth(admin_keys[0]), timeout=300) as mine,
        httpx.Client(base_url=live_server.url, headers=_auth(admin_keys[1]), timeout=300) as other,
    ):
        for n, (method, path) in enumerate(operations):
            if not _call(mine, method, path, owned, n).is_success:
                owner_failures.append(f"{method.upper()} {path}")
            answer = _call(other, method, path, owned, n)
            if answer.status_code != 404:
                leaks.append(f"{method.upper()} {path}: {answer.status_code} {answer.text[:200]}")
    print(f"\nisolation: {len(operations)} {{id}} operations, {len(leaks)} leaks")
    assert owner_failures == [], owner_failures
    assert leaks == []


def test_listings_and_filters_show_nothing_of_another_organization(
    live_server: LiveServer, other_write_key: str, owned: dict[str, str]
) -> None:
    own_ids = set(owned.values())
    with httpx.Client(
        base_url=live_server.url, headers=_auth(other_write_key), timeout=300
    ) as other:
        for path in ("/v1/records", "/v1/diagnoses", "/v1/assets", "/v1/bearings"):
            answer = other.get(path)
            assert answer.status_code == 200, (path, answer.text)
            assert not any(i in answer.text for i in own_ids), path
        for params in ({"point_id": owned["point_id"]}, {"asset_id": owned["asset_id"]}):
            for path in ("/v1/records", "/v1/diagnoses"):
                answer = other.get(path, params=params)
                assert answer.status_code in (200, 404), (path, answer.text)
                if answer.status_code == 200:
                    assert answer.json()["items"] == [], (path, params)
        # writing into another organization's point or bearing must not work either
        into_point = other.post(
            "/v1/records",
            params={"point_id": owned["point_id"], "fs_hz": 12000, "rpm": 1797},
            content=record_samples(2).tobytes(),
            headers={"Content-Type": "application/octet-stream"},
        )
        assert into_point.status_code in (404, 422), into_point.text
        with_bearing = upload_record(other, other_write_key, record_samples(3), bearing="x")
        assert with_bearing.status_code in (404, 422)
        with_their_bearing = upload_record(
            other, other_write_key, record_samples(3), bearing=owned["bearing_ref"]
        )
        assert with_their_bearing.status_code in (404, 422), with_their_bearing.text


def test_a_read_key_cannot_call_any_write_operation(
    live_server: LiveServer, read_key: str, openapi: dict[str, Any], owned: dict[str, str]
) -> None:
    ids = {name: owned.get(name, str(uuid.uuid4())) for name in owned}
    refused, allowed = 0, []
    with httpx.Client(base_url=live_server.url, headers=_auth(read_key), timeout=300) as c:
        assert c.get(f"/v1/records/{owned['record_id']}").status_code == 200
        for path, item in openapi["paths"].items():
            for method in item:
                if method not in WRITE_METHODS:
                    continue
                answer = _call(c, method, path, ids, 0)
                if answer.status_code == 403:
                    refused += 1
                else:
                    allowed.append(f"{method.upper()} {path}: {answer.status_code}")
    print(f"\nread key: {refused} write operations refused with 403")
    assert allowed == []
    assert refused >= 5


def _stored_text(url: str) -> str:
    engine = create_engine(url)
    try:
        chunks = []
        with engine.connect() as connection:
            for name in inspect(connection).get_table_names():
                columns = [c["name"] for c in inspect(connection).get_columns(name)]
                query = select(*(table(name, *[_col(c) for c in columns]).c))
                chunks += [repr(tuple(row)) for row in connection.execute(query)]
        return "\n".join(chunks)
    finally:
        engine.dispose()


def _col(name: str) -> Any:
    from sqlalchemy import column

    return column(name)


def _files_under(root: Path) -> Iterator[bytes]:
    for path in root.rglob("*"):
        if path.is_file() and path.stat().st_size < 64 * 1024 * 1024:
            yield path.read_bytes()


def test_keys_are_never_stored_or_logged_in_clear(
    live_server: LiveServer, write_key: str, read_key: str, other_write_key: str
) -> None:
    with httpx.Client(base_url=live_server.url, timeout=300) as c:
        assert c.get("/v1/bearings", headers=_auth(read_key)).status_code == 200
        prefix = "_".join(write_key.split("_", 2)[:2])
        wrong = f"{prefix}_{'A' * 43}"
        assert c.get("/v1/bearings", headers=_auth(wrong)).status_code == 401
        assert upload_record(c, write_key, record_samples(4)).status_code == 201
    secrets = {k: k.split("_", 2)[2] for k in (write_key, read_key, other_write_key, wrong)}
    assert all(len(s) >= 32 for s in secrets.values())
    haystacks = {
        "database rows": _stored_text(live_server.database_url).encode(),
        "server log": live_server.log_text().encode(),
    }
    for n, blob in enumerate(_files_under(live_server.data_dir)):
        haystacks[f"data file {n}"] = blob
    database = make_url(live_server.database_url).database
    if live_server.database_url.startswith("sqlite") and database:
        for path in Path(database).parent.glob(Path(database).name + "*"):
            haystacks[f"SQLite file {path.name}"] = path.read_bytes()
    found = [
        f"{where}: {key[:16]}..."
        for key, secret in secrets.items()
        for where, data in haystacks.items()
        if secret.encode() in data
    ]
    assert found == []

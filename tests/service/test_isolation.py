"""Another organization's objects answer 404 on every route with an id in its path.

The routes come from the app's OpenAPI schema, so a route added later is covered without
editing this test; a path parameter nobody taught it fails loudly below.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from tests.service.conftest import add_diagnosis_row, make_key
from tests.service.test_auth import api_routes

BEARING = "6205-2RS JEM SKF"


@pytest.fixture(autouse=True)
def _store_only(app, settings):  # type: ignore[no-untyped-def]
    app.state.settings = settings.model_copy(update={"diagnose_on_ingest": False})


@pytest.fixture
def other_key(app) -> str:  # type: ignore[no-untyped-def]
    """Globex's admin key: it may manage keys, so a key route's 404 is about the key."""
    return make_key(app, org="globex", role="admin")


@pytest.fixture
def acme_objects(client, app, auth, write_key) -> dict[str, str]:  # type: ignore[no-untyped-def]
    """One object of each kind in organization acme, by path-parameter name."""
    bearing = client.post(
        "/v1/bearings",
        headers=auth,
        json={
            "name": "acme-only",
            "n_balls": 8,
            "ball_diameter_mm": 6.0,
            "pitch_diameter_mm": 30.0,
        },
    ).json()
    asset = client.post("/v1/assets", headers=auth, json={"name": "press"}).json()
    point = client.post(
        f"/v1/assets/{asset['id']}/points",
        headers=auth,
        json={"name": "DE", "bearing": BEARING, "direction": "radial"},
    ).json()
    samples = np.random.default_rng(0).standard_normal(24_000).astype(np.float32)
    record = client.post(
        "/v1/records",
        params={"point_id": point["id"], "fs_hz": 12_000, "rpm": 1797},
        content=samples.tobytes(),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )
    assert record.status_code == 201, record.text
    add_diagnosis_row(app, record.json()["id"], "healthy")
    rule = client.post(
        f"/v1/points/{point['id']}/alarm-rules",
        headers=auth,
        json={"name": "v", "metric": "kurtosis", "alert_at": 4.0},
    ).json()
    webhook = client.post("/v1/webhooks", headers=auth, json={"url": "http://receiver.invalid:9/"})
    return {
        "bearing_ref": bearing["id"],
        "asset_id": asset["id"],
        "point_id": point["id"],
        "record_id": record.json()["id"],
        "key_id": _key_id(app, write_key),
        "rule_id": rule["id"],
        "alarm_id": _alarm_of(app, rule["id"]),
        "webhook_id": webhook.json()["id"],
    }


def _key_id(app, token: str) -> str:  # type: ignore[no-untyped-def]
    from service.auth.service import list_keys
    from service.db import session_scope

    with session_scope(app.state.engine) as session:
        return next(str(k.id) for k in list_keys(session) if token.startswith(k.prefix + "_"))


def _alarm_of(app, rule_id: str) -> str:  # type: ignore[no-untyped-def]
    """An alarm of the rule, stored directly (as a diagnosis over its threshold would)."""
    import uuid

    from service.db import session_scope
    from service.orm.monitoring import Alarm, AlarmRule

    with session_scope(app.state.engine) as session:
        rule = session.get(AlarmRule, uuid.UUID(rule_id))
        assert rule is not None
        alarm = Alarm(
            organization_id=rule.organization_id,
            rule_id=rule.id,
            point_id=rule.point_id,
            state="alert",
            previous_state="normal",
            metric=rule.metric,
            value=5.0,
        )
        session.add(alarm)
        session.flush()
        return str(alarm.id)


# bodies for write routes with an id in the path, so that validation passes and the
# look-up decides; a route not listed is sent an empty JSON object
_BODIES = {
    "/v1/assets/{asset_id}/points": {"name": "x", "bearing": BEARING, "direction": "axial"},
    "/v1/points/{point_id}/alarm-rules": {"name": "x", "metric": "kurtosis", "alert_at": 4.0},
}


def test_another_organizations_id_is_404_on_every_id_route(
    client, auth, other_auth, acme_objects: dict[str, str]
) -> None:
    routes = [(m, p) for m, p in api_routes(client.app) if "{" in p]
    assert ("GET", "/v1/records/{record_id}") in routes
    for method, path in routes:
        names = re.findall(r"\{([^}]+)\}", path)
        unknown = [n for n in names if n not in acme_objects]
        assert not unknown, f"teach this test the path parameter(s) {unknown} of {path}"
        url = path.format(**acme_objects)
        body = _BODIES.get(path, {}) if method in {"POST", "PUT", "PATCH"} else None
        # the owner finds it ...
        if method == "GET":
            owner = client.get(url, headers=auth)
            assert owner.status_code != 404 and owner.status_code < 500, (path, owner.text)
        # ... another organization does not even learn that it exists
        response = client.request(method, url, headers=other_auth, json=body)
        assert response.status_code == 404, (method, path, response.text)
        assert response.headers["content-type"].startswith("application/problem+json")


def test_another_organizations_objects_are_not_listed(
    client, other_auth, acme_objects: dict[str, str]
) -> None:
    assert client.get("/v1/assets", headers=other_auth).json()["items"] == []
    assert client.get("/v1/records", headers=other_auth).json()["items"] == []
    filtered = client.get(
        "/v1/records", headers=other_auth, params={"asset_id": acme_objects["asset_id"]}
    )
    assert filtered.status_code == 200 and filtered.json()["items"] == []

"""The console's routes through the real app: sign-in, sessions, CSRF, roles, isolation,
the fleet order and the reduced charts of a record."""

from __future__ import annotations

import uuid
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from model.bearing import fault_frequencies, get_bearing
from tests.service.conftest import add_diagnosis_row, bearer, make_key
from tests.ui.conftest import sign_in

BEARING = "6205-2RS JEM SKF"
FS_HZ = 12_000.0


def _record(client: TestClient, key: str, samples: np.ndarray, **params: Any) -> dict[str, Any]:
    query = {"fs_hz": FS_HZ, "rpm": 1797, **params}
    if "point_id" not in query:
        query["bearing"] = BEARING
    response = client.post(
        "/v1/records",
        params=query,
        content=np.asarray(samples, dtype="<f4").tobytes(),
        headers={**bearer(key), "Content-Type": "application/octet-stream"},
    )
    assert response.status_code == 201, response.text
    body: dict[str, Any] = response.json()
    return body


@pytest.fixture
def stored(settings):  # type: ignore[no-untyped-def]
    # stored only: neither the upload nor this process's queue diagnoses the record
    settings.diagnose_on_ingest = False
    settings.diagnosis_queue = False
    return settings


@pytest.fixture
def noise() -> np.ndarray:
    return np.random.default_rng(1).standard_normal(int(2 * FS_HZ))


def test_sign_in_sets_an_httponly_strict_cookie_and_never_echoes_the_key(app, client) -> None:
    key = make_key(app)
    response = client.post("/ui/login", data={"api_key": key}, follow_redirects=False)
    assert response.status_code == 303
    cookie = response.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie and "Path=/ui" in cookie
    assert key not in cookie and key not in response.headers["location"]
    assert key not in response.text
    page = client.get("/ui/")
    assert page.status_code == 200 and key not in page.text
    assert "default-src 'self'" in page.headers["content-security-policy"]
    assert page.headers["cache-control"] == "no-store"


def test_a_wrong_key_goes_back_to_the_sign_in_page(app, client) -> None:
    make_key(app)
    response = client.post("/ui/login", data={"api_key": "bcm_nope"}, follow_redirects=False)
    assert response.status_code == 303
    assert response.headers["location"] == "/ui/login?error=invalid"
    assert "set-cookie" not in response.headers
    assert client.get("/ui/api/session").status_code == 401


def test_pages_redirect_to_sign_in_and_the_api_says_401_without_a_session(client) -> None:
    for path in ("/ui/", "/ui/upload", f"/ui/records/{uuid.uuid4()}", f"/ui/points/{uuid.uuid4()}"):
        response = client.get(path, follow_redirects=False)
        assert response.status_code == 303, path
        assert response.headers["location"] == "/ui/login"
    api = client.get("/ui/api/fleet")
    assert api.status_code == 401
    assert api.headers["content-type"] == "application/problem+json"


def test_a_bearer_key_does_not_open_the_console(app, client) -> None:
    assert client.get("/ui/api/fleet", headers=bearer(make_key(app))).status_code == 401


def test_sign_out_ends_the_session_on_the_server(app, client) -> None:
    csrf = sign_in(client, make_key(app))
    cookie = client.cookies.get("bcm_console")
    refused = client.post("/ui/logout", data={"csrf_token": "wrong"}, follow_redirects=False)
    assert refused.status_code == 403
    out = client.post("/ui/logout", data={"csrf_token": csrf}, follow_redirects=False)
    assert out.status_code == 303 and out.headers["location"] == "/ui/login?signed_out=1"
    # the old cookie, replayed, opens nothing
    client.cookies.set("bcm_console", cookie, path="/ui")
    assert client.get("/ui/api/session").status_code == 401


def test_signing_in_again_ends_the_session_before(app, client) -> None:
    key = make_key(app)
    sign_in(client, key)
    first = client.cookies.get("bcm_console")
    sign_in(client, key)
    assert client.cookies.get("bcm_console") != first
    client.cookies.clear()
    client.cookies.set("bcm_console", first, path="/ui")
    assert client.get("/ui/api/session").status_code == 401


def test_the_console_root_without_a_slash_leads_to_it(client) -> None:
    response = client.get("/ui", follow_redirects=False)
    assert response.status_code in (307, 308) and response.headers["location"].endswith("/ui/")


def test_revoking_the_key_ends_its_sessions(app, client) -> None:
    from datetime import UTC, datetime

    from service.db import session_scope
    from service.orm.organizations import ApiKey

    key = make_key(app)
    sign_in(client, key)
    with session_scope(app.state.engine) as session:
        for row in session.query(ApiKey).all():
            row.revoked_at = datetime.now(UTC)
    assert client.get("/ui/api/session").status_code == 401


def test_changes_need_the_csrf_token_and_this_origin(app, stored, client, noise) -> None:
    key = make_key(app)
    record = _record(client, key, noise)
    csrf = sign_in(client, key)
    path = f"/ui/api/records/{record['id']}/diagnoses"
    assert client.post(path).status_code == 403
    assert client.post(path, headers={"X-CSRF-Token": "forged"}).status_code == 403
    cross = client.post(path, headers={"X-CSRF-Token": csrf, "Origin": "https://evil.example"})
    assert cross.status_code == 403 and "origin" in cross.json()["detail"]
    site = client.post(path, headers={"X-CSRF-Token": csrf, "Sec-Fetch-Site": "cross-site"})
    assert site.status_code == 403
    login = client.post(
        "/ui/login", data={"api_key": key}, headers={"Origin": "https://evil.example"}
    )
    assert login.status_code == 403


def test_a_read_key_sees_everything_and_changes_nothing(app, stored, client, noise) -> None:
    write = make_key(app)
    record = _record(client, write, noise)
    csrf = sign_in(client, make_key(app, role="read"))
    assert client.get("/ui/api/session").json()["can_write"] is False
    assert client.get(f"/ui/api/records/{record['id']}").status_code == 200
    assert client.get(f"/ui/records/{record['id']}/samples").status_code == 200
    rerun = client.post(f"/ui/api/records/{record['id']}/diagnoses", headers={"X-CSRF-Token": csrf})
    assert rerun.status_code == 403 and "read-only" in rerun.json()["detail"]
    upload = client.post(
        "/ui/api/records",
        files={"file": ("r.npy", b"\x93NUMPY", "application/octet-stream")},
        data={"bearing": BEARING, "fs_hz": "12000", "rpm": "1797"},
        headers={"X-CSRF-Token": csrf},
    )
    assert upload.status_code == 403
    listed = client.get("/v1/records", headers=bearer(write)).json()["items"]
    assert [r["id"] for r in listed] == [record["id"]]


def test_another_organizations_record_and_point_are_not_found(app, stored, client, noise) -> None:
    other = make_key(app, org="globex")
    asset = client.post("/v1/assets", json={"name": "fan"}, headers=bearer(other)).json()
    point = client.post(
        f"/v1/assets/{asset['id']}/points",
        json={"name": "NDE", "bearing": BEARING, "direction": "radial"},
        headers=bearer(other),
    ).json()
    record = _record(client, other, noise, point_id=point["id"])
    sign_in(client, make_key(app, org="acme"))
    for path in (
        f"/ui/api/records/{record['id']}",
        f"/ui/api/records/{record['id']}/traces",
        f"/ui/records/{record['id']}/samples",
        f"/ui/api/points/{point['id']}",
        f"/ui/api/points/{point['id']}/trend",
    ):
        assert client.get(path).status_code == 404, path
    assert client.get("/ui/api/fleet").json()["total"] == 0


def _point(client: TestClient, key: str, asset: str, name: str) -> str:
    found = client.get("/v1/assets", headers=bearer(key)).json()["items"]
    ids = {a["name"]: a["id"] for a in found}
    if asset not in ids:
        ids[asset] = client.post("/v1/assets", json={"name": asset}, headers=bearer(key)).json()[
            "id"
        ]
    point = client.post(
        f"/v1/assets/{ids[asset]}/points",
        json={"name": name, "bearing": BEARING, "direction": "radial"},
        headers=bearer(key),
    )
    assert point.status_code == 201, point.text
    return str(point.json()["id"])


def test_fleet_lists_points_worst_first_with_filters_and_pages(app, stored, client, noise) -> None:
    key = make_key(app)
    verdicts = {"a": "healthy", "b": "inner", "c": "no_call", "d": None, "e": "outer"}
    points = {}
    for name, verdict in verdicts.items():
        points[name] = _point(client, key, "line-1" if name < "c" else "line-2", name)
        record = _record(client, key, noise, point_id=points[name])
        if verdict is not None:
            add_diagnosis_row(app, record["id"], verdict)
    # a later record of b supersedes its inner call
    later = _record(client, key, noise, point_id=points["b"])
    add_diagnosis_row(app, later["id"], "healthy")
    sign_in(client, key)
    fleet = client.get("/ui/api/fleet").json()
    order = [
        (i["point"], i["diagnosis"]["verdict"] if i["diagnosis"] else None) for i in fleet["items"]
    ]
    assert order[0] == ("e", "outer")
    assert order[-1] == ("d", None)
    assert order[-2][1] == "healthy" and order[1] == ("c", "no_call")
    assert fleet["total"] == 5 and {a["name"] for a in fleet["assets"]} == {"line-1", "line-2"}
    healthy = client.get("/ui/api/fleet", params={"verdict": "healthy"}).json()
    assert sorted(i["point"] for i in healthy["items"]) == ["a", "b"]
    none = client.get("/ui/api/fleet", params={"verdict": "none"}).json()
    assert [i["point"] for i in none["items"]] == ["d"]
    line1 = next(a["id"] for a in fleet["assets"] if a["name"] == "line-1")
    by_asset = client.get("/ui/api/fleet", params={"asset_id": line1}).json()
    assert sorted(i["point"] for i in by_asset["items"]) == ["a", "b"]
    page2 = client.get("/ui/api/fleet", params={"page_size": 2, "page": 2}).json()
    assert page2["pages"] == 3 and [i["point"] for i in page2["items"]] == [
        p for p, _ in order[2:4]
    ]
    bad = client.get("/ui/api/fleet", params={"verdict": "broken"})
    assert bad.status_code == 422


def test_traces_keep_every_peak_within_the_column_budget(app, stored, client) -> None:
    key = make_key(app)
    t = np.arange(int(4 * FS_HZ)) / FS_HZ
    samples = 0.1 * np.sin(2 * np.pi * 1000.0 * t)
    spike_at = 30_001
    samples[spike_at] = 5.0  # one sample: a min/max reduction must keep it
    record = _record(client, key, samples)
    sign_in(client, key)
    traces = client.get(f"/ui/api/records/{record['id']}/traces", params={"columns": 400}).json()
    wave = traces["waveform"]
    assert wave["decimated"] and len(wave["x"]) <= 400
    assert max(wave["y_max"]) == pytest.approx(5.0, rel=1e-6)
    column = int(np.argmax(wave["y_max"]))
    assert wave["x"][column] <= spike_at / FS_HZ < wave["x"][column] + 4.0 / 400 + 1 / FS_HZ
    spectrum = traces["spectrum"]
    peak_hz = spectrum["x"][int(np.argmax(spectrum["y_max"]))]
    assert abs(peak_hz - 1000.0) <= (spectrum["extent"][1] / 400) + spectrum["step"]
    assert traces["envelope"] is None  # no diagnosis, no band
    zoom = client.get(
        f"/ui/api/records/{record['id']}/traces",
        params={"kind": "waveform", "lo": 3.0, "hi": 3.1, "columns": 800},
    ).json()["waveform"]
    assert not zoom["decimated"]  # 1,201 samples in 800 columns: drawn as they are
    assert zoom["x"][0] == pytest.approx(3.0, abs=1 / FS_HZ) and zoom["lo"] == 3.0
    assert max(zoom["y_max"]) == pytest.approx(0.1, rel=1e-3)
    empty = client.get(
        f"/ui/api/records/{record['id']}/traces", params={"kind": "waveform", "lo": 9, "hi": 10}
    )
    assert empty.status_code == 422 and "empty" in empty.json()["detail"]
    no_band = client.get(f"/ui/api/records/{record['id']}/traces", params={"kind": "envelope"})
    assert no_band.status_code == 422


def test_record_cursors_are_the_fault_frequencies_at_the_nominal_speed_without_diagnosis(
    app, stored, client, noise
) -> None:
    key = make_key(app)
    record = _record(client, key, noise)
    sign_in(client, key)
    detail = client.get(f"/ui/api/records/{record['id']}").json()
    ff = fault_frequencies(get_bearing(BEARING), shaft_speed_hz=1797 / 60)
    assert detail["speed_source"] == "nominal"
    cursors = {(c["family"], c["harmonic"], c["sideband"]): c for c in detail["cursors"]}
    assert cursors[("bpfo", 3, 0)]["frequency_hz"] == pytest.approx(3 * ff.bpfo_hz)
    assert cursors[("bpfi", 2, 1)]["frequency_hz"] == pytest.approx(2 * ff.bpfi_hz + 1797 / 60)
    assert cursors[("bsf", 1, -1)]["frequency_hz"] == pytest.approx(ff.bsf_hz - ff.ftf_hz)
    assert cursors[("shaft", 2, 0)]["order"] == pytest.approx(2.0)


def test_upload_through_the_console_stores_the_record(app, stored, client, noise) -> None:
    key = make_key(app)
    csrf = sign_in(client, key)
    import io

    buffer = io.BytesIO()
    np.save(buffer, noise)
    response = client.post(
        "/ui/api/records",
        files={"file": ("r.npy", buffer.getvalue(), "application/octet-stream")},
        data={"bearing": BEARING, "fs_hz": "12000", "rpm": "1797"},
        headers={"X-CSRF-Token": csrf},
    )
    assert response.status_code == 201, response.text
    assert response.json()["n_samples"] == noise.size
    bad = client.post(
        "/ui/api/records",
        files={"file": ("r.npy", buffer.getvalue(), "application/octet-stream")},
        data={"bearing": "no such bearing", "fs_hz": "12000", "rpm": "1797"},
        headers={"X-CSRF-Token": csrf},
    )
    assert 400 <= bad.status_code < 500 and "bearing" in bad.json()["detail"]
    found = client.get("/ui/api/bearings", params={"q": "6205"}).json()["items"]
    assert BEARING in [b["name"] for b in found]


@pytest.mark.parametrize("when", ["0001-01-01T00:00:00+14:00", "9999-12-31T23:59:59-14:00"])
def test_a_trend_range_outside_utc_is_a_422(app, client, when: str) -> None:
    key = make_key(app, org="acme")
    point_id = _point(client, key, "fan", "DE")
    sign_in(client, key)
    for bound in ("since", "until"):
        response = client.get(f"/ui/api/points/{point_id}/trend", params={bound: when})
        assert response.status_code == 422, response.text
        assert "outside the accepted range" in response.text

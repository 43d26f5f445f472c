from __future__ import annotations

import pytest

CWRU_DE = "6205-2RS JEM SKF"


def _asset(client, auth, name: str = "pump 7") -> dict:  # type: ignore[no-untyped-def]
    response = client.post("/v1/assets", headers=auth, json={"name": name, "description": "P7"})
    assert response.status_code == 201, response.text
    return response.json()


def _point(client, auth, asset_id: str, **fields) -> dict:  # type: ignore[no-untyped-def]
    body = {"name": "DE horizontal", "bearing": CWRU_DE, "direction": "horizontal", **fields}
    response = client.post(f"/v1/assets/{asset_id}/points", headers=auth, json=body)
    assert response.status_code == 201, response.text
    return response.json()


def test_creates_and_gets_an_asset(client, auth) -> None:
    asset = _asset(client, auth)
    assert asset["name"] == "pump 7" and asset["points"] == []
    got = client.get(f"/v1/assets/{asset['id']}", headers=auth)
    assert got.status_code == 200 and got.json() == asset
    listed = client.get("/v1/assets", headers=auth).json()["items"]
    assert [a["id"] for a in listed] == [asset["id"]]


def test_an_assets_points_come_by_name_whatever_order_they_were_made_in(client, auth) -> None:
    asset = _asset(client, auth)
    made = [_point(client, auth, asset["id"], name=name) for name in ("NDE", "DE axial", "Motor")]
    got = client.get(f"/v1/assets/{asset['id']}", headers=auth).json()
    assert [p["name"] for p in got["points"]] == ["DE axial", "Motor", "NDE"]
    assert sorted(got["points"], key=lambda p: p["created_at"]) == made
    (listed,) = client.get("/v1/assets", headers=auth).json()["items"]
    assert listed == got


def test_rejects_duplicate_asset_name_with_409(client, auth) -> None:
    _asset(client, auth)
    response = client.post("/v1/assets", headers=auth, json={"name": "pump 7"})
    assert response.status_code == 409


def test_rejects_asset_without_name_with_422(client, auth) -> None:
    response = client.post("/v1/assets", headers=auth, json={"name": ""})
    assert response.status_code == 422
    assert "name" in response.json()["detail"]


def test_creates_a_point_on_a_catalogue_bearing_with_default_load(client, auth) -> None:
    asset = _asset(client, auth)
    point = _point(client, auth, asset["id"], load_n=1200.0)
    assert point["asset_id"] == asset["id"]
    assert point["bearing"] == CWRU_DE and point["bearing_id"] is None
    assert point["load_n"] == 1200.0
    assert client.get(f"/v1/points/{point['id']}", headers=auth).json() == point
    points = client.get(f"/v1/assets/{asset['id']}/points", headers=auth).json()["items"]
    assert points == [point]
    assert client.get(f"/v1/assets/{asset['id']}", headers=auth).json()["points"] == [point]


def test_creates_a_point_on_an_organization_bearing(client, auth) -> None:
    own = client.post(
        "/v1/bearings",
        headers=auth,
        json={"name": "fan", "n_balls": 8, "ball_diameter_mm": 6.0, "pitch_diameter_mm": 30.0},
    ).json()
    asset = _asset(client, auth)
    point = _point(client, auth, asset["id"], bearing=own["id"])
    assert point["bearing"] == "fan" and point["bearing_id"] == own["id"]


def test_point_bearing_name_is_matched_ignoring_case(client, auth) -> None:
    asset = _asset(client, auth)
    point = _point(client, auth, asset["id"], bearing=CWRU_DE.lower())
    assert point["bearing"] == CWRU_DE


def test_rejects_point_on_unknown_bearing_with_422(client, auth) -> None:
    asset = _asset(client, auth)
    response = client.post(
        f"/v1/assets/{asset['id']}/points",
        headers=auth,
        json={"name": "x", "bearing": "nope", "direction": "axial"},
    )
    assert response.status_code == 422
    assert "unknown bearing 'nope'" in response.json()["detail"]


@pytest.mark.parametrize(
    ("change", "field"), [({"direction": "sideways"}, "direction"), ({"load_n": -1}, "load_n")]
)
def test_rejects_invalid_point_field_with_422(client, auth, change, field) -> None:
    asset = _asset(client, auth)
    body = {"name": "x", "bearing": CWRU_DE, "direction": "axial", **change}
    response = client.post(f"/v1/assets/{asset['id']}/points", headers=auth, json=body)
    assert response.status_code == 422
    assert field in response.json()["detail"]


def test_rejects_duplicate_point_name_with_409(client, auth) -> None:
    asset = _asset(client, auth)
    _point(client, auth, asset["id"])
    body = {"name": "DE horizontal", "bearing": CWRU_DE, "direction": "vertical"}
    response = client.post(f"/v1/assets/{asset['id']}/points", headers=auth, json=body)
    assert response.status_code == 409


def test_point_on_unknown_asset_is_404(client, auth) -> None:
    body = {"name": "x", "bearing": CWRU_DE, "direction": "axial"}
    response = client.post(
        "/v1/assets/00000000-0000-4000-8000-000000000000/points", headers=auth, json=body
    )
    assert response.status_code == 404


def test_malformed_id_is_422_problem(client, auth) -> None:
    response = client.get("/v1/assets/not-a-uuid", headers=auth)
    assert response.status_code == 422
    assert response.headers["content-type"].startswith("application/problem+json")

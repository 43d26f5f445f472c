from __future__ import annotations

from urllib.parse import quote

import pytest

from tests.service.conftest import bearer

CWRU_DE = "6205-2RS JEM SKF"
OWN = {
    "name": "NU 210 pump",
    "n_balls": 14,
    "ball_diameter_mm": 11.0,
    "pitch_diameter_mm": 70.0,
    "contact_angle_deg": 0.0,
    "source": "supplier drawing 4711",
}


def test_lists_the_builtin_catalogue_with_fault_orders(client, read_auth) -> None:
    response = client.get("/v1/bearings", headers=read_auth)
    assert response.status_code == 200
    items = {b["name"]: b for b in response.json()["items"]}
    de = items[CWRU_DE]
    assert de["builtin"] is True and de["id"] is None
    assert de["n_balls"] == 9
    assert de["ball_diameter_mm"] == pytest.approx(7.94)
    # the CWRU bearing-information page: BPFO 3.5848, BPFI 5.4152, FTF 0.39828 orders
    assert de["fault_orders"]["bpfo"] == pytest.approx(3.5848, rel=1e-3)
    assert de["fault_orders"]["bpfi"] == pytest.approx(5.4152, rel=1e-3)
    assert de["fault_orders"]["ftf"] == pytest.approx(0.39828, rel=1e-3)


def test_creates_an_organization_bearing_with_its_fault_orders(client, auth) -> None:
    response = client.post("/v1/bearings", headers=auth, json=OWN)
    assert response.status_code == 201, response.text
    body = response.json()
    assert body["builtin"] is False and body["id"]
    ratio = OWN["ball_diameter_mm"] / OWN["pitch_diameter_mm"]
    assert body["fault_orders"]["bpfo"] == pytest.approx(14 / 2 * (1 - ratio))
    assert body["fault_orders"]["bpfi"] == pytest.approx(14 / 2 * (1 + ratio))
    listed = client.get("/v1/bearings", headers=auth).json()["items"]
    assert [b["name"] for b in listed if not b["builtin"]] == [OWN["name"]]


def test_gets_a_bearing_by_id_by_name_and_by_catalogue_name(client, auth) -> None:
    created = client.post("/v1/bearings", headers=auth, json=OWN).json()
    by_id = client.get(f"/v1/bearings/{created['id']}", headers=auth)
    by_name = client.get(f"/v1/bearings/{quote(OWN['name'])}", headers=auth)
    assert by_id.status_code == by_name.status_code == 200
    assert by_id.json() == by_name.json() == created
    builtin = client.get(f"/v1/bearings/{quote('6305 (Patil 2010)')}", headers=auth)
    assert builtin.status_code == 200 and builtin.json()["n_balls"] == 7


def test_a_blank_source_reads_as_null_like_a_missing_one(client, auth) -> None:
    blank = client.post("/v1/bearings", headers=auth, json={**OWN, "source": ""})
    missing = client.post("/v1/bearings", headers=auth, json={**OWN, "name": "x", "source": None})
    assert blank.status_code == missing.status_code == 201, blank.text
    assert blank.json()["source"] is None and missing.json()["source"] is None
    listed = {b["name"]: b for b in client.get("/v1/bearings", headers=auth).json()["items"]}
    assert listed[OWN["name"]] == blank.json() and listed["x"] == missing.json()


def test_unknown_bearing_is_404(client, auth) -> None:
    response = client.get("/v1/bearings/no-such-bearing", headers=auth)
    assert response.status_code == 404
    assert response.headers["content-type"].startswith("application/problem+json")


def test_rejects_duplicate_name_with_409(client, auth) -> None:
    assert client.post("/v1/bearings", headers=auth, json=OWN).status_code == 201
    again = client.post("/v1/bearings", headers=auth, json=OWN)
    assert again.status_code == 409
    assert "already has a bearing" in again.json()["detail"]


def test_rejects_a_catalogue_name_with_409(client, auth) -> None:
    response = client.post("/v1/bearings", headers=auth, json={**OWN, "name": CWRU_DE})
    assert response.status_code == 409
    assert "built-in" in response.json()["detail"]


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"n_balls": 2}, "n_balls"),
        ({"ball_diameter_mm": 0}, "ball_diameter_mm"),
        ({"contact_angle_deg": 90}, "contact_angle_deg"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_rejects_invalid_geometry_field_with_422(client, auth, change, field) -> None:
    response = client.post("/v1/bearings", headers=auth, json={**OWN, **change})
    assert response.status_code == 422
    assert field in response.json()["detail"]


def test_rejects_balls_that_do_not_fit_the_pitch_circle(client, auth) -> None:
    response = client.post(
        "/v1/bearings", headers=auth, json={**OWN, "ball_diameter_mm": 30.0, "n_balls": 14}
    )
    assert response.status_code == 422
    assert "invalid bearing geometry" in response.json()["detail"]


def test_another_organizations_bearing_is_invisible(client, auth, other_key) -> None:
    created = client.post("/v1/bearings", headers=auth, json=OWN).json()
    other = bearer(other_key)
    assert client.get(f"/v1/bearings/{created['id']}", headers=other).status_code == 404
    assert client.get(f"/v1/bearings/{quote(OWN['name'])}", headers=other).status_code == 404
    names = [b["name"] for b in client.get("/v1/bearings", headers=other).json()["items"]]
    assert OWN["name"] not in names
    # the same name is free in the other organization
    assert client.post("/v1/bearings", headers=other, json=OWN).status_code == 201


def test_rejects_a_geometry_too_small_to_give_finite_fault_orders(client, auth) -> None:
    response = client.post("/v1/bearings", headers=auth, json={**OWN, "ball_diameter_mm": 2.2e-311})
    assert response.status_code == 422
    assert "ball_diameter_mm" in response.json()["detail"]


def test_resolves_names_as_the_cli_does_a_unique_prefix_and_not_an_ambiguous_one(
    client, auth
) -> None:
    assert client.get("/v1/bearings/6205", headers=auth).json()["name"] == CWRU_DE
    asset = client.post("/v1/assets", json={"name": "m"}, headers=auth).json()
    point = client.post(
        f"/v1/assets/{asset['id']}/points",
        json={"name": "DE", "bearing": "6205", "direction": "radial"},
        headers=auth,
    )
    assert point.status_code == 201, point.text
    assert point.json()["bearing"] == CWRU_DE
    ambiguous = client.post(
        f"/v1/assets/{asset['id']}/points",
        json={"name": "FE", "bearing": "6203", "direction": "radial"},
        headers=auth,
    )
    assert ambiguous.status_code == 422
    assert "matches several bearings" in ambiguous.json()["detail"]


def test_rig_bearings_are_listed_with_their_sources(client, auth) -> None:
    items = {b["name"]: b for b in client.get("/v1/bearings", headers=auth).json()["items"]}
    for name in ("NICE (MFPT)", "6203 (Paderborn KAt)", "UER204 LDK (XJTU-SY)", "ZA-2115 Rexnord"):
        assert items[name]["source"]
    # MFPT: BPFO 81.125 Hz at 25 Hz
    assert items["NICE (MFPT)"]["fault_orders"]["bpfo"] * 25 == pytest.approx(81.125, rel=1e-3)

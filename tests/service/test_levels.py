"""Levels on every diagnosis: columns, indicators in the JSON, ISO zone, the trend."""

from __future__ import annotations

import pytest

from tests.service.monitoring_support import make_iso_point, post_velocity


@pytest.mark.parametrize("units", ["m/s^2", "g"])
def test_record_of_known_velocity_gets_its_levels_and_zone(client, auth, units) -> None:
    point_id = make_iso_point(client, auth, machine_group=2, support="rigid")
    indicators = post_velocity(client, auth, point_id, 3.5, units=units)["diagnosis"]["indicators"]
    assert indicators["rms_velocity_mm_s"] == pytest.approx(3.5, rel=0.01)
    assert indicators["iso20816_zone"] == "C"  # 2.8 < 3.5 <= 4.5 mm/s, group 2 rigid
    assert indicators["crest_factor"] == pytest.approx(2**0.5, rel=0.05)
    assert indicators["kurtosis"] == pytest.approx(1.5, rel=0.05)
    assert indicators["envelope_rms_m_s2"] is not None
    assert indicators["rms_m_s2"] > 0 and indicators["peak_m_s2"] > indicators["rms_m_s2"]


def test_zone_is_null_without_the_points_class_and_without_a_point(client, auth) -> None:
    point_id = make_iso_point(client, auth, machine_group=None)
    indicators = post_velocity(client, auth, point_id, 3.5)["diagnosis"]["indicators"]
    assert indicators["iso20816_zone"] is None
    assert indicators["rms_velocity_mm_s"] == pytest.approx(3.5, rel=0.01)


def test_trend_carries_the_levels(client, auth) -> None:
    point_id = make_iso_point(client, auth)
    for hour, velocity in enumerate((1.0, 2.0, 5.0)):
        post_velocity(client, auth, point_id, velocity, hour=hour)
    trend = client.get(f"/v1/points/{point_id}/trend", headers=auth).json()["items"]
    assert [round(p["indicators"]["rms_velocity_mm_s"], 1) for p in trend] == [1.0, 2.0, 5.0]
    assert [p["indicators"]["iso20816_zone"] for p in trend] == ["A", "B", "D"]


def test_point_rejects_an_unknown_machine_class(client, auth) -> None:
    asset = client.post("/v1/assets", json={"name": "m"}, headers=auth).json()
    response = client.post(
        f"/v1/assets/{asset['id']}/points",
        json={
            "name": "p",
            "bearing": "6205-2RS JEM SKF",
            "direction": "radial",
            "machine_group": 3,
        },
        headers=auth,
    )
    assert response.status_code == 422
    assert "machine_group" in response.text

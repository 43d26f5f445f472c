"""Records of known levels for the levels, alarm, webhook and export tests: a sine of
known RMS velocity in noise, POSTed through the real API (diagnosed without the
signature matching, which these tests do not need)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tests.service.diagnosis_support import BEARING, FS_HZ, RPM, hours

SINE_HZ = 160.0


def velocity_record(v_rms_mm_s: float, *, seed: int = 0, units: str = "m/s^2") -> bytes:
    """2 s of a sine at SINE_HZ whose velocity has RMS ``v_rms_mm_s``, plus weak noise."""
    t = np.arange(round(FS_HZ * 2.0)) / FS_HZ
    amplitude_m_s2 = v_rms_mm_s * 1e-3 * math.sqrt(2) * 2 * math.pi * SINE_HZ
    x = amplitude_m_s2 * np.sin(2 * np.pi * SINE_HZ * t)
    x = x + 0.01 * np.random.default_rng(seed).standard_normal(t.size)
    if units == "g":
        x = x / 9.80665
    return np.asarray(x, dtype="<f4").tobytes()


def make_iso_point(
    client: Any, auth: dict[str, str], *, machine_group: int | None = 2, support: str = "rigid"
) -> str:
    """A point on the test bearing with an ISO 20816-3 class; its id."""
    asset = client.post("/v1/assets", json={"name": "fan"}, headers=auth)
    assert asset.status_code == 201, asset.text
    payload: dict[str, Any] = {"name": "NDE", "bearing": BEARING, "direction": "horizontal"}
    if machine_group is not None:
        payload |= {"machine_group": machine_group, "support": support}
    point = client.post(f"/v1/assets/{asset.json()['id']}/points", json=payload, headers=auth)
    assert point.status_code == 201, point.text
    return str(point.json()["id"])


def post_velocity(
    client: Any,
    auth: dict[str, str],
    point_id: str,
    v_rms_mm_s: float,
    *,
    hour: float = 0.0,
    units: str = "m/s^2",
    check_diagnosis: bool = True,
) -> dict[str, Any]:
    """POST a velocity_record at ``point_id``, measured ``hour`` hours after T0."""
    response = client.post(
        "/v1/records",
        params={
            "point_id": point_id,
            "fs_hz": FS_HZ,
            "rpm": RPM,
            "units": units,
            "measured_at": hours(hour).isoformat(),
        },
        content=velocity_record(v_rms_mm_s, seed=int(hour * 10), units=units),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )
    assert response.status_code == 201, response.text
    body: dict[str, Any] = response.json()
    if check_diagnosis:
        assert body["diagnosis_status"] == "done", body
    return body

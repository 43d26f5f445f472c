"""Records for the diagnosis, spectrum and trend tests, POSTed through the real API.

The signals are synthetic (``tests/model/signal/bcm_synthetic.py``): impacts at a fault
frequency of the CWRU drive-end bearing ringing a resonance, in noise. Every record has
the same speed and load, so the whole session needs one simulated signature library.
"""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from functools import lru_cache
from typing import Any

import numpy as np

from tests.model.signal.bcm_synthetic import (
    entry_exit_record,
    fault_orders_of,
    impulse_train_record,
)

BEARING = "6205-2RS JEM SKF"
RPM = 1797.0
FS_HZ = 12_000.0
DURATION_S = 2.0
LOAD_N = 500.0
T0 = datetime(2026, 1, 1, tzinfo=UTC)


@lru_cache(maxsize=8)
def _signal(kind: str, seed: int) -> bytes:
    rng = np.random.default_rng(seed)
    shaft_hz = RPM / 60.0
    if kind == "healthy":
        x = rng.standard_normal(round(FS_HZ * DURATION_S))
    else:
        x = impulse_train_record(
            rng,
            fs_hz=FS_HZ,
            duration_s=DURATION_S,
            rate_hz=fault_orders_of(BEARING)[kind] * shaft_hz,
            snr_db=-5.0,
            modulation_hz=shaft_hz if kind == "inner" else 0.0,
            modulation_depth=0.8 if kind == "inner" else 0.0,
        )
    return np.asarray(x, dtype="<f4").tobytes()


def post_record(
    client: Any,
    auth: dict[str, str],
    kind: str = "outer",
    *,
    seed: int = 0,
    measured_at: datetime | None = None,
    point_id: str | None = None,
    load_n: float | None = LOAD_N,
    status: str = "done",
) -> dict[str, Any]:
    """POST a synthetic ``kind`` (outer, inner, healthy) record; return the 201 body,
    whose ``diagnosis_status`` must be ``status``."""
    params: dict[str, Any] = {"fs_hz": FS_HZ, "rpm": RPM, "units": "m/s^2"}
    if point_id is None:
        params["bearing"] = BEARING
    else:
        params["point_id"] = point_id
    if load_n is not None:
        params["load_n"] = load_n
    if measured_at is not None:
        params["measured_at"] = measured_at.isoformat()
    response = client.post(
        "/v1/records",
        params=params,
        content=_signal(kind, seed),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )
    assert response.status_code == 201, response.text
    body: dict[str, Any] = response.json()
    assert body["diagnosis_status"] == status, body
    return body


PAIR_RPM = 600.0
PAIR_FS_HZ = 51_200.0


def post_pair_record(
    client: Any,
    auth: dict[str, str],
    *,
    delay_s: float,
    point_id: str,
    measured_at: datetime,
) -> dict[str, Any]:
    """POST an outer-race record whose passes are entry/exit pairs ``delay_s`` apart."""
    x = entry_exit_record(
        np.random.default_rng(round(delay_s * 1e6)),
        fs_hz=PAIR_FS_HZ,
        duration_s=2.0,
        rate_hz=fault_orders_of(BEARING)["outer"] * PAIR_RPM / 60.0,
        delay_s=delay_s,
        snr_db=0.0,
    )
    params = {
        "fs_hz": PAIR_FS_HZ,
        "rpm": PAIR_RPM,
        "point_id": point_id,
        "measured_at": measured_at.isoformat(),
    }
    response = client.post(
        "/v1/records",
        params=params,
        content=np.asarray(x, dtype="<f4").tobytes(),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )
    assert response.status_code == 201, response.text
    body: dict[str, Any] = response.json()
    assert body["diagnosis_status"] == "done", body
    return body


def make_point(
    client: Any, auth: dict[str, str], *, name: str = "pump-1", load_n: float | None = None
) -> tuple[str, str]:
    """A new asset with one point on the test bearing: ``(asset_id, point_id)``."""
    asset = client.post("/v1/assets", json={"name": name}, headers=auth)
    assert asset.status_code == 201, asset.text
    asset_id = asset.json()["id"]
    payload: dict[str, Any] = {"name": "DE", "bearing": BEARING, "direction": "radial"}
    if load_n is not None:
        payload["load_n"] = load_n
    point = client.post(f"/v1/assets/{asset_id}/points", json=payload, headers=auth)
    assert point.status_code == 201, point.text
    return asset_id, point.json()["id"]


def hours(n: float) -> datetime:
    """``n`` hours after the tests' epoch."""
    return T0 + timedelta(hours=n)

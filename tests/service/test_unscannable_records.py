"""A record that cannot be analysed is diagnosed no_call with its quality flags, not failed.

A dead sensor (all zeros, a constant, values at the float32 limit) and a sampling rate too
low for the fault lines give the engine nothing to demodulate; the service still stores
the diagnosis, with a null ``band_hz`` and the levels it can compute, on both databases.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from tests.service.diagnosis_support import BEARING, RPM

FS_HZ = 12_000.0
N = 24_000


def _zeros() -> np.ndarray:
    return np.zeros(N)


def _constant() -> np.ndarray:
    return np.full(N, 0.25)


def _extreme() -> np.ndarray:
    x = np.random.default_rng(1).standard_normal(N)
    x[::97] = 3.0e38  # at the float32 range's end: overflowed on the way
    return x


@pytest.mark.parametrize(
    ("make", "fs_hz", "flag"),
    [
        (_zeros, FS_HZ, "flat_line"),
        (_constant, FS_HZ, "dc_only"),
        (_extreme, FS_HZ, "extreme_values"),
        # 500 Hz cannot hold BPFO-BPFI combs with their noise floor at 1797 rpm
        (lambda: np.random.default_rng(2).standard_normal(N), 500.0, "fs_too_low"),
    ],
)
def test_an_unscannable_record_is_diagnosed_no_call_with_its_flag(
    client: Any, auth: dict[str, str], make: Any, fs_hz: float, flag: str
) -> None:
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": fs_hz, "rpm": RPM},
        content=np.asarray(make(), dtype="<f4").tobytes(),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )
    assert response.status_code == 201, response.text
    body = response.json()
    assert body["diagnosis_status"] == "done", body
    assert body["diagnosis_error"] is None
    diagnosis = body["diagnosis"]
    assert diagnosis["verdict"] == "no_call"
    assert diagnosis["confidence"] == 0.0
    assert flag in diagnosis["quality"]["flags"]
    assert diagnosis["quality"]["ok"] is False
    assert diagnosis["band_hz"] is None
    assert diagnosis["indicators"]["envelope_rms_m_s2"] is None
    # the stored diagnosis reads back the same
    again = client.get(f"/v1/records/{body['id']}/diagnosis", headers=auth)
    assert again.status_code == 200
    assert again.json()["quality"] == diagnosis["quality"]
    listed = client.get("/v1/records", headers=auth).json()["items"]
    assert [(r["diagnosis_status"], r["diagnosis"]["verdict"]) for r in listed] == [
        ("done", "no_call")
    ]

"""POST /v1/records refuses what cannot be stored or diagnosed, saying why."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import numpy as np
import pytest

from tests.service.records.records_support import (
    BEARING,
    FS_HZ,
    RAW,
    RPM,
    _limits,
    _post_raw,
    _problem,
    _signal,
)


@pytest.mark.parametrize(("value", "name"), [(np.nan, "NaN"), (np.inf, "+inf"), (-np.inf, "-inf")])
def test_rejects_non_finite_samples(client, auth, value: float, name: str) -> None:
    x = _signal()
    x[100] = value
    _problem(_post_raw(client, auth, x), 422, f"sample 100 is {name}")


def test_rejects_nan_in_json_samples(client, auth) -> None:
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        content=b'{"samples": [0.1, NaN, 0.3]}',
        headers={**auth, "Content-Type": "application/json"},
    )
    assert response.status_code == 422
    assert "NaN" in response.json()["detail"] or "sample 1" in response.json()["detail"]


def test_rejects_empty_body(client, auth) -> None:
    _problem(_post_raw(client, auth, np.zeros(0, np.float32)), 422, "empty")


def test_rejects_truncated_raw_body(client, auth) -> None:
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        content=_signal().tobytes() + b"\x00",
        headers={**auth, "Content-Type": RAW},
    )
    _problem(response, 422, "raw")


def test_rejects_too_short_record(client, auth) -> None:
    _problem(_post_raw(client, auth, _signal(0.25)), 422, "too short", "BCM_MIN_RECORD_S")


@pytest.mark.parametrize("fs_hz", [0, -12000])
def test_rejects_non_positive_fs_hz(client, auth, fs_hz: float) -> None:
    _problem(_post_raw(client, auth, _signal(), fs_hz=fs_hz), 422, "fs_hz", "greater than 0")


def test_rejects_missing_fs_hz_for_raw_body(client, auth) -> None:
    response = _post_raw(client, auth, _signal(), fs_hz=None)
    _problem(response, 422, "fs_hz is required")


@pytest.mark.parametrize("rpm", [0.5, 1, 20, 60, 119.9, 250_000])
def test_rejects_rpm_out_of_range(client, auth, rpm: float) -> None:
    _problem(
        _post_raw(client, auth, _signal(), rpm=rpm),
        422,
        "rpm must be in [120, 60000] (BCM_MIN_RPM, BCM_MAX_RPM)",
    )


def test_slow_shaft_of_the_probe_is_refused_before_any_simulation(app, client, auth) -> None:
    # 24,000 float32 samples at 12 kHz, rpm 1: the probe's unbounded simulation.
    app.state.settings = app.state.settings.model_copy(update={"diagnose_on_ingest": True})
    response = _post_raw(client, auth, _signal(2.0), rpm=1)
    _problem(response, 422, "BCM_MIN_RPM")
    listing = client.get("/v1/records", headers=auth).json()
    assert listing["items"] == []


def test_min_rpm_cannot_go_below_what_the_signature_library_serves() -> None:
    from pydantic import ValidationError

    from model.diagnosis.signatures import MIN_SHAFT_SPEED_HZ
    from service.config import MIN_DIAGNOSIS_RPM, Settings

    assert MIN_DIAGNOSIS_RPM == 60.0 * MIN_SHAFT_SPEED_HZ
    assert Settings().min_rpm == MIN_DIAGNOSIS_RPM
    with pytest.raises(ValidationError, match="min_rpm"):
        Settings(min_rpm=60.0)


def test_rejects_zero_rpm(client, auth) -> None:
    _problem(_post_raw(client, auth, _signal(), rpm=0), 422, "rpm")


def test_rejects_fault_frequencies_above_nyquist(client, auth) -> None:
    # BPFI of the 6205 at 1797 rpm is 162 Hz: fs_hz = 300 Hz cannot show it
    x = np.zeros(600, np.float32)
    _problem(_post_raw(client, auth, x, fs_hz=300), 422, "BPFI", "Nyquist frequency 150")


def test_rejects_unsupported_content_type_with_415(client, auth) -> None:
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        content=b"GIF89a....",
        headers={**auth, "Content-Type": "image/gif"},
    )
    _problem(response, 415, "image/gif")


def test_rejects_unknown_query_parameter(client, auth) -> None:
    _problem(_post_raw(client, auth, _signal(), fs=12000), 422, "fs", "Extra inputs")


def test_rejects_unknown_units(client, auth) -> None:
    _problem(_post_raw(client, auth, _signal(), units="mm/s"), 422, "units")


def test_rejects_body_over_the_limit_with_413(client, app, auth) -> None:
    _limits(app, max_body_bytes=64 * 1024)
    _problem(_post_raw(client, auth, _signal(2.0)), 413, "65536")


def test_rejects_chunked_body_over_the_limit_with_413(client, app, auth) -> None:
    _limits(app, max_body_bytes=64 * 1024)
    data = _signal(2.0).tobytes()

    def chunks():  # no Content-Length: the server counts as the body arrives
        for start in range(0, len(data), 8192):
            yield data[start : start + 8192]

    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        content=chunks(),
        headers={**auth, "Content-Type": RAW},
    )
    _problem(response, 413, "exceeds the limit of 65536 bytes")


def test_rejects_too_many_samples_with_413(client, app, auth) -> None:
    _limits(app, max_samples=10_000)
    _problem(_post_raw(client, auth, _signal(1.5)), 413, "BCM_MAX_SAMPLES")


def test_rejects_json_over_its_own_limit_with_413(client, app, auth) -> None:
    _limits(app, max_json_bytes=4096)
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        json={"samples": _signal().tolist()},
        headers=auth,
    )
    _problem(response, 413, "JSON")


@pytest.mark.parametrize("declared", [100, 10**6])
def test_rejects_body_whose_content_length_lies(client, auth, declared: int) -> None:
    data = _signal().tobytes()
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        content=data,
        headers={**auth, "Content-Type": RAW, "Content-Length": str(declared)},
    )
    assert 400 <= response.status_code < 500, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    assert "Content-Length" in response.json()["detail"]


def test_rejects_non_numeric_content_length(client, auth) -> None:
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        content=b"\x00" * 16,
        headers={**auth, "Content-Type": RAW, "Content-Length": "sixteen"},
    )
    assert response.status_code == 400


def test_rejects_record_without_point_or_bearing(client, auth) -> None:
    _problem(_post_raw(client, auth, _signal(), bearing=None), 422, "exactly one of point_id")


def test_rejects_unknown_bearing(client, auth) -> None:
    _problem(_post_raw(client, auth, _signal(), bearing="9999 XYZ"), 422, "unknown bearing")


def test_rejects_future_measured_at(client, auth) -> None:
    future = (datetime.now(UTC) + timedelta(days=3)).isoformat()
    _problem(_post_raw(client, auth, _signal(), measured_at=future), 422, "in the future")


def test_rejects_measured_at_without_time_zone(client, auth) -> None:
    response = _post_raw(client, auth, _signal(), measured_at="2026-01-01T00:00:00")
    _problem(response, 422, "measured_at", "timezone")


def test_rejects_multipart_without_a_file(client, auth) -> None:
    response = client.post(
        "/v1/records",
        data={"bearing": BEARING, "fs_hz": "12000", "rpm": "1797"},
        headers=auth,
        files={"x": (None, "")},
    )
    assert response.status_code in (400, 422), response.text


def test_read_key_cannot_post_a_record(client, read_auth) -> None:
    assert _post_raw(client, read_auth, _signal()).status_code == 403


def test_no_key_cannot_post_a_record(client) -> None:
    response = _post_raw(client, {}, _signal())
    assert response.status_code == 401

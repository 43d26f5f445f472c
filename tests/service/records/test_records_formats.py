"""POST /v1/records in every format: the samples and metadata round-trip."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from tests.service.records.records_support import (
    BEARING,
    FS_HZ,
    RPM,
    _encoded,
    _post_raw,
    _problem,
    _samples,
    _signal,
)


def test_raw_float32_body_round_trips_to_identical_samples(client, auth) -> None:
    x = _signal()
    response = _post_raw(client, auth, x)
    assert response.status_code == 201, response.text
    record = response.json()
    assert response.headers["location"] == f"/v1/records/{record['id']}"
    assert record["n_samples"] == x.size and record["fs_hz"] == FS_HZ and record["rpm"] == RPM
    assert record["source_format"] == "raw" and record["units"] == "g"
    assert record["duration_s"] == pytest.approx(x.size / FS_HZ)
    assert record["diagnosis_status"] == "pending" and record["diagnosis"] is None
    y = _samples(client, auth, record["id"])
    assert y.dtype == np.float32 and record["dtype"] == "float32"
    assert y.tobytes() == x.tobytes()


def test_raw_float64_body_round_trips_to_identical_samples(client, auth) -> None:
    x = np.random.default_rng(1).standard_normal(int(1.2 * FS_HZ))
    response = _post_raw(client, auth, x, dtype="float64")
    assert response.status_code == 201, response.text
    np.testing.assert_array_equal(_samples(client, auth, response.json()["id"]), x)


FORMATS = ["npy", "npz", "json", "wav", "csv", "mat"]


def _needs_reader(fmt: str) -> None:
    from service.readers import _dispatch

    encoders = importlib.import_module("tests.service.readers.bcm_encoders")
    if fmt not in _dispatch.DECODERS or not hasattr(encoders, f"encode_{fmt}"):
        pytest.skip(f"no {fmt} reader yet")


@pytest.mark.parametrize("fmt", FORMATS)
def test_file_body_with_its_content_type_round_trips(client, auth, fmt: str) -> None:
    _needs_reader(fmt)
    x = _signal(seed=3)
    body, content_type, _ = _encoded(fmt, x)
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        content=body,
        headers={**auth, "Content-Type": content_type},
    )
    assert response.status_code == 201, response.text
    assert response.json()["source_format"].startswith(fmt)
    np.testing.assert_array_equal(_samples(client, auth, response.json()["id"]), x)


@pytest.mark.parametrize("fmt", FORMATS)
def test_multipart_upload_round_trips(client, auth, fmt: str) -> None:
    _needs_reader(fmt)
    x = _signal(seed=4)
    body, _, filename = _encoded(fmt, x)
    response = client.post(
        "/v1/records",
        params={"rpm": RPM},
        data={"bearing": BEARING, "fs_hz": str(FS_HZ)},
        files={"file": (filename, body, "application/octet-stream")},
        headers=auth,
    )
    assert response.status_code == 201, response.text
    np.testing.assert_array_equal(_samples(client, auth, response.json()["id"]), x)


def test_json_record_carries_its_metadata(client, auth) -> None:
    x = _signal(seed=5)
    measured_at = "2026-11-01T08:00:00+01:00"
    response = client.post(
        "/v1/records",
        json={
            "samples": x.tolist(),
            "fs_hz": FS_HZ,
            "rpm": 1750,
            "bearing": BEARING,
            "load_n": 900,
            "measured_at": measured_at,
            "units": "m/s^2",
        },
        headers=auth,
    )
    assert response.status_code == 201, response.text
    record = response.json()
    assert (record["rpm"], record["load_n"], record["units"]) == (1750, 900, "m/s^2")
    assert record["measured_at"].startswith("2026-11-01T07:00:00")
    np.testing.assert_array_equal(_samples(client, auth, record["id"]), x)


def test_npz_gives_its_sampling_rate(client, auth) -> None:
    x = _signal(seed=6)
    body, content_type, _ = _encoded("npz", x)
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "rpm": RPM},
        content=body,
        headers={**auth, "Content-Type": content_type},
    )
    assert response.status_code == 201, response.text
    assert response.json()["fs_hz"] == FS_HZ


def test_rejects_fs_hz_contradicting_the_file(client, auth) -> None:
    body, content_type, _ = _encoded("npz", _signal())
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "rpm": RPM, "fs_hz": 48_000},
        content=body,
        headers={**auth, "Content-Type": content_type},
    )
    _problem(response, 422, "fs_hz=48000 contradicts", "12000")


def test_rejects_metadata_given_twice_differently(client, auth) -> None:
    response = client.post(
        "/v1/records",
        params={"bearing": BEARING, "rpm": 1000},
        json={"samples": _signal().tolist(), "fs_hz": FS_HZ, "rpm": 1797},
        headers=auth,
    )
    _problem(response, 422, "rpm is given twice")

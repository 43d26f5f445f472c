from __future__ import annotations

import errno
import hashlib
import importlib
import io
import json
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest

from service.readers import CHUNK_SAMPLES
from tests.service.conftest import add_diagnosis_row, bearer

FS_HZ = 12_000.0
RPM = 1797.0
BEARING = "6205-2RS JEM SKF"
RAW = "application/octet-stream"


@pytest.fixture(autouse=True)
def _store_only(app, settings):  # type: ignore[no-untyped-def]
    # the diagnosis engine has its own tests; here a record is only stored (pending)
    app.state.settings = settings.model_copy(update={"diagnose_on_ingest": False})


def _limits(app, **changes) -> None:  # type: ignore[no-untyped-def]
    app.state.settings = app.state.settings.model_copy(update=changes)


def _signal(duration_s: float = 1.5, *, seed: int = 0) -> np.ndarray:
    # float32-representable, so every format (WAV float32 included) holds it exactly
    rng = np.random.default_rng(seed)
    return rng.standard_normal(int(duration_s * FS_HZ)).astype(np.float32)


def _post_raw(client, auth, samples: np.ndarray, headers=None, **params):  # type: ignore[no-untyped-def]
    query = {"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM, **params}
    query = {k: v for k, v in query.items() if v is not None}
    return client.post(
        "/v1/records",
        params=query,
        content=samples.tobytes(),
        headers={**auth, "Content-Type": RAW, **(headers or {})},
    )


def _samples(client, auth, record_id: str) -> np.ndarray:
    response = client.get(f"/v1/records/{record_id}/samples", headers=auth)
    assert response.status_code == 200
    assert response.headers["content-type"] == "application/x-npy"
    return np.load(io.BytesIO(response.content), allow_pickle=False)


def _problem(response, status: int, *fragments: str) -> None:  # type: ignore[no-untyped-def]
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    detail = response.json()["detail"]
    for fragment in fragments:
        assert fragment in detail, detail


# --- formats -------------------------------------------------------------------------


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
    assert y.dtype == np.float64
    np.testing.assert_array_equal(y, x.astype(np.float64))


def test_raw_float64_body_round_trips_to_identical_samples(client, auth) -> None:
    x = np.random.default_rng(1).standard_normal(int(1.2 * FS_HZ))
    response = _post_raw(client, auth, x, dtype="float64")
    assert response.status_code == 201, response.text
    np.testing.assert_array_equal(_samples(client, auth, response.json()["id"]), x)


def _encoded(fmt: str, x: np.ndarray) -> tuple[bytes, str, str]:
    """The record encoded as a client would: body, content type and file name."""
    encoders = importlib.import_module("tests.service.readers.bcm_encoders")
    if fmt == "wav":
        return encoders.encode_wav(x, int(FS_HZ)), "audio/wav", "r.wav"
    if fmt == "csv":
        return encoders.encode_csv(x), "text/csv", "r.csv"
    if fmt == "mat":
        return (
            encoders.encode_mat({"X097_DE_time": x[:, None].astype(np.float64)}),
            ("application/x-matlab-data"),
            "r.mat",
        )
    if fmt == "npz":
        return encoders.encode_npz(x, fs=np.float64(FS_HZ)), "application/x-npz", "r.npz"
    if fmt == "json":
        return encoders.encode_json(x), "application/json", "r.json"
    assert fmt == "npy"
    return encoders.encode_npy(x), "application/x-npy", "r.npy"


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


# --- bad input -----------------------------------------------------------------------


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


# --- points, storage ---------------------------------------------------------------


def _point(client, auth, load_n: float | None = 1500.0) -> dict:  # type: ignore[no-untyped-def]
    asset = client.post("/v1/assets", headers=auth, json={"name": "fan 2"}).json()
    point = client.post(
        f"/v1/assets/{asset['id']}/points",
        headers=auth,
        json={"name": "DE", "bearing": BEARING, "direction": "vertical", "load_n": load_n},
    )
    return point.json()


def test_record_at_a_point_takes_its_bearing_asset_and_load(client, auth) -> None:
    point = _point(client, auth)
    response = _post_raw(client, auth, _signal(), bearing=None, point_id=point["id"])
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["point_id"] == point["id"] and record["asset_id"] == point["asset_id"]
    assert record["bearing"] == BEARING and record["load_n"] == 1500.0
    explicit = _post_raw(client, auth, _signal(), bearing=None, point_id=point["id"], load_n=10)
    assert explicit.json()["load_n"] == 10


def test_rejects_another_organizations_point(client, auth, other_auth) -> None:
    point = _point(client, other_auth)
    response = _post_raw(client, auth, _signal(), bearing=None, point_id=point["id"])
    _problem(response, 422, "no such measurement point")


def test_stored_blob_matches_the_row_hash(client, app, auth) -> None:
    from service.db import session_scope
    from service.orm.records import Record
    from service.storage import BlobStore

    record = _post_raw(client, auth, _signal()).json()
    store = BlobStore(app.state.settings.blob_dir)
    with session_scope(app.state.engine) as session:
        row = session.get(Record, __import__("uuid").UUID(record["id"]))
        assert row is not None
        assert store.sha256_of(row.blob_key) == row.blob_sha256 == record["samples_sha256"]
    response = client.get(f"/v1/records/{record['id']}/samples", headers=auth)
    assert hashlib.sha256(response.content).hexdigest() == record["samples_sha256"]


def _blob_files(app) -> list:  # type: ignore[no-untyped-def]
    """Every file of the blob store, its tmp dir (uploads, staged samples) included."""
    return sorted(p for p in app.state.settings.blob_dir.rglob("*") if p.is_file())


@pytest.mark.parametrize("where", ["staging", "adopting"])
@pytest.mark.parametrize("fmt", ["raw", "npz"])
def test_no_row_and_no_file_when_the_blob_cannot_be_written(
    client, app, auth, monkeypatch, where: str, fmt: str
) -> None:
    from service.storage import blobs

    def full_after_the_header(self, data):  # type: ignore[no-untyped-def]
        if self.n_bytes:
            raise OSError(errno.ENOSPC, "No space left on device")
        return write(self, data)

    def failed_fsync(path, **_):  # type: ignore[no-untyped-def]
        raise OSError(errno.EIO, "Input/output error")

    write = blobs._HashingWriter.write
    if where == "staging":
        monkeypatch.setattr(blobs._HashingWriter, "write", full_after_the_header)
    else:
        monkeypatch.setattr(blobs, "_fsync", failed_fsync)
    x = _signal(3 * CHUNK_SAMPLES / FS_HZ)
    if fmt == "raw":
        response = _post_raw(client, auth, x)
    else:
        body, content_type, _ = _encoded("npz", x)
        response = client.post(
            "/v1/records",
            params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
            content=body,
            headers={**auth, "Content-Type": content_type},
        )
    strerror = "No space left" if where == "staging" else "Input/output error"
    _problem(response, 507, "could not be stored", strerror, "nothing was recorded")
    monkeypatch.undo()
    assert client.get("/v1/records", headers=auth).json()["items"] == []
    assert _blob_files(app) == []


def test_upload_temp_files_are_removed(client, app, auth) -> None:
    _post_raw(client, auth, _signal())
    _post_raw(client, auth, _signal(0.1))
    tmp = app.state.settings.blob_dir / "tmp"
    assert list(tmp.iterdir()) == []


# --- idempotency ---------------------------------------------------------------------


def test_idempotent_retry_returns_the_first_record(client, auth) -> None:
    x = _signal()
    first = _post_raw(client, auth, x, headers={"Idempotency-Key": "abc-1"})
    again = _post_raw(client, auth, x, headers={"Idempotency-Key": "abc-1"})
    assert first.status_code == again.status_code == 201
    assert again.json() == first.json()
    assert again.headers["idempotent-replayed"] == "true"
    assert len(client.get("/v1/records", headers=auth).json()["items"]) == 1


def test_idempotency_key_reused_for_another_record_is_422(client, auth) -> None:
    _post_raw(client, auth, _signal(seed=1), headers={"Idempotency-Key": "k"})
    again = _post_raw(client, auth, _signal(seed=2), headers={"Idempotency-Key": "k"})
    _problem(again, 422, "Idempotency-Key 'k' was already used")


def test_idempotency_keys_are_per_organization(client, auth, other_auth) -> None:
    x = _signal()
    a = _post_raw(client, auth, x, headers={"Idempotency-Key": "same"}).json()
    b = _post_raw(client, other_auth, x, headers={"Idempotency-Key": "same"}).json()
    assert a["id"] != b["id"]


def test_concurrent_duplicates_resolve_to_one_record(client, auth) -> None:
    x = _signal()
    with ThreadPoolExecutor(max_workers=4) as pool:
        responses = list(
            pool.map(
                lambda _: _post_raw(client, auth, x, headers={"Idempotency-Key": "race"}),
                range(4),
            )
        )
    assert [r.status_code for r in responses] == [201] * 4
    assert len({r.json()["id"] for r in responses}) == 1
    assert len(client.get("/v1/records", headers=auth).json()["items"]) == 1


# --- long raw bodies, streamed to their blob -------------------------------------------


def _long_signal(dtype: str, *, seed: int = 3) -> np.ndarray:
    # over two chunks and a part one: the chunking and the last chunk are exercised
    n = 2 * CHUNK_SAMPLES + 1234
    return np.random.default_rng(seed).standard_normal(n).astype(dtype)


def _row(app, record_id: str):  # type: ignore[no-untyped-def]
    import uuid

    from service.db import session_scope
    from service.orm.records import Record

    with session_scope(app.state.engine) as session:
        row = session.get(Record, uuid.UUID(record_id))
        assert row is not None
        session.expunge(row)
        return row


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_streamed_raw_body_is_stored_as_np_save_writes_its_samples(
    client, app, auth, dtype: str
) -> None:
    x = _long_signal(dtype)
    response = _post_raw(client, auth, x, dtype=dtype)
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["n_samples"] == x.size and record["source_format"] == "raw"
    expected = io.BytesIO()
    np.save(expected, x.astype(np.float64), allow_pickle=False)
    got = client.get(f"/v1/records/{record['id']}/samples", headers=auth)
    assert got.content == expected.getvalue()
    assert record["samples_sha256"] == hashlib.sha256(expected.getvalue()).hexdigest()
    np.testing.assert_array_equal(_samples(client, auth, record["id"]), x.astype(np.float64))
    row = _row(app, record["id"])
    blob = app.state.settings.blob_dir / row.blob_key
    assert blob.read_bytes() == expected.getvalue() and row.blob_bytes == blob.stat().st_size
    # the Idempotency-Key fingerprint is the one rows stored before streaming hold: the
    # resolved metadata, then the float64 samples
    resolved = {
        "point_id": None,
        "bearing": row.bearing_name,
        "bearing_id": row.bearing_id,
        "fs_hz": FS_HZ,
        "rpm": RPM,
        "load_n": None,
        "units": "g",
        "measured_at": None,
    }
    fingerprint = hashlib.sha256(json.dumps(resolved, sort_keys=True, default=str).encode())
    fingerprint.update(x.astype(np.float64).tobytes())
    assert row.request_sha256 == fingerprint.hexdigest()
    assert list((app.state.settings.blob_dir / "tmp").iterdir()) == []


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ({-1: np.nan}, f"raw: body: sample {2 * CHUNK_SAMPLES + 1233} is NaN"),
        ({-5: np.inf}, f"raw: body: sample {2 * CHUNK_SAMPLES + 1229} is +inf"),
        (
            {7: -np.inf, -1: np.nan},
            "raw: body: sample 7 is -inf (and 1 more non-finite samples)",
        ),
    ],
)
def test_non_finite_sample_in_the_last_chunk_is_422_leaving_no_row_or_file(
    client, app, auth, bad: dict, message: str
) -> None:
    x = _long_signal("float32")
    for index, value in bad.items():
        x[index] = value
    response = _post_raw(client, auth, x)
    _problem(response, 422, message)
    assert response.json()["detail"] == message
    assert client.get("/v1/records", headers=auth).json()["items"] == []
    assert _blob_files(app) == []


def test_idempotent_retry_of_a_streamed_body_returns_the_first_record(client, app, auth) -> None:
    x = _long_signal("float32")
    first = _post_raw(client, auth, x, headers={"Idempotency-Key": "long-1"})
    again = _post_raw(client, auth, x, headers={"Idempotency-Key": "long-1"})
    assert first.status_code == again.status_code == 201, again.text
    assert again.json() == first.json() and again.headers["idempotent-replayed"] == "true"
    # the same samples as a .npz body (decoded whole) are the same request
    body, content_type, _ = _encoded("npz", x)
    as_npz = client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        content=body,
        headers={**auth, "Content-Type": content_type, "Idempotency-Key": "long-1"},
    )
    assert as_npz.status_code == 201, as_npz.text
    assert as_npz.json() == first.json() and as_npz.headers["idempotent-replayed"] == "true"
    other = x.copy()
    other[-1] += 1.0
    different = _post_raw(client, auth, other, headers={"Idempotency-Key": "long-1"})
    _problem(different, 422, "Idempotency-Key 'long-1' was already used")
    assert len(client.get("/v1/records", headers=auth).json()["items"]) == 1
    # the replays' staged copies are gone: one blob, nothing in tmp
    assert [p.name for p in _blob_files(app)] == [f"{first.json()['id']}.npy"]


# --- reading and listing -------------------------------------------------------------


def test_gets_a_record(client, auth) -> None:
    created = _post_raw(client, auth, _signal()).json()
    got = client.get(f"/v1/records/{created['id']}", headers=auth)
    assert got.status_code == 200 and got.json() == created


def test_unknown_record_is_404(client, auth) -> None:
    missing = "00000000-0000-4000-8000-000000000000"
    _problem(client.get(f"/v1/records/{missing}", headers=auth), 404, missing)
    assert client.get(f"/v1/records/{missing}/samples", headers=auth).status_code == 404


def _at(hour: int) -> str:
    return datetime(2026, 12, 1, hour, tzinfo=UTC).isoformat()


def test_lists_records_filtered_by_point_asset_and_time(client, auth) -> None:
    point = _point(client, auth)
    at_point = [
        _post_raw(
            client, auth, _signal(), bearing=None, point_id=point["id"], measured_at=_at(h)
        ).json()["id"]
        for h in (1, 2, 3)
    ]
    _post_raw(client, auth, _signal(), measured_at=_at(4))

    def ids(**params) -> list[str]:  # type: ignore[no-untyped-def]
        response = client.get("/v1/records", headers=auth, params=params)
        assert response.status_code == 200, response.text
        return [r["id"] for r in response.json()["items"]]

    assert ids(point_id=point["id"]) == at_point[::-1]
    assert ids(asset_id=point["asset_id"]) == at_point[::-1]
    assert ids(since=_at(2), until=_at(3), point_id=point["id"]) == [at_point[1]]
    assert len(ids()) == 4


def test_pagination_is_stable_under_inserts(client, auth) -> None:
    first_ids = [
        _post_raw(client, auth, _signal(), measured_at=_at(h)).json()["id"] for h in range(1, 8)
    ]
    expected = first_ids[::-1]
    seen: list[str] = []
    cursor = None
    page_no = 0
    while True:
        params = {"limit": 3, **({"cursor": cursor} if cursor else {})}
        page = client.get("/v1/records", headers=auth, params=params).json()
        seen += [r["id"] for r in page["items"]]
        # records arriving meanwhile, newer and older than the page, change nothing
        _post_raw(client, auth, _signal(), measured_at=_at(20 + page_no))
        page_no += 1
        cursor = page["next_cursor"]
        if cursor is None:
            break
    older = [r for r in seen if r not in expected]
    assert [r for r in seen if r in expected] == expected
    assert older == [] and len(seen) == len(set(seen))


def test_rejects_a_forged_cursor(client, auth) -> None:
    _problem(client.get("/v1/records?cursor=bm9wZQ", headers=auth), 422, "cursor")


def test_lists_records_by_latest_verdict(client, app, auth) -> None:
    a = _post_raw(client, auth, _signal(), measured_at=_at(1)).json()
    b = _post_raw(client, auth, _signal(), measured_at=_at(2)).json()
    # a was outer, then re-diagnosed healthy; b is outer
    add_diagnosis_row(app, a["id"], "outer", datetime(2026, 12, 2, 0, 1, tzinfo=UTC))
    add_diagnosis_row(app, a["id"], "healthy", datetime(2026, 12, 2, 0, 2, tzinfo=UTC))
    add_diagnosis_row(app, b["id"], "outer", datetime(2026, 12, 2, 0, 3, tzinfo=UTC))

    def ids(verdict: str) -> list[str]:
        response = client.get("/v1/records", headers=auth, params={"verdict": verdict})
        assert response.status_code == 200, response.text
        return [r["id"] for r in response.json()["items"]]

    assert ids("outer") == [b["id"]]
    assert ids("healthy") == [a["id"]]
    assert ids("inner") == []
    got = client.get(f"/v1/records/{a['id']}", headers=auth).json()
    assert got["diagnosis_status"] == "done" and got["diagnosis"]["verdict"] == "healthy"
    _problem(client.get("/v1/records?verdict=broken", headers=auth), 422, "verdict")


def test_failed_diagnosis_leaves_the_record_stored(
    client, app, settings, auth, monkeypatch
) -> None:
    import service.diagnoses.service as diagnoses

    def broken(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise RuntimeError("engine down")

    monkeypatch.setattr(diagnoses, "run_diagnosis", broken)
    # diagnose on ingest; the first failure goes back to the queue, the last is final
    app.state.settings = settings.model_copy(update={"diagnosis_attempts": 2})
    response = _post_raw(client, auth, _signal())
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["diagnosis_status"] == "pending" and record["diagnosis"] is None
    got = client.get(f"/v1/records/{record['id']}", headers=auth).json()
    assert got["diagnosis_status"] == "pending"
    np.testing.assert_array_equal(_samples(client, auth, record["id"]), _signal().astype(float))
    app.state.settings = settings.model_copy(update={"diagnosis_attempts": 1})
    last = _post_raw(client, auth, _signal(seed=1)).json()
    assert last["diagnosis_status"] == "failed" and last["diagnosis"] is None
    got = client.get(f"/v1/records/{last['id']}", headers=auth).json()
    assert got["diagnosis_status"] == "failed"


# --- end to end ----------------------------------------------------------------------


@pytest.mark.slow
def test_cwru_record_posted_end_to_end_gets_its_label(client, app, settings, cwru_dir) -> None:
    import csv

    app.state.settings = settings  # diagnose on ingest, as in production
    with (cwru_dir / "manifest.csv").open() as f:
        rows = list(csv.DictReader(f))
    row = next(r for r in rows if r["file"] == "12k_DE_IR007_0_105.npz")
    key = bearer(_write_key(app))
    response = client.post(
        "/v1/records",
        params={"bearing": row["bearing_model"], "rpm": row["rpm"]},
        content=(cwru_dir / row["file"]).read_bytes(),
        headers={**key, "Content-Type": "application/x-npz"},
    )
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["fs_hz"] == float(row["fs"]) and record["n_samples"] == int(row["n_samples"])
    assert record["diagnosis_status"] == "done", record
    assert record["diagnosis"]["verdict"] == row["label"] == "inner"
    again = client.get(f"/v1/records/{record['id']}", headers=key).json()
    assert again["diagnosis"]["verdict"] == "inner"


def _write_key(app) -> str:  # type: ignore[no-untyped-def]
    from tests.service.conftest import make_key

    return make_key(app, org="cwru")

"""Where a record is stored: its point, its blob (streamed for long raw bodies), nothing
left behind when storing fails."""

from __future__ import annotations

import errno
import hashlib
import io
import json

import numpy as np
import pytest

from service.readers import CHUNK_SAMPLES
from tests.service.records.records_support import (
    BEARING,
    FS_HZ,
    RPM,
    _encoded,
    _point,
    _post_raw,
    _problem,
    _row,
    _samples,
    _signal,
)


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


def _long_signal(dtype: str, *, seed: int = 3) -> np.ndarray:
    # over two chunks and a part one: the chunking and the last chunk are exercised
    n = 2 * CHUNK_SAMPLES + 1234
    return np.random.default_rng(seed).standard_normal(n).astype(dtype)


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_streamed_raw_body_is_stored_as_np_save_writes_its_samples(
    client, app, auth, dtype: str
) -> None:
    x = _long_signal(dtype)
    response = _post_raw(client, auth, x, dtype=dtype)
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["n_samples"] == x.size and record["source_format"] == "raw"
    assert record["dtype"] == dtype
    expected = io.BytesIO()
    np.save(expected, x, allow_pickle=False)
    got = client.get(f"/v1/records/{record['id']}/samples", headers=auth)
    assert got.content == expected.getvalue()
    assert record["samples_sha256"] == hashlib.sha256(expected.getvalue()).hexdigest()
    np.testing.assert_array_equal(_samples(client, auth, record["id"]), x)
    row = _row(app, record["id"])
    blob = app.state.settings.blob_dir / row.blob_key
    assert blob.read_bytes() == expected.getvalue() and row.blob_bytes == blob.stat().st_size
    # the Idempotency-Key fingerprint is the one rows stored before streaming (and before
    # samples kept their dtype) hold: the resolved metadata, then the float64 samples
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

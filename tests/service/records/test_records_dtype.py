"""A record keeps the float type it was uploaded in: stored, said in its JSON, downloaded
bit for bit; integers, scaled PCM and text come back as float64."""

from __future__ import annotations

import hashlib
import importlib
import io
from typing import Any

import numpy as np
import pytest

from tests.service.conftest import bearer, make_key
from tests.service.records.records_support import BEARING, FS_HZ, RPM, _post_raw, _row, _samples
from tests.ui.conftest import sign_in

encoders = importlib.import_module("tests.service.readers.bcm_encoders")


def _values(dtype: str, *, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = int(1.5 * FS_HZ)
    if np.dtype(dtype).kind == "i":
        info = np.iinfo(dtype)
        return rng.integers(info.min, info.max, n, endpoint=True).astype(dtype)
    return (rng.standard_normal(n) * 3.0).astype(dtype)


def _post_file(client, auth, body: bytes, content_type: str):  # type: ignore[no-untyped-def]
    return client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": RPM},
        content=body,
        headers={**auth, "Content-Type": content_type},
    )


def _check_download(client, auth, record: dict[str, Any], expected: np.ndarray) -> bytes:  # type: ignore[no-untyped-def]
    """The download is a .npy of the record's dtype holding ``expected`` bit for bit, and
    the record's hash is that of the body."""
    response = client.get(f"/v1/records/{record['id']}/samples", headers=auth)
    assert response.status_code == 200
    y = np.load(io.BytesIO(response.content), allow_pickle=False)
    assert y.dtype == expected.dtype == np.dtype(record["dtype"]).newbyteorder("<")
    assert y.tobytes() == expected.tobytes()
    assert hashlib.sha256(response.content).hexdigest() == record["samples_sha256"]
    assert response.headers["etag"] == f'"{record["samples_sha256"]}"'
    return response.content


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_raw_body_downloads_bit_exactly_in_its_dtype(client, app, auth, dtype: str) -> None:
    x = _values(dtype)
    response = _post_raw(client, auth, x, dtype=dtype)
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["dtype"] == dtype
    body = _check_download(client, auth, record, x)
    row = _row(app, record["id"])
    assert row.dtype == dtype
    # the blob is what np.save writes of the upload: a float32 one is half a float64 one
    expected = io.BytesIO()
    np.save(expected, x, allow_pickle=False)
    assert body == expected.getvalue() == (app.state.settings.blob_dir / row.blob_key).read_bytes()
    assert row.blob_bytes == len(body) == 128 + x.size * x.itemsize


@pytest.mark.parametrize(
    ("stored", "kept"),
    [
        ("<f2", "<f2"),
        ("<f4", "<f4"),
        (">f4", "<f4"),
        ("<f8", "<f8"),
        (">f8", "<f8"),
        ("<i2", "<f8"),
        ("<i4", "<f8"),
    ],
)
def test_npy_body_keeps_its_float_type_and_turns_integers_to_float64(
    client, auth, stored: str, kept: str
) -> None:
    x = _values(np.dtype(stored).name).astype(stored)
    response = _post_file(client, auth, encoders.encode_npy(x), "application/x-npy")
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["dtype"] == np.dtype(kept).name
    _check_download(client, auth, record, x.astype(kept))


@pytest.mark.parametrize(
    ("fmt", "dtype", "kept"),
    [
        ("npz", "float32", "float32"),
        ("npz", "float16", "float16"),
        ("npz", "int16", "float64"),
        ("wav", "float32", "float32"),
        ("wav", "float64", "float64"),
        ("mat", "float32", "float32"),  # MATLAB single
        ("mat", "float64", "float64"),
        ("csv", "float32", "float64"),  # text
        ("json", "float32", "float64"),
    ],
)
def test_decoded_formats_keep_their_float_type(
    client, auth, fmt: str, dtype: str, kept: str
) -> None:
    x = _values(dtype)
    body, content_type = {
        "npz": lambda: (encoders.encode_npz(x), "application/x-npz"),
        "wav": lambda: (encoders.encode_wav(x, int(FS_HZ)), "audio/wav"),
        "mat": lambda: (encoders.encode_mat({"acc": x[:, None]}), "application/x-matlab-data"),
        "csv": lambda: (encoders.encode_csv(x), "text/csv"),
        "json": lambda: (encoders.encode_json(x), "application/json"),
    }[fmt]()
    response = _post_file(client, auth, body, content_type)
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["dtype"] == kept
    _check_download(client, auth, record, x.astype(kept))


@pytest.mark.parametrize(("pcm", "full_scale"), [("int16", 2**15), ("int32", 2**31)])
def test_pcm_wav_downloads_as_float64_at_full_scale_one(
    client, auth, pcm: str, full_scale: int
) -> None:
    x = _values(pcm)
    response = _post_file(client, auth, encoders.encode_wav(x, int(FS_HZ)), "audio/wav")
    assert response.status_code == 201, response.text
    record = response.json()
    assert record["dtype"] == "float64"
    _check_download(client, auth, record, x.astype(np.float64) / full_scale)


def test_console_download_is_the_stored_float32_file(client, app) -> None:
    key = make_key(app)
    x = _values("float32")
    record = _post_raw(client, bearer(key), x).json()
    api = client.get(f"/v1/records/{record['id']}/samples", headers=bearer(key)).content
    sign_in(client, key)
    console = client.get(f"/ui/records/{record['id']}/samples")
    assert console.status_code == 200
    assert console.content == api
    assert np.load(io.BytesIO(console.content)).tobytes() == x.tobytes()


def test_record_json_says_the_dtype_everywhere_it_is_listed(client, auth) -> None:
    first = _post_raw(client, auth, _values("float32")).json()
    second = _post_raw(client, auth, _values("float64"), dtype="float64").json()
    items = {r["id"]: r["dtype"] for r in client.get("/v1/records", headers=auth).json()["items"]}
    assert items == {first["id"]: "float32", second["id"]: "float64"}
    assert client.get(f"/v1/records/{first['id']}", headers=auth).json()["dtype"] == "float32"


def test_a_float32_upload_and_its_float64_retry_are_one_request(client, auth) -> None:
    # the Idempotency-Key fingerprint hashes the float64 values, whatever type is stored
    x = _values("float32")
    first = _post_raw(client, auth, x, headers={"Idempotency-Key": "k-32"})
    assert first.status_code == 201 and first.json()["dtype"] == "float32"
    again = _post_file(
        client,
        {**auth, "Idempotency-Key": "k-32"},
        encoders.encode_npy(x.astype(np.float64)),
        "application/x-npy",
    )
    assert again.status_code == 201, again.text
    assert again.headers["idempotent-replayed"] == "true"
    assert again.json() == first.json()
    assert _samples(client, auth, first.json()["id"]).dtype == np.float32

"""Hostile uploads: files that try to make the server read other files, decode past its
memory, or echo megabytes back; and the small validation faults a probe found."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "readers"))
from bcm_hostile import (
    h5_external,
    h5_external_link,
    h5_plugin_filter,
    h5_soft_link,
    h5_virtual,
)

BEARING = "6205-2RS JEM SKF"
QUERY = {"bearing": BEARING, "rpm": 1797}
HDF5 = "application/x-hdf5"


@pytest.fixture(autouse=True)
def _store_only(app, settings):  # type: ignore[no-untyped-def]
    app.state.settings = settings.model_copy(update={"diagnose_on_ingest": False})


def _records(client, auth) -> list[dict]:  # type: ignore[no-untyped-def]
    response = client.get("/v1/records", headers=auth)
    assert response.status_code == 200
    return response.json()["items"]


def _post(client, auth, data: bytes, content_type: str = HDF5, **params):  # type: ignore[no-untyped-def]
    return client.post(
        "/v1/records",
        params={**QUERY, **params},
        content=data,
        headers={**auth, "Content-Type": content_type},
    )


def _assert_nothing_of(response, secret: bytes) -> None:  # type: ignore[no-untyped-def]
    """No run of 16 bytes of ``secret`` is in the answer (as bytes or as numbers)."""
    body = response.content
    for start in range(0, max(1, len(secret) - 16), 16):
        assert secret[start : start + 16] not in body
    assert b"root:" not in body


def _other_blob(client, other_auth, settings) -> Path:  # type: ignore[no-untyped-def]
    x = np.random.default_rng(3).standard_normal(12_000).astype(np.float32)
    response = client.post(
        "/v1/records",
        params={**QUERY, "fs_hz": 12000},
        content=x.tobytes(),
        headers={**other_auth, "Content-Type": "application/octet-stream"},
    )
    assert response.status_code == 201, response.text
    (blob,) = settings.data_dir.joinpath("blobs").rglob(f"{response.json()['id']}.npy")
    return blob


def _targets(client, other_auth, settings) -> list[Path]:  # type: ignore[no-untyped-def]
    targets = [Path("/etc/passwd"), _other_blob(client, other_auth, settings)]
    url = settings.database_url
    if url.startswith("sqlite:///"):
        targets.append(Path(url.removeprefix("sqlite:///")))
    return targets


def test_hdf5_external_storage_cannot_read_any_file_of_the_server(
    client, auth, other_auth, settings
) -> None:
    for target in _targets(client, other_auth, settings):
        secret = target.read_bytes()[:4096]
        response = _post(client, auth, h5_external(target, max(1500, len(secret))))
        assert 400 <= response.status_code < 500, (target, response.text)
        assert "external files" in response.json()["detail"]
        _assert_nothing_of(response, secret)
    assert _records(client, auth) == []


@pytest.mark.parametrize(
    ("build", "what"),
    [
        (h5_virtual, "virtual dataset"),
        (h5_external_link, "an external link"),
        (lambda tmp: h5_soft_link(), "a soft link"),
        (lambda tmp: h5_plugin_filter(), "HDF5 filter"),
    ],
    ids=["virtual", "external-link", "soft-link", "plugin-filter"],
)
def test_hdf5_that_points_outside_itself_is_422(client, auth, tmp_path, build, what) -> None:
    response = _post(client, auth, build(tmp_path))
    assert response.status_code == 422, response.text
    assert what in response.json()["detail"]
    assert b"secret-line" not in response.content
    assert _records(client, auth) == []


def test_hdf5_as_multipart_is_refused_the_same(client, auth) -> None:
    data = h5_external(Path("/etc/passwd"), 1500)
    response = client.post(
        "/v1/records",
        data={k: str(v) for k, v in QUERY.items()},
        files={"file": ("r.mat", io.BytesIO(data), "application/octet-stream")},
        headers=auth,
    )
    assert response.status_code == 422, response.text
    assert b"root:" not in response.content


def test_a_plain_hdf5_record_is_still_accepted(client, auth) -> None:
    import h5py

    x = np.random.default_rng(4).standard_normal(2000)
    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as h5:
        h5["X100_DE_time"] = x[:, None]
        h5["fs"] = np.array([[1000.0]])
    response = _post(client, auth, buffer.getvalue())
    assert response.status_code == 201, response.text
    assert response.json()["source_format"] == "mat73"
    samples = client.get(f"/v1/records/{response.json()['id']}/samples", headers=auth)
    np.testing.assert_array_equal(np.load(io.BytesIO(samples.content)), x)

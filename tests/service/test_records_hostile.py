"""Hostile uploads: files that try to make the server read other files, decode past its
memory, or echo megabytes back; and the small validation faults a probe found."""

from __future__ import annotations

import io
import json
import struct
import sys
import zipfile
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


def _post_file(client, auth, name: str, data: bytes, content_type: str):  # type: ignore[no-untyped-def]
    return client.post(
        "/v1/records",
        data={k: str(v) for k, v in QUERY.items()},
        files={"file": (name, io.BytesIO(data), content_type)},
        headers=auth,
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
    response = _post_file(client, auth, "r.mat", data, "application/octet-stream")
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


# --- item: every format within the limits, whatever the route ----------------------------


def _limits(app, **changes) -> None:  # type: ignore[no-untyped-def]
    app.state.settings = app.state.settings.model_copy(update=changes)


def _json_record(n: int) -> bytes:
    return json.dumps({"samples": [0.1234567] * n, "fs_hz": 12000}).encode()


def test_json_as_multipart_is_held_to_the_json_limit(client, app, auth) -> None:
    _limits(app, max_json_bytes=64 * 1024)
    data = _json_record(20_000)  # 200 KB, under the body limit, over the JSON one
    response = _post_file(client, auth, "r.json", data, "application/json")
    assert response.status_code == 413, response.text
    assert "BCM_MAX_JSON_BYTES" in response.json()["detail"]
    assert _records(client, auth) == []


def test_a_chunked_json_body_413_names_the_json_limit(client, app, auth) -> None:
    _limits(app, max_json_bytes=64 * 1024)
    data = _json_record(20_000)
    response = client.post(
        "/v1/records",
        params=QUERY,
        content=(data[i : i + 8192] for i in range(0, len(data), 8192)),
        headers={**auth, "Content-Type": "application/json"},
    )
    assert response.status_code == 413, response.text
    assert "BCM_MAX_JSON_BYTES" in response.json()["detail"]
    assert "BCM_MAX_BODY_BYTES" not in response.json()["detail"]


def _npz(**arrays: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def test_a_compressed_npz_counts_by_what_it_declares(client, app, auth) -> None:
    _limits(app, max_body_bytes=1024 * 1024)
    data = _npz(signal=np.zeros(2_000_000), fs=np.array(12000.0))  # 16 MB declared
    assert len(data) < 100_000
    response = _post(client, auth, data, "application/x-npz")
    assert response.status_code == 413, response.text
    detail = response.json()["detail"]
    assert "declare 16000" in detail and "BCM_MAX_BODY_BYTES" in detail
    assert _records(client, auth) == []


def test_an_npz_whose_header_outgrows_its_member_is_422_before_inflating(client, auth) -> None:
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (1_000_000,)}
    )
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("signal.npy", b"\x93NUMPY\x01\x00" + header.getvalue()[8:] + b"\0" * 64)
    response = _post(client, auth, buffer.getvalue(), "application/x-npz")
    assert response.status_code in (413, 422), response.text
    assert "declares" in response.json()["detail"]


# --- item: bounded error bodies ------------------------------------------------------------


@pytest.mark.parametrize(
    "body",
    [
        b"x" * 2_000_000 + b"\n",  # a 2 MB header and no data
        b",".join(b"column%d" % i for i in range(100_000)) + b"\n" + b"1," * 99_999 + b"1\n",
        b"a," * 1_000_000 + b"\n",
    ],
    ids=["long-header", "100k-columns", "2MB-line"],
)
def test_an_error_quotes_a_bounded_part_of_the_input(client, auth, body: bytes) -> None:
    response = _post(client, auth, body, "text/csv", fs_hz=12000)
    assert 400 <= response.status_code < 500, response.text[:500]
    assert len(response.content) < 5000, len(response.content)


def test_a_validation_error_quotes_a_bounded_name(client, auth) -> None:
    response = client.post("/v1/assets", json={"name": "a", "x" * 100_000: 1}, headers=auth)
    assert response.status_code == 422
    assert len(response.content) < 5000


# --- item: small validation faults ---------------------------------------------------------


def _raw_record(client, auth) -> str:  # type: ignore[no-untyped-def]
    x = np.random.default_rng(5).standard_normal(12_000).astype(np.float32)
    response = _post(client, auth, x.tobytes(), "application/octet-stream", fs_hz=12000)
    assert response.status_code == 201, response.text
    return response.json()["id"]


@pytest.mark.parametrize("load_n", ["NaN", 2e8, 0, -1])
def test_load_n_has_one_rule_and_one_message(client, auth, load_n) -> None:
    record_id = _raw_record(client, auth)
    rerun = client.post(f"/v1/records/{record_id}/diagnoses", json={"load_n": load_n}, headers=auth)
    upload = _post(
        client,
        auth,
        np.zeros(12_000, dtype=np.float32).tobytes(),
        "application/octet-stream",
        fs_hz=12000,
        load_n=load_n,
    )
    assert rerun.status_code == upload.status_code == 422, (rerun.text, upload.text)
    assert rerun.json()["errors"][0]["msg"] == upload.json()["errors"][0]["msg"]


def test_blank_names_are_422_everywhere(client, auth) -> None:
    assert client.post("/v1/assets", json={"name": " "}, headers=auth).status_code == 422
    response = _post(
        client, auth, np.zeros(12_000, np.float32).tobytes(), "application/octet-stream",
        fs_hz=12000, bearing=" ",
    )  # fmt: skip
    assert response.status_code == 422


_GEOMETRY = {"n_balls": 9, "ball_diameter_mm": 7.94, "pitch_diameter_mm": 39.04}


@pytest.mark.parametrize("name", ["pump\x00", "pump\x07", "a\nb"])
def test_control_characters_in_names_are_422(client, auth, name: str) -> None:
    assert client.post("/v1/assets", json={"name": name}, headers=auth).status_code == 422
    asset = client.post("/v1/assets", json={"name": "pump"}, headers=auth).json()
    point = {"name": name, "bearing": BEARING, "direction": "radial"}
    assert (
        client.post(f"/v1/assets/{asset['id']}/points", json=point, headers=auth).status_code == 422
    )
    bearing = {"name": name, **_GEOMETRY}
    assert client.post("/v1/bearings", json=bearing, headers=auth).status_code == 422
    described = {"name": "fan", "description": "a\x00b"}
    assert client.post("/v1/assets", json=described, headers=auth).status_code == 422
    response = _post(
        client, auth, np.zeros(12_000, np.float32).tobytes(), "application/octet-stream",
        fs_hz=12000, bearing=name,
    )  # fmt: skip
    assert response.status_code == 422, response.text


def test_a_bearing_ref_with_nul_is_404(client, auth) -> None:
    response = client.get("/v1/bearings/6205%00", headers=auth)
    assert response.status_code == 404, response.text


def test_a_bearing_named_with_a_slash_can_be_fetched_by_name(client, auth) -> None:
    created = client.post("/v1/bearings", json={"name": "ACME 6205/C3", **_GEOMETRY}, headers=auth)
    assert created.status_code == 201, created.text
    for path in ("/v1/bearings/ACME%206205%2FC3", "/v1/bearings/ACME 6205/C3"):
        response = client.get(path, headers=auth)
        assert response.status_code == 200, (path, response.text)
        assert response.json()["name"] == "ACME 6205/C3"


def _wav(n_channels: int, bits: int, block: int) -> bytes:
    fmt = struct.pack("<HHIIHH", 1, n_channels, 12000, 12000 * block, block, bits)
    data = b"\0" * 24000
    body = b"fmt " + struct.pack("<I", 16) + fmt + b"data" + struct.pack("<I", len(data)) + data
    return b"RIFF" + struct.pack("<I", 4 + len(body)) + b"WAVE" + body


@pytest.mark.parametrize(
    ("n_channels", "bits", "block", "match"),
    [
        (65535, 16, 65534, "65535 channels of 16 bits"),
        (1, 0, 2, "0 bits per sample"),
        (1, 16, 0, "the header says 0"),
        (0, 16, 2, "0 channels"),
    ],
)
def test_a_wav_whose_fmt_chunk_disagrees_is_422(client, auth, n_channels, bits, block, match):  # type: ignore[no-untyped-def]
    response = _post(client, auth, _wav(n_channels, bits, block), "audio/wav", channel="0")
    assert response.status_code == 422, response.text
    assert match in response.json()["detail"]


@pytest.mark.parametrize(
    ("content_type", "data"),
    [
        ("application/octet-stream", np.zeros(12_000, np.float32).tobytes()),
        ("application/json", json.dumps({"samples": [0.0] * 12_000}).encode()),
    ],
)
def test_channel_for_a_single_series_body_is_422(client, auth, content_type, data) -> None:
    response = _post(client, auth, data, content_type, fs_hz=12000, channel="1")
    assert response.status_code == 422, response.text
    assert "leave channel out" in response.json()["detail"]

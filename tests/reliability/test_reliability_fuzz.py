"""Arbitrary bytes to ``POST /v1/records`` never produce a 5xx (hypothesis, in process).

Bodies are random bytes, or a valid record of each format (raw, .npy, .npz, .wav, .csv,
.mat v5, .mat v7.3, JSON) truncated, with bytes flipped or spliced, sent as the body with
any content type or as a multipart file. Whatever comes in, the answer is a 201 with a
readable record or a problem+json 4xx.
"""

from __future__ import annotations

import io
import json
from collections import Counter
from collections.abc import Iterator
from functools import cache
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

FS_HZ = 1000
N = 1200
BEARING = "6205-2RS JEM SKF"
CONTENT_TYPES = (
    "application/octet-stream",
    "application/x-npy",
    "application/x-npz",
    "application/zip",
    "audio/wav",
    "text/csv",
    "text/plain",
    "application/x-matlab-data",
    "application/x-hdf5",
    "application/json",
    "image/png",
    "",
)


@cache
def _valid_files() -> dict[str, bytes]:
    import h5py
    import scipy.io
    import scipy.io.wavfile

    samples = np.random.default_rng(3).normal(size=N)
    files: dict[str, bytes] = {"raw": samples.astype("<f4").tobytes()}
    buffer = io.BytesIO()
    np.save(buffer, samples)
    files["npy"] = buffer.getvalue()
    buffer = io.BytesIO()
    np.savez(buffer, signal=samples, fs=FS_HZ)
    files["npz"] = buffer.getvalue()
    buffer = io.BytesIO()
    scipy.io.wavfile.write(buffer, FS_HZ, samples.astype(np.float32))
    files["wav"] = buffer.getvalue()
    files["csv"] = ("x\n" + "\n".join(f"{v:.6f}" for v in samples)).encode()
    buffer = io.BytesIO()
    scipy.io.savemat(buffer, {"signal": samples, "fs": float(FS_HZ)})
    files["mat"] = buffer.getvalue()
    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as h5:
        h5["signal"] = samples
        h5["fs"] = float(FS_HZ)
    files["mat73"] = buffer.getvalue()
    files["json"] = json.dumps(
        {"samples": samples.tolist(), "fs_hz": FS_HZ, "rpm": 1797, "bearing": BEARING}
    ).encode()
    return files


@st.composite
def _mutated(draw: st.DrawFn) -> bytes:
    base = _valid_files()[draw(st.sampled_from(sorted(_valid_files())))]
    data = bytearray(base)
    for _ in range(draw(st.integers(0, 4))):
        kind = draw(st.sampled_from(["truncate", "flip", "splice", "duplicate"]))
        if not data:
            break
        at = draw(st.integers(0, len(data) - 1))
        if kind == "truncate":
            del data[at:]
        elif kind == "flip":
            data[at] ^= draw(st.integers(1, 255))
        elif kind == "splice":
            data[at:at] = draw(st.binary(min_size=1, max_size=64))
        else:
            data[at:at] = data[at : at + draw(st.integers(1, 512))]
    return bytes(data)


_bodies = st.one_of(st.binary(max_size=4096), _mutated())
_queries = st.one_of(
    st.just({"bearing": BEARING, "fs_hz": FS_HZ, "rpm": 1797}),
    st.just({"bearing": BEARING, "rpm": 1797}),
    st.fixed_dictionaries(
        {"bearing": st.just(BEARING)},
        optional={
            "fs_hz": st.sampled_from(["1000", "0", "-5", "nan", "inf", "1e308", "x"]),
            "rpm": st.sampled_from(["1797", "0", "1e9", "nan"]),
            "dtype": st.sampled_from(["float32", "float64", "int8"]),
            "channel": st.sampled_from(["signal", "0", "DE", "nope"]),
            "units": st.sampled_from(["g", "m/s^2", "furlongs"]),
        },
    ),
)


@pytest.fixture(scope="module")
def fuzz_client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, str]]:
    from fastapi.testclient import TestClient

    from service.auth.service import create_key
    from service.config import Settings
    from service.db import migrate, session_scope
    from service.main import create_app

    root = tmp_path_factory.mktemp("fuzz")
    url = f"sqlite:///{root / 'fuzz.db'}"
    migrate(url)
    app = create_app(Settings(database_url=url, data_dir=root / "data", min_record_s=0.5))
    with session_scope(app.state.engine) as session:
        key = create_key(session, organization="fuzz", role="write").token
    with TestClient(app, raise_server_exceptions=False) as client:
        if "/v1/records" not in client.get("/openapi.json").json()["paths"]:
            pytest.skip("POST /v1/records is not in this build yet")
        yield client, key
    app.state.engine.dispose()
    print(f"\nfuzz: POST /v1/records answers {dict(sorted(STATUSES.items()))}")


STATUSES: Counter[int] = Counter()


def _post(client: Any, key: str, body: bytes, content_type: str, query: dict, multipart: bool):
    auth = {"Authorization": f"Bearer {key}"}
    if multipart:
        files = {"file": ("record.bin", body, content_type or "application/octet-stream")}
        return client.post("/v1/records", params=query, files=files, headers=auth)
    headers = {**auth, "Content-Type": content_type} if content_type else auth
    return client.post("/v1/records", params=query, content=body, headers=headers)


def _check(client: Any, key: str, response: Any) -> None:
    STATUSES[response.status_code] += 1
    assert response.status_code < 500, response.text[:500]
    if response.status_code == 201:
        record_id = response.json()["id"]
        samples = client.get(
            f"/v1/records/{record_id}/samples", headers={"Authorization": f"Bearer {key}"}
        )
        assert samples.status_code == 200
        stored = np.load(io.BytesIO(samples.content), allow_pickle=False)
        assert stored.size == response.json()["n_samples"]
        assert np.all(np.isfinite(stored))
    else:
        assert 400 <= response.status_code < 500, response.status_code
        assert response.headers["content-type"].startswith("application/problem+json")


_settings = dict(deadline=None, database=None, suppress_health_check=list(HealthCheck))


@settings(max_examples=150, **_settings)
@given(
    body=_bodies,
    content_type=st.sampled_from(CONTENT_TYPES),
    query=_queries,
    multipart=st.booleans(),
)
def test_arbitrary_bodies_never_give_a_5xx(
    fuzz_client: tuple[Any, str], body: bytes, content_type: str, query: dict, multipart: bool
) -> None:
    client, key = fuzz_client
    _check(client, key, _post(client, key, body, content_type, query, multipart))


@pytest.mark.slow
@settings(max_examples=2000, **_settings)
@given(
    body=_bodies,
    content_type=st.sampled_from(CONTENT_TYPES),
    query=_queries,
    multipart=st.booleans(),
)
def test_arbitrary_bodies_never_give_a_5xx_long(
    fuzz_client: tuple[Any, str], body: bytes, content_type: str, query: dict, multipart: bool
) -> None:
    client, key = fuzz_client
    _check(client, key, _post(client, key, body, content_type, query, multipart))


@pytest.mark.parametrize("fmt", ["raw", "npy", "npz", "wav", "csv", "mat", "mat73", "json"])
def test_each_unmutated_format_is_accepted(fuzz_client: tuple[Any, str], fmt: str) -> None:
    """The mutations start from files the service does accept (else the fuzz is shallow)."""
    client, key = fuzz_client
    content_type = {
        "raw": "application/octet-stream",
        "npy": "application/x-npy",
        "npz": "application/x-npz",
        "wav": "audio/wav",
        "csv": "text/csv",
        "mat": "application/x-matlab-data",
        "mat73": "application/x-matlab-data",
        "json": "application/json",
    }[fmt]
    query = {} if fmt == "json" else {"bearing": BEARING, "fs_hz": FS_HZ, "rpm": 1797}
    response = _post(client, key, _valid_files()[fmt], content_type, query, multipart=False)
    assert response.status_code == 201, (fmt, response.text[:300])

"""What the records tests share: a test signal, a raw POST, the stored samples, and the
check of a problem+json answer."""

from __future__ import annotations

import importlib
import io

import numpy as np

FS_HZ = 12_000.0
RPM = 1797.0
BEARING = "6205-2RS JEM SKF"
RAW = "application/octet-stream"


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


def _row(app, record_id: str):  # type: ignore[no-untyped-def]
    """The record's row, detached from its session."""
    import uuid

    from service.db import session_scope
    from service.orm.records import Record

    with session_scope(app.state.engine) as session:
        row = session.get(Record, uuid.UUID(record_id))
        assert row is not None
        session.expunge(row)
        return row


def _problem(response, status: int, *fragments: str) -> None:  # type: ignore[no-untyped-def]
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    detail = response.json()["detail"]
    for fragment in fragments:
        assert fragment in detail, detail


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


def _point(client, auth, load_n: float | None = 1500.0) -> dict:  # type: ignore[no-untyped-def]
    asset = client.post("/v1/assets", headers=auth, json={"name": "fan 2"}).json()
    point = client.post(
        f"/v1/assets/{asset['id']}/points",
        headers=auth,
        json={"name": "DE", "bearing": BEARING, "direction": "vertical", "load_n": load_n},
    )
    return point.json()

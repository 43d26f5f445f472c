from __future__ import annotations

import os
import time

import numpy as np
import pytest

from service.storage import BlobStore


def test_written_blob_round_trips_with_its_hash(tmp_path) -> None:
    store = BlobStore(tmp_path)
    x = np.random.default_rng(0).standard_normal(1000)
    blob = store.write_samples("org/ab/rec.npy", x)
    np.testing.assert_array_equal(store.read_samples(blob.key), x)
    assert store.sha256_of(blob.key) == blob.sha256
    assert blob.n_bytes == store.path(blob.key).stat().st_size
    # nothing temporary is left next to it
    assert [p.name for p in store.path(blob.key).parent.iterdir()] == ["rec.npy"]


def test_blob_is_byte_for_byte_what_np_save_writes(tmp_path) -> None:
    import hashlib
    import io

    store = BlobStore(tmp_path)
    # larger than one write slice, so the slicing is exercised
    for x in (np.random.default_rng(1).standard_normal(300_000), np.arange(7.0)):
        blob = store.write_samples("org/ab/rec.npy", x)
        expected = io.BytesIO()
        np.save(expected, x, allow_pickle=False)
        assert store.path(blob.key).read_bytes() == expected.getvalue()
        assert blob.sha256 == hashlib.sha256(expected.getvalue()).hexdigest()


def test_rejects_a_key_that_leaves_the_store(tmp_path) -> None:
    with pytest.raises(ValueError, match="leaves the store"):
        BlobStore(tmp_path / "blobs").path("../../etc/passwd")


def test_failed_write_leaves_no_file(tmp_path) -> None:
    store = BlobStore(tmp_path)
    with pytest.raises(ValueError, match="1-D little-endian float16, float32 or float64"):
        store.write_samples("a/b.npy", np.array([object()], dtype=object))
    assert not store.path("a/b.npy").exists()
    assert list(store.tmp_dir.iterdir()) == []


def _chunks(x: np.ndarray, size: int):  # type: ignore[no-untyped-def]
    return (x[start : start + size] for start in range(0, x.size, size))


def test_staged_chunks_become_the_blob_np_save_would_write(tmp_path) -> None:
    import hashlib
    import io

    store = BlobStore(tmp_path)
    x = np.random.default_rng(2).standard_normal(300_001)
    data_digest = hashlib.sha256(b"seed")
    with store.stage(_chunks(x, 70_000), x.size, data_digests=[data_digest]) as staged:
        assert staged.path.parent == store.tmp_dir and staged.n_samples == x.size
        blob = store.adopt("org/ab/rec.npy", staged)
    expected = io.BytesIO()
    np.save(expected, x, allow_pickle=False)
    assert store.path(blob.key).read_bytes() == expected.getvalue()
    assert blob.sha256 == hashlib.sha256(expected.getvalue()).hexdigest() == staged.sha256
    assert blob.n_bytes == len(expected.getvalue())
    # the digests given see the samples' bytes alone, after what they held
    assert data_digest.hexdigest() == hashlib.sha256(b"seed" + x.tobytes()).hexdigest()
    assert list(store.tmp_dir.iterdir()) == []


def test_staging_that_fails_in_its_last_chunk_leaves_nothing(tmp_path) -> None:
    store = BlobStore(tmp_path)

    def chunks():  # type: ignore[no-untyped-def]
        yield np.zeros(1000)
        raise ValueError("a bad value in the last chunk")

    with pytest.raises(ValueError, match="last chunk"):
        store.stage(chunks(), 2000)
    with pytest.raises(ValueError, match="1000 samples were given for a blob of 2000"):
        store.stage([np.zeros(1000)], 2000)
    assert list(store.tmp_dir.iterdir()) == []


def test_staged_samples_not_adopted_are_removed(tmp_path) -> None:
    store = BlobStore(tmp_path)
    with store.stage([np.zeros(10)], 10) as staged:
        assert staged.path.is_file()
    assert list(store.tmp_dir.iterdir()) == []


def _age(path, seconds: float) -> None:  # type: ignore[no-untyped-def]
    old = time.time() - seconds
    os.utime(path, (old, old))


def test_sweep_removes_only_old_orphans(tmp_path) -> None:
    store = BlobStore(tmp_path)
    kept = store.write_samples("o/kept.npy", np.zeros(4))
    orphan = store.write_samples("o/orphan.npy", np.zeros(4))
    young = store.write_samples("o/young.npy", np.zeros(4))
    stale_upload = store.tmp_dir / "upload-x.part"
    stale_upload.write_bytes(b"123")
    for key in (kept.key, orphan.key):
        _age(store.path(key), 7200)
    _age(stale_upload, 7200)
    assert store.sweep_orphans({kept.key}) == 2
    assert store.path(kept.key).is_file() and store.path(young.key).is_file()
    assert not store.path(orphan.key).exists() and not stale_upload.exists()


def test_blobs_sweep_command_keeps_the_records_samples(
    client, app, auth, settings, monkeypatch, capsys
) -> None:
    from service import cli
    from service.config import get_settings

    app.state.settings = settings.model_copy(update={"diagnose_on_ingest": False})
    samples = np.zeros(24_000, np.float32)
    record = client.post(
        "/v1/records",
        params={"bearing": "6205-2RS JEM SKF", "fs_hz": 12_000, "rpm": 1797},
        content=samples.tobytes(),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )
    assert record.status_code == 201
    orphan = BlobStore(settings.blob_dir).write_samples("lost/one.npy", samples.astype(np.float64))
    monkeypatch.setenv("BCM_DATABASE_URL", settings.database_url)
    monkeypatch.setenv("BCM_DATA_DIR", str(settings.data_dir))
    get_settings.cache_clear()
    try:
        assert cli.main(["blobs", "sweep", "--older-than-s", "0"]) == 0
    finally:
        get_settings.cache_clear()
    assert "removed 1 orphan" in capsys.readouterr().out
    assert not BlobStore(settings.blob_dir).path(orphan.key).exists()
    got = client.get(f"/v1/records/{record.json()['id']}/samples", headers=auth)
    assert got.status_code == 200

"""The file-system blob store (``settings.blob_dir``)."""

from __future__ import annotations

import hashlib
import os
import tempfile
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

# A temporary file older than this is a leftover of a killed process.
_STALE_TMP_S = 3600.0


@dataclass(frozen=True)
class StoredBlob:
    """Where a blob is (``key``, relative to the store) and what it holds."""

    key: str
    sha256: str
    n_bytes: int


class _HashingWriter:
    """A write-only file that hashes what goes through it."""

    def __init__(self, raw: Any) -> None:
        self._raw = raw
        self.sha256 = hashlib.sha256()
        self.n_bytes = 0

    def write(self, data: bytes | memoryview) -> int:
        self.sha256.update(data)
        self.n_bytes += len(data)
        return int(self._raw.write(data))


# Slices written (and hashed) at a time: views of the array, never copies of it.
_WRITE_CHUNK_BYTES = 1 << 20


def _write_npy(writer: _HashingWriter, samples: np.ndarray) -> None:
    """``samples`` as a ``.npy`` file, byte for byte what ``np.save`` writes.

    ``np.lib.format.write_array`` copies the data in 16 MiB chunks when the target is
    not a plain file (here: the hashing writer); slices of the array's own buffer do not.
    """
    array = np.ascontiguousarray(samples)
    if array.dtype.hasobject:
        raise ValueError("object arrays cannot be stored as samples")
    np.lib.format.write_array_header_1_0(writer, np.lib.format.header_data_from_array_1_0(array))  # type: ignore[arg-type]
    data = memoryview(array.reshape(-1)).cast("B")
    for start in range(0, len(data), _WRITE_CHUNK_BYTES):
        writer.write(data[start : start + _WRITE_CHUNK_BYTES])


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class BlobStore:
    """Blobs under ``root``; keys are relative POSIX paths made by the caller."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    def path(self, key: str) -> Path:
        """The file of ``key`` (which must stay inside the store)."""
        path = (self.root / key).resolve()
        if self.root.resolve() not in path.parents:
            raise ValueError(f"blob key {key!r} leaves the store")
        return path

    @property
    def tmp_dir(self) -> Path:
        """Where uploads are spooled: on the same file system, so renames are atomic."""
        path = self.root / "tmp"
        path.mkdir(parents=True, exist_ok=True)
        return path

    def write_samples(self, key: str, samples: np.ndarray) -> StoredBlob:
        """Store ``samples`` as a ``.npy`` file durably; return its hash and size."""
        final = self.path(key)
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=".tmp-", suffix=".npy", dir=final.parent)
        tmp = Path(tmp_name)
        try:
            with os.fdopen(fd, "wb") as raw:
                writer = _HashingWriter(raw)
                _write_npy(writer, samples)
                raw.flush()
                os.fsync(raw.fileno())
            os.replace(tmp, final)
            _fsync_dir(final.parent)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return StoredBlob(key=key, sha256=writer.sha256.hexdigest(), n_bytes=writer.n_bytes)

    def read_samples(self, key: str) -> np.ndarray:
        """The samples of ``key``."""
        return np.asarray(np.load(self.path(key), allow_pickle=False))

    def sha256_of(self, key: str) -> str:
        """The hash of the stored file (to check it against the row)."""
        digest = hashlib.sha256()
        with self.path(key).open("rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                digest.update(chunk)
        return digest.hexdigest()

    def delete(self, key: str) -> None:
        self.path(key).unlink(missing_ok=True)

    def sweep_orphans(self, known_keys: Iterable[str], *, older_than_s: float = 3600.0) -> int:
        """Delete blobs no row refers to (and stale temporary files); return how many.

        Only files older than ``older_than_s`` go, so a blob written for a row that is
        being committed right now is left alone.
        """
        known = set(known_keys)
        now = time.time()
        removed = 0
        if not self.root.is_dir():
            return 0
        for path in self.root.rglob("*"):
            if not path.is_file():
                continue
            key = path.relative_to(self.root).as_posix()
            stale_tmp = path.name.startswith(".tmp-") or key.startswith("tmp/")
            age_s = now - path.stat().st_mtime
            limit_s = _STALE_TMP_S if stale_tmp else older_than_s
            if (stale_tmp or key not in known) and age_s > limit_s:
                path.unlink(missing_ok=True)
                removed += 1
        return removed

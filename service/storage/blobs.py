"""The file-system blob store (``settings.blob_dir``)."""

from __future__ import annotations

import hashlib
import os
import tempfile
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from service.readers import SAMPLE_DTYPES

# A temporary file older than this is a leftover of a killed process.
_STALE_TMP_S = 3600.0


@dataclass(frozen=True)
class StoredBlob:
    """Where a blob is (``key``, relative to the store) and what it holds."""

    key: str
    sha256: str
    n_bytes: int


class Digest(Protocol):
    """A running hash (``hashlib.sha256()``, ...)."""

    def update(self, data: bytes | memoryview, /) -> None: ...


@dataclass(frozen=True)
class StagedSamples:
    """Samples (float16, float32 or float64: ``dtype``) written as a whole ``.npy`` file
    in the store's tmp dir, hashed, not yet a blob.

    Staging comes first so that a long record is written as it is read (never held whole)
    and the blob's hash is known before anything is committed; ``BlobStore.adopt`` then
    renames the file into place. Leaving the ``with`` block removes the file unless it
    was adopted, so that no path through the ingest (a replay, an error) leaves it in tmp.
    """

    path: Path
    n_samples: int
    dtype: str
    sha256: str
    n_bytes: int

    def discard(self) -> None:
        self.path.unlink(missing_ok=True)

    def __enter__(self) -> StagedSamples:
        return self

    def __exit__(self, *_: object) -> None:
        self.discard()


class _HashingWriter:
    """A write-only file that hashes what goes through it; the samples' values alone also
    go into ``data_digests`` (the caller's hashes of the samples, e.g. a request's), as
    float64 bytes whatever the dtype written, so that such a hash does not depend on it."""

    def __init__(self, raw: Any, data_digests: Iterable[Digest] = ()) -> None:
        self._raw = raw
        self._data_digests = tuple(data_digests)
        self.sha256 = hashlib.sha256()
        self.n_bytes = 0

    def write(self, data: bytes | memoryview) -> int:
        self.sha256.update(data)
        self.n_bytes += len(data)
        return int(self._raw.write(data))

    def write_samples(self, chunk: np.ndarray) -> None:
        # slices of the chunk's own buffer, never copies of it (but for the float64 values
        # of a narrower slice that data_digests take)
        per_write = _WRITE_CHUNK_BYTES // chunk.dtype.itemsize
        for start in range(0, chunk.shape[0], per_write):
            piece = chunk[start : start + per_write]
            if self._data_digests:
                wide = piece.astype(_FLOAT64, copy=False).data.cast("B")
                for digest in self._data_digests:
                    digest.update(wide)
            self.write(piece.data.cast("B"))


# Slices written (and hashed) at a time.
_WRITE_CHUNK_BYTES = 1 << 20
_FLOAT64 = SAMPLE_DTYPES["float64"]


def _checked_dtype(dtype: np.dtype | str) -> np.dtype:
    """``dtype`` as one the store keeps (``SAMPLE_DTYPES``), or a ValueError."""
    kept = np.dtype(dtype)
    if kept not in SAMPLE_DTYPES.values():
        raise ValueError(
            f"samples are stored as 1-D little-endian float16, float32 or float64, got {kept}"
        )
    return kept


def _write_npy(
    writer: _HashingWriter, n_samples: int, dtype: np.dtype, chunks: Iterable[np.ndarray]
) -> None:
    """``n_samples`` samples of ``dtype`` given in ``chunks`` as a ``.npy`` file, byte for
    byte what ``np.save`` writes of them as one array.

    ``np.save`` would need the whole array; its header is a function of dtype and shape
    alone, and its data the samples' native bytes in order.
    """
    header = {
        "descr": np.lib.format.dtype_to_descr(dtype),
        "fortran_order": False,
        "shape": (n_samples,),
    }
    np.lib.format.write_array_header_1_0(writer, header)
    written = 0
    for chunk in chunks:
        if chunk.dtype != dtype or chunk.ndim != 1:
            raise ValueError(
                f"samples are stored as 1-D {dtype.name}, got {chunk.dtype} of shape {chunk.shape}"
            )
        writer.write_samples(np.ascontiguousarray(chunk))
        written += chunk.shape[0]
    if written != n_samples:
        raise ValueError(f"{written} samples were given for a blob of {n_samples}")


def _fsync(path: Path, *, directory: bool = False) -> None:
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    fd = os.open(path, flags)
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

    def stage(
        self,
        chunks: Iterable[np.ndarray],
        n_samples: int,
        *,
        dtype: np.dtype | str = _FLOAT64,
        data_digests: Iterable[Digest] = (),
    ) -> StagedSamples:
        """Write ``n_samples`` samples of ``dtype`` (float16, float32 or float64), given in
        ``chunks``, to a ``.npy`` file in ``tmp_dir``; the samples' values, as float64
        bytes, also go into each of ``data_digests``.

        Any error (from ``chunks`` too, e.g. a bad value in the last one) removes the file.
        """
        kept = _checked_dtype(dtype)
        fd, name = tempfile.mkstemp(prefix="stage-", suffix=".npy", dir=self.tmp_dir)
        path = Path(name)
        try:
            with os.fdopen(fd, "wb") as raw:
                writer = _HashingWriter(raw, data_digests)
                _write_npy(writer, n_samples, kept, chunks)
        except BaseException:
            path.unlink(missing_ok=True)
            raise
        return StagedSamples(
            path=path,
            n_samples=n_samples,
            dtype=kept.name,
            sha256=writer.sha256.hexdigest(),
            n_bytes=writer.n_bytes,
        )

    def adopt(self, key: str, staged: StagedSamples) -> StoredBlob:
        """Make ``staged`` the blob ``key`` durably: fsync the file, rename it into place
        (atomic: tmp is on the same file system), fsync the directory."""
        final = self.path(key)
        final.parent.mkdir(parents=True, exist_ok=True)
        _fsync(staged.path)
        os.replace(staged.path, final)
        _fsync(final.parent, directory=True)
        return StoredBlob(key=key, sha256=staged.sha256, n_bytes=staged.n_bytes)

    def write_samples(self, key: str, samples: np.ndarray) -> StoredBlob:
        """Store float16, float32 or float64 ``samples`` as a ``.npy`` file durably, in
        their dtype; return its hash and size."""
        array = np.asarray(samples)
        with self.stage([array], array.size, dtype=array.dtype) as staged:
            return self.adopt(key, staged)

    def read_samples(self, key: str) -> np.ndarray:
        """The samples of ``key`` as float64, the type the analysis works in; a narrower
        blob is converted from its memory map, never loaded whole beside that copy."""
        return np.array(np.load(self.path(key), mmap_mode="r", allow_pickle=False), np.float64)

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

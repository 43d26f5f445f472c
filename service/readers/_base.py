"""What every decoder shares: the errors, the result and the final checks on samples."""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from service.quoting import quoted

Source = bytes | bytearray | memoryview | str | os.PathLike[str] | BinaryIO

# Array kinds a record may be stored as: float, signed and unsigned integer.
_NUMERIC_KINDS = "fiu"
# Samples a streamed record converts and checks at a time: 1 MiB of float64, so that a
# long record is never held whole (nor its stored values beside their float64 copy).
CHUNK_SAMPLES = (1 << 20) // 8
# The float types a record keeps as uploaded (little-endian); everything else (integers,
# scaled PCM, extended precision, text) becomes float64, which holds any int32 exactly.
SAMPLE_DTYPES: dict[str, np.dtype] = {
    name: np.dtype(name).newbyteorder("<") for name in ("float16", "float32", "float64")
}
_FLOAT64 = SAMPLE_DTYPES["float64"]


def sample_dtype(stored: np.dtype, *, scaled: bool = False) -> np.dtype:
    """The dtype a record's samples are kept in, given the file's ``stored`` dtype.

    A float16, float32 or float64 series keeps its type (in little-endian order), so
    that its download is the upload bit for bit; integers and values a reader had to
    scale (PCM WAV) are float64, the type their scaled values are computed in.
    """
    stored = np.dtype(stored)
    if scaled or stored.kind != "f":
        return _FLOAT64
    return SAMPLE_DTYPES.get(stored.name, _FLOAT64)


class ReaderError(ValueError):
    """The input cannot be decoded into samples; the message says what is wrong."""

    def __init__(self, message: str, *, source_format: str | None = None) -> None:
        super().__init__(quoted(message))  # a message may quote the input: a part of it
        self.source_format = source_format


class TooManySamples(ReaderError):
    """The record holds more samples than ``max_samples`` (the service answers 413)."""

    def __init__(self, message: str, *, source_format: str, n_samples: int, max_samples: int):
        super().__init__(message, source_format=source_format)
        self.n_samples = n_samples
        self.max_samples = max_samples


class TooManyBytes(ReaderError):
    """A compressed record declares more bytes than ``max_bytes`` (the service answers 413)."""


class UnsupportedFormat(ReaderError):
    """Neither the content type nor the file name names a format we read (the service: 415)."""


@dataclass(frozen=True, eq=False)
class DecodedRecord:
    """One decoded accelerometer record.

    Attributes
    ----------
    samples
        1-D, C-contiguous, finite, read-only, in ``sample_dtype`` of the file's: float16,
        float32 or float64 as stored (little-endian), float64 for anything else; in the
        file's own units (PCM WAV integers are scaled to full scale = 1.0).
    fs_hz
        Sampling rate from the file (header, field or time column), or None.
    rpm
        Shaft speed from the file, or None.
    source_format
        ``raw``, ``npy``, ``npz``, ``wav``, ``csv``, ``mat`` (v4/v5), ``mat73`` (v7.3 or
        plain HDF5) or ``json``.
    channel
        The array, variable, column or channel index the samples came from, if chosen.
    metadata
        JSON-safe extras: the stored dtype, the other channels, ...
    """

    samples: np.ndarray
    fs_hz: float | None
    rpm: float | None
    source_format: str
    channel: str | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        return int(self.samples.shape[0])

    @property
    def dtype(self) -> np.dtype:
        """The samples' dtype: what the record is stored as."""
        return self.samples.dtype

    @property
    def duration_s(self) -> float | None:
        return None if self.fs_hz is None else self.n_samples / self.fs_hz


@dataclass(frozen=True, eq=False)
class StreamedRecord:
    """A record whose layout is checked and whose samples are handed out a chunk at a time.

    ``chunks()`` yields 1-D, finite arrays of ``dtype`` (``sample_dtype`` of the file's)
    of at most ``CHUNK_SAMPLES`` that together are the samples ``DecodedRecord`` would
    hold; a non-finite value raises the same ``ReaderError`` as decoding whole, once
    every chunk has been scanned (the message counts them all), and no chunk from the
    first bad one on is yielded. Raw and ``.npy``
    bodies are read from their source as the chunks are taken, so the ingest path writes
    the blob while it reads the body; other formats are decoded whole first
    (``StreamedRecord.of``).
    """

    n_samples: int
    fs_hz: float | None
    rpm: float | None
    source_format: str
    dtype: np.dtype
    read_chunks: Callable[[], Iterator[np.ndarray]]
    channel: str | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, decoded: DecodedRecord) -> StreamedRecord:
        """A record decoded whole, handed out as views of its samples."""
        samples = decoded.samples
        return cls(
            n_samples=decoded.n_samples,
            fs_hz=decoded.fs_hz,
            rpm=decoded.rpm,
            source_format=decoded.source_format,
            dtype=decoded.dtype,
            read_chunks=lambda: (
                samples[start : start + CHUNK_SAMPLES]
                for start in range(0, samples.shape[0], CHUNK_SAMPLES)
            ),
            channel=decoded.channel,
            metadata=decoded.metadata,
        )

    @classmethod
    def stored(
        cls, source: Input, *, offset: int, dtype: np.dtype, n_samples: int, fmt: str, what: str
    ) -> StreamedRecord:
        """``n_samples`` values of ``dtype`` at byte ``offset`` of ``source`` (all there),
        read as the chunks are taken; no rate or speed."""
        kept = sample_dtype(dtype)
        return cls(
            n_samples=n_samples,
            fs_hz=None,
            rpm=None,
            source_format=fmt,
            dtype=kept,
            read_chunks=partial(
                _stream_values,
                source,
                offset=offset,
                dtype=dtype,
                to=kept,
                count=n_samples,
                fmt=fmt,
                what=what,
            ),
            metadata={"dtype": dtype.name},
        )

    def chunks(self) -> Iterator[np.ndarray]:
        """The samples in order, a checked chunk of ``dtype`` at a time (see the class)."""
        return self.read_chunks()

    def decode(self) -> DecodedRecord:
        """All the samples in one read-only array of ``dtype``, filled a chunk at a time
        (the stored values are never held whole beside it)."""
        samples = np.empty(self.n_samples, dtype=self.dtype)
        start = 0
        for chunk in self.chunks():
            samples[start : start + chunk.shape[0]] = chunk
            start += chunk.shape[0]
        samples.flags.writeable = False
        return DecodedRecord(
            samples=samples,
            fs_hz=self.fs_hz,
            rpm=self.rpm,
            source_format=self.source_format,
            channel=self.channel,
            metadata=self.metadata,
        )


@dataclass(frozen=True)
class Input:
    """The bytes to decode, wherever they are: in memory, in a file, or behind a file object."""

    data: bytes | memoryview | None = None
    path: Path | None = None
    fileobj: BinaryIO | None = None

    @classmethod
    def of(cls, source: Source) -> Input:
        if isinstance(source, bytes):
            return cls(data=source)
        if isinstance(source, bytearray | memoryview):
            # A mutable buffer could change under the decoded samples: take a copy.
            return cls(data=bytes(source))
        if isinstance(source, str | os.PathLike):
            path = Path(source)
            if not path.is_file():
                raise ReaderError(f"no such file: {path}")
            return cls(path=path)
        if hasattr(source, "read"):
            if not (hasattr(source, "seek") and source.seekable()):
                return cls(data=source.read())
            return cls(fileobj=source)
        raise TypeError(f"source must be bytes, a path or a binary file, got {type(source)!r}")

    @property
    def size(self) -> int:
        if self.data is not None:
            return len(self.data)
        if self.path is not None:
            return self.path.stat().st_size
        assert self.fileobj is not None
        here = self.fileobj.seek(0, io.SEEK_END)
        self.fileobj.seek(0)
        return here

    @contextmanager
    def open(self) -> Iterator[BinaryIO]:
        """A seekable binary file positioned at the start."""
        if self.data is not None:
            yield io.BytesIO(self.data)
        elif self.path is not None:
            with self.path.open("rb") as f:
                yield f
        else:
            assert self.fileobj is not None
            self.fileobj.seek(0)
            yield self.fileobj

    def read(self) -> bytes | memoryview:
        if self.data is not None:
            return self.data
        with self.open() as f:
            return f.read()

    def head(self, n: int) -> bytes:
        if self.data is not None:
            return bytes(self.data[:n])
        with self.open() as f:
            return f.read(n)


def check_count(n: int, max_samples: int | None, fmt: str, what: str = "record") -> None:
    """Refuse a record over ``max_samples`` before its data are read."""
    if max_samples is not None and n > max_samples:
        raise TooManySamples(
            f"{fmt}: {what} holds {n} samples, more than the limit of {max_samples}",
            source_format=fmt,
            n_samples=n,
            max_samples=max_samples,
        )


def check_layout(shape: tuple[int, ...], dtype: np.dtype, fmt: str, what: str) -> tuple[int, ...]:
    """Check a stored array's dtype and shape; return its shape with singleton axes dropped."""
    if dtype.kind not in _NUMERIC_KINDS or dtype.fields is not None:
        raise ReaderError(
            f"{fmt}: {what} has dtype {dtype.str!r} ({dtype.name}): expected real numbers "
            "(float or integer)",
            source_format=fmt,
        )
    if len(shape) == 0:
        raise ReaderError(
            f"{fmt}: {what} is 0-d (a single number): expected a 1-D array of samples",
            source_format=fmt,
        )
    squeezed = tuple(n for n in shape if n != 1)
    if len(squeezed) > 1:
        raise ReaderError(
            f"{fmt}: {what} has shape {tuple(shape)}: expected a 1-D array of samples "
            "(one channel)",
            source_format=fmt,
        )
    if 0 in shape:
        raise ReaderError(f"{fmt}: {what} is empty (shape {tuple(shape)})", source_format=fmt)
    return squeezed or (1,)


def finish(
    values: np.ndarray,
    *,
    fmt: str,
    what: str,
    max_samples: int | None,
    fs_hz: float | None = None,
    rpm: float | None = None,
    channel: str | None = None,
    metadata: dict[str, Any] | None = None,
    scale: float | None = None,
) -> DecodedRecord:
    """Check and convert decoded values into a ``DecodedRecord``."""
    values = np.asarray(values)
    shape = check_layout(values.shape, values.dtype, fmt, what)
    check_count(shape[0], max_samples, fmt, what)
    kept = sample_dtype(values.dtype, scaled=scale is not None)
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite values are named below
        samples = np.ascontiguousarray(values.reshape(shape), dtype=kept)
        if scale is not None:
            samples = samples * scale
    check_finite(samples, fmt, what)
    samples.flags.writeable = False
    meta = {"dtype": values.dtype.name, **(metadata or {})}
    return DecodedRecord(
        samples=samples,
        fs_hz=fs_hz,
        rpm=rpm,
        source_format=fmt,
        channel=channel,
        metadata=meta,
    )


class _NonFinite:
    """The non-finite samples of a record scanned in pieces: the first one and how many."""

    def __init__(self) -> None:
        self.first: int | None = None
        self.value = 0.0
        self.count = 0

    def scan(self, samples: np.ndarray, offset: int) -> bool:
        """Note the non-finite values of ``samples`` (sample ``offset`` on); all finite so far?"""
        finite = np.isfinite(samples)
        if not finite.all():
            bad = np.flatnonzero(~finite)
            if self.first is None:
                self.first = offset + int(bad[0])
                self.value = float(samples[bad[0]])
            self.count += int(bad.size)
        return self.count == 0

    def check(self, fmt: str, what: str) -> None:
        if self.first is None:
            return
        kind = "NaN" if np.isnan(self.value) else ("+inf" if self.value > 0 else "-inf")
        more = f" (and {self.count - 1} more non-finite samples)" if self.count > 1 else ""
        raise ReaderError(f"{fmt}: {what}: sample {self.first} is {kind}{more}", source_format=fmt)


def check_finite(samples: np.ndarray, fmt: str, what: str) -> None:
    non_finite = _NonFinite()
    non_finite.scan(samples, 0)
    non_finite.check(fmt, what)


def _stream_values(
    source: Input,
    *,
    offset: int,
    dtype: np.dtype,
    to: np.dtype,
    count: int,
    fmt: str,
    what: str,
) -> Iterator[np.ndarray]:
    """The ``count`` values of ``dtype`` at byte ``offset`` of ``source`` as checked chunks
    of ``to`` (``StreamedRecord.chunks``); the caller has checked that they are all there."""
    non_finite = _NonFinite()
    with source.open() as f:
        f.seek(offset)
        for start in range(0, count, CHUNK_SAMPLES):
            n = min(CHUNK_SAMPLES, count - start)
            data = f.read(n * dtype.itemsize)
            if len(data) < n * dtype.itemsize:
                raise ReaderError(
                    f"{fmt}: {what} ends after {start * dtype.itemsize + len(data)} bytes of "
                    f"data, {count * dtype.itemsize} were there when it was opened",
                    source_format=fmt,
                )
            with np.errstate(invalid="ignore", over="ignore"):  # non-finite values: below
                chunk = np.frombuffer(data, dtype=dtype).astype(to, copy=False)
            if non_finite.scan(chunk, start):
                yield chunk
    non_finite.check(fmt, what)


def positive_number(value: Any, fmt: str, name: str) -> float:
    """A rate or speed stored in the file: one finite number > 0."""
    array = np.asarray(value)
    if array.dtype.kind not in _NUMERIC_KINDS or array.size != 1:
        raise ReaderError(
            f"{fmt}: {name} must be a single number, got {_describe(array)}", source_format=fmt
        )
    number = float(array.reshape(()))
    if not np.isfinite(number) or number <= 0:
        raise ReaderError(f"{fmt}: {name} must be > 0 and finite, got {number}", source_format=fmt)
    return number


def _describe(array: np.ndarray) -> str:
    if array.size == 1:
        return f"{array.reshape(()).item()!r} ({array.dtype.name})"
    return f"an array of shape {array.shape} ({array.dtype.name})"

"""What every decoder shares: the errors, the result and the final checks on samples."""

from __future__ import annotations

import io
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

Source = bytes | bytearray | memoryview | str | os.PathLike[str] | BinaryIO

# Array kinds a record may be stored as: float, signed and unsigned integer.
_NUMERIC_KINDS = "fiu"


class ReaderError(ValueError):
    """The input cannot be decoded into samples; the message says what is wrong."""

    def __init__(self, message: str, *, source_format: str | None = None) -> None:
        super().__init__(message)
        self.source_format = source_format


class TooManySamples(ReaderError):
    """The record holds more samples than ``max_samples`` (the service answers 413)."""

    def __init__(self, message: str, *, source_format: str, n_samples: int, max_samples: int):
        super().__init__(message, source_format=source_format)
        self.n_samples = n_samples
        self.max_samples = max_samples


class UnsupportedFormat(ReaderError):
    """Neither the content type nor the file name names a format we read (the service: 415)."""


@dataclass(frozen=True, eq=False)
class DecodedRecord:
    """One decoded accelerometer record.

    Attributes
    ----------
    samples
        float64, 1-D, C-contiguous, finite, read-only; in the file's own units (PCM WAV
        integers are scaled to full scale = 1.0).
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
    def duration_s(self) -> float | None:
        return None if self.fs_hz is None else self.n_samples / self.fs_hz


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
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite values are named below
        samples = np.ascontiguousarray(values.reshape(shape), dtype=np.float64)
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


def check_finite(samples: np.ndarray, fmt: str, what: str) -> None:
    finite = np.isfinite(samples)
    if finite.all():
        return
    bad = np.flatnonzero(~finite)
    first = int(bad[0])
    value = samples[first]
    kind = "NaN" if np.isnan(value) else ("+inf" if value > 0 else "-inf")
    more = f" (and {bad.size - 1} more non-finite samples)" if bad.size > 1 else ""
    raise ReaderError(f"{fmt}: {what}: sample {first} is {kind}{more}", source_format=fmt)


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

"""Raw little-endian float32 or float64 samples, no header."""

from __future__ import annotations

from typing import Any

import numpy as np

from service.readers._base import (
    DecodedRecord,
    Input,
    ReaderError,
    StreamedRecord,
    check_count,
)

# Spellings accepted for the dtype of a raw body, all little-endian.
RAW_DTYPES: dict[str, np.dtype] = {
    name: np.dtype(code)
    for code, names in (
        ("<f4", ("float32", "f4", "<f4", "single")),
        ("<f8", ("float64", "f8", "<f8", "double")),
    )
    for name in names
}
DEFAULT_RAW_DTYPE = "float32"


def raw_dtype(dtype: str | np.dtype | type | None) -> np.dtype:
    """The numpy dtype of a raw body named by ``dtype`` (default float32)."""
    if dtype is None:
        return RAW_DTYPES[DEFAULT_RAW_DTYPE]
    if not isinstance(dtype, str):
        try:
            dtype = np.dtype(dtype).newbyteorder("<").str
        except TypeError as exc:
            raise ReaderError(
                f"raw: dtype {dtype!r} is not a dtype: {exc}", source_format="raw"
            ) from exc
    key = dtype.strip().lower()
    if key not in RAW_DTYPES:
        raise ReaderError(
            f"raw: dtype must be float32 or float64 (little-endian), got {dtype!r}",
            source_format="raw",
        )
    return RAW_DTYPES[key]


def stream_raw(
    source: Input, *, dtype: str | np.dtype | None, max_samples: int | None, **_: Any
) -> StreamedRecord:
    """The raw body checked for size (empty, whole samples, the count limit), its values
    read a chunk at a time."""
    fmt = "raw"
    kind = raw_dtype(dtype)
    size = source.size
    if size == 0:
        raise ReaderError("raw: the body is empty", source_format=fmt)
    if size % kind.itemsize:
        raise ReaderError(
            f"raw: {size} bytes is not a whole number of {kind.name} samples "
            f"({kind.itemsize} bytes each): truncated, or the wrong dtype?",
            source_format=fmt,
        )
    n_samples = size // kind.itemsize
    check_count(n_samples, max_samples, fmt, "body")
    return StreamedRecord.stored(
        source, offset=0, dtype=kind, n_samples=n_samples, fmt=fmt, what="body"
    )


def decode_raw(
    source: Input, *, dtype: str | np.dtype | None, max_samples: int | None, **_: Any
) -> DecodedRecord:
    return stream_raw(source, dtype=dtype, max_samples=max_samples).decode()

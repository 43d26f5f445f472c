"""Raw little-endian float32 or float64 samples, no header."""

from __future__ import annotations

from typing import Any

import numpy as np

from service.readers._base import DecodedRecord, Input, ReaderError, check_count, finish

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


def decode_raw(
    source: Input, *, dtype: str | np.dtype | None, max_samples: int | None, **_: Any
) -> DecodedRecord:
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
    check_count(size // kind.itemsize, max_samples, fmt, "body")
    if source.path is not None:
        values = np.fromfile(source.path, dtype=kind)
    else:
        values = np.frombuffer(source.read(), dtype=kind)
    return finish(values, fmt=fmt, what="body", max_samples=max_samples)

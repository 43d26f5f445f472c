"""Choose the decoder from the content type, the file name or, failing both, the bytes."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import PurePath
from typing import Any, TypeVar

from service.readers import _isolated, _mat, _npy, _raw, _wav
from service.readers._base import (
    DecodedRecord,
    Input,
    ReaderError,
    Source,
    StreamedRecord,
    UnsupportedFormat,
)
from service.readers._decoders import DECODERS

Streamer = Callable[..., StreamedRecord]
R = TypeVar("R", DecodedRecord, StreamedRecord)


def _decoded_isolated(fmt: str) -> Streamer:
    return partial(_isolated.decode_isolated, fmt=fmt)


# Raw and .npy values are read as the chunks are taken; the other formats are decoded
# whole, in a child process that can read nothing else and whose memory is bounded.
STREAMERS: dict[str, Streamer] = {
    **{fmt: _decoded_isolated(fmt) for fmt in DECODERS},
    "raw": _raw.stream_raw,
    "npy": _npy.stream_npy,
}

# Content type -> format; the first type listed for a format is its canonical one.
CONTENT_TYPES: dict[str, str] = {
    "application/octet-stream": "raw",
    "application/x-npy": "npy",
    "application/npy": "npy",
    "application/x-npz": "npz",
    "application/npz": "npz",
    "application/zip": "npz",
    "audio/wav": "wav",
    "audio/x-wav": "wav",
    "audio/wave": "wav",
    "audio/vnd.wave": "wav",
    "text/csv": "csv",
    "application/csv": "csv",
    "text/tab-separated-values": "csv",
    "text/plain": "csv",
    "application/x-matlab-data": "mat",
    "application/matlab": "mat",
    "application/x-mat": "mat",
    "application/x-hdf5": "mat",
    "application/x-hdf": "mat",
    "application/json": "json",
}

EXTENSIONS: dict[str, str] = {
    ".bin": "raw",
    ".raw": "raw",
    ".f32": "raw",
    ".f64": "raw",
    ".npy": "npy",
    ".npz": "npz",
    ".wav": "wav",
    ".csv": "csv",
    ".tsv": "csv",
    ".txt": "csv",
    ".mat": "mat",
    ".h5": "mat",
    ".hdf5": "mat",
    ".json": "json",
}

# The formats that hold one series, which a channel cannot choose from.
_SINGLE_SERIES = {"raw": "raw body", "npy": ".npy array", "json": "JSON record"}

# Types that say nothing about the format: the file name (or the bytes) decide.
_GENERIC_TYPES = {"", "application/octet-stream", "binary/octet-stream", "application/unknown"}

# Magic numbers at the start of the container formats.
_MAGIC: tuple[tuple[bytes, int, str], ...] = (
    (_npy.NPY_MAGIC, 0, "npy"),
    (_npy.ZIP_MAGIC, 0, "npz"),
    (_npy.EMPTY_ZIP_MAGIC, 0, "npz"),
    (_mat.MAT5_MAGIC, 0, "mat"),
    (_mat.HDF5_MAGIC, 0, "mat"),
    (_mat.HDF5_MAGIC, 512, "mat"),
)


def supported_content_types() -> tuple[str, ...]:
    """Every content type ``decode_samples`` accepts (for a 415 answer)."""
    return tuple(CONTENT_TYPES)


def supported_extensions() -> tuple[str, ...]:
    """Every file-name extension ``decode_samples`` recognises."""
    return tuple(EXTENSIONS)


def _base_type(content_type: str | None) -> str:
    if content_type is None:
        return ""
    return content_type.split(";", 1)[0].strip().lower()


def sniff_format(head: bytes) -> str | None:
    """The container format whose magic number starts ``head``, if any."""
    for magic, offset, fmt in _MAGIC:
        if head[offset : offset + len(magic)] == magic:
            return fmt
    if head[:4] == _wav.RIFF_MAGIC and head[8:12] == _wav.WAVE_MAGIC:
        return "wav"
    return None


def detect_format(
    content_type: str | None,
    filename: str | None,
    *,
    dtype: Any = None,
    head: Callable[[], bytes] | None = None,
) -> str:
    """The format named by ``content_type`` or ``filename``.

    A specific content type wins; a generic one (``application/octet-stream`` or none)
    defers to the file name's extension. ``application/octet-stream`` with an explicit
    ``dtype`` is always raw samples. Otherwise the magic number of a container decides,
    and a generic body with none is raw float32.
    """
    ctype = _base_type(content_type)
    if ctype.endswith("+json"):
        ctype = "application/json"
    if ctype == "application/octet-stream" and dtype is not None:
        return "raw"
    if ctype and ctype not in _GENERIC_TYPES:
        if ctype in CONTENT_TYPES:
            return CONTENT_TYPES[ctype]
        raise UnsupportedFormat(
            f"unsupported content type {ctype!r}; supported: "
            + ", ".join(supported_content_types())
        )
    if filename:
        suffix = PurePath(filename).suffix.lower()
        if suffix in EXTENSIONS:
            return EXTENSIONS[suffix]
    sniffed = sniff_format(head()) if head is not None else None
    if sniffed is not None:
        return sniffed
    if ctype in _GENERIC_TYPES and ctype:
        return "raw"
    raise UnsupportedFormat(
        "cannot tell the format: give a content type ("
        + ", ".join(supported_content_types())
        + ") or a file name ending in "
        + ", ".join(supported_extensions())
    )


def decode_samples(
    source: Source,
    *,
    content_type: str | None = None,
    filename: str | None = None,
    dtype: Any = None,
    channel: str | int | None = None,
    max_samples: int | None = None,
    max_bytes: int | None = None,
) -> DecodedRecord:
    """Decode one accelerometer record.

    Parameters
    ----------
    source
        The record: ``bytes`` (or a buffer), a path (``str`` or ``os.PathLike``: a ``str``
        is always a path, never content) or a binary file object.
    content_type
        The media type (parameters ignored); see ``supported_content_types()``.
    filename
        The file name, whose extension names the format when the content type is generic;
        defaults to the path's name.
    dtype
        For raw bodies: ``float32`` (default) or ``float64``, little-endian. Ignored by the
        self-describing formats.
    channel
        Which series to take: an npz array name, a WAV channel index, a CSV column (name or
        0-based index), a MAT variable name or ``DE``/``FE``/``BA`` (CWRU style).
    max_samples
        Refuse records with more samples (``TooManySamples``), checked before the data is
        read wherever the format declares its size.
    max_bytes
        Refuse a compressed record (npz) whose arrays declare more bytes uncompressed
        (``TooManyBytes``), before they are decompressed.

    Returns
    -------
    DecodedRecord
        Samples (1-D, finite, read-only; float16, float32 or float64 as the file stores
        them, else float64: ``sample_dtype``) with the rate and speed the file gives.

    Raises
    ------
    UnsupportedFormat
        Neither content type nor file name names a supported format.
    TooManySamples
        More than ``max_samples`` samples.
    TooManyBytes
        More than ``max_bytes`` declared by a compressed record.
    ReaderError
        Anything else wrong with the input; the message names the format and the problem.
    """
    return _dispatch(
        DECODERS,
        source,
        content_type=content_type,
        filename=filename,
        dtype=dtype,
        channel=channel,
        max_samples=max_samples,
        max_bytes=max_bytes,
    )


def stream_samples(source: Source, **options: Any) -> StreamedRecord:
    """``decode_samples`` a chunk at a time: what the ingest path writes to its blob.

    The arguments (``options``: content_type, filename, dtype, channel, max_samples) and
    the errors are those of ``decode_samples``. A raw or ``.npy`` record is checked here
    as far as its size and header tell (empty, truncated, too many samples, layout) and
    its values are read as ``chunks()`` are taken, so that it is never in memory whole;
    the non-finite check is then raised from ``chunks()``. Other formats are decoded
    whole in an isolated child process (``limits``: an ``_isolated.Limits``; its
    samples spool to a temporary file in ``spool_dir``), which raises ``DecodeLimit``
    past its memory or time.
    """
    return _dispatch(STREAMERS, source, **options)


def _dispatch(
    readers: dict[str, Callable[..., R]],
    source: Source,
    *,
    content_type: str | None = None,
    filename: str | None = None,
    dtype: Any = None,
    channel: str | int | None = None,
    max_samples: int | None = None,
    max_bytes: int | None = None,
    **extra: Any,
) -> R:
    if max_samples is not None and (isinstance(max_samples, bool) or max_samples < 1):
        raise ValueError(f"max_samples must be a positive integer, got {max_samples!r}")
    data = Input.of(source)
    if filename is None and data.path is not None:
        filename = data.path.name
    fmt = detect_format(content_type, filename, dtype=dtype, head=lambda: data.head(1024))
    if channel is not None and fmt in _SINGLE_SERIES:
        raise ReaderError(
            f"{fmt}: channel={channel!r} chooses a series of a multi-channel file, but a "
            f"{_SINGLE_SERIES[fmt]} holds just one: leave channel out",
            source_format=fmt,
        )
    try:
        return readers[fmt](
            data,
            dtype=dtype,
            channel=channel,
            max_samples=max_samples,
            max_bytes=max_bytes,
            **extra,
        )
    except ReaderError:
        raise
    except MemoryError:
        raise ReaderError(f"{fmt}: the record does not fit in memory", source_format=fmt) from None

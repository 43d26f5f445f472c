"""WAV files: PCM 8/16/24/32-bit integers and 32/64-bit floats, mono or one channel.

The RIFF chunks are walked here (the ``fmt `` and ``data`` chunks found, their sizes
checked against the file, the sample count checked against ``max_samples`` before the
data is read); ``scipy.io.wavfile`` then decodes a stream holding just those two chunks,
so it has nothing to warn about (warnings are process-global state, unsafe to silence
from the service's worker threads). Integer PCM is scaled to full scale = 1.0 (a
left-justified 24-bit sample and a 32-bit one scale alike), floats are kept as stored.
The rate comes from the header.
"""

from __future__ import annotations

import io
import struct
from typing import IO, Any

import numpy as np

from service.readers._base import (
    DecodedRecord,
    Input,
    ReaderError,
    check_count,
    finish,
    positive_number,
)

RIFF_MAGIC = b"RIFF"
WAVE_MAGIC = b"WAVE"
_FMT = "wav"
# The sample sizes scipy reads (PCM 8-32 bits, float 32/64).
_BITS = (8, 16, 24, 32, 64)
# A fmt chunk is 16, 18 or 40 bytes; more is not a WAV header.
_MAX_FMT_CHUNK = 1024


def _chunks(f: IO[bytes], size: int) -> tuple[bytes, int, int]:
    """(fmt chunk, data offset, data size) of a little-endian RIFF/WAVE file."""
    head = f.read(12)
    if len(head) < 12 or head[:4] != RIFF_MAGIC or head[8:12] != WAVE_MAGIC:
        kind = "big-endian RIFX and RF64 are not read" if head[:4] in (b"RIFX", b"RF64") else ""
        raise ReaderError(
            f"wav: not a WAV file (no RIFF/WAVE header{'; ' + kind if kind else ''})",
            source_format=_FMT,
        )
    fmt_chunk: bytes | None = None
    position = 12
    while position + 8 <= size:
        f.seek(position)
        chunk_id, chunk_size = struct.unpack("<4sI", f.read(8))
        start = position + 8
        if chunk_id == b"fmt ":
            if not 16 <= chunk_size <= _MAX_FMT_CHUNK:
                raise ReaderError(f"wav: bad fmt chunk of {chunk_size} bytes", source_format=_FMT)
            if start + chunk_size > size:
                raise ReaderError(
                    f"wav: truncated file: the fmt chunk declares {chunk_size} bytes, "
                    f"{size - start} remain",
                    source_format=_FMT,
                )
            fmt_chunk = f.read(chunk_size)
        elif chunk_id == b"data":
            if fmt_chunk is None:
                raise ReaderError(
                    "wav: the data chunk comes before the fmt chunk", source_format=_FMT
                )
            if start + chunk_size > size:
                raise ReaderError(
                    f"wav: truncated file: the data chunk declares {chunk_size} bytes, "
                    f"{size - start} remain",
                    source_format=_FMT,
                )
            return fmt_chunk, start, chunk_size
        position = start + chunk_size + (chunk_size & 1)
    raise ReaderError(
        "wav: no fmt chunk" if fmt_chunk is None else "wav: no data chunk", source_format=_FMT
    )


def _frame_bytes(fmt_chunk: bytes) -> int:
    """The bytes of one frame, once the fmt chunk's channels, bits and block agree."""
    _, n_channels, _, _, block, bits = struct.unpack("<HHIIHH", fmt_chunk[:16])
    if n_channels == 0:
        raise ReaderError("wav: bad fmt chunk: 0 channels", source_format=_FMT)
    if bits not in _BITS:
        raise ReaderError(
            f"wav: bad fmt chunk: {bits} bits per sample (expected 8, 16, 24, 32 or 64)",
            source_format=_FMT,
        )
    if block != n_channels * bits // 8:
        raise ReaderError(
            f"wav: bad fmt chunk: {n_channels} channels of {bits} bits make "
            f"{n_channels * bits // 8} bytes a frame, the header says {block}",
            source_format=_FMT,
        )
    return block


def _scale(dtype: np.dtype) -> tuple[float, float]:
    """(offset, factor) taking stored PCM integers to full scale = 1.0."""
    if dtype.kind == "u":  # 8-bit PCM is unsigned, centred on 128
        half = 2.0 ** (8 * dtype.itemsize - 1)
        return half, 1.0 / half
    if dtype.kind == "i":
        return 0.0, 1.0 / 2.0 ** (8 * dtype.itemsize - 1)
    return 0.0, 1.0


def _channel_index(channel: str | int | None, n_channels: int) -> int:
    if channel is None:
        if n_channels == 1:
            return 0
        raise ReaderError(
            f"wav: {n_channels} channels: choose one with channel=0..{n_channels - 1}",
            source_format=_FMT,
        )
    try:
        index = int(channel)
    except ValueError:
        raise ReaderError(
            f"wav: channel must be an index 0..{n_channels - 1}, got {channel!r}",
            source_format=_FMT,
        ) from None
    if not 0 <= index < n_channels:
        raise ReaderError(
            f"wav: no channel {index}: the file has {n_channels} (0..{n_channels - 1})",
            source_format=_FMT,
        )
    return index


def decode_wav(
    source: Input, *, channel: str | int | None, max_samples: int | None, **_: Any
) -> DecodedRecord:
    with source.open() as f:
        fmt_chunk, data_offset, data_size = _chunks(f, source.size)
        block = _frame_bytes(fmt_chunk)
        check_count(data_size // block, max_samples, _FMT, "data chunk")
        f.seek(data_offset)
        data = f.read(data_size)
    # Just the two chunks: scipy sees a clean file with nothing to warn about.
    body = b"fmt " + struct.pack("<I", len(fmt_chunk)) + fmt_chunk + (b"\0" * (len(fmt_chunk) & 1))
    body += b"data" + struct.pack("<I", len(data)) + data
    clean = RIFF_MAGIC + struct.pack("<I", 4 + len(body)) + WAVE_MAGIC + body
    from scipy.io import wavfile  # here: scipy.io costs a decoder of another format 0.3 s

    try:
        rate, samples = wavfile.read(io.BytesIO(clean), mmap=False)
    except MemoryError:
        raise
    except Exception as exc:  # ValueError (unknown format tag, bit depth), struct.error, ...
        raise ReaderError(f"wav: unreadable WAV file: {exc}", source_format=_FMT) from exc
    fs_hz = positive_number(rate, _FMT, "sampling rate in the header")
    n_channels = 1 if samples.ndim == 1 else samples.shape[1]
    index = _channel_index(channel, n_channels)
    column = samples if samples.ndim == 1 else samples[:, index]
    offset, factor = _scale(column.dtype)
    metadata: dict[str, Any] = {"dtype": column.dtype.name, "n_channels": n_channels}
    if column.dtype.kind in "iu":
        metadata["pcm_full_scale"] = 1.0
    values = column if offset == 0.0 else column.astype(np.float64) - offset
    return finish(
        values,
        fmt=_FMT,
        what=f"channel {index}",
        max_samples=max_samples,
        fs_hz=fs_hz,
        channel=str(index) if n_channels > 1 else None,
        metadata=metadata,
        scale=None if factor == 1.0 else factor,
    )

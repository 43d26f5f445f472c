"""WAV files (``scipy.io.wavfile``): PCM 8/16/24/32-bit integers and 32/64-bit floats.

Integer PCM is scaled to full scale = 1.0 (a left-justified 24-bit sample and a 32-bit one
scale alike), floats are kept as stored. The rate comes from the header.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from scipy.io import wavfile

from service.readers._base import DecodedRecord, Input, ReaderError, finish, positive_number

RIFF_MAGIC = b"RIFF"
WAVE_MAGIC = b"WAVE"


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
            source_format="wav",
        )
    try:
        index = int(channel)
    except ValueError:
        raise ReaderError(
            f"wav: channel must be an index 0..{n_channels - 1}, got {channel!r}",
            source_format="wav",
        ) from None
    if not 0 <= index < n_channels:
        raise ReaderError(
            f"wav: no channel {index}: the file has {n_channels} (0..{n_channels - 1})",
            source_format="wav",
        )
    return index


def decode_wav(
    source: Input, *, channel: str | int | None, max_samples: int | None, **_: Any
) -> DecodedRecord:
    fmt = "wav"
    head = source.head(12)
    if head[:4] not in (RIFF_MAGIC, b"RIFX", b"RF64") or head[8:12] != WAVE_MAGIC:
        raise ReaderError("wav: not a WAV file (no RIFF/WAVE header)", source_format=fmt)
    with source.open() as f, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            rate, data = wavfile.read(f, mmap=False)
        except MemoryError:
            raise
        except Exception as exc:  # scipy raises ValueError, EOFError, struct.error, ...
            raise ReaderError(f"wav: unreadable WAV file: {exc}", source_format=fmt) from exc
    fs_hz = positive_number(rate, fmt, "sampling rate in the header")
    n_channels = 1 if data.ndim == 1 else data.shape[1]
    index = _channel_index(channel, n_channels)
    column = data if data.ndim == 1 else data[:, index]
    offset, factor = _scale(column.dtype)
    metadata: dict[str, Any] = {"dtype": column.dtype.name, "n_channels": n_channels}
    if column.dtype.kind in "iu":
        metadata["pcm_full_scale"] = 1.0
    if caught:
        metadata["warnings"] = [str(w.message) for w in caught]
    values = column if offset == 0.0 else column.astype(np.float64) - offset
    return finish(
        values,
        fmt=fmt,
        what=f"channel {index}",
        max_samples=max_samples,
        fs_hz=fs_hz,
        channel=str(index) if n_channels > 1 else None,
        metadata=metadata,
        scale=None if factor == 1.0 else factor,
    )

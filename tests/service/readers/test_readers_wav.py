"""WAV files: float and PCM round trips, channels, malformed headers."""

from __future__ import annotations

import numpy as np
import pytest
from bcm_encoders import (
    encode_wav,
)
from readers_support import WAV, assert_exact

from service.readers import (
    ReaderError,
    TooManySamples,
    decode_samples,
)


def test_wav_float32_round_trips_exactly_with_its_rate(samples: np.ndarray) -> None:
    record = decode_samples(encode_wav(samples, 12000), content_type=WAV)
    assert_exact(record, samples)
    assert (record.fs_hz, record.source_format, record.channel) == (12000.0, "wav", None)


@pytest.mark.parametrize(("dtype", "full_scale"), [("int16", 2**15), ("int32", 2**31)])
def test_wav_pcm_is_scaled_to_full_scale_one(
    rng: np.random.Generator, dtype: str, full_scale: int
) -> None:
    info = np.iinfo(dtype)
    pcm = rng.integers(info.min, info.max, 2000, endpoint=True).astype(dtype)
    record = decode_samples(encode_wav(pcm, 48000), filename="rec.WAV")
    assert_exact(record, pcm.astype(np.float64) / full_scale)
    assert record.metadata["pcm_full_scale"] == 1.0


def test_wav_24_bit_pcm(rng: np.random.Generator) -> None:
    values = rng.integers(-(2**23), 2**23, 500)
    frames = b"".join(int(v).to_bytes(3, "little", signed=True) for v in values)
    header = (
        b"RIFF" + (36 + len(frames)).to_bytes(4, "little") + b"WAVEfmt "
        + (16).to_bytes(4, "little") + (1).to_bytes(2, "little") + (1).to_bytes(2, "little")
        + (25600).to_bytes(4, "little") + (25600 * 3).to_bytes(4, "little")
        + (3).to_bytes(2, "little") + (24).to_bytes(2, "little")
        + b"data" + len(frames).to_bytes(4, "little")
    )  # fmt: skip
    record = decode_samples(header + frames, content_type="audio/x-wav")
    assert_exact(record, values / 2**23)
    assert record.fs_hz == 25600.0


def test_wav_8_bit_pcm_is_centred(rng: np.random.Generator) -> None:
    pcm = rng.integers(0, 256, 300).astype(np.uint8)
    record = decode_samples(encode_wav(pcm, 8000), content_type=WAV)
    assert_exact(record, (pcm.astype(np.float64) - 128) / 128)


def test_wav_stereo_needs_a_channel(samples: np.ndarray) -> None:
    data = encode_wav(np.stack([samples, -samples], axis=1), 12000)
    with pytest.raises(ReaderError, match=r"wav: 2 channels: choose one with channel=0..1"):
        decode_samples(data, content_type=WAV)
    assert_exact(decode_samples(data, content_type=WAV, channel=1), -samples)
    assert decode_samples(data, content_type=WAV, channel="0").channel == "0"
    with pytest.raises(ReaderError, match=r"wav: no channel 2: the file has 2"):
        decode_samples(data, content_type=WAV, channel=2)
    with pytest.raises(ReaderError, match=r"wav: channel must be an index 0..1, got 'left'"):
        decode_samples(data, content_type=WAV, channel="left")


def test_rejects_malformed_wav(samples: np.ndarray) -> None:
    data = encode_wav(samples, 12000)
    with pytest.raises(ReaderError, match=r"wav: not a WAV file \(no RIFF/WAVE header\)"):
        decode_samples(data[:8] + b"AVI " + data[12:], content_type=WAV)
    with pytest.raises(ReaderError, match=r"wav: not a WAV file .*big-endian RIFX"):
        decode_samples(b"RIFX" + data[4:], content_type=WAV)
    with pytest.raises(ReaderError, match=r"wav: truncated file: the fmt chunk declares 18"):
        decode_samples(data[:30], content_type=WAV)
    with pytest.raises(ReaderError, match=r"wav: no data chunk"):
        decode_samples(data[:38], content_type=WAV)
    with pytest.raises(ReaderError, match=r"wav: truncated file: the data chunk declares 16384"):
        decode_samples(data[:-100], content_type=WAV)
    with pytest.raises(ReaderError, match=r"wav: bad fmt chunk: 0 channels"):
        decode_samples(data[:22] + b"\0\0" + data[24:], content_type=WAV)
    nan = samples.copy()
    nan[5] = np.nan
    with pytest.raises(ReaderError, match=r"wav: channel 0: sample 5 is NaN"):
        decode_samples(encode_wav(nan, 12000), content_type=WAV)
    with pytest.raises(TooManySamples, match=r"wav: data chunk holds 4096 samples"):
        decode_samples(data, content_type=WAV, max_samples=1000)


def test_wav_with_extra_chunks_decodes_without_warnings(samples: np.ndarray) -> None:
    data = encode_wav(samples, 12000)
    listing = b"LIST" + (5).to_bytes(4, "little") + b"INFOx\0"  # odd size: one pad byte
    data = data[:4] + (len(data) - 8 + len(listing)).to_bytes(4, "little") + data[8:]
    fmt_end = 12 + 8 + int.from_bytes(data[16:20], "little")
    tagged = data[:fmt_end] + listing + data[fmt_end:]
    assert_exact(decode_samples(tagged, content_type=WAV), samples)

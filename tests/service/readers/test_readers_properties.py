"""Property tests: arbitrary bytes only ever raise ReaderError; finite arrays round-trip."""

from __future__ import annotations

import numpy as np
import pytest
from bcm_encoders import (
    encode_csv,
    encode_json,
    encode_mat,
    encode_mat73,
    encode_npy,
    encode_npz,
    encode_raw,
    encode_wav,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from service.readers import ReaderError, decode_samples

# One content type per decoder (mat covers v5 and, by its magic number, v7.3).
CONTENT_TYPES = {
    "raw": "application/octet-stream",
    "npy": "application/x-npy",
    "npz": "application/x-npz",
    "wav": "audio/wav",
    "csv": "text/csv",
    "mat": "application/x-matlab-data",
    "json": "application/json",
}

SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MAX_SAMPLES = 100_000

finite32 = st.floats(width=32, allow_nan=False, allow_infinity=False)
finite64 = st.floats(allow_nan=False, allow_infinity=False)


def arrays(
    dtype: type, elements: st.SearchStrategy[float], min_size: int = 1
) -> st.SearchStrategy[np.ndarray]:
    return hnp.arrays(dtype, st.integers(min_size, 64), elements=elements)


def series(min_size: int = 1) -> st.SearchStrategy[np.ndarray]:
    """float32 or float64 arrays of finite values."""
    return st.one_of(arrays(np.float32, finite32, min_size), arrays(np.float64, finite64, min_size))


def _decode_or_reader_error(data: bytes, fmt: str) -> None:
    try:
        record = decode_samples(
            data, content_type=CONTENT_TYPES[fmt], dtype="float32" if fmt == "raw" else None,
            max_samples=MAX_SAMPLES,
        )  # fmt: skip
    except ReaderError:
        return
    assert record.samples.ndim == 1 and record.samples.size >= 1
    assert np.isfinite(record.samples).all()


def _prefixed(magic: bytes) -> st.SearchStrategy[bytes]:
    """Bytes that start like the format, so the fuzzing gets past the first check."""
    return st.binary(max_size=600).map(lambda tail: magic + tail)


@pytest.mark.parametrize("fmt", sorted(CONTENT_TYPES))
@SETTINGS
@given(data=st.binary(max_size=2000))
def test_arbitrary_bytes_raise_only_reader_error(fmt: str, data: bytes) -> None:
    _decode_or_reader_error(data, fmt)


MAGICS = {
    "npy": b"\x93NUMPY\x01\x00",
    "npz": b"PK\x03\x04",
    "wav": b"RIFF\x00\x10\x00\x00WAVEfmt ",
    "mat": b"MATLAB 5.0 MAT-file".ljust(124) + b"\x00\x01IM",
}


@pytest.mark.parametrize("fmt", sorted(MAGICS))
@SETTINGS
@given(data=st.data())
def test_bytes_with_a_valid_magic_raise_only_reader_error(fmt: str, data: st.DataObject) -> None:
    _decode_or_reader_error(data.draw(_prefixed(MAGICS[fmt])), fmt)


def _corrupt(valid: bytes, data: st.DataObject) -> bytes:
    """A valid file truncated or with some bytes overwritten."""
    if data.draw(st.booleans()):
        return valid[: data.draw(st.integers(0, len(valid) - 1))]
    damaged = bytearray(valid)
    for _ in range(data.draw(st.integers(1, 8))):
        damaged[data.draw(st.integers(0, len(valid) - 1))] = data.draw(st.integers(0, 255))
    return bytes(damaged)


VALID = np.linspace(-1.0, 1.0, 64, dtype=np.float32)
VALID_FILES = {
    "npy": encode_npy(VALID),
    "npz": encode_npz(VALID, fs=np.float64(12000), rpm=np.float64(1797)),
    "wav": encode_wav(VALID, 12000),
    "csv": encode_csv(VALID, header="time,x", fs_hz=12000),
    "mat": encode_mat({"X1_DE_time": VALID[:, None], "X1RPM": np.array([[1797.0]])}),
    "json": encode_json(VALID, fs_hz=12000),
}
VALID_FILES_MAT73 = encode_mat73({"X1_DE_time": VALID[:, None], "X1RPM": np.array([[1.0]])})


@pytest.mark.parametrize("fmt", sorted(VALID_FILES))
@SETTINGS
@given(data=st.data())
def test_damaged_files_raise_only_reader_error(fmt: str, data: st.DataObject) -> None:
    _decode_or_reader_error(_corrupt(VALID_FILES[fmt], data), fmt)


@settings(max_examples=50, deadline=None)
@given(data=st.data())
def test_damaged_mat73_raises_only_reader_error(data: st.DataObject) -> None:
    _decode_or_reader_error(_corrupt(VALID_FILES_MAT73, data), "mat")


def _assert_round_trip(record, expected: np.ndarray) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_array_equal(record.samples, expected.astype(np.float64))


@SETTINGS
@given(x=series())
def test_raw_round_trips(x: np.ndarray) -> None:
    record = decode_samples(encode_raw(x), content_type="application/octet-stream", dtype=x.dtype)
    _assert_round_trip(record, x)


@SETTINGS
@given(x=series())
def test_npy_round_trips(x: np.ndarray) -> None:
    _assert_round_trip(decode_samples(encode_npy(x), content_type="application/x-npy"), x)


@SETTINGS
@given(x=arrays(np.float32, finite32), fs=st.floats(1.0, 1e6), compressed=st.booleans())
def test_npz_round_trips(x: np.ndarray, fs: float, compressed: bool) -> None:
    record = decode_samples(encode_npz(x, compressed=compressed, fs=fs), filename="r.npz")
    _assert_round_trip(record, x)
    assert record.fs_hz == fs


@SETTINGS
@given(x=arrays(np.float32, finite32), fs=st.integers(1, 200_000))
def test_wav_round_trips(x: np.ndarray, fs: int) -> None:
    record = decode_samples(encode_wav(x, fs), content_type="audio/wav")
    _assert_round_trip(record, x)
    assert record.fs_hz == fs


@SETTINGS
@given(x=arrays(np.int16, st.integers(-(2**15), 2**15 - 1)))
def test_wav_pcm16_round_trips(x: np.ndarray) -> None:
    record = decode_samples(encode_wav(x, 8000), content_type="audio/wav")
    _assert_round_trip(record, x / 2**15)


@SETTINGS
@given(x=series())
def test_csv_round_trips(x: np.ndarray) -> None:
    _assert_round_trip(decode_samples(encode_csv(x), content_type="text/csv"), x)


@SETTINGS
@given(x=arrays(np.float64, finite64), header=st.sampled_from(["x", "signal", "Acc (m/s^2)"]))
def test_csv_with_header_round_trips(x: np.ndarray, header: str) -> None:
    record = decode_samples(encode_csv(x, header=header), content_type="text/csv")
    _assert_round_trip(record, x)


@SETTINGS
@given(x=series())
def test_json_round_trips(x: np.ndarray) -> None:
    _assert_round_trip(decode_samples(encode_json(x), content_type="application/json"), x)


@SETTINGS
@given(x=series(min_size=2), zlib=st.booleans())
def test_mat_v5_round_trips(x: np.ndarray, zlib: bool) -> None:
    data = encode_mat({"X7_DE_time": x[:, None], "X7RPM": np.array([[1730.0]])}, compressed=zlib)
    record = decode_samples(data, content_type="application/x-matlab-data")
    _assert_round_trip(record, x)
    assert record.rpm == 1730.0


@settings(max_examples=100, deadline=None)
@given(x=series(min_size=2))
def test_mat_v7_3_round_trips(x: np.ndarray) -> None:
    record = decode_samples(encode_mat73({"acc": x[:, None]}), filename="r.mat")
    _assert_round_trip(record, x)

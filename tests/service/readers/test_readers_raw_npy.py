"""Raw and .npy bodies: exact round trips, precise refusals, and streaming a chunk at a
time."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from bcm_encoders import (
    encode_npy,
    encode_npz,
    encode_raw,
    encode_wav,
)
from readers_support import NPY, NPZ, OCTET, WAV, assert_exact

from service.readers import (
    CHUNK_SAMPLES,
    ReaderError,
    StreamedRecord,
    TooManySamples,
    decode_samples,
    stream_samples,
)


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_raw_round_trips_exactly(rng: np.random.Generator, dtype: str) -> None:
    x = rng.standard_normal(1000).astype(dtype)
    record = decode_samples(encode_raw(x), content_type=OCTET, dtype=dtype)
    assert_exact(record, x)
    assert record.source_format == "raw"
    assert record.fs_hz is None and record.rpm is None
    assert record.metadata["dtype"] == dtype


def test_raw_defaults_to_float32(samples: np.ndarray) -> None:
    assert_exact(decode_samples(samples.tobytes(), content_type=OCTET), samples)


def test_raw_reads_a_path_and_a_file_object(tmp_path: Path, samples: np.ndarray) -> None:
    path = tmp_path / "record.f32"
    path.write_bytes(samples.tobytes())
    assert_exact(decode_samples(path), samples)
    assert_exact(decode_samples(str(path), dtype="float32"), samples)
    with path.open("rb") as f:
        assert_exact(decode_samples(f, content_type=OCTET, dtype="<f4"), samples)


def test_raw_copies_a_mutable_buffer(samples: np.ndarray) -> None:
    buffer = bytearray(samples.tobytes())
    record = decode_samples(buffer, content_type=OCTET, dtype="float32")
    buffer[:4] = b"\0\0\0\0"
    assert_exact(record, samples)


def test_rejects_raw_body_not_a_whole_number_of_samples(samples: np.ndarray) -> None:
    with pytest.raises(ReaderError, match=r"raw: 16383 bytes is not a whole number of float32"):
        decode_samples(samples.tobytes()[:-1], content_type=OCTET, dtype="float32")


def test_rejects_raw_dtype_other_than_float32_or_float64(samples: np.ndarray) -> None:
    for dtype in ("int16", ">f4", "complex64"):
        with pytest.raises(ReaderError, match=r"raw: dtype must be float32 or float64"):
            decode_samples(samples.tobytes(), content_type=OCTET, dtype=dtype)


def test_rejects_empty_raw_body() -> None:
    with pytest.raises(ReaderError, match=r"raw: the body is empty"):
        decode_samples(b"", content_type=OCTET, dtype="float32")


@pytest.mark.parametrize(
    ("value", "name"), [(np.nan, "NaN"), (np.inf, r"\+inf"), (-np.inf, "-inf")]
)
def test_rejects_non_finite_raw_sample_naming_its_index(
    samples: np.ndarray, value: float, name: str
) -> None:
    x = samples.copy()
    x[17] = value
    x[99] = value
    with pytest.raises(ReaderError, match=rf"raw: body: sample 17 is {name} \(and 1 more"):
        decode_samples(x.tobytes(), content_type=OCTET, dtype="float32")


def test_raw_over_max_samples_is_too_many_samples(samples: np.ndarray) -> None:
    with pytest.raises(
        TooManySamples, match=r"raw: body holds 4096 samples, more than the limit of 4000"
    ) as info:
        decode_samples(samples.tobytes(), content_type=OCTET, max_samples=4000)
    assert (info.value.n_samples, info.value.max_samples) == (4096, 4000)
    assert isinstance(info.value, ReaderError)


# --- npy -------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", ["float32", "float64", ">f8", "int16", "uint8", "float16"])
def test_npy_round_trips_exactly(rng: np.random.Generator, dtype: str) -> None:
    x = (rng.standard_normal(777) * 50).astype(dtype)
    record = decode_samples(encode_npy(x), content_type=NPY)
    assert_exact(record, x)
    assert record.source_format == "npy"


def test_npy_accepts_a_column_vector(samples: np.ndarray) -> None:
    assert_exact(decode_samples(encode_npy(samples[:, None]), content_type=NPY), samples)
    assert_exact(
        decode_samples(encode_npy(np.asfortranarray(samples[None, :])), filename="a.npy"), samples
    )


def test_npy_never_loads_a_pickle() -> None:
    buffer = io.BytesIO()
    np.save(buffer, np.array([1.0, None, "x"], dtype=object), allow_pickle=True)
    with pytest.raises(ReaderError, match=r"npy: array holds Python objects .* never loaded"):
        decode_samples(buffer.getvalue(), content_type=NPY)


def test_rejects_npy_of_0d_2d_empty_complex_and_strings() -> None:
    cases = [
        (np.float64(3.0), r"npy: array is 0-d"),
        (np.zeros((10, 3)), r"npy: array has shape \(10, 3\): expected a 1-D"),
        (np.zeros(0), r"npy: array is empty"),
        (np.zeros(5, dtype=complex), r"npy: array has dtype '<c16' \(complex128\)"),
        (np.array(["a", "b"]), r"npy: array has dtype '<U1'"),
        (np.zeros(3, dtype=bool), r"npy: array has dtype '\|b1'"),
    ]
    for value, message in cases:
        with pytest.raises(ReaderError, match=message):
            decode_samples(encode_npy(np.asarray(value)), content_type=NPY)


def test_rejects_truncated_npy(samples: np.ndarray) -> None:
    data = encode_npy(samples)
    with pytest.raises(ReaderError, match=r"npy: array is truncated: header declares 4096 values"):
        decode_samples(data[:-10], content_type=NPY)
    with pytest.raises(ReaderError, match=r"npy: array has a malformed .npy header"):
        decode_samples(data[:40], content_type=NPY)


def test_rejects_npy_without_magic(samples: np.ndarray) -> None:
    with pytest.raises(ReaderError, match=r"npy: array is not a .npy array"):
        decode_samples(samples.tobytes(), content_type=NPY)


def test_npy_nan_names_the_sample(samples: np.ndarray) -> None:
    x = samples.copy()
    x[4000] = np.nan
    with pytest.raises(ReaderError, match=r"npy: array: sample 4000 is NaN$"):
        decode_samples(encode_npy(x), content_type=NPY)


def test_npy_over_max_samples_before_reading(samples: np.ndarray) -> None:
    header_only = encode_npy(samples)[:128]  # the data is not there: refused on the header
    with pytest.raises(TooManySamples, match=r"npy: array holds 4096 samples"):
        decode_samples(header_only, content_type=NPY, max_samples=100)


# --- streamed: raw and npy a chunk at a time ------------------------------------------


def _joined(record: StreamedRecord) -> np.ndarray:
    chunks = list(record.chunks())
    for chunk in chunks:
        assert chunk.dtype == record.dtype and chunk.ndim == 1 and chunk.size <= CHUNK_SAMPLES
    return np.concatenate(chunks)


@pytest.mark.parametrize(
    ("stored", "content_type", "dtype"),
    [
        ("<f4", OCTET, "float32"),
        ("<f8", OCTET, "float64"),
        ("<f4", NPY, None),
        (">i2", NPY, None),
        ("fortran-row", NPY, None),
    ],
)
def test_streamed_record_gives_the_decoded_samples_a_chunk_at_a_time(
    rng: np.random.Generator, tmp_path: Path, stored: str, content_type: str, dtype: str | None
) -> None:
    x = rng.standard_normal(2 * CHUNK_SAMPLES + 123) * 50
    if stored == "fortran-row":
        body = encode_npy(np.asfortranarray(x[None, :]))
    elif content_type == NPY:
        body = encode_npy(x.astype(stored))
    else:
        body = x.astype(stored).tobytes()
    whole = decode_samples(body, content_type=content_type, dtype=dtype)
    path = tmp_path / "body"
    path.write_bytes(body)
    with path.open("rb") as spooled:
        for source in (body, path, spooled):
            record = stream_samples(source, content_type=content_type, dtype=dtype)
            assert record.n_samples == whole.n_samples == x.size
            assert record.source_format == whole.source_format
            assert (
                record.dtype
                == whole.dtype
                == ("<f8" if stored in (">i2", "fortran-row") else stored)
            )
            assert len(list(record.chunks())) == 3
            np.testing.assert_array_equal(_joined(record), whole.samples)


@pytest.mark.parametrize(
    ("bad", "message", "n_yielded"),
    [
        ([-1], f"sample {2 * CHUNK_SAMPLES + 4} is NaN", 2),
        ([10, -1], "sample 10 is NaN (and 1 more non-finite samples)", 0),
        ([CHUNK_SAMPLES + 1, -2, -1], f"sample {CHUNK_SAMPLES + 1} is NaN (and 2 more", 1),
    ],
)
def test_streamed_non_finite_sample_is_named_as_decoding_whole_names_it(
    rng: np.random.Generator, bad: list[int], message: str, n_yielded: int
) -> None:
    x = rng.standard_normal(2 * CHUNK_SAMPLES + 5).astype(np.float32)
    x[bad] = np.nan
    with pytest.raises(ReaderError) as whole:
        decode_samples(x.tobytes(), content_type=OCTET)
    assert message in str(whole.value)
    yielded = []
    with pytest.raises(ReaderError) as streamed:
        for chunk in stream_samples(x.tobytes(), content_type=OCTET).chunks():
            yielded.append(chunk)
    assert str(streamed.value) == str(whole.value)
    # every chunk before the first bad value, none from it on
    assert len(yielded) == n_yielded


def test_streamed_npy_is_checked_on_its_header_before_any_value_is_read(
    samples: np.ndarray,
) -> None:
    data = encode_npy(samples)
    with pytest.raises(ReaderError, match=r"npy: array is truncated: header declares 4096 values"):
        stream_samples(data[:-10], content_type=NPY)
    with pytest.raises(TooManySamples, match=r"npy: array holds 4096 samples"):
        stream_samples(data[:128], content_type=NPY, max_samples=100)


def test_other_formats_stream_their_decoded_samples(samples: np.ndarray) -> None:
    body = encode_wav(samples, 12_000)
    record = stream_samples(body, content_type=WAV)
    assert record.fs_hz == 12_000 and record.source_format == "wav"
    np.testing.assert_array_equal(_joined(record), decode_samples(body, content_type=WAV).samples)


@pytest.mark.parametrize(
    ("stored", "kept"),
    [("<f2", "<f2"), ("<f4", "<f4"), (">f4", "<f4"), ("<f8", "<f8"), ("<i2", "<f8")],
)
def test_isolated_decoder_hands_back_the_dtype_it_keeps(
    rng: np.random.Generator, stored: str, kept: str
) -> None:
    # an npz is decoded in the child process: its samples come back over the pipe as kept
    x = (rng.standard_normal(3 * CHUNK_SAMPLES // 2) * 100).astype(stored)
    record = stream_samples(encode_npz(x, fs=12_000.0), content_type=NPZ)
    assert record.dtype == np.dtype(kept)
    joined = _joined(record)
    assert joined.dtype == np.dtype(kept)
    np.testing.assert_array_equal(joined, x.astype(kept))

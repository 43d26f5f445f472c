"""Each format round-trips to identical samples; each malformed input is named precisely."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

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

from service.readers import (
    CHUNK_SAMPLES,
    DecodedRecord,
    ReaderError,
    StreamedRecord,
    TooManySamples,
    UnsupportedFormat,
    decode_samples,
    detect_format,
    stream_samples,
    supported_content_types,
)

NPY = "application/x-npy"
NPZ = "application/x-npz"
OCTET = "application/octet-stream"
JSON = "application/json"
WAV = "audio/wav"
CSV = "text/csv"
MAT = "application/x-matlab-data"


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture
def samples(rng: np.random.Generator) -> np.ndarray:
    return rng.standard_normal(4096).astype(np.float32)


def assert_exact(record: DecodedRecord, expected: np.ndarray) -> None:
    assert record.samples.dtype == np.float64
    assert record.samples.ndim == 1
    assert record.samples.flags.c_contiguous
    assert not record.samples.flags.writeable
    np.testing.assert_array_equal(record.samples, expected.astype(np.float64))


# --- raw -------------------------------------------------------------------------------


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
        assert chunk.dtype == np.float64 and chunk.ndim == 1 and chunk.size <= CHUNK_SAMPLES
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


# --- npz -------------------------------------------------------------------------------


@pytest.mark.parametrize("compressed", [True, False])
def test_npz_round_trips_with_fs_and_rpm(samples: np.ndarray, compressed: bool) -> None:
    data = encode_npz(samples, compressed=compressed, fs=12000.0, rpm=1797, signal_fe=samples * 2)
    record = decode_samples(data, content_type=NPZ)
    assert_exact(record, samples)
    assert (record.fs_hz, record.rpm) == (12000.0, 1797.0)
    assert record.channel == "signal"
    assert record.metadata["other_arrays"] == ["signal_fe"]
    other = decode_samples(data, filename="x.npz", channel="signal_fe")
    assert_exact(other, samples * 2)


def test_npz_single_array_without_name(samples: np.ndarray) -> None:
    buffer = io.BytesIO()
    np.savez(buffer, samples, fs_hz=np.float64(48000))
    record = decode_samples(buffer.getvalue(), content_type=NPZ)
    assert_exact(record, samples)
    assert record.channel == "arr_0" and record.fs_hz == 48000.0


def test_npz_reads_the_cwru_layout(tmp_path: Path, samples: np.ndarray) -> None:
    path = tmp_path / "12k_DE_IR007_0_105.npz"
    np.savez(path, signal=samples, fs=np.float64(12000), rpm=np.float64(1797))
    record = decode_samples(path)
    assert_exact(record, samples)
    assert record.fs_hz == 12000.0


def test_rejects_npz_with_ambiguous_or_missing_arrays(samples: np.ndarray) -> None:
    buffer = io.BytesIO()
    np.savez(buffer, a=samples, b=samples)
    with pytest.raises(ReaderError, match=r"npz: several arrays \(a, b\) and none named 'signal'"):
        decode_samples(buffer.getvalue(), content_type=NPZ)
    with pytest.raises(ReaderError, match=r"npz: no array named 'c' \(arrays: a, b\)"):
        decode_samples(buffer.getvalue(), content_type=NPZ, channel="c")
    buffer = io.BytesIO()
    np.savez(buffer, fs=12000.0)
    with pytest.raises(ReaderError, match=r"npz: no array of samples \(arrays: fs\)"):
        decode_samples(buffer.getvalue(), content_type=NPZ)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"fs": -1.0}, r"npz: sampling rate array 'fs' must be > 0 and finite, got -1.0"),
        ({"fs": np.nan}, r"npz: sampling rate array 'fs' must be > 0 and finite, got nan"),
        ({"fs": np.array([1.0, 2.0])}, r"npz: sampling rate array 'fs' must hold one number"),
        ({"rpm": "fast"}, r"npz: speed array 'rpm' must be a single number"),
    ],
)
def test_rejects_npz_with_bad_fs_or_rpm(samples: np.ndarray, fields: dict, message: str) -> None:
    with pytest.raises(ReaderError, match=message):
        decode_samples(encode_npz(samples, **fields), content_type=NPZ)


def test_rejects_npz_with_2d_signal() -> None:
    with pytest.raises(ReaderError, match=r"npz: array 'signal' has shape \(100, 2\)"):
        decode_samples(encode_npz(np.zeros((100, 2))), content_type=NPZ)


def test_npz_never_loads_a_pickle() -> None:
    buffer = io.BytesIO()
    np.savez(buffer, signal=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ReaderError, match=r"npz: array 'signal' holds Python objects"):
        decode_samples(buffer.getvalue(), content_type=NPZ)


def test_npz_bomb_is_refused_before_decompressing() -> None:
    # The header declares 8 GB of float64 zeros (a few MB of deflate); only the header is read.
    buffer = io.BytesIO()
    n = 1_000_000_000
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        with archive.open("signal.npy", "w", force_zip64=True) as member:
            np.lib.format.write_array_header_1_0(
                member, {"descr": "<f8", "fortran_order": False, "shape": (n,)}
            )
            member.write(bytes(1_000_000))
    with pytest.raises(TooManySamples, match=r"npz: array 'signal' holds 1000000000 samples"):
        decode_samples(buffer.getvalue(), content_type=NPZ, max_samples=10_000_000)


def test_rejects_npz_that_is_not_a_zip_or_is_truncated(samples: np.ndarray) -> None:
    with pytest.raises(ReaderError, match=r"npz: not a readable zip archive"):
        decode_samples(b"not a zip at all", content_type=NPZ)
    data = encode_npz(samples)
    with pytest.raises(ReaderError, match=r"npz: "):
        decode_samples(data[: len(data) // 2], content_type=NPZ)


def test_rejects_npz_with_corrupt_member(samples: np.ndarray) -> None:
    data = bytearray(encode_npz(samples, compressed=False))
    data[400:420] = bytes(20)  # inside signal.npy's data: the CRC no longer matches
    with pytest.raises(ReaderError, match=r"npz: damaged archive: Bad CRC-32"):
        decode_samples(bytes(data), content_type=NPZ)


# --- wav -------------------------------------------------------------------------------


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


# --- csv -------------------------------------------------------------------------------


def test_csv_single_column_round_trips_exactly(samples: np.ndarray) -> None:
    record = decode_samples(encode_csv(samples), content_type=CSV)
    assert_exact(record, samples)
    assert (record.fs_hz, record.source_format) == (None, "csv")


def test_csv_time_column_gives_the_rate(samples: np.ndarray) -> None:
    record = decode_samples(encode_csv(samples, header="time,accel", fs_hz=12000), filename="a.csv")
    assert_exact(record, samples)
    assert record.fs_hz == pytest.approx(12000, rel=1e-9)
    assert (record.channel, record.metadata["time_column"]) == ("accel", "time")


def test_csv_time_column_without_header(samples: np.ndarray) -> None:
    record = decode_samples(encode_csv(samples[:100], fs_hz=2560), content_type=CSV)
    assert_exact(record, samples[:100])
    assert record.fs_hz == pytest.approx(2560, rel=1e-9)


def test_csv_time_in_milliseconds_and_named_columns() -> None:
    text = "Time [ms];Drive end;Fan end\n0,0;0,5;1\n0,5;-0,25;2\n1,0;1,5e-1;3\n"
    record = decode_samples(text.encode(), content_type=CSV, channel="drive END")
    assert_exact(record, np.array([0.5, -0.25, 0.15]))
    assert record.fs_hz == pytest.approx(2000.0)
    assert_exact(decode_samples(text.encode(), content_type=CSV, channel=2), np.array([1, 2, 3.0]))


def test_csv_comments_give_fs_and_rpm_and_tabs_and_quotes_work() -> None:
    text = '# fs_hz = 48000\n# rpm: 1772\n"x"\t"y"\n1\t"2"\n3\t4\n'
    record = decode_samples(text.encode(), content_type="text/tab-separated-values", channel="y")
    assert_exact(record, np.array([2.0, 4.0]))
    assert (record.fs_hz, record.rpm) == (48000.0, 1772.0)


def test_csv_is_locale_free(samples: np.ndarray) -> None:
    import locale

    before = locale.setlocale(locale.LC_NUMERIC)
    try:
        for name in ("de_DE.UTF-8", "fr_FR.UTF-8"):
            try:
                locale.setlocale(locale.LC_NUMERIC, name)
            except locale.Error:
                continue
            assert_exact(decode_samples(encode_csv(samples[:50]), content_type=CSV), samples[:50])
    finally:
        locale.setlocale(locale.LC_NUMERIC, before)


def test_csv_signal_column_is_the_default_among_several() -> None:
    record = decode_samples(b"a,signal,b\n1,2,3\n4,5,6\n", content_type=CSV)
    assert_exact(record, np.array([2.0, 5.0]))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"csv: no data lines \(the file is empty\)"),
        ("# only a comment\n\n", r"csv: no data lines"),
        ("x,y\n", r"csv: a header \(x, y\) but no data lines"),
        ("x,y\n1,2\n3\n", r"csv: line 3 has 1 fields, expected 2"),
        ("x\n1\n2\nabc\n", r"csv: line 4, column 1: 'abc', not a number"),
        ("x,y\n1,\n", r"csv: line 2, column 2: an empty field"),
        ("1,2,3\n4,5,6\n", r"csv: 3 data columns \(0, 1, 2\): choose one with channel"),
        ("a,b\n1,2\n", r"csv: 2 data columns \(a, b\)"),
        ("a,b\n1,2\n", r"csv: 2 data columns"),
        ("x\n1\nnan\n", r"csv: column 'x': sample 1 is NaN"),
        ("1\n-inf\n", r"csv: column 0: sample 1 is -inf"),
        ("t,x\n0,1\n1,2\n5,3\n", r"csv: time column 't' is not evenly increasing"),
        ("t,x\n0,1\n0,2\n", r"csv: time column 't' is not evenly increasing"),
        ("t,x\n0,1\n", r"csv: time column 't' needs at least 2 rows"),
        ("# fs_hz = fast\n1\n", r"csv: line 1: fs_hz in a comment must be a number, got 'fast'"),
        ("# fs_hz = -5\n1\n", r"csv: fs_hz in a comment must be > 0 and finite, got -5.0"),
    ],
)
def test_rejects_malformed_csv(text: str, message: str) -> None:
    with pytest.raises(ReaderError, match=message):
        decode_samples(text.encode(), content_type=CSV)


def test_rejects_csv_with_unknown_column_or_binary_data() -> None:
    with pytest.raises(ReaderError, match=r"csv: no column named 'z' \(columns: x, y\)"):
        decode_samples(b"x,y\n1,2\n", content_type=CSV, channel="z")
    with pytest.raises(ReaderError, match=r"csv: no column 5: the file has 2"):
        decode_samples(b"x,y\n1,2\n", content_type=CSV, channel=5)
    with pytest.raises(ReaderError, match=r"csv: binary data \(NUL bytes\)"):
        decode_samples("1\n2\n".encode("utf-16"), content_type=CSV)


def test_csv_windows_line_endings_and_trailing_comments() -> None:
    text = "# fs_hz = 100\r\nx\r\n1.5 # first\r\n\r\n-2\r\n# done\r\n"
    record = decode_samples(text.encode(), content_type=CSV)
    assert_exact(record, np.array([1.5, -2.0]))
    assert record.fs_hz == 100.0


def test_csv_over_max_samples_before_parsing(samples: np.ndarray) -> None:
    with pytest.raises(TooManySamples, match=r"csv: file holds 4096 samples"):
        decode_samples(encode_csv(samples), content_type=CSV, max_samples=4095)


# --- mat -------------------------------------------------------------------------------


def _cwru(samples: np.ndarray) -> dict[str, np.ndarray]:
    column = samples.astype(np.float64)[:, None]  # MATLAB stores the series as N x 1
    return {
        "X105_DE_time": column,
        "X105_FE_time": 2 * column,
        "X105_BA_time": column / 3,
        "X105RPM": np.array([[1797.0]]),
    }


@pytest.mark.parametrize("compressed", [False, True])
def test_mat_v5_cwru_layout(samples: np.ndarray, compressed: bool) -> None:
    data = encode_mat(_cwru(samples), compressed=compressed)
    record = decode_samples(data, content_type=MAT)
    assert_exact(record, samples)
    assert (record.source_format, record.channel, record.rpm, record.fs_hz) == (
        "mat",
        "X105_DE_time",
        1797.0,
        None,
    )
    assert record.metadata["other_variables"] == ["X105_FE_time", "X105_BA_time"]
    assert_exact(decode_samples(data, content_type=MAT, channel="fe"), 2 * samples)
    assert_exact(
        decode_samples(data, content_type=MAT, channel="X105_BA_time"),
        samples.astype(np.float64) / 3,
    )


def test_mat_v7_3_cwru_layout(samples: np.ndarray, tmp_path: Path) -> None:
    path = tmp_path / "105.mat"
    path.write_bytes(encode_mat73(_cwru(samples)))
    record = decode_samples(path)
    assert_exact(record, samples)
    assert (record.source_format, record.channel, record.rpm) == ("mat73", "X105_DE_time", 1797.0)
    assert_exact(decode_samples(path, channel="FE"), 2 * samples)


@pytest.mark.parametrize("encode", [encode_mat, encode_mat73])
def test_mat_single_series_float32_and_fs(samples: np.ndarray, encode) -> None:  # type: ignore[no-untyped-def]
    data = encode({"acc": samples[None, :], "fs": np.array([[25600.0]])})
    record = decode_samples(data, filename="r.mat")
    assert_exact(record, samples)
    assert (record.channel, record.fs_hz, record.metadata["dtype"]) == ("acc", 25600.0, "float32")


def _mat_element(order: str, mdtype: int, payload: bytes, *, small: bool = False) -> bytes:
    if small:  # tag and up to 4 bytes of data in one 8-byte word
        word = np.array([(len(payload) << 16) | mdtype], f"{order}u4").tobytes()
        return word + payload.ljust(4, b"\0")
    tag = np.array([mdtype, len(payload)], f"{order}u4").tobytes()
    return tag + payload + b"\0" * (-len(payload) % 8)


def _matlab_file(order: str, name: str, data: np.ndarray, mdtype: int, *, small=False) -> bytes:
    """One double-class variable as MATLAB writes it: its data may be stored as integers."""
    flags = _mat_element(order, 6, np.array([6, 0], f"{order}u4").tobytes())  # class double
    dims = _mat_element(order, 5, np.array([1, data.size], f"{order}i4").tobytes())
    label = _mat_element(order, 1, name.encode())
    real = _mat_element(
        order, mdtype, data.astype(data.dtype.newbyteorder(order)).tobytes(), small=small
    )
    matrix = _mat_element(order, 14, flags + dims + label + real)
    header = b"MATLAB 5.0 MAT-file, Platform: SOL2".ljust(124)
    header += np.array([0x0100], f"{order}u2").tobytes() + (b"IM" if order == "<" else b"MI")
    return header + matrix


@pytest.mark.parametrize("order", ["<", ">"])
def test_mat_reads_matlab_compact_storage_in_either_byte_order(order: str) -> None:
    # MATLAB stores integer-valued doubles as the smallest integer type that holds them.
    values = np.array([1, 200, 3, 255, 0, 17], dtype=np.uint8)
    record = decode_samples(_matlab_file(order, "acc", values, 2), content_type=MAT)
    assert_exact(record, values.astype(np.float64))
    assert record.metadata["dtype"] == "float64"
    short = np.array([-3, 7], dtype=np.int16)  # 4 bytes: a small data element
    record = decode_samples(_matlab_file(order, "x", short, 3, small=True), content_type=MAT)
    assert_exact(record, short.astype(np.float64))


def test_mat_picks_the_rpm_of_the_chosen_record(samples: np.ndarray) -> None:
    arrays = {**_cwru(samples), "X099_DE_time": samples[:, None], "X099RPM": np.array([[1750.0]])}
    data = encode_mat(arrays)
    with pytest.raises(ReaderError, match=r"mat: several DE series \(X105_DE_time, X099_DE_time\)"):
        decode_samples(data, content_type=MAT)
    assert decode_samples(data, content_type=MAT, channel="X099_DE_time").rpm == 1750.0


@pytest.mark.parametrize(
    ("arrays", "message"),
    [
        ({"a": np.zeros((10, 3))}, r"mat: no numeric series|variable 'a' has shape \(10, 3\)"),
        ({"a": np.arange(5.0), "b": np.arange(5.0)}, r"mat: several series \(a, b\)"),
        ({"name": "text"}, r"mat: no numeric series among the variables \(name: char 1x4\)"),
        ({"a": np.zeros(0)}, r"mat: no numeric series"),
        ({"a": np.array([1.0, np.inf])}, r"mat: variable 'a': sample 1 is \+inf"),
        ({"a": np.arange(5.0), "fs": np.array(-1.0)}, r"mat: variable 'fs' must be > 0"),
        (
            {"a": np.arange(4) + 1j},
            r"mat: no numeric series among the variables \(a: complex double 1x4\)",
        ),
    ],
)
def test_rejects_bad_mat_content(arrays: dict, message: str) -> None:
    with pytest.raises(ReaderError, match=message):
        decode_samples(encode_mat(arrays), content_type=MAT)


def test_rejects_mat_with_2d_channel_or_missing_variable(samples: np.ndarray) -> None:
    data = encode_mat({"a": np.zeros((10, 3)), "b": samples})
    with pytest.raises(ReaderError, match=r"mat: variable 'a' has shape \(10, 3\)"):
        decode_samples(data, content_type=MAT, channel="a")
    with pytest.raises(
        ReaderError, match=r"mat: no variable 'DE' \(variables: a: double 10x3, b: single 1x4096\)"
    ):
        decode_samples(data, content_type=MAT, channel="DE")
    with pytest.raises(
        ReaderError, match=r"mat: variable 'c' is not a real numeric array \(it is char\)"
    ):
        decode_samples(encode_mat({"b": samples, "c": "text"}), content_type=MAT, channel="c")


def test_rejects_truncated_or_garbage_mat(samples: np.ndarray) -> None:
    data = encode_mat(_cwru(samples))
    for cut in (len(data) // 2, len(data) - 20, 300):
        with pytest.raises(ReaderError, match=r"mat: truncated file: the data element at byte"):
            decode_samples(data[:cut], content_type=MAT)
    with pytest.raises(ReaderError, match=r"mat: not a MATLAB v5 file .* nor v7.3"):
        decode_samples(b"this is not a MAT file at all" * 10, content_type=MAT)
    h5 = encode_mat73(_cwru(samples))
    with pytest.raises(ReaderError, match=r"mat73: unreadable HDF5 file"):
        decode_samples(h5[:2000], content_type=MAT)


def test_mat_over_max_samples_before_reading(samples: np.ndarray) -> None:
    for data in (encode_mat(_cwru(samples), compressed=True), encode_mat73(_cwru(samples))):
        with pytest.raises(TooManySamples, match=r"variable 'X105_DE_time' holds 4096 samples"):
            decode_samples(data, content_type=MAT, max_samples=4000)


# --- json ------------------------------------------------------------------------------


def test_json_round_trips_exactly(rng: np.random.Generator) -> None:
    x = rng.standard_normal(500)
    record = decode_samples(encode_json(x, fs_hz=25600, rpm=1500.5), content_type=JSON)
    assert_exact(record, x)
    assert (record.fs_hz, record.rpm, record.source_format) == (25600.0, 1500.5, "json")


def test_json_float32_stays_exact(samples: np.ndarray) -> None:
    record = decode_samples(encode_json(samples.astype(np.float64)), filename="r.json")
    assert_exact(record, samples)


def test_json_accepts_a_bare_list_and_problem_suffix() -> None:
    record = decode_samples(b"[1, 2.5, -3]", content_type="application/vnd.bcm+json")
    assert_exact(record, np.array([1, 2.5, -3]))


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (b"{", r"json: invalid JSON: Expecting property name"),
        (b"\xff\xfe\x00", r"json: "),
        (b'"samples"', r"json: expected an object with 'samples', got a str"),
        (b'{"fs_hz": 1}', r"json: no 'samples' field \(fields: fs_hz\)"),
        (b'{"samples": 3}', r"json: 'samples' must be a list of numbers, got a int"),
        (b'{"samples": []}', r"json: 'samples' is empty"),
        (b'{"samples": [1, "2"]}', r"json: samples\[1\] is a str, expected a number"),
        (b'{"samples": [1, [2]]}', r"json: samples\[1\] is a list \(samples must be a flat"),
        (b'{"samples": [null]}', r"json: samples\[0\] is null"),
        (b'{"samples": [0, 1, NaN]}', r"json: samples: sample 2 is NaN"),
        (b'{"samples": [0, Infinity]}', r"json: samples: sample 1 is \+inf"),
        (b'{"samples": [0, 1e999]}', r"json: samples: sample 1 is \+inf"),
        (b'{"samples": [0, 1' + b"0" * 400 + b"]}", r"json: samples\[1\] is out of the float64"),
        (b'{"samples": [0, 1], "fs_hz": 0}', r"json: fs_hz must be > 0 and finite, got 0.0"),
        (b'{"samples": [0, 1], "rpm": "x"}', r"json: rpm must be a number, got 'x'"),
    ],
)
def test_rejects_malformed_json(body: bytes, message: str) -> None:
    with pytest.raises(ReaderError, match=message):
        decode_samples(body, content_type=JSON)


def test_json_over_max_samples() -> None:
    with pytest.raises(TooManySamples, match=r"json: 'samples' holds 5 samples"):
        decode_samples(json.dumps([1, 2, 3, 4, 5]).encode(), content_type=JSON, max_samples=4)


# --- choosing the format ---------------------------------------------------------------


def test_content_type_wins_and_parameters_are_ignored() -> None:
    assert detect_format("Application/X-NPY; charset=binary", "a.json") == "npy"
    assert detect_format("application/octet-stream", "a.npz") == "npz"
    assert detect_format("application/octet-stream", "a.npz", dtype="float32") == "raw"
    assert detect_format("application/octet-stream", None) == "raw"
    assert detect_format(None, "A.NPY") == "npy"


def test_generic_body_is_sniffed_by_magic(samples: np.ndarray) -> None:
    assert decode_samples(encode_npy(samples), content_type=OCTET).source_format == "npy"
    assert decode_samples(encode_npz(samples)).source_format == "npz"
    assert decode_samples(encode_wav(samples, 8000), content_type=OCTET).source_format == "wav"
    assert decode_samples(encode_mat(_cwru(samples))).source_format == "mat"
    assert decode_samples(encode_mat73(_cwru(samples))).source_format == "mat73"


def test_unsupported_content_type_lists_the_supported_ones() -> None:
    with pytest.raises(
        UnsupportedFormat,
        match=r"unsupported content type 'image/png'; supported: .*application/x-npy",
    ):
        decode_samples(b"\x89PNG", content_type="image/png")
    with pytest.raises(UnsupportedFormat, match=r"cannot tell the format"):
        decode_samples(b"1,2,3", filename="record.xyz")
    assert {OCTET, NPY, NPZ, WAV, CSV, MAT, JSON} <= set(supported_content_types())


@pytest.mark.parametrize("rolled", [False, True])
def test_every_format_decodes_from_a_spooled_upload(samples: np.ndarray, rolled: bool) -> None:
    """What the API hands over: a SpooledTemporaryFile, in memory or rolled to disk."""
    import tempfile

    bodies = {
        OCTET: encode_raw(samples),
        NPY: encode_npy(samples),
        NPZ: encode_npz(samples, fs=12000.0),
        WAV: encode_wav(samples, 12000),
        CSV: encode_csv(samples),
        MAT: encode_mat({"acc": samples}),
        JSON: encode_json(samples),
    }
    for content_type, body in bodies.items():
        with tempfile.SpooledTemporaryFile(max_size=10 if rolled else 10**8) as upload:
            upload.write(body)
            upload.seek(7)  # wherever the upload left it
            record = decode_samples(upload, content_type=content_type)
        assert_exact(record, samples)
    h5 = encode_mat73({"acc": samples})
    with tempfile.SpooledTemporaryFile(max_size=10 if rolled else 10**8) as upload:
        upload.write(h5)
        assert_exact(decode_samples(upload, content_type=MAT), samples)


def test_missing_file_is_a_reader_error(tmp_path: Path) -> None:
    with pytest.raises(ReaderError, match=r"no such file: .*nope.npy"):
        decode_samples(tmp_path / "nope.npy")


def test_rejects_a_bad_max_samples_argument() -> None:
    with pytest.raises(ValueError, match=r"max_samples must be a positive integer, got 0"):
        decode_samples(b"\0\0\0\0", content_type=OCTET, max_samples=0)


@pytest.mark.parametrize("stored", [np.nan, 1.5, 1e6])
def test_rejects_mat_whose_values_do_not_fit_their_class(stored: float) -> None:
    values = np.arange(64.0)
    values[17] = stored
    body = bytearray(encode_mat({"x": values}))
    # Array flags of the first matrix: after the 128-byte header, the matrix tag and the
    # flags tag; the low byte is the class. Make it int16 (10) while the data stay doubles.
    assert body[144] == 6
    body[144] = 10
    with pytest.raises(
        ReaderError, match=r"mat: variable 'x': stored values do not fit its class int16"
    ):
        decode_samples(bytes(body), content_type=MAT)

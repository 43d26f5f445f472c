"""Each format round-trips to identical samples; each malformed input is named precisely."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from bcm_encoders import encode_json, encode_npy, encode_npz, encode_raw

from service.readers import (
    DecodedRecord,
    ReaderError,
    TooManySamples,
    UnsupportedFormat,
    decode_samples,
    detect_format,
    supported_content_types,
)

NPY = "application/x-npy"
NPZ = "application/x-npz"
OCTET = "application/octet-stream"
JSON = "application/json"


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


def test_unsupported_content_type_lists_the_supported_ones() -> None:
    with pytest.raises(
        UnsupportedFormat,
        match=r"unsupported content type 'image/png'; supported: .*application/x-npy",
    ):
        decode_samples(b"\x89PNG", content_type="image/png")
    with pytest.raises(UnsupportedFormat, match=r"cannot tell the format"):
        decode_samples(b"1,2,3", filename="record.xyz")
    assert {"application/octet-stream", NPY, NPZ, JSON} <= set(supported_content_types())


def test_missing_file_is_a_reader_error(tmp_path: Path) -> None:
    with pytest.raises(ReaderError, match=r"no such file: .*nope.npy"):
        decode_samples(tmp_path / "nope.npy")


def test_rejects_a_bad_max_samples_argument() -> None:
    with pytest.raises(ValueError, match=r"max_samples must be a positive integer, got 0"):
        decode_samples(b"\0\0\0\0", content_type=OCTET, max_samples=0)

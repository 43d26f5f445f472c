"""MATLAB files, v5 and v7.3: the CWRU layout, byte orders, and what is refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from bcm_encoders import (
    encode_mat,
    encode_mat73,
)
from readers_support import MAT, _cwru, assert_exact

from service.readers import (
    ReaderError,
    TooManySamples,
    decode_samples,
)


@pytest.mark.parametrize("compressed", [False, True])
def test_mat_v5_cwru_layout(samples: np.ndarray, compressed: bool) -> None:
    data = encode_mat(_cwru(samples), compressed=compressed)
    record = decode_samples(data, content_type=MAT)
    assert_exact(record, samples.astype(np.float64))  # CWRU stores doubles
    assert (record.source_format, record.channel, record.rpm, record.fs_hz) == (
        "mat",
        "X105_DE_time",
        1797.0,
        None,
    )
    assert record.metadata["other_variables"] == ["X105_FE_time", "X105_BA_time"]
    assert_exact(
        decode_samples(data, content_type=MAT, channel="fe"), 2 * samples.astype(np.float64)
    )
    assert_exact(
        decode_samples(data, content_type=MAT, channel="X105_BA_time"),
        samples.astype(np.float64) / 3,
    )


def test_mat_v7_3_cwru_layout(samples: np.ndarray, tmp_path: Path) -> None:
    path = tmp_path / "105.mat"
    path.write_bytes(encode_mat73(_cwru(samples)))
    record = decode_samples(path)
    assert_exact(record, samples.astype(np.float64))
    assert (record.source_format, record.channel, record.rpm) == ("mat73", "X105_DE_time", 1797.0)
    assert_exact(decode_samples(path, channel="FE"), 2 * samples.astype(np.float64))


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

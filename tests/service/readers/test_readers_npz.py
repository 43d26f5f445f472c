""".npz files: round trips with fs and rpm, the CWRU layout, and what is refused."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest
from bcm_encoders import (
    encode_npz,
)
from readers_support import NPZ, assert_exact

from service.readers import (
    ReaderError,
    TooManySamples,
    decode_samples,
)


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

"""Choosing the format: content type, file name, magic bytes; spooled uploads."""

from __future__ import annotations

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
from readers_support import CSV, JSON, MAT, NPY, NPZ, OCTET, WAV, _cwru, assert_exact

from service.readers import (
    ReaderError,
    UnsupportedFormat,
    decode_samples,
    detect_format,
    supported_content_types,
)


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
        # numbers written as text are read back as float64
        assert_exact(record, samples.astype(np.float64) if content_type in (CSV, JSON) else samples)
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

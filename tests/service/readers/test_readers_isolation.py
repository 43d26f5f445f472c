"""HDF5 (and every whole-decoded format) is decoded in a child that can read nothing else.

Two layers are checked: the reader refuses every HDF5 feature that reads outside the
file (external storage, virtual datasets, external and soft links, plugin filters), and
the child it runs in cannot open a file even when libhdf5 is asked to read one.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from bcm_encoders import encode_csv, encode_mat73, encode_npz
from bcm_hostile import (
    SECRET,
    h5_external,
    h5_external_link,
    h5_plugin_filter,
    h5_soft_link,
    h5_virtual,
    secret_file,
)

from service.readers import DecodeLimit, DecoderLimits, ReaderError, decode_samples, stream_samples


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(15)


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda tmp: h5_external(secret_file(tmp), len(SECRET)), "external files"),
        (lambda tmp: h5_external(Path("/etc/passwd"), 1500), "external files"),
        (h5_virtual, "virtual dataset"),
        (h5_external_link, "an external link"),
        (lambda tmp: h5_soft_link(), "a soft link"),
        (lambda tmp: h5_plugin_filter(), "HDF5 filter 32000"),
    ],
    ids=["external-storage", "external-passwd", "virtual", "external-link", "soft-link", "lzf"],
)
@pytest.mark.parametrize("read", [decode_samples, stream_samples])
def test_refuses_hdf5_that_reads_outside_the_file(tmp_path, build, match, read) -> None:
    data = build(tmp_path)
    with pytest.raises(ReaderError, match=match) as caught:
        read(data, content_type="application/x-hdf5")
    assert b"secret-line" not in str(caught.value).encode()


def test_an_hdf5_record_still_decodes(rng) -> None:
    samples = rng.standard_normal(3000)
    data = encode_mat73({"X7_DE_time": samples[:, None], "X7RPM": np.array([[1797.0]])})
    record = decode_samples(data, content_type="application/x-hdf5")
    np.testing.assert_array_equal(record.samples, samples)
    streamed = stream_samples(data, content_type="application/x-hdf5").decode()
    np.testing.assert_array_equal(streamed.samples, samples)
    assert (streamed.rpm, streamed.channel, streamed.source_format) == (
        1797.0,
        "X7_DE_time",
        "mat73",
    )


def test_every_whole_format_streams_from_its_child(rng) -> None:
    samples = rng.standard_normal(500)
    for data, content_type in (
        (encode_npz(samples, fs=np.array(1000.0)), "application/x-npz"),
        (encode_csv(samples), "text/csv"),
    ):
        record = stream_samples(data, content_type=content_type).decode()
        np.testing.assert_allclose(record.samples, samples, rtol=1e-12)


@pytest.mark.parametrize("codec", ["utf-8-sig", "utf-16-le", "utf-16-be", "utf-32", "utf-16"])
def test_json_in_any_encoding_json_accepts_decodes_in_the_child(codec) -> None:
    # json.loads picks the codec from the bytes; a codec first imported after the lock-down
    # found no file to import from (a 500 instead of the record)
    body = '{"samples": [0.5, -1.0, 2.0], "fs_hz": 1000}'.encode(codec)
    record = stream_samples(body, content_type="application/json").decode()
    np.testing.assert_array_equal(record.samples, [0.5, -1.0, 2.0])
    assert record.fs_hz == 1000.0


def test_errors_raised_in_the_child_keep_their_type_and_message() -> None:
    with pytest.raises(ReaderError, match=r"csv: line 3, column 1: 'x', not a number"):
        stream_samples(b"1\n2\nx\n", content_type="text/csv")


def test_a_decoder_past_its_memory_is_a_decode_limit(rng) -> None:
    # 3 M float64 in a CSV: the text, the table and its float64 copy need far more than 64 MiB
    text = "\n".join(["0.123456789"] * 3_000_000).encode()
    with pytest.raises(DecodeLimit, match="more memory"):
        stream_samples(text, content_type="text/csv", limits=DecoderLimits(memory_bytes=64 << 20))


_LOCKED_DOWN = textwrap.dedent(
    """
    import io, os, sys
    import h5py, numpy as np
    from service.readers._isolated import lock_down
    image = sys.stdin.buffer.read()
    lock_down(256 << 20, 30)
    results = []
    for attempt in (
        lambda: open("/etc/passwd", "rb").read(),
        lambda: open(sys.argv[1], "rb").read(),
        lambda: os.listdir("/"),
        lambda: os.open(sys.argv[1], os.O_RDONLY),
        # libhdf5 asked to read external storage: the checks are bypassed on purpose here
        lambda: bytes(h5py.File(io.BytesIO(image), "r")["X100_DE_time"][()]),
        lambda: os.fork(),
    ):
        try:
            value = attempt()
        except Exception as exc:
            results.append(type(exc).__name__)
        else:
            results.append("READ " + repr(value)[:80])
    print(";".join(results))
    # an in-memory HDF5 file still decodes
    x = h5py.File(io.BytesIO(image), "r")["fs"][()]
    print(float(np.asarray(x).ravel()[0]))
    """
)


def test_the_locked_down_child_can_open_no_file(tmp_path) -> None:
    secret = secret_file(tmp_path)
    image = h5_external(secret, len(SECRET))
    result = subprocess.run(
        [sys.executable, "-c", _LOCKED_DOWN, str(secret)],
        input=image,
        capture_output=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr.decode()[-2000:]
    attempts, fs = result.stdout.decode().splitlines()
    assert "READ" not in attempts, attempts
    assert b"secret-line" not in result.stdout
    assert len(attempts.split(";")) == 6
    assert fs == "1000.0"


def test_a_decoder_past_its_time_is_killed_and_a_decode_limit() -> None:
    with pytest.raises(DecodeLimit, match="takes longer"):
        stream_samples(b"1\n2\n3\n", content_type="text/csv", limits=DecoderLimits(wall_s=0.01))

"""What the reader tests share: the content types, the exactness check, a CWRU layout."""

from __future__ import annotations

import numpy as np

from service.readers import DecodedRecord

NPY = "application/x-npy"
NPZ = "application/x-npz"
OCTET = "application/octet-stream"
JSON = "application/json"
WAV = "audio/wav"
CSV = "text/csv"
MAT = "application/x-matlab-data"


def kept_dtype(stored: np.dtype) -> np.dtype:
    """What a reader keeps of a stored series: its float16/32/64 (little-endian), else
    float64."""
    if stored.kind == "f" and stored.itemsize <= 8:
        return stored.newbyteorder("<")
    return np.dtype("<f8")


def assert_exact(record: DecodedRecord, expected: np.ndarray) -> None:
    """The record holds ``expected``, in the dtype a reader keeps of ``expected``'s."""
    assert record.samples.dtype == kept_dtype(expected.dtype) == record.dtype
    assert record.samples.ndim == 1
    assert record.samples.flags.c_contiguous
    assert not record.samples.flags.writeable
    np.testing.assert_array_equal(record.samples, expected)


def _cwru(samples: np.ndarray) -> dict[str, np.ndarray]:
    """The variables of a CWRU .mat file: three accelerometers and the speed."""
    column = samples.astype(np.float64)[:, None]  # MATLAB stores the series as N x 1
    return {
        "X105_DE_time": column,
        "X105_FE_time": 2 * column,
        "X105_BA_time": column / 3,
        "X105RPM": np.array([[1797.0]]),
    }

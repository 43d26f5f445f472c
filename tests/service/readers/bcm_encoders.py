"""Encoders for the reader tests: each writes samples the way a client would."""

from __future__ import annotations

import io
import json

import numpy as np


def encode_raw(samples: np.ndarray) -> bytes:
    return np.ascontiguousarray(samples, dtype=samples.dtype.newbyteorder("<")).tobytes()


def encode_npy(samples: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, samples, allow_pickle=False)
    return buffer.getvalue()


def encode_npz(samples: np.ndarray, *, compressed: bool = True, **arrays: object) -> bytes:
    buffer = io.BytesIO()
    save = np.savez_compressed if compressed else np.savez
    save(buffer, signal=samples, **arrays)
    return buffer.getvalue()


def encode_json(samples: np.ndarray, **fields: object) -> bytes:
    return json.dumps({"samples": samples.tolist(), **fields}).encode()


def encode_wav(samples: np.ndarray, fs_hz: int) -> bytes:
    from scipy.io import wavfile

    buffer = io.BytesIO()
    wavfile.write(buffer, fs_hz, samples)
    return buffer.getvalue()


def encode_csv(
    samples: np.ndarray, *, header: str | None = None, fs_hz: float | None = None
) -> bytes:
    """One value per line (``repr`` round-trips exactly); with ``fs_hz``, a time column."""
    lines = [] if header is None else [header]
    if fs_hz is None:
        lines += [repr(float(v)) for v in samples]
    else:
        lines += [f"{i / fs_hz!r},{float(v)!r}" for i, v in enumerate(samples)]
    return ("\n".join(lines) + "\n").encode()


def encode_mat(arrays: dict[str, np.ndarray], *, compressed: bool = False) -> bytes:
    from scipy.io import savemat

    buffer = io.BytesIO()
    savemat(buffer, arrays, do_compression=compressed)
    return buffer.getvalue()


def encode_mat73(arrays: dict[str, np.ndarray]) -> bytes:
    """An HDF5 file laid out as MATLAB v7.3 writes it: a 512-byte header, transposed arrays."""
    import h5py

    buffer = io.BytesIO()
    with h5py.File(buffer, "w", userblock_size=512) as h5:
        for name, value in arrays.items():
            array = np.asarray(value)
            h5[name] = array.T
            cls = {"float64": "double", "float32": "single"}.get(array.dtype.name, array.dtype.name)
            h5[name].attrs["MATLAB_class"] = np.bytes_(cls)
    data = bytearray(buffer.getvalue())
    data[:128] = b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(116) + bytes(12)
    return bytes(data)

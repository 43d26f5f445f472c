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

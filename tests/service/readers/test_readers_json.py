"""JSON records: exact round trips and what is refused."""

from __future__ import annotations

import json

import numpy as np
import pytest
from bcm_encoders import (
    encode_json,
)
from readers_support import JSON, assert_exact

from service.readers import (
    ReaderError,
    TooManySamples,
    decode_samples,
)


def test_json_round_trips_exactly(rng: np.random.Generator) -> None:
    x = rng.standard_normal(500)
    record = decode_samples(encode_json(x, fs_hz=25600, rpm=1500.5), content_type=JSON)
    assert_exact(record, x)
    assert (record.fs_hz, record.rpm, record.source_format) == (25600.0, 1500.5, "json")


def test_json_float32_stays_exact(samples: np.ndarray) -> None:
    record = decode_samples(encode_json(samples.astype(np.float64)), filename="r.json")
    assert_exact(record, samples.astype(np.float64))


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

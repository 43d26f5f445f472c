"""Small JSON records: ``{"samples": [...], "fs_hz": ..., "rpm": ...}`` or a bare list."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from service.readers._base import (
    DecodedRecord,
    Input,
    ReaderError,
    check_count,
    finish,
    positive_number,
)

_KNOWN_KEYS = {"samples", "fs_hz", "rpm"}
_FLOAT64_MAX = float(np.finfo(np.float64).max)


def _number_check(samples: list[Any]) -> None:
    if set(map(type, samples)) <= {int, float}:  # the common case, at C speed
        return
    for index, value in enumerate(samples):
        if type(value) is not float and type(value) is not int:
            kind = "a boolean" if isinstance(value, bool) else f"a {type(value).__name__}"
            if isinstance(value, list):
                kind = "a list (samples must be a flat list of numbers)"
            elif isinstance(value, dict):
                kind = "an object"
            elif value is None:
                kind = "null"
            raise ReaderError(
                f"json: samples[{index}] is {kind}, expected a number", source_format="json"
            )


def _optional_number(body: dict[str, Any], key: str) -> float | None:
    value = body.get(key)
    if value is None:
        return None
    if type(value) is not float and type(value) is not int:
        raise ReaderError(f"json: {key} must be a number, got {value!r}", source_format="json")
    try:
        number = float(value)
    except OverflowError:
        raise ReaderError(
            f"json: {key} is out of the float64 range", source_format="json"
        ) from None
    return positive_number(number, "json", key)


def decode_json(source: Input, *, max_samples: int | None, **_: Any) -> DecodedRecord:
    fmt = "json"
    text = source.read()
    try:
        body = json.loads(bytes(text))
    except UnicodeDecodeError as exc:
        raise ReaderError(f"json: not UTF-8 text: {exc}", source_format=fmt) from exc
    except json.JSONDecodeError as exc:
        raise ReaderError(f"json: invalid JSON: {exc}", source_format=fmt) from exc
    except ValueError as exc:  # e.g. an integer literal longer than Python's digit limit
        raise ReaderError(f"json: invalid JSON: {exc}", source_format=fmt) from exc
    except RecursionError:
        raise ReaderError("json: nested too deeply", source_format=fmt) from None
    if isinstance(body, list):
        body = {"samples": body}
    if not isinstance(body, dict):
        raise ReaderError(
            f"json: expected an object with 'samples', got a {type(body).__name__}",
            source_format=fmt,
        )
    if "samples" not in body:
        raise ReaderError(
            f"json: no 'samples' field (fields: {', '.join(sorted(body)) or 'none'})",
            source_format=fmt,
        )
    samples = body["samples"]
    if not isinstance(samples, list):
        raise ReaderError(
            f"json: 'samples' must be a list of numbers, got a {type(samples).__name__}",
            source_format=fmt,
        )
    if not samples:
        raise ReaderError("json: 'samples' is empty", source_format=fmt)
    check_count(len(samples), max_samples, fmt, "'samples'")
    _number_check(samples)
    try:
        values = np.array(samples, dtype=np.float64)
    except OverflowError:
        index = next(i for i, v in enumerate(samples) if abs(v) > _FLOAT64_MAX)
        raise ReaderError(
            f"json: samples[{index}] is out of the float64 range", source_format=fmt
        ) from None
    extra = {k: v for k, v in body.items() if k not in _KNOWN_KEYS}
    return finish(
        values,
        fmt=fmt,
        what="samples",
        max_samples=max_samples,
        fs_hz=_optional_number(body, "fs_hz"),
        rpm=_optional_number(body, "rpm"),
        metadata={"fields": sorted(extra)} if extra else None,
    )

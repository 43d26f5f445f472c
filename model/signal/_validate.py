"""Argument checks shared by the public functions of ``model.signal``."""

from __future__ import annotations

import math

import numpy as np

from model.errors import ParameterError


def positive(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not a finite number > 0."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(out) or out <= 0.0:
        raise ParameterError(f"{name} must be finite and > 0, got {value!r}")
    return out


def signal_1d(name: str, samples: object, *, min_length: int = 16) -> np.ndarray:
    """Return ``samples`` as a finite 1-D float64 array of at least ``min_length``."""
    arr = np.asarray(samples, dtype=np.float64)
    if arr.ndim != 1:
        raise ParameterError(f"{name} must be 1-D, got shape {arr.shape}")
    if arr.size < min_length:
        raise ParameterError(f"{name} must hold at least {min_length} samples, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got NaN or inf")
    return arr


def band(name: str, value: object, *, fs_hz: float) -> tuple[float, float]:
    """Return ``value`` as ``(lo, hi)`` with ``0 <= lo < hi <= fs_hz / 2``."""
    try:
        lo, hi = (float(v) for v in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a pair (lo, hi) in Hz, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or not 0.0 <= lo < hi <= fs_hz / 2:
        raise ParameterError(
            f"{name} must satisfy 0 <= lo < hi <= fs_hz/2 = {fs_hz / 2:g}, got {value!r}"
        )
    return lo, hi

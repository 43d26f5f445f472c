"""Argument checks shared by the public functions of ``model``.

Each check raises :class:`model.errors.ParameterError` naming the argument and the
value it was given, and returns the value converted to the type the caller works
with. Numbers must be real numbers: a string ("12000") or a bool is refused, never
converted.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from numbers import Integral, Real
from typing import Any

import numpy as np

from model.errors import ParameterError


def real(name: str, value: Any) -> float:
    """``value`` as a finite float."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ParameterError(f"{name} must be a real number, got {value!r}")
    result = float(value)
    if not math.isfinite(result):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return result


def positive(name: str, value: Any) -> float:
    """``value`` as a finite float > 0."""
    result = real(name, value)
    if result <= 0.0:
        raise ParameterError(f"{name} must be > 0, got {value!r}")
    return result


def non_negative(name: str, value: Any) -> float:
    """``value`` as a finite float >= 0."""
    result = real(name, value)
    if result < 0.0:
        raise ParameterError(f"{name} must be >= 0, got {value!r}")
    return result


def in_range(
    name: str, value: Any, low: float, high: float, *, low_open: bool, high_open: bool
) -> float:
    """``value`` as a finite float within the interval from ``low`` to ``high``."""
    result = real(name, value)
    below = result <= low if low_open else result < low
    above = result >= high if high_open else result > high
    if below or above:
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        raise ParameterError(f"{name} must be in {left}{low}, {high}{right}, got {value!r}")
    return result


def integer(name: str, value: Any, *, minimum: int) -> int:
    """``value`` as an int >= ``minimum`` (bools are refused)."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ParameterError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ParameterError(f"{name} must be >= {minimum}, got {value!r}")
    return int(value)


def choice(name: str, value: Any, options: Collection[str]) -> str:
    """``value`` if it is one of ``options``."""
    if not isinstance(value, str) or value not in options:
        raise ParameterError(f"{name} must be one of {sorted(options)}, got {value!r}")
    return value


def instance(name: str, value: Any, kind: type | tuple[type, ...]) -> Any:
    """``value`` if it is an instance of ``kind``."""
    if not isinstance(value, kind):
        expected = (
            kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        )
        raise ParameterError(f"{name} must be a {expected}, got {value!r}")
    return value


def signal_1d(name: str, samples: object, *, min_length: int = 16) -> np.ndarray:
    """``samples`` as a finite 1-D float64 array of at least ``min_length`` values."""
    try:
        arr = np.asarray(samples, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be an array of numbers, got {samples!r}") from None
    return _finite_1d(name, arr, min_length)


def real_1d(name: str, samples: object, *, min_length: int = 16) -> np.ndarray:
    """``samples`` as a finite 1-D array of real numbers (float or integer) of at least
    ``min_length`` values, in its own dtype: no float64 copy of a record that is used a
    block at a time (other inputs are converted as by :func:`signal_1d`)."""
    arr = np.asarray(samples)
    if arr.dtype.kind not in "fiu":
        return signal_1d(name, arr, min_length=min_length)
    return _finite_1d(name, arr, min_length)


def _finite_1d(name: str, arr: np.ndarray, min_length: int) -> np.ndarray:
    if arr.ndim != 1:
        raise ParameterError(f"{name} must be 1-D, got shape {arr.shape}")
    if arr.size < min_length:
        raise ParameterError(f"{name} must hold at least {min_length} samples, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got NaN or inf")
    return arr


def band(name: str, value: Any, *, fs_hz: float) -> tuple[float, float]:
    """``value`` as ``(lo, hi)`` in Hz with ``0 <= lo < hi <= fs_hz / 2``."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a pair (lo, hi) in Hz, got {value!r}") from None
    lo, hi = real(f"{name}[0]", lo), real(f"{name}[1]", hi)
    if not 0.0 <= lo < hi <= fs_hz / 2:
        raise ParameterError(
            f"{name} must satisfy 0 <= lo < hi <= fs_hz/2 = {fs_hz / 2:g}, got {value!r}"
        )
    return lo, hi

"""Argument checks shared by the public functions of ``model.bearing``.

Each check raises :class:`model.errors.ParameterError` whose message names the
argument and the value it was given, and returns the value converted to the
type the caller works with.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from numbers import Integral, Real
from typing import Any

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

"""What the science commands share: argument types, bearing lookup, error exits."""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from model.bearing import BearingGeometry

# Exit status for anything the user gave wrong (argparse uses it too).
EXIT_USAGE = 2


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def bearing_geometry(name: str) -> BearingGeometry:
    """argparse type: a catalogue bearing, resolved as the API resolves it
    (``model.bearing.get_bearing``: case and blanks ignored, a unique prefix will do)."""
    from model.bearing import get_bearing
    from model.errors import ParameterError

    try:
        return get_bearing(name)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def fail(command: str, message: str) -> int:
    """Print ``message`` the way argparse does and return the usage exit status."""
    print(f"bearing-cm {command}: error: {message}", file=sys.stderr)
    return EXIT_USAGE

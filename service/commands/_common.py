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


def _squash(name: str) -> str:
    return "".join(name.split()).casefold()


def bearing_geometry(name: str) -> BearingGeometry:
    """argparse type: a catalogue bearing, matched ignoring case and white space.

    A unique prefix also matches (``6205`` is ``6205-2RS JEM SKF``).
    """
    from model.bearing import CATALOGUE

    wanted = _squash(name)
    exact = [g for key, g in CATALOGUE.items() if _squash(key) == wanted]
    if exact:
        return exact[0]
    prefixed = [key for key in CATALOGUE if wanted and _squash(key).startswith(wanted)]
    if len(prefixed) == 1:
        return CATALOGUE[prefixed[0]]
    known = "; ".join(sorted(CATALOGUE))
    if len(prefixed) > 1:
        raise argparse.ArgumentTypeError(
            f"{name!r} matches several bearings ({'; '.join(sorted(prefixed))})"
        )
    raise argparse.ArgumentTypeError(f"unknown bearing {name!r}; known: {known}")


def fail(command: str, message: str) -> int:
    """Print ``message`` the way argparse does and return the usage exit status."""
    print(f"bearing-cm {command}: error: {message}", file=sys.stderr)
    return EXIT_USAGE

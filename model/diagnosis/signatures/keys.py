"""Speed nodes and cache keys of signature libraries.

A signature is read in shaft orders, so one simulation serves a band of speeds: the
nodes are ``2^(k/8)`` Hz, and a record's speed gets its nearest node. Keys quantise
speed and load in log bins and carry a digest of the geometry and the size grid.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Sequence

from model import _validate as check
from model.bearing.geometry import BearingGeometry
from model.diagnosis.signatures.library import DEFAULT_SIZES_MM, SIGNATURE_VERSION
from model.errors import ParameterError

# Quantisation of the cache key (log bins).
SPEED_BIN_REL = 0.01
LOAD_BIN_REL = 0.10

# Speed nodes of a bearing's library: 2^(k/8) Hz, from 2 Hz (120 rpm) to 1024 Hz
# (61,440 rpm). Eight a factor two: a record is at most 4.4 % from its node.
SPEED_NODES_PER_OCTAVE = 8
MIN_SHAFT_SPEED_HZ = 2.0
MAX_SHAFT_SPEED_HZ = 1024.0
# A refined speed may fall up to 10 % short of the nominal one (model.signal.speed):
# such speeds are served by the lowest node, slower ones refused.
SPEED_FLOOR_MARGIN = 0.8


def _check_sizes(sizes_mm: Sequence[float] | None) -> tuple[float, ...]:
    if sizes_mm is None:
        return DEFAULT_SIZES_MM
    try:
        values = tuple(check.real("sizes_mm", s) for s in sizes_mm)
    except TypeError:
        raise ParameterError(f"sizes_mm must be a sequence of numbers, got {sizes_mm!r}") from None
    if len(values) < 2:
        raise ParameterError(f"sizes_mm must hold at least 2 sizes, got {sizes_mm!r}")
    if any(not math.isfinite(v) or v <= 0.0 or v > 20.0 for v in values):
        raise ParameterError(f"sizes_mm must be in (0, 20] mm, got {sizes_mm!r}")
    if any(b <= a for a, b in itertools.pairwise(values)):
        raise ParameterError(f"sizes_mm must be strictly increasing, got {sizes_mm!r}")
    return values


def _log_bin(value: float, rel: float) -> float:
    step = math.log1p(rel)
    return math.exp(round(math.log(value) / step) * step)


def _geometry_digest(geometry: BearingGeometry) -> str:
    names = sorted(geometry.__dataclass_fields__)
    text = "|".join(f"{n}={getattr(geometry, n)!r}" for n in names if n != "source")
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def speed_node_hz(shaft_speed_hz: float) -> float:
    """The speed node whose signatures serve a shaft speed, Hz.

    Parameters
    ----------
    shaft_speed_hz : float
        Shaft speed, Hz, >= ``SPEED_FLOOR_MARGIN * MIN_SHAFT_SPEED_HZ``.

    Returns
    -------
    float
        ``2^(k/8)`` Hz nearest in log speed, clamped to
        [:data:`MIN_SHAFT_SPEED_HZ`, :data:`MAX_SHAFT_SPEED_HZ`].

    Raises
    ------
    ParameterError
        For a speed that is not a positive number or lies below the lowest node's reach.
    """
    speed = check.positive("shaft_speed_hz", shaft_speed_hz)
    if speed < SPEED_FLOOR_MARGIN * MIN_SHAFT_SPEED_HZ:
        raise ParameterError(
            f"shaft_speed_hz must be >= {SPEED_FLOOR_MARGIN * MIN_SHAFT_SPEED_HZ:g} Hz "
            f"(the slowest the signature library serves), got {shaft_speed_hz!r}"
        )
    clamped = min(max(speed, MIN_SHAFT_SPEED_HZ), MAX_SHAFT_SPEED_HZ)
    k = round(SPEED_NODES_PER_OCTAVE * math.log2(clamped))
    return float(2.0 ** (k / SPEED_NODES_PER_OCTAVE))


def _key(
    geometry: BearingGeometry,
    speed_part: str,
    load_n: float | None,
    sizes_mm: Sequence[float] | None,
) -> str:
    load = (
        "unknown"
        if load_n is None
        else f"{_log_bin(check.positive('load_n', load_n), LOAD_BIN_REL):.4g}"
    )
    grid = hashlib.sha1(repr(_check_sizes(sizes_mm)).encode()).hexdigest()[:8]
    bearing = f"{geometry.name}/{_geometry_digest(geometry)}"
    return f"{SIGNATURE_VERSION}/{bearing}/{speed_part}/W{load}/{grid}"


def node_key(
    geometry: BearingGeometry,
    *,
    shaft_speed_hz: float,
    load_n: float | None = None,
    sizes_mm: Sequence[float] | None = None,
) -> str:
    """Key of the stored speed node that serves a shaft speed (what is simulated).

    Parameters are those of :func:`library_key`. Returns
    ``"<version>/<bearing name>/<geometry digest>/n<node Hz>/W<load|unknown>/<grid>"``.
    """
    check.instance("geometry", geometry, BearingGeometry)
    return _key(geometry, f"n{speed_node_hz(shaft_speed_hz):.6g}", load_n, sizes_mm)


def library_key(
    geometry: BearingGeometry,
    *,
    shaft_speed_hz: float,
    load_n: float | None = None,
    sizes_mm: Sequence[float] | None = None,
) -> str:
    """Cache key of the signature library of one bearing and operating point.

    Parameters
    ----------
    geometry : BearingGeometry
    shaft_speed_hz : float
        Shaft speed, Hz, > 0; quantised to 1 % log bins.
    load_n : float or None
        Radial load, N, > 0; quantised to 10 % log bins. ``None``: unknown.
    sizes_mm : sequence of float, optional
        Size grid (default :data:`DEFAULT_SIZES_MM`).

    Returns
    -------
    str
        ``"<version>/<bearing name>/<geometry digest>/f<speed>/W<load|unknown>/<grid>"``.
    """
    check.instance("geometry", geometry, BearingGeometry)
    speed = _log_bin(check.positive("shaft_speed_hz", shaft_speed_hz), SPEED_BIN_REL)
    return _key(geometry, f"f{speed:.6g}", load_n, sizes_mm)

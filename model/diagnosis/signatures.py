"""Predicted envelope-spectrum signatures of localised bearing defects.

For one bearing, shaft speed and radial load the Hertzian simulator of
:mod:`model.bearing` (Patil et al. 2010, with the finite-ball-size correction) is
run, in one batched call, for an outer-race and an inner-race defect over a grid of
defect lengths (and a ball defect when the simulator supports it), plus a healthy
bearing. Each run is reduced to a *scale-free* pattern that a housing accelerometer
on a real machine can check, a :class:`Signature`; the set for one operating point
is a :class:`SignatureLibrary`.

API (what the decision calls)
-----------------------------
```
library = build_signature_library(geometry, *, shaft_speed_hz, load_n=None,
                                  sizes_mm=None, store=None)   # SignatureLibrary
result = match.score_signatures(evidence_by_family, library)   # MatchResult
result.scores            # {"outer"|"inner"|"ball": score in 0-1}
result.best_sizes_mm     # {hypothesis: mm or None}
result.matches[h]        # HypothesisMatch: fit, presence, posterior over sizes_mm
size = sizing.estimate_size(result, hypothesis=verdict)        # SizeEstimate
size.size_mm, size.interval_mm, size.informative, size.note
```
``store`` is any object with ``get(key) -> bytes | dict | None`` and
``put(key, value: dict)``; ``SignatureLibrary.to_dict`` / ``from_dict`` are the
persisted form (JSON-safe, ~50 kB for the default grid and unknown load).

What a signature is, and why
----------------------------
The simulator predicts the rigid-rotor acceleration. A real accelerometer sees the
same defect impacts through the structural resonances of its housing, whose gain,
frequency and damping are unknown. Two things survive that transfer path:

1. **The impact series.** Above the rotor-bearing mode the rotor's response is mass
   controlled, so the high-passed acceleration of the defective minus the healthy
   run is, up to the factor ``M``, the impulsive part of the force the rotor puts on
   the housing. A housing resonance excited by it rings once per impact, with an
   amplitude proportional to that impact's local strength. The squared envelope of
   the high-passed difference is therefore the simulator's prediction of the
   *sequence of impact energies*: their timing (k x f_fault) and their modulation
   by the load zone (sidebands at +/- f_r for an inner-race defect, +/- FTF for a
   ball defect). Taking the difference with the healthy run removes the
   varying-compliance lines, which exist in the model but not as impacts.
2. **Ratios inside one spectrum.** Amplitudes are only compared relative to each
   other: the harmonics ``A_k / max_j A_j`` and the sidebands relative to the same
   normaliser. The structural decay of the real housing adds a smooth low-pass on
   top of the harmonic roll-off (handled as a nuisance by
   :mod:`model.diagnosis.match`); sideband / carrier ratios at the same harmonic are
   almost untouched by it, which makes them the most transferable part.

What depends on the defect size, and can be measured:

* the load-zone modulation depth. A ball of radius r can drop into a defect of
  length L by at most ``r - sqrt(r^2 - (L/2)^2)`` (finite-ball correction). While
  that drop is small against the static contact deflection the force change is
  proportional to the local contact stiffness, ``~ delta^(1/2)``; once it exceeds
  the deflection the ball unloads completely and the force change saturates at the
  local ball load ``~ delta^(3/2)``. The impact strength therefore varies more
  steeply across the load zone for larger defects: inner-race sidebands grow with
  size at a given load.
* the entry-to-exit duration ``L / v_rel`` (``v_rel`` the surface speed of the ball
  relative to the defective race), which sets the roll-off of the harmonics when it
  approaches ``1 / (k f_fault)``: a weak effect below ~1 mm at usual speeds.

The absolute vibration level also grows with size, but it cannot be compared with a
measurement without the transfer path, so it is not part of the signature.

What the simulator actually predicts (6205, 30 Hz, 77-766 N, zero clearance)
-----------------------------------------------------------------------------
* Outer race: no +/- f_r sidebands (below -35 dB) up to 0.8 mm. Harmonics 1-6 flat
  within 1 dB for L <= 0.3 mm, down 3 dB at k = 6 for 0.56-0.8 mm; beyond ~1 mm the
  entry and exit events interfere (notches, e.g. -15 dB at k = 5 for 1.6 mm at light
  load), and a rigid rotor bouncing over an unloaded ball adds irregular modulation.
* Inner race (and ball at FTF): sidebands about 1 dB below the carriers at every
  size and load: with zero clearance the load zone spans half a turn and its on/off
  duty, not the defect, sets the modulation. Harmonic 6 falls from -0.3 dB (0.1 mm)
  to about -8 dB (0.8 mm).
* Consequence: below ~1 mm the size shows only in harmonics k >= 4, by a few dB, in
  the same direction as the unknown structural decay. The signature separates the
  hypotheses well (frequencies, modulation); it sizes only spalls of ~1.5 mm and
  more, and only with many harmonics (see :mod:`model.diagnosis.sizing`).

Fixed choices (decided from the physics before any evaluation)
--------------------------------------------------------------
* Defect lengths 0.1-3 mm, about sqrt(2) apart (:data:`DEFAULT_SIZES_MM`).
* Depth 0.3 mm (:data:`DEFECT_DEPTH_M`): of the order of spall and EDM-notch depths.
  With the finite-ball correction on, a ball of the usual sizes (r >= 2 mm) cannot
  reach this depth for L <= 2 mm, so the predicted signature does not depend on the
  (usually unknown) depth, only on the length.
* Unknown load: the library is built at three loads, 1 %, 3 % and 10 % of the
  static load rating ``C_0`` estimated from the geometry (ISO 76), spanning a lightly
  loaded rotor (self-weight of a small machine) to a moderate service load;
  matching and sizing marginalise over them.
* The load acts along x, where accelerometers usually sit (over the load zone); the
  pattern is taken from the x response.

One library per bearing, across speeds
--------------------------------------
A signature is read in shaft orders: the fault and modulation orders are the
kinematics' (fixed by the geometry), and the harmonic and sideband amplitudes are
ratios inside one spectrum. In shaft-angle time the defect, the ball positions and
the contact gap do not depend on the speed at all; what does not scale with it are
the rotor-bearing (contact) resonance ``sqrt(k_r / M) / 2 pi`` (set by the load),
the damping decay ``2 M / c`` and the high-pass that keeps the impacts above that
resonance (a fixed frequency, a speed-dependent order). The patterns therefore are
functions of the speed relative to that resonance and are simulated at speed nodes
``2^(k/8)`` Hz, 9 % apart (:data:`SPEED_NODES_PER_OCTAVE`); a record's speed gets
the signatures of its nearest node, with the entry-to-exit time, the one
dimensional term, rescaled to its speed. Defects up to ~0.3 mm keep their pattern
in orders to a fraction of a dB over a factor eight in speed; for longer ones the
simulated pattern changes by several dB between speeds only 1 % apart (entry and
exit events interfere, the rotor bounces), so a node is as good a sample of it as
a simulation at the record's exact speed (``tests/model/diagnosis/test_signatures.py``
measures both).

A node is simulated for a fixed number of shaft turns at a fixed number of samples
per turn (and at least :data:`MIN_SIM_FS_HZ`), so its cost is bounded whatever the
record: the lowest node, :data:`MIN_SHAFT_SPEED_HZ`, costs about three times one at
the usual speeds, and speeds below it are refused.

Caching
-------
Nodes are kept in an in-memory LRU keyed by :func:`node_key` (geometry, node, load
quantised to 10 % log bins, size grid), and a persistent store implementing
:class:`SignatureStore` (e.g. an SQL table in the service) is consulted before
simulating and fed after; a store that also offers ``building(key)`` (a context
manager) lets processes that share it simulate each node once. What a record is
matched against is the node's view at its speed (:func:`library_key`, 1 % speed bins),
cached in the same way.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import math
import threading
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np
import scipy.fft as sfft
import scipy.signal as ssig

from model import _validate as check
from model.bearing.geometry import BearingGeometry
from model.errors import ParameterError

__all__ = [
    "DEFAULT_SIZES_MM",
    "DEFECT_DEPTH_M",
    "HYPOTHESES",
    "MIN_SHAFT_SPEED_HZ",
    "N_HARMONICS",
    "SIGNATURE_VERSION",
    "SPEED_NODES_PER_OCTAVE",
    "Signature",
    "SignatureLibrary",
    "SignatureStore",
    "build_signature_library",
    "clear_signature_cache",
    "default_loads_n",
    "library_key",
    "node_key",
    "signature_cache_info",
    "speed_node_hz",
    "static_load_rating_n",
]

# Bump when the definition of a signature changes: persisted libraries with another
# version are ignored and rebuilt.
SIGNATURE_VERSION = "sig-2"

HYPOTHESES = ("outer", "inner", "ball")

# Roughly sqrt(2) apart: the matching tolerance cannot separate finer steps.
DEFAULT_SIZES_MM: tuple[float, ...] = (
    0.1,
    0.14,
    0.2,
    0.28,
    0.4,
    0.56,
    0.8,
    1.1,
    1.6,
    2.2,
    3.0,
)
DEFECT_DEPTH_M = 0.3e-3
N_HARMONICS = 6

# Loads used when the record's load is unknown, as fractions of C_0.
DEFAULT_LOAD_FRACTIONS_OF_C0 = (0.01, 0.03, 0.1)
# ISO 76 static rating of a radial ball bearing, C_0 = f_0 i Z D_w^2 cos(alpha) with
# f_0 (N/mm^2) between 12.3 and 14.7 for deep-groove bearings; the midpoint is taken.
ISO76_F0_N_PER_MM2 = 13.5

# Quantisation of the cache key (log bins).
SPEED_BIN_REL = 0.01
LOAD_BIN_REL = 0.10
LRU_SIZE = 32

# Speed nodes of a bearing's library: 2^(k/8) Hz, from 2 Hz (120 rpm) to 1024 Hz
# (61,440 rpm). Eight a factor two: a record is at most 4.4 % from its node.
SPEED_NODES_PER_OCTAVE = 8
MIN_SHAFT_SPEED_HZ = 2.0
MAX_SHAFT_SPEED_HZ = 1024.0
# A refined speed may fall up to 10 % short of the nominal one (model.signal.speed):
# such speeds are served by the lowest node, slower ones refused.
SPEED_FLOOR_MARGIN = 0.8
# Largest simulator output held at once (cases x 4 rows x samples, float64), bytes.
SIM_CHUNK_BYTES = 32 * 2**20

# Simulated record: revolutions kept for the pattern, after the start-up transient.
# Six revolutions separate lines f_r apart by six bins (Hann main lobe: 2 bins);
# two revolutions (>= 2 decay times of the rotor mode at usual speeds) settle the start.
N_REVOLUTIONS_KEPT = 6
N_REVOLUTIONS_SETTLE = 2
# Sampling rate of the simulated record: 1800 samples per shaft turn, i.e. two of the
# simulator's 0.1-degree RK4 steps per sample (the fewest steps for that step size),
# 54 kHz at 30 Hz; impact durations scale with 1 / f_r, so resolution in turns is what
# matters. Not below 20 kHz, so the band above the rotor mode is kept at low speed.
FS_PER_SHAFT_TURN = 1800.0
MIN_SIM_FS_HZ = 20_000.0
# High-pass of the simulated acceleration: 3 x the rotor-bearing mode, 8th order. The
# lightly damped mode (c = 200 N s/m, ~0.5 % of critical) rings ~100 times the direct
# response; (1/3)^8 = -76 dB leaves it well below the impacts.
HIGHPASS_OVER_NATURAL = 3.0
HIGHPASS_ORDER = 8
# Floor of a relative amplitude: a line 80 dB below the strongest is "absent".
REL_FLOOR = 1e-4


@runtime_checkable
class SignatureStore(Protocol):
    """A persistent key-value store for signature libraries (e.g. an SQL table).

    ``get`` returns what ``put`` was given (a JSON-safe dict) or its JSON encoding as
    bytes, or ``None`` when the key is unknown.
    """

    def get(self, key: str) -> bytes | dict[str, Any] | None:
        """The stored value for ``key``, or ``None``."""
        ...

    def put(self, key: str, value: dict[str, Any]) -> None:
        """Store ``value`` (JSON-safe) under ``key``."""
        ...


@dataclass(frozen=True)
class Signature:
    """Predicted scale-free envelope pattern of one defect (type, size, load).

    Attributes
    ----------
    hypothesis : str
        ``"outer"``, ``"inner"`` or ``"ball"``.
    size_mm : float
        Defect length along the rolling direction, mm.
    depth_mm : float
        Defect depth used in the simulation, mm.
    load_n : float
        Radial load of the simulation, N.
    fault_order : float
        Impact rate / shaft speed: BPFO, BPFI or 2 x BSF in shaft orders.
    modulation_order : float
        Sideband spacing / shaft speed: 1 (f_r) for the races, the FTF order for a
        ball defect. An outer-race defect is not modulated: its sidebands are the
        level the analysis leaks there (close to 0), which is itself a prediction.
    harmonics : tuple of float, length N_HARMONICS
        Squared-envelope amplitude at k x f_fault, k = 1..N, over the largest of them
        (dimensionless, in (0, 1]).
    sidebands : tuple of float, length N_HARMONICS
        Mean squared-envelope amplitude at k x f_fault +/- f_mod, over the same
        normaliser as ``harmonics``. For an outer-race defect: the level leaked by
        the analysis (close to 0).
    pulse_duration_s : float
        Entry-to-exit time of a ball over the defect, L / v_rel, s.
    ball_drop_m : float
        Largest drop of the ball into the defect, min(depth, r - sqrt(r^2 - L^2/4)), m.
    deflection_m : float
        Static contact deflection of the most loaded ball of the healthy run, m
        (``ball_drop_m / deflection_m`` > 1 means the ball unloads over the defect).
    """

    hypothesis: str
    size_mm: float
    depth_mm: float
    load_n: float
    fault_order: float
    modulation_order: float
    harmonics: tuple[float, ...]
    sidebands: tuple[float, ...]
    pulse_duration_s: float
    ball_drop_m: float
    deflection_m: float

    def sideband_ratios(self) -> np.ndarray:
        """Sideband / carrier amplitude at each harmonic, shape (N_HARMONICS,)."""
        return np.asarray(self.sidebands) / np.maximum(np.asarray(self.harmonics), REL_FLOOR)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (floats and lists)."""
        return {
            "hypothesis": self.hypothesis,
            "size_mm": self.size_mm,
            "depth_mm": self.depth_mm,
            "load_n": self.load_n,
            "fault_order": self.fault_order,
            "modulation_order": self.modulation_order,
            "harmonics": list(self.harmonics),
            "sidebands": list(self.sidebands),
            "pulse_duration_s": self.pulse_duration_s,
            "ball_drop_m": self.ball_drop_m,
            "deflection_m": self.deflection_m,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Signature:
        """Inverse of :meth:`to_dict`; ``ParameterError`` on a malformed dict."""
        try:
            return cls(
                hypothesis=str(data["hypothesis"]),
                size_mm=float(data["size_mm"]),
                depth_mm=float(data["depth_mm"]),
                load_n=float(data["load_n"]),
                fault_order=float(data["fault_order"]),
                modulation_order=float(data["modulation_order"]),
                harmonics=tuple(float(v) for v in data["harmonics"]),
                sidebands=tuple(float(v) for v in data["sidebands"]),
                pulse_duration_s=float(data["pulse_duration_s"]),
                ball_drop_m=float(data["ball_drop_m"]),
                deflection_m=float(data["deflection_m"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError(f"data is not a serialised Signature: {exc!r}") from exc


@dataclass(frozen=True)
class SignatureLibrary:
    """Signatures of every hypothesis and size for one bearing and operating point.

    Attributes
    ----------
    key : str
        Cache key (:func:`library_key`).
    bearing_name : str
        ``BearingGeometry.name``.
    shaft_speed_hz : float
        Shaft speed the library was simulated at (centre of the speed bin), Hz.
    load_n : float or None
        Requested radial load (bin centre), N; ``None`` when unknown.
    loads_n : tuple of float
        Loads actually simulated, N (one, or the default set when ``load_n`` is None).
    signatures : tuple of Signature
        Ordered by hypothesis, load, size.
    """

    key: str
    bearing_name: str
    shaft_speed_hz: float
    load_n: float | None
    loads_n: tuple[float, ...]
    signatures: tuple[Signature, ...]

    @property
    def hypotheses(self) -> tuple[str, ...]:
        """Hypotheses present, in :data:`HYPOTHESES` order."""
        present = {s.hypothesis for s in self.signatures}
        return tuple(h for h in HYPOTHESES if h in present)

    @property
    def sizes_mm(self) -> tuple[float, ...]:
        """Defect lengths of the grid, mm, ascending."""
        return tuple(sorted({s.size_mm for s in self.signatures}))

    def select(self, hypothesis: str, *, load_n: float | None = None) -> tuple[Signature, ...]:
        """Signatures of one hypothesis (optionally one simulated load), by load then size."""
        if hypothesis not in HYPOTHESES:
            raise ParameterError(f"hypothesis must be one of {HYPOTHESES}, got {hypothesis!r}")
        chosen = [s for s in self.signatures if s.hypothesis == hypothesis]
        if load_n is not None:
            chosen = [s for s in chosen if s.load_n == load_n]
        return tuple(sorted(chosen, key=lambda s: (s.load_n, s.size_mm)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict, the form handed to a :class:`SignatureStore`."""
        return {
            "version": SIGNATURE_VERSION,
            "key": self.key,
            "bearing_name": self.bearing_name,
            "shaft_speed_hz": self.shaft_speed_hz,
            "load_n": self.load_n,
            "loads_n": list(self.loads_n),
            "signatures": [s.to_dict() for s in self.signatures],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SignatureLibrary:
        """Inverse of :meth:`to_dict`; ``ParameterError`` on a malformed or stale dict."""
        if not isinstance(data, Mapping):
            raise ParameterError(f"data must be a mapping, got {type(data).__name__}")
        if data.get("version") != SIGNATURE_VERSION:
            raise ParameterError(
                f"data version must be {SIGNATURE_VERSION!r}, got {data.get('version')!r}"
            )
        try:
            load = data["load_n"]
            return cls(
                key=str(data["key"]),
                bearing_name=str(data["bearing_name"]),
                shaft_speed_hz=float(data["shaft_speed_hz"]),
                load_n=None if load is None else float(load),
                loads_n=tuple(float(v) for v in data["loads_n"]),
                signatures=tuple(Signature.from_dict(s) for s in data["signatures"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError(f"data is not a serialised SignatureLibrary: {exc!r}") from exc


# --------------------------------------------------------------------------- checks


def _check_geometry(geometry: Any) -> None:
    check.instance("geometry", geometry, BearingGeometry)


def _check_sizes(sizes_mm: Sequence[float] | None) -> tuple[float, ...]:
    if sizes_mm is None:
        return DEFAULT_SIZES_MM
    try:
        values = tuple(float(s) for s in sizes_mm)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"sizes_mm must be a sequence of numbers, got {sizes_mm!r}") from exc
    if len(values) < 2:
        raise ParameterError(f"sizes_mm must hold at least 2 sizes, got {sizes_mm!r}")
    if any(not math.isfinite(v) or v <= 0.0 or v > 20.0 for v in values):
        raise ParameterError(f"sizes_mm must be in (0, 20] mm, got {sizes_mm!r}")
    if any(b <= a for a, b in itertools.pairwise(values)):
        raise ParameterError(f"sizes_mm must be strictly increasing, got {sizes_mm!r}")
    return values


# ------------------------------------------------------------------------ physics


def static_load_rating_n(geometry: Any) -> float:
    """ISO 76 basic static load rating C_0 of a single-row radial ball bearing, N.

    Parameters
    ----------
    geometry : BearingGeometry

    Returns
    -------
    float
        ``C_0 = f_0 Z D_w^2 cos(alpha)`` with D_w in mm and f_0 = 13.5 N/mm^2 (the
        middle of the ISO 76 range 12.3-14.7 for deep-groove bearings).
    """
    _check_geometry(geometry)
    d_mm = geometry.ball_diameter_m * 1e3
    return ISO76_F0_N_PER_MM2 * geometry.n_balls * d_mm**2 * math.cos(geometry.contact_angle_rad)


def default_loads_n(geometry: Any) -> tuple[float, ...]:
    """The radial loads (N) simulated when the record's load is unknown: 1, 3, 10 % of C_0."""
    c0 = static_load_rating_n(geometry)
    return tuple(round(f * c0, 1) for f in DEFAULT_LOAD_FRACTIONS_OF_C0)


def _relative_surface_speed_m_s(geometry: Any, hypothesis: str, shaft_speed_hz: float) -> float:
    gamma = geometry.ball_diameter_m * math.cos(geometry.contact_angle_rad)
    gamma /= geometry.pitch_diameter_m
    omega = 2.0 * math.pi * shaft_speed_hz
    omega_cage = 0.5 * omega * (1.0 - gamma)
    if hypothesis == "outer":
        return omega_cage * 0.5 * geometry.pitch_diameter_m * (1.0 + gamma)
    if hypothesis == "inner":
        return (omega - omega_cage) * 0.5 * geometry.pitch_diameter_m * (1.0 - gamma)
    # Ball defect: the ball surface spins at omega_spin r relative to both races.
    omega_spin = omega * geometry.pitch_diameter_m / (2.0 * geometry.ball_diameter_m)
    omega_spin *= 1.0 - gamma**2
    return omega_spin * 0.5 * geometry.ball_diameter_m


# -------------------------------------------------------------------------- cache


def _log_bin(value: float, rel: float) -> float:
    step = math.log1p(rel)
    return math.exp(round(math.log(value) / step) * step)


def _geometry_digest(geometry: Any) -> str:
    fields = getattr(geometry, "__dataclass_fields__", None)
    names = sorted(fields) if fields else sorted(vars(geometry))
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
    geometry: Any, speed_part: str, load_n: float | None, sizes_mm: Sequence[float] | None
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
    geometry: Any,
    *,
    shaft_speed_hz: float,
    load_n: float | None = None,
    sizes_mm: Sequence[float] | None = None,
) -> str:
    """Key of the stored speed node that serves a shaft speed (what is simulated).

    Parameters are those of :func:`library_key`. Returns
    ``"<version>/<bearing name>/<geometry digest>/n<node Hz>/W<load|unknown>/<grid>"``.
    """
    _check_geometry(geometry)
    return _key(geometry, f"n{speed_node_hz(shaft_speed_hz):.6g}", load_n, sizes_mm)


def library_key(
    geometry: Any,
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
    _check_geometry(geometry)
    speed = _log_bin(check.positive("shaft_speed_hz", shaft_speed_hz), SPEED_BIN_REL)
    return _key(geometry, f"f{speed:.6g}", load_n, sizes_mm)


_CACHE: OrderedDict[str, SignatureLibrary] = OrderedDict()  # views, by library_key
_NODES: OrderedDict[str, SignatureLibrary] = OrderedDict()  # nodes, by node_key
_CACHE_LOCK = threading.Lock()
_BUILD_LOCKS: dict[str, threading.Lock] = {}
_STATS = {"hits": 0, "misses": 0, "store_hits": 0, "simulations": 0}


def clear_signature_cache() -> None:
    """Empty the in-memory LRUs and reset their counters."""
    with _CACHE_LOCK:
        _CACHE.clear()
        _NODES.clear()
        for name in _STATS:
            _STATS[name] = 0


def signature_cache_info() -> dict[str, int]:
    """Counters of the in-memory cache: hits, misses, store_hits, simulations, size, nodes."""
    with _CACHE_LOCK:
        return {**_STATS, "size": len(_CACHE), "nodes": len(_NODES)}


def _from_store(store: SignatureStore, key: str) -> SignatureLibrary | None:
    raw = store.get(key)
    if raw is None:
        return None
    if isinstance(raw, bytes | bytearray):
        import json

        raw = json.loads(bytes(raw).decode())
    try:
        library = SignatureLibrary.from_dict(raw)
    except ParameterError:
        return None  # stale or foreign entry: rebuild
    return library if library.key == key else None


# ----------------------------------------------------------------------- building


def build_signature_library(
    geometry: Any,
    *,
    shaft_speed_hz: float,
    load_n: float | None = None,
    sizes_mm: Sequence[float] | None = None,
    store: SignatureStore | None = None,
) -> SignatureLibrary:
    """Signature library of one bearing at one speed and load (cached).

    Parameters
    ----------
    geometry : BearingGeometry
        The bearing.
    shaft_speed_hz : float
        Refined shaft speed, Hz, >= ``SPEED_FLOOR_MARGIN * MIN_SHAFT_SPEED_HZ``.
        Served by the nearest speed node (:func:`speed_node_hz`).
    load_n : float or None, default None
        Radial load, N, > 0. ``None`` (unknown): simulated at
        :func:`default_loads_n` (1, 3 and 10 % of C_0) and matched over all three.
    sizes_mm : sequence of float, optional
        Defect lengths, mm, strictly increasing, in (0, 20]. Default
        :data:`DEFAULT_SIZES_MM` (0.1-3 mm).
    store : SignatureStore, optional
        Persistent cache of the speed nodes, consulted on an in-memory miss and fed
        after a build.

    Returns
    -------
    SignatureLibrary
        At the centre of the speed's 1 % bin: the node's signatures, their
        entry-to-exit times rescaled to that speed.

    Raises
    ------
    ParameterError
        For an invalid argument.
    SimulationError
        When the simulator fails.

    Notes
    -----
    One call of ``model.bearing.simulate_batch`` per chunk simulates, per load, the
    healthy bearing and every (hypothesis, size) at the node speed
    (``benchmarks/bench_signatures.py``).
    """
    _check_geometry(geometry)
    speed = check.positive("shaft_speed_hz", shaft_speed_hz)
    if load_n is not None:
        check.positive("load_n", load_n)
    sizes = _check_sizes(sizes_mm)
    if store is not None and not isinstance(store, SignatureStore):
        raise ParameterError(f"store must implement get(key) and put(key, value), got {store!r}")
    nkey = node_key(geometry, shaft_speed_hz=speed, load_n=load_n, sizes_mm=sizes)
    key = library_key(geometry, shaft_speed_hz=speed, load_n=load_n, sizes_mm=sizes)
    cached = _memory_get(_CACHE, key)
    if cached is not None:
        return cached
    node = _memory_get(_NODES, nkey, count=False)
    if node is None:
        # One build per node at a time: concurrent requests for the same node
        # (worker threads of the service) wait for the first instead of simulating too.
        with _key_lock(nkey):
            node = _memory_get(_NODES, nkey, count=False)
            if node is None:
                node = _build_node(geometry, nkey, speed_node_hz(speed), load_n, sizes, store)
    view = _view(node, key, _log_bin(speed, SPEED_BIN_REL))
    return _remember(_CACHE, key, view)


def _memory_get(
    cache: OrderedDict[str, SignatureLibrary], key: str, *, count: bool = True
) -> SignatureLibrary | None:
    with _CACHE_LOCK:
        cached = cache.get(key)
        if cached is not None:
            cache.move_to_end(key)
        if count:
            _STATS["hits" if cached is not None else "misses"] += 1
        return cached


def _remember(
    cache: OrderedDict[str, SignatureLibrary], key: str, library: SignatureLibrary
) -> SignatureLibrary:
    with _CACHE_LOCK:
        library = cache.setdefault(key, library)  # a concurrent view of the same key wins
        cache.move_to_end(key)
        while len(cache) > LRU_SIZE:
            cache.popitem(last=False)
    return library


def _key_lock(key: str) -> threading.Lock:
    with _CACHE_LOCK:
        lock = _BUILD_LOCKS.get(key)
        if lock is None:
            lock = _BUILD_LOCKS[key] = threading.Lock()
            while len(_BUILD_LOCKS) > 4 * LRU_SIZE:
                # Forget the oldest lock that nobody holds.
                for old, held in list(_BUILD_LOCKS.items()):
                    if old != key and not held.locked():
                        del _BUILD_LOCKS[old]
                        break
                else:
                    break
        return lock


def _build_node(
    geometry: Any,
    key: str,
    node_hz: float,
    load_n: float | None,
    sizes: tuple[float, ...],
    store: SignatureStore | None,
) -> SignatureLibrary:
    building = getattr(store, "building", None)
    with building(key) if callable(building) else contextlib.nullcontext():
        library = _from_store(store, key) if store is not None else None
        if library is not None:
            with _CACHE_LOCK:
                _STATS["store_hits"] += 1
        else:
            load_bin = None if load_n is None else _log_bin(float(load_n), LOAD_BIN_REL)
            loads = default_loads_n(geometry) if load_bin is None else (round(load_bin, 3),)
            signatures = _simulate_signatures(geometry, node_hz, loads, sizes)
            with _CACHE_LOCK:
                _STATS["simulations"] += 1
            library = SignatureLibrary(
                key=key,
                bearing_name=geometry.name,
                shaft_speed_hz=node_hz,
                load_n=load_bin,
                loads_n=loads,
                signatures=signatures,
            )
            if store is not None:
                store.put(key, library.to_dict())
    return _remember(_NODES, key, library)


def _view(node: SignatureLibrary, key: str, shaft_speed_hz: float) -> SignatureLibrary:
    """The node's signatures at ``shaft_speed_hz``: only the entry-to-exit time, L / v_rel
    with v_rel proportional to the speed, is not an order and is rescaled."""
    scale = node.shaft_speed_hz / shaft_speed_hz
    return SignatureLibrary(
        key=key,
        bearing_name=node.bearing_name,
        shaft_speed_hz=shaft_speed_hz,
        load_n=node.load_n,
        loads_n=node.loads_n,
        signatures=tuple(
            replace(s, pulse_duration_s=s.pulse_duration_s * scale) for s in node.signatures
        ),
    )


def _simulate_signatures(
    geometry: Any, shaft_speed_hz: float, loads_n: tuple[float, ...], sizes_mm: tuple[float, ...]
) -> tuple[Signature, ...]:
    """Run the batch and reduce every defective run to its signature."""
    from model.bearing import fault_frequencies
    from model.bearing.simulate import Defect, effective_defect_depth

    hypotheses = _supported_hypotheses()
    ff = fault_frequencies(geometry, shaft_speed_hz=shaft_speed_hz)
    orders = {
        # Outer: sidebands read at +/- f_r too; the model predicts none there.
        "outer": (ff.bpfo_hz / shaft_speed_hz, 1.0),
        "inner": (ff.bpfi_hz / shaft_speed_hz, 1.0),
        "ball": (2.0 * ff.bsf_hz / shaft_speed_hz, ff.ftf_hz / shaft_speed_hz),
    }
    plan: list[tuple[float, str | None, float]] = []
    for load in loads_n:
        plan.append((load, None, 0.0))
        plan.extend((load, h, size) for h in hypotheses for size in sizes_mm)
    fs_hz, _, duration_s = _record_length(shaft_speed_hz)
    responses = _simulate_cases(geometry, shaft_speed_hz, plan, duration_s=duration_s, fs_hz=fs_hz)
    healthy = {load: responses[i] for i, (load, hyp, _) in enumerate(plan) if hyp is None}
    out: list[Signature] = []
    for (load, hyp, size), response in zip(plan, responses, strict=True):
        if hyp is None:
            continue
        fault_order, mod_order = orders[hyp]
        harmonics, sidebands = _pattern(
            response.accel - healthy[load].accel,
            fs_hz=fs_hz,
            fault_hz=fault_order * shaft_speed_hz,
            modulation_hz=mod_order * shaft_speed_hz,
            highpass_hz=_highpass_hz(healthy[load], fs_hz, fault_order * shaft_speed_hz),
        )
        length_m = size * 1e-3
        out.append(
            Signature(
                hypothesis=hyp,
                size_mm=size,
                depth_mm=DEFECT_DEPTH_M * 1e3,
                load_n=load,
                fault_order=fault_order,
                modulation_order=mod_order,
                harmonics=harmonics,
                sidebands=sidebands,
                pulse_duration_s=length_m
                / _relative_surface_speed_m_s(geometry, hyp, shaft_speed_hz),
                ball_drop_m=effective_defect_depth(
                    geometry,
                    Defect(race=hyp, length_m=length_m, depth_m=DEFECT_DEPTH_M),  # type: ignore[arg-type]
                    finite_ball=True,
                ),
                deflection_m=healthy[load].max_deflection_m,
            )
        )
    return tuple(out)


def _record_length(shaft_speed_hz: float) -> tuple[float, float, float]:
    """Sampling rate, settling time and whole simulated time (s) of a node: fixed turns."""
    fs_hz = max(MIN_SIM_FS_HZ, FS_PER_SHAFT_TURN * shaft_speed_hz)
    settle_s = N_REVOLUTIONS_SETTLE / shaft_speed_hz
    return fs_hz, settle_s, settle_s + N_REVOLUTIONS_KEPT / shaft_speed_hz


@dataclass(frozen=True)
class _Response:
    accel: np.ndarray  # (n,) acceleration along the load, m/s^2
    max_deflection_m: float  # static deflection of the most loaded ball, m
    natural_hz: float  # small-oscillation rotor-bearing mode along the load, Hz


def _supported_hypotheses() -> tuple[str, ...]:
    """Hypotheses the simulator models: outer, inner and (ball 0) ball defects."""
    return HYPOTHESES


def _simulate_cases(
    geometry: Any,
    shaft_speed_hz: float,
    plan: Sequence[tuple[float, str | None, float]],
    *,
    duration_s: float,
    fs_hz: float,
) -> list[_Response]:
    """The plan's responses, simulated in chunks; the seam the tests count.

    The settling revolutions are integrated by the simulator and dropped
    (``transient_s``), so the returned responses are the kept part only. Each
    ``simulate_batch`` call holds at most :data:`SIM_CHUNK_BYTES` of output, and only
    the acceleration along the load is kept of it.
    """
    from model.bearing import load_deflection_factor, static_load_distribution
    from model.bearing.simulate import Defect, SimulationCase, simulate_batch

    cases = [
        SimulationCase(
            shaft_speed_hz=shaft_speed_hz,
            load_n=load,
            defect=None
            if hyp is None
            else Defect(race=hyp, length_m=size * 1e-3, depth_m=DEFECT_DEPTH_M),  # type: ignore[arg-type]
        )
        for load, hyp, size in plan
    ]
    settle_s = N_REVOLUTIONS_SETTLE / shaft_speed_hz
    n_samples = round((duration_s - settle_s) * fs_hz)
    n_calls = -(-len(cases) // max(1, SIM_CHUNK_BYTES // (4 * 8 * n_samples)))
    per_call = -(-len(cases) // n_calls)
    accels: list[np.ndarray] = []
    for start in range(0, len(cases), per_call):
        results = simulate_batch(
            geometry,
            cases[start : start + per_call],
            duration_s=duration_s - settle_s,
            fs_hz=fs_hz,
            transient_s=settle_s,
            finite_ball=True,
        )
        accels.extend(np.array(r.acceleration_x, dtype=float) for r in results)
        del results
    k = load_deflection_factor(geometry)
    statics: dict[float, tuple[float, float]] = {}
    for case in cases:
        if case.load_n not in statics:
            dist = static_load_distribution(geometry, load_n=case.load_n)
            deflection = (dist.max_ball_load_n / k) ** (2.0 / 3.0)
            natural = math.sqrt(dist.radial_stiffness_n_per_m / case.rotor_mass_kg) / (2 * math.pi)
            statics[case.load_n] = (deflection, natural)
    return [
        _Response(
            accel=accel,
            max_deflection_m=statics[c.load_n][0],
            natural_hz=statics[c.load_n][1],
        )
        for accel, c in zip(accels, cases, strict=True)
    ]


def _highpass_hz(healthy: _Response, fs_hz: float, fault_hz: float) -> float:
    """Cut-off that keeps the impacts and drops the quasi-static load-zone motion.

    Above the rotor-bearing mode the rotor is mass controlled and its acceleration is
    the impulsive force on the housing; below it the acceleration follows the slow
    displacement pattern, which a structural resonance would not see.
    """
    cut = HIGHPASS_OVER_NATURAL * healthy.natural_hz
    return float(min(max(cut, 20.0 * fault_hz), 0.25 * fs_hz))


def _pattern(
    excitation: np.ndarray,
    *,
    fs_hz: float,
    fault_hz: float,
    modulation_hz: float,
    highpass_hz: float,
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Harmonic and sideband amplitudes of the squared envelope of the impacts.

    The squared envelope ``|analytic(high-passed excitation)|^2`` is projected on
    ``exp(-2 pi i f t)`` at k f_fault and k f_fault +/- f_mod under a Hann window,
    which is the squared envelope spectrum read exactly at the kinematic lines
    (the simulator does not slip).
    """
    sos = ssig.butter(HIGHPASS_ORDER, highpass_hz, btype="highpass", fs=fs_hz, output="sos")
    filtered = ssig.sosfiltfilt(sos, excitation)
    n_fast = sfft.next_fast_len(filtered.size)
    envelope = np.abs(ssig.hilbert(filtered, N=n_fast)[: filtered.size]) ** 2
    # The lines of interest lie below (N + 1) f_fault + f_mod: decimate (zero-phase
    # FIR, flat in that range) before the direct projections, which cost O(n) each.
    top_hz = (N_HARMONICS + 1) * fault_hz + modulation_hz
    q = max(1, int(fs_hz / (8.0 * top_hz)))
    if q > 1:
        envelope = ssig.decimate(envelope, q, ftype="fir", zero_phase=True)
    envelope = envelope - envelope.mean()
    n = envelope.size
    t = np.arange(n) * (q / fs_hz)
    weighted = envelope * np.hanning(n)
    k = np.arange(1, N_HARMONICS + 1)

    def amp(freqs: np.ndarray) -> np.ndarray:
        # Elementwise products, not a BLAS matrix-vector call: this is tiny, and a
        # threaded BLAS on a busy machine costs more than the arithmetic.
        phase = 2.0 * np.pi * np.outer(freqs, t)
        return np.hypot(
            (np.cos(phase) * weighted).sum(axis=1), (np.sin(phase) * weighted).sum(axis=1)
        )

    carriers = amp(k * fault_hz)
    sides = 0.5 * (amp(k * fault_hz - modulation_hz) + amp(k * fault_hz + modulation_hz))
    norm = float(carriers.max())
    if not math.isfinite(norm) or norm <= 0.0:
        from model.errors import SimulationError

        raise SimulationError("the simulated defect produced no impacts (flat envelope)")
    rel_h = np.maximum(carriers / norm, REL_FLOOR)
    rel_s = np.maximum(sides / norm, REL_FLOOR)
    return tuple(float(v) for v in rel_h), tuple(float(v) for v in rel_s)

"""What a signature is: the predicted scale-free envelope pattern of one defect.

``Signature`` (one hypothesis, size and load), ``SignatureLibrary`` (every one for a
bearing and operating point) and their JSON-safe persisted form, and the
``SignatureStore`` protocol a persistent cache implements.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from model.errors import ParameterError

# Bump when the definition of a signature changes: persisted libraries with another
# version are ignored and rebuilt.
SIGNATURE_VERSION = "sig-3"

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
# Of the order of spall and EDM-notch depths. With the finite-ball correction a ball of
# radius >= 2 mm cannot reach it over L <= 2 mm, so a signature depends on the
# (measurable) length, not on the (unknown) depth.
DEFECT_DEPTH_M = 0.3e-3
# Harmonics of the fault rate in a signature.
N_HARMONICS = 6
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

"""The ``Diagnosis`` result and the algorithm version it is stamped with."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from model.errors import ParameterError
from model.signal.quality import RecordQuality

# Bump on any change that can alter a verdict, a confidence or a size.
ALGORITHM_VERSION = "bcm-diag-2.8.0"

VERDICTS = ("healthy", "outer", "inner", "ball", "no_call")


@dataclass(frozen=True)
class EvidenceLine:
    """One matched spectral line: ``family`` line ``harmonic`` at ``found_hz``."""

    family: str
    harmonic: int
    expected_hz: float
    found_hz: float
    snr_db: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "family": self.family,
            "harmonic": int(self.harmonic),
            "expected_hz": _num(self.expected_hz),
            "found_hz": _num(self.found_hz),
            "snr_db": _num(self.snr_db),
        }


@dataclass(frozen=True)
class Diagnosis:
    """Outcome of ``diagnose`` for one record (the Diagnosis JSON of docs/contracts.md).

    Attributes
    ----------
    verdict : str
        One of ``healthy``, ``outer``, ``inner``, ``ball``, ``no_call``.
    confidence : float
        Probability, 0-1, that the verdict is right (see ``classify``).
    shaft_speed_hz : float
        Refined shaft speed, Hz (nominal when ``speed_refined`` is False).
    band_hz : tuple of float
        Demodulation band the verdict rests on, Hz; NaN edges (null in ``to_dict``) when
        the record could not be scanned (a quality flag says why).
    fault_frequencies_hz : dict
        ``ftf_hz``, ``bpfo_hz``, ``bpfi_hz``, ``bsf_hz`` at ``shaft_speed_hz``.
    evidence : tuple of EvidenceLine
        Lines of the families that were found significant.
    signature_match : dict
        Score 0-1 per hypothesis (``healthy``, ``outer``, ``inner``, ``ball``).
    size_mm : float or None
        Estimated defect length along the raceway, mm.
    size_interval_mm : tuple of float or None
        80 % interval of ``size_mm``, mm.
    algorithm_version : str
        ``ALGORITHM_VERSION`` of the code that made it.
    shaft_speed_uncertainty_hz : float
        One standard uncertainty of ``shaft_speed_hz``, Hz.
    speed_refined : bool
        False when no shaft line was found and the nominal speed was used.
    significance : dict
        ``-log10`` of the false-alarm probability per fault family.
    size_basis : str
        What the size estimate rests on, or why there is none ("" without a defect).
    size_resolution_mm : float or None
        The longest defect this record could not size, mm (``sizing``).
    size_below_resolution : bool
        True when the size is reported as "smaller than size_resolution_mm":
        ``size_mm`` None, ``size_interval_mm`` ``(0, size_resolution_mm)``.
    model_matching : bool
        Whether simulated signatures took part.
    notes : tuple of str
        Human-readable remarks (fallbacks, why no call).
    quality : RecordQuality
        Record quality flags; a failing flag makes the verdict ``no_call``.
    weak : dict
        Families significant by their lines that do not count, and why (one
        line, sidebands without carriers, no better than decoys, explained by a
        race comb).
    decoy_p : dict
        Per family that reached the decoy test, the share of decoy combs of this
        spectrum that stand out as much (``model.signal.evidence.decoy_rank``).
    """

    verdict: str
    confidence: float
    shaft_speed_hz: float
    band_hz: tuple[float, float]
    fault_frequencies_hz: dict[str, float]
    evidence: tuple[EvidenceLine, ...]
    signature_match: dict[str, float]
    size_mm: float | None
    size_interval_mm: tuple[float, float] | None
    algorithm_version: str = ALGORITHM_VERSION
    shaft_speed_uncertainty_hz: float = 0.0
    speed_refined: bool = False
    significance: dict[str, float] = field(default_factory=dict)
    size_basis: str = ""
    size_resolution_mm: float | None = None
    size_below_resolution: bool = False
    model_matching: bool = False
    notes: tuple[str, ...] = ()
    quality: RecordQuality = field(default_factory=RecordQuality)
    weak: dict[str, str] = field(default_factory=dict)
    decoy_p: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ParameterError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (plain floats, lists; NaN/inf become None)."""
        return {
            "verdict": self.verdict,
            "confidence": _num(self.confidence),
            "shaft_speed_hz": _num(self.shaft_speed_hz),
            "band_hz": [_num(v) for v in self.band_hz],
            "fault_frequencies_hz": {k: _num(v) for k, v in self.fault_frequencies_hz.items()},
            "evidence": [e.to_dict() for e in self.evidence],
            "signature_match": {k: _num(v) for k, v in self.signature_match.items()},
            "size_mm": None if self.size_mm is None else _num(self.size_mm),
            "size_interval_mm": None
            if self.size_interval_mm is None
            else [_num(v) for v in self.size_interval_mm],
            "algorithm_version": self.algorithm_version,
            "shaft_speed_uncertainty_hz": _num(self.shaft_speed_uncertainty_hz),
            "speed_refined": bool(self.speed_refined),
            "significance": {k: _num(v) for k, v in self.significance.items()},
            "size_basis": self.size_basis,
            "size_resolution_mm": None
            if self.size_resolution_mm is None
            else _num(self.size_resolution_mm),
            "size_below_resolution": bool(self.size_below_resolution),
            "model_matching": bool(self.model_matching),
            "notes": list(self.notes),
            "quality": self.quality.to_dict(),
            "weak": dict(self.weak),
            "decoy_p": {k: _num(v) for k, v in self.decoy_p.items()},
        }


def _num(value: float) -> float | None:
    out = float(value)
    return out if math.isfinite(out) else None

"""Overall vibration levels of a record and its ISO 20816-3 evaluation zone.

``vibration_levels`` gives the time-domain statistics (RMS, peak, crest factor,
kurtosis) and, from one Welch power spectral density, the RMS velocity of a band
(integrated in the frequency domain, ``V(f) = A(f) / (2 pi f)``) and the envelope RMS
of the diagnosis band. A record read a block at a time (``BlockSource``) is never held
whole. ``iso20816_zone`` maps an RMS velocity to the zones A-D of ISO 20816-3:2022,
Annex A.

References
----------
ISO 20816-3:2022, Mechanical vibration - Measurement and evaluation of machine
vibration - Part 3: Industrial machinery with a power rating above 15 kW and operating
speeds between 120 r/min and 30 000 r/min, Tables A.1 and A.2.
P. D. Welch, IEEE Trans. Audio Electroacoust. 15 (1967) 70-73.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.fft

from model._validate import positive, real
from model.errors import ParameterError
from model.signal.source import BlockSource, RecordSource

__all__ = [
    "ISO20816_BOUNDARIES_MM_S",
    "STANDARD_GRAVITY_M_S2",
    "VELOCITY_BAND_HZ",
    "VibrationLevels",
    "iso20816_zone",
    "vibration_levels",
]

# CGPM 1901, the conventional value of g (the record unit "g").
STANDARD_GRAVITY_M_S2 = 9.80665
# ISO 20816-3 broad-band velocity range for machines running above 600 r/min.
VELOCITY_BAND_HZ = (10.0, 1000.0)
# ISO 20816-3 applies its 10 Hz lower limit above 600 r/min (2 Hz below that).
ISO20816_MIN_RPM = 600.0
# Zone boundaries A/B, B/C, C/D of RMS velocity, mm/s, on bearing housings:
# ISO 20816-3:2022 Table A.1 (group 1: above 300 kW) and Table A.2 (group 2: 15-300 kW).
ISO20816_BOUNDARIES_MM_S: dict[tuple[int, str], tuple[float, float, float]] = {
    (1, "rigid"): (2.3, 4.5, 7.1),
    (1, "flexible"): (3.5, 7.1, 11.0),
    (2, "rigid"): (1.4, 2.8, 4.5),
    (2, "flexible"): (2.3, 4.5, 7.1),
}
# Welch segments of this length give 1 Hz bins: the 10 Hz edge is resolved.
_SEGMENT_S = 1.0
_BLOCK = 1 << 19

Zone = Literal["A", "B", "C", "D"]


@dataclass(frozen=True)
class VibrationLevels:
    """Overall levels of one record (acceleration in m/s^2, about its mean).

    Attributes
    ----------
    rms_m_s2, peak_m_s2 : float
        RMS and largest absolute deviation from the mean, m/s^2.
    crest_factor : float
        ``peak_m_s2 / rms_m_s2`` (sqrt(2) for a sine); NaN-free: 0 for a constant record.
    kurtosis : float
        Fourth standardised moment (3 for Gaussian noise, 1.5 for a sine).
    rms_velocity_mm_s : float
        RMS velocity in ``velocity_band_hz``, mm/s.
    envelope_rms_m_s2 : float | None
        RMS of the analytic envelope of the record band-passed to ``band_hz``, m/s^2
        (None when no band was given).
    """

    rms_m_s2: float
    peak_m_s2: float
    crest_factor: float
    kurtosis: float
    rms_velocity_mm_s: float
    envelope_rms_m_s2: float | None

    def as_dict(self) -> dict[str, float | None]:
        """The levels by field name (the JSON and column names)."""
        return {
            "rms_m_s2": self.rms_m_s2,
            "peak_m_s2": self.peak_m_s2,
            "crest_factor": self.crest_factor,
            "kurtosis": self.kurtosis,
            "rms_velocity_mm_s": self.rms_velocity_mm_s,
            "envelope_rms_m_s2": self.envelope_rms_m_s2,
        }


def vibration_levels(
    samples: np.ndarray | BlockSource,
    *,
    fs_hz: float,
    scale_to_m_s2: float = 1.0,
    band_hz: tuple[float, float] | None = None,
    velocity_band_hz: tuple[float, float] = VELOCITY_BAND_HZ,
) -> VibrationLevels:
    """Overall levels of an acceleration record.

    Parameters
    ----------
    samples : ndarray, shape (n,), or BlockSource
        Acceleration in the record's units; at least 16 samples, finite.
    fs_hz : float
        Sampling rate, Hz, > 0.
    scale_to_m_s2 : float
        Factor from the record's units to m/s^2 (``STANDARD_GRAVITY_M_S2`` for g), > 0.
    band_hz : (float, float), optional
        Demodulation band for the envelope RMS, Hz, ``0 <= low < high``.
    velocity_band_hz : (float, float)
        Band of the RMS velocity, Hz (default ISO 20816-3's 10-1000 Hz), ``0 < low < high``.

    Returns
    -------
    VibrationLevels

    Notes
    -----
    The spectral levels integrate a Welch PSD ``S_a(f)`` (Hann, 1 s segments, half
    overlap; the whole record when it is shorter): ``v_rms^2 = sum S_a(f) / (2 pi f)^2
    df`` over the velocity band, and ``e_rms^2 = 2 sum S_a(f) df`` over ``band_hz``, as
    the analytic signal of a band-passed record has twice its power (a sine of
    amplitude ``A`` in the band has the constant envelope ``A``).
    """
    positive("fs_hz", fs_hz)
    positive("scale_to_m_s2", scale_to_m_s2)
    _check_band("velocity_band_hz", velocity_band_hz, allow_zero=False)
    if band_hz is not None:
        _check_band("band_hz", band_hz, allow_zero=True)
    source = RecordSource("samples", samples)
    mean, rms, peak, kurtosis = _moments(source)
    freqs_hz, psd = _welch_psd(source, fs_hz, mean)
    df_hz = freqs_hz[1] - freqs_hz[0]
    low, high = velocity_band_hz
    in_band = (freqs_hz >= low) & (freqs_hz <= high) & (freqs_hz > 0)
    velocity_m_s = math.sqrt(
        float(np.sum(psd[in_band] / (2.0 * np.pi * freqs_hz[in_band]) ** 2)) * df_hz
    )
    envelope = None
    if band_hz is not None:
        band = (freqs_hz >= band_hz[0]) & (freqs_hz <= band_hz[1])
        envelope = math.sqrt(2.0 * float(np.sum(psd[band])) * df_hz) * scale_to_m_s2
    return VibrationLevels(
        rms_m_s2=rms * scale_to_m_s2,
        peak_m_s2=peak * scale_to_m_s2,
        crest_factor=peak / rms if rms > 0 else 0.0,
        kurtosis=kurtosis,
        rms_velocity_mm_s=velocity_m_s * scale_to_m_s2 * 1e3,
        envelope_rms_m_s2=envelope,
    )


def iso20816_zone(
    rms_velocity_mm_s: float | None,
    *,
    machine_group: int | None,
    support: str | None,
    rpm: float | None = None,
) -> Zone | None:
    """The ISO 20816-3 evaluation zone of a broad-band RMS velocity.

    Parameters
    ----------
    rms_velocity_mm_s : float or None
        RMS velocity, 10-1000 Hz, on a bearing housing, mm/s.
    machine_group : {1, 2} or None
        1: rated power above 300 kW; 2: 15-300 kW.
    support : {"rigid", "flexible"} or None
        The machine's support class.
    rpm : float, optional
        Shaft speed; below 600 r/min the standard's band starts at 2 Hz, not 10 Hz,
        so no zone is given.

    Returns
    -------
    "A", "B", "C", "D" or None
        None when the group, support or velocity is unknown. A value on a boundary
        belongs to the lower zone (a zone is entered when its boundary is exceeded).
    """
    if rms_velocity_mm_s is None or machine_group is None or support is None:
        return None
    if rpm is not None and rpm < ISO20816_MIN_RPM:
        return None
    try:
        boundaries = ISO20816_BOUNDARIES_MM_S[(machine_group, support)]
    except KeyError:
        raise ParameterError(
            f"no ISO 20816-3 boundaries for machine_group={machine_group!r}, "
            f"support={support!r}; groups 1 or 2, support rigid or flexible"
        ) from None
    for zone, boundary in zip("ABC", boundaries, strict=True):
        if rms_velocity_mm_s <= boundary:
            return zone  # type: ignore[return-value]
    return "D"


def _check_band(name: str, band: tuple[float, float], *, allow_zero: bool) -> None:
    try:
        low, high = band
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a pair of numbers, got {band!r}") from None
    low, high = real(f"{name}[0]", low), real(f"{name}[1]", high)
    if not ((low >= 0 if allow_zero else low > 0) and low < high):
        raise ParameterError(f"{name} must satisfy 0 <= low < high, finite, got {band!r}")


def _blocks(source: RecordSource) -> list[tuple[int, int]]:
    n = source.n_samples
    return [(start, min(start + _BLOCK, n)) for start in range(0, n, _BLOCK)]


def _moments(source: RecordSource) -> tuple[float, float, float, float]:
    """Mean, RMS and peak about the mean, and kurtosis, in two passes over the blocks."""
    n = source.n_samples
    mean = sum(float(np.sum(source.block(a, b))) for a, b in _blocks(source)) / n
    m2 = m4 = peak = 0.0
    for a, b in _blocks(source):
        x = source.block(a, b) - mean
        x2 = x * x
        m2 += float(np.sum(x2))
        m4 += float(np.sum(x2 * x2))
        peak = max(peak, float(np.max(np.abs(x))))
    m2 /= n
    m4 /= n
    kurtosis = m4 / (m2 * m2) if m2 > 0 else 0.0
    return mean, math.sqrt(m2), peak, kurtosis


def _welch_psd(source: RecordSource, fs_hz: float, mean: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD (units^2/Hz) averaged over Hann segments, mean removed."""
    n = source.n_samples
    nperseg = min(n, scipy.fft.next_fast_len(math.ceil(_SEGMENT_S * fs_hz), real=True))
    step = max(1, nperseg // 2)
    window = np.hanning(nperseg + 1)[:-1] if nperseg > 1 else np.ones(1)  # periodic Hann
    scale = 1.0 / (fs_hz * float(np.sum(window * window)))
    total = np.zeros(nperseg // 2 + 1)
    count = 0
    for start in range(0, n - nperseg + 1, step):
        segment = (source.block(start, start + nperseg) - mean) * window
        total += np.abs(scipy.fft.rfft(segment)) ** 2
        count += 1
    psd = total * (scale / count)
    psd[1 : (nperseg + 1) // 2] *= 2.0  # one-sided: every bin but DC (and Nyquist)
    return scipy.fft.rfftfreq(nperseg, d=1.0 / fs_hz), psd

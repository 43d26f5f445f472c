"""Antoni's fast kurtogram: spectral kurtosis over a 1/3-binary tree of bands.

The tree (Antoni, MSSP 21 (2007) 108-124): level 0 is the whole band
``[0, fs/2]``; level k splits it into ``2^k`` bands and the intermediate level
``k + 0.6`` (log2 3 = 1.58) into ``3 * 2^(k-1)``. Each band's complex envelope
comes from one FFT of the record (``_filterbank``), not from a cascade of
quasi-analytic FIR filters; the tree and the statistic are Antoni's.

Guards against the known pitfalls
---------------------------------
* Very narrow deep-level bands: a band must be wide enough to hold the
  modulation it is meant to reveal, ``min_bandwidth_hz`` (the diagnosis passes
  a few fault harmonics plus sidebands); deeper levels are not built.
* Filter start-up transients at the record edges: the envelope is cut by
  several filter time constants at both ends (``_filterbank``).
* A single impulsive burst: the kurtosis of each band is the median over
  ``N_SEGMENTS`` consecutive segments, so one burst moves one segment only,
  while a repetitive fault raises all of them.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from model._validate import integer, positive, signal_1d
from model.errors import ParameterError
from model.signal._filterbank import BandEnvelope, band_envelopes, record_spectrum

# Segments over which the kurtosis is taken as a median (single-burst guard).
N_SEGMENTS = 8
# Deepest level considered when min_bandwidth_hz does not stop the tree first.
DEFAULT_MAX_LEVEL = 8


@dataclass(frozen=True)
class Kurtogram:
    """Spectral kurtosis of every band of the 1/3-binary tree.

    Attributes
    ----------
    level : ndarray, shape (n_bands,)
        Tree level of each band (0, 1, 1.6, 2, 2.6, ...).
    band_lo_hz, band_hi_hz : ndarray, shape (n_bands,)
        Band edges, Hz.
    kurtosis : ndarray, shape (n_bands,)
        Segment-median kurtosis of the complex envelope (0 for Gaussian noise).
    fs_hz : float
        Sampling rate, Hz.
    """

    level: np.ndarray
    band_lo_hz: np.ndarray
    band_hi_hz: np.ndarray
    kurtosis: np.ndarray
    fs_hz: float

    @property
    def best_band_hz(self) -> tuple[float, float]:
        """Band of largest kurtosis, Hz."""
        i = int(np.argmax(self.kurtosis))
        return float(self.band_lo_hz[i]), float(self.band_hi_hz[i])

    @property
    def best_level(self) -> float:
        """Tree level of the best band."""
        return float(self.level[int(np.argmax(self.kurtosis))])


def tree_bands(
    fs_hz: float, *, min_bandwidth_hz: float, max_level: int = DEFAULT_MAX_LEVEL
) -> Iterator[tuple[float, float, float]]:
    """Yield ``(level, lo_hz, hi_hz)`` of the 1/3-binary tree, coarse to fine."""
    nyq = fs_hz / 2.0
    for k in range(max_level + 1):
        levels = [(float(k), 2**k)]
        if k >= 1:
            levels.append((k + 0.6, 3 * 2 ** (k - 1)))
        for level, n_bands in levels:
            width = nyq / n_bands
            if width < min_bandwidth_hz:
                return
            for i in range(n_bands):
                yield level, i * width, (i + 1) * width


def envelope_kurtosis(env: BandEnvelope) -> float:
    """Segment-median kurtosis of a complex envelope: ``E|c|^4 / (E|c|^2)^2 - 2``."""
    return kurtosis_of_power(env.power())


def kurtosis_of_power(p: np.ndarray) -> float:
    """``envelope_kurtosis`` from the squared envelope ``|c|^2``."""
    n_seg = N_SEGMENTS if p.size >= 32 * N_SEGMENTS else 1
    segs = p[: p.size - p.size % n_seg].reshape(n_seg, -1)
    m2 = segs.mean(axis=1)
    # sum of squares without the squared copy
    m4 = np.einsum("ij,ij->i", segs, segs) / segs.shape[1]
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(m2 > 0, m4 / np.maximum(m2, np.finfo(float).tiny) ** 2 - 2.0, 0.0)
    return float(np.median(k))


def fast_kurtogram(
    samples: np.ndarray,
    *,
    fs_hz: float,
    min_bandwidth_hz: float | None = None,
    max_level: int = DEFAULT_MAX_LEVEL,
) -> Kurtogram:
    """Fast kurtogram of ``samples``.

    Parameters
    ----------
    samples : ndarray, shape (n,)
        Record, n >= 256.
    fs_hz : float
        Sampling rate, Hz, > 0.
    min_bandwidth_hz : float, optional
        Narrowest band built, Hz (> 0). Default: 64 frequency bins of the record
        (``64 fs / n``), enough for a stable kurtosis.
    max_level : int
        Deepest binary level, 0-12.

    Returns
    -------
    Kurtogram
        One entry per band of the tree.

    Notes
    -----
    ``K(band) = median_s [ <|c|^4>_s / <|c|^2>_s^2 ] - 2`` over segments s of the
    complex envelope c of the band (Antoni 2006: spectral kurtosis of a complex
    signal is 0 for a stationary Gaussian process).

    References
    ----------
    Antoni J., "Fast computation of the kurtogram for the detection of
    transient faults", MSSP 21 (2007) 108-124.
    """
    fs = positive("fs_hz", fs_hz)
    x = signal_1d("samples", samples, min_length=256)
    if integer("max_level", max_level, minimum=0) > 12:
        raise ParameterError(f"max_level must be an integer in 0..12, got {max_level!r}")
    b_min = (
        64.0 * fs / x.size
        if min_bandwidth_hz is None
        else positive("min_bandwidth_hz", min_bandwidth_hz)
    )
    spec = record_spectrum(x, fs)
    bands = list(tree_bands(fs, min_bandwidth_hz=b_min, max_level=int(max_level)))
    envelopes = band_envelopes(spec, [(lo, hi) for _lv, lo, hi in bands])
    rows = [
        (lv, lo, hi, envelope_kurtosis(env))
        for (lv, lo, hi), env in zip(bands, envelopes, strict=True)
    ]
    if not rows:
        raise ParameterError(
            f"min_bandwidth_hz must be <= fs_hz/2 = {fs / 2:g}, got {min_bandwidth_hz!r}"
        )
    arr = np.array(rows)
    return Kurtogram(
        level=arr[:, 0], band_lo_hz=arr[:, 1], band_hi_hz=arr[:, 2], kurtosis=arr[:, 3], fs_hz=fs
    )


__all__ = [
    "Kurtogram",
    "envelope_kurtosis",
    "fast_kurtogram",
    "kurtosis_of_power",
    "tree_bands",
]

"""Frequency-domain band extraction shared by the envelope and the kurtogram.

A band is cut out of one real FFT of the whole record and brought to base band
by an inverse FFT of just its bins, twice oversampled so that the squared
envelope (whose spectrum reaches the band width) is not aliased. One forward FFT
serves every band of the kurtogram tree, which is what keeps the tree fast.
The filter is circular: the wrap-around between the record's end and start acts
like a transient at both edges, so callers discard ``edge_samples`` at each end.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

# Share of the band's bins tapered by a raised cosine at each edge: softens the
# sinc ringing of a brick-wall mask, small enough to keep the band's width.
_TAPER_FRACTION = 0.1
# Edge guard, in units of the filter's time constant 1 / bandwidth.
_EDGE_TIME_CONSTANTS = 8.0


@dataclass(frozen=True)
class RecordSpectrum:
    """One-sided FFT of a record, kept to extract many bands from."""

    bins: np.ndarray  # complex, shape (n_fft // 2 + 1,)
    n_fft: int
    n_samples: int
    fs_hz: float

    @property
    def resolution_hz(self) -> float:
        return self.fs_hz / self.n_fft


@dataclass(frozen=True)
class BandEnvelope:
    """Complex envelope of one band, sampled at ``fs_hz``, edges already cut."""

    envelope: np.ndarray  # complex, shape (n,)
    fs_hz: float
    band_hz: tuple[float, float]


def record_spectrum(samples: np.ndarray, fs_hz: float) -> RecordSpectrum:
    """FFT of the mean-removed record at a fast length (zero padded)."""
    n = samples.shape[-1]
    n_fft = sfft.next_fast_len(n, real=True)
    bins = sfft.rfft(samples - samples.mean(), n=n_fft)
    return RecordSpectrum(bins=bins, n_fft=n_fft, n_samples=n, fs_hz=fs_hz)


def band_envelope(
    spec: RecordSpectrum, band_hz: tuple[float, float], *, max_cyclic_hz: float | None = None
) -> BandEnvelope:
    """Complex envelope of ``band_hz`` (analytic, base band, amplitude in signal units).

    The squared envelope is free of aliasing below ``max_cyclic_hz`` (default:
    the band width, i.e. everywhere): the rate is band width + that reach.
    """
    lo, hi = band_hz
    df = spec.resolution_hz
    i_lo = max(int(np.ceil(lo / df)), 1)
    i_hi = min(int(np.floor(hi / df)), spec.bins.size - 1)
    n_band = max(i_hi - i_lo + 1, 2)
    i_hi = i_lo + n_band - 1
    sel = spec.bins[i_lo : i_hi + 1] * _taper(n_band)
    n_reach = n_band if max_cyclic_hz is None else min(int(np.ceil(max_cyclic_hz / df)) + 1, n_band)
    n_out = sfft.next_fast_len(n_band + n_reach)
    buf = np.zeros(n_out, dtype=np.complex128)
    # Band centre at zero frequency: positive half first, negative half wrapped.
    half = n_band // 2
    buf[: n_band - half] = sel[half:]
    buf[n_out - half :] = sel[:half]
    # 2/N for the analytic signal of a real record, times n_out for ifft's 1/n_out.
    env = sfft.ifft(buf) * (2.0 * n_out / spec.n_fft)
    fs_env = n_out * df
    # Only the span that holds the record, not the zero padding.
    n_keep = round(spec.n_samples * fs_env / spec.fs_hz)
    edge = int(np.ceil(_EDGE_TIME_CONSTANTS * fs_env / max(hi - lo, df)))
    if n_keep - 2 * edge < 16:
        edge = max((n_keep - 16) // 2, 0)
    return BandEnvelope(
        envelope=env[edge : n_keep - edge], fs_hz=fs_env, band_hz=(i_lo * df, i_hi * df)
    )


@functools.lru_cache(maxsize=64)
def _taper(n: int) -> np.ndarray:
    n_taper = int(n * _TAPER_FRACTION)
    w = np.ones(n)
    if n_taper > 0:
        ramp = 0.5 - 0.5 * np.cos(np.pi * (np.arange(n_taper) + 0.5) / n_taper)
        w[:n_taper] = ramp
        w[n - n_taper :] = ramp[::-1]
    w.setflags(write=False)
    return w


def whitened_spectrum(raw: RecordSpectrum) -> RecordSpectrum:
    """Spectrum of the cepstrally pre-whitened record, ``X / |X|``, unit variance.

    Equal to ``record_spectrum(cepstral_prewhiten(x))`` up to the truncation of
    the zero padding, without the two extra FFTs.
    """
    mag = np.abs(raw.bins)
    floor = 1e-12 * max(float(np.median(mag)), np.finfo(float).tiny)
    bins = raw.bins / np.maximum(mag, floor) * np.sqrt(raw.n_fft)
    bins[0] = 0.0
    return RecordSpectrum(bins=bins, n_fft=raw.n_fft, n_samples=raw.n_samples, fs_hz=raw.fs_hz)

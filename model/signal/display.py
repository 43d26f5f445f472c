"""Averaged spectra for display: a long record's amplitude spectrum and squared envelope
spectrum from one FFT per segment.

A chart of a 60 s record needs neither a 1/60 Hz resolution nor two whole-record FFTs.
Segments of a few seconds (Hann window) are transformed once; the amplitude spectrum is
their power average, and the squared envelope spectrum comes from the same transforms:
the band is cut from each segment's spectrum and brought to base band, which gives the
windowed complex envelope ``w(t) c(t)``, whose squared magnitude is tapered by ``w^2``
(Welch's averaged periodogram, IEEE Trans. Audio Electroacoust. 15 (1967) 70-73; the
squared envelope spectrum as in Randall & Antoni, MSSP 25 (2011) 485-520).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from model._validate import band as check_band
from model._validate import positive, real_1d
from model.errors import ParameterError


@dataclass(frozen=True)
class DisplaySpectra:
    """Averaged amplitude spectrum and (when a band was given) squared envelope spectrum.

    Attributes
    ----------
    amplitude : ndarray, shape (L // 2 + 1,)
        Peak amplitude of a sinusoid at each bin, in the record's unit, float32; bin
        ``i`` is at ``i * amplitude_step_hz``.
    amplitude_step_hz : float
        Bin spacing ``fs_hz / L``, Hz.
    envelope : ndarray or None, shape (m,)
        Squared envelope spectrum up to the band width, in the record's unit squared,
        float32; bin ``i`` at ``i * envelope_step_hz``.
    envelope_step_hz : float
        Its bin spacing, Hz (``fs_hz / (2 L)``: twice zero-padded), 0 without a band.
    band_hz : (float, float) or None
        Demodulation band, Hz.
    n_segments : int
        Segments averaged.
    """

    amplitude: np.ndarray
    amplitude_step_hz: float
    envelope: np.ndarray | None
    envelope_step_hz: float
    band_hz: tuple[float, float] | None
    n_segments: int


def _segments(x: np.ndarray, length: int) -> np.ndarray:
    """``ceil(n / length)`` segments spread evenly from the first sample to the last."""
    count = math.ceil(x.size / length)
    starts = np.linspace(0, x.size - length, count).round().astype(np.int64)
    out = np.empty((count, length), dtype=np.float32)
    for row, start in zip(out, starts, strict=True):
        row[:] = x[start : start + length]
    return out


@functools.lru_cache(maxsize=8)
def _hann(length: int) -> np.ndarray:
    w = np.hanning(length).astype(np.float32)
    w.flags.writeable = False
    return w


def display_spectra(
    samples: np.ndarray,
    *,
    fs_hz: float,
    band_hz: tuple[float, float] | None = None,
    segment_s: float = 5.0,
) -> DisplaySpectra:
    """Welch-averaged amplitude and squared envelope spectra of ``samples``.

    Parameters
    ----------
    samples : ndarray, shape (n,)
        Record, n >= 16.
    fs_hz : float
        Sampling rate, Hz, > 0.
    band_hz : (float, float) or None
        Demodulation band ``(lo, hi)``, Hz, ``0 <= lo < hi <= fs_hz / 2``; None: no
        envelope spectrum.
    segment_s : float
        Segment length, s, > 0 (the resolution is about ``1 / segment_s``); a record
        shorter than one segment is one segment.

    Returns
    -------
    DisplaySpectra
        float32 spectra (a display needs no more).

    Notes
    -----
    Per segment ``X = FFT{w (x - mean)}``; ``A(f) = 2 sqrt(mean |X|^2) / sum(w)``. The
    band's bins of ``X``, inverse-transformed, give ``w c`` with ``c`` the complex
    envelope scaled so that ``|c|`` is the band signal's amplitude; then
    ``SES(alpha) = 2 sqrt(mean |FFT{w^2 (|c|^2 - mu)}|^2) / sum(w^2)`` with ``mu`` the
    ``w^2``-weighted mean of ``|c|^2``, twice zero-padded.
    """
    fs = positive("fs_hz", fs_hz)
    x = real_1d("samples", samples)  # the segments are float32 copies: no float64 one
    seg = positive("segment_s", segment_s)
    lo_hi = check_band("band_hz", band_hz, fs_hz=fs) if band_hz is not None else None
    length = min(x.size, sfft.next_fast_len(math.ceil(seg * fs), real=True))
    if length < 16:
        raise ParameterError(f"segment_s={segment_s!r} gives fewer than 16 samples per segment")
    segs = _segments(x, length)
    segs -= segs.mean(axis=1, keepdims=True)
    w = _hann(length)
    spectra = sfft.rfft(segs * w, axis=1)
    power = np.mean(spectra.real**2 + spectra.imag**2, axis=0)
    amplitude = (np.sqrt(power) * (2.0 / w.sum())).astype(np.float32)
    step = fs / length
    envelope, envelope_step = None, 0.0
    if lo_hi is not None:
        envelope = _ses(spectra, lo_hi, step=step, length=length)
        envelope_step = step / 2.0
    return DisplaySpectra(amplitude, step, envelope, envelope_step, lo_hi, len(segs))


def _ses(spectra: np.ndarray, band: tuple[float, float], *, step: float, length: int) -> np.ndarray:
    k_lo = math.ceil(band[0] / step)
    k_hi = min(spectra.shape[1] - 1, math.floor(band[1] / step))
    m = k_hi - k_lo + 1
    if m < 8:
        raise ParameterError(
            f"band_hz {band} holds {m} bins of {step:.4g} Hz: too narrow for an envelope"
        )
    # base band; w c has |c| = the band signal's amplitude (2 m / L undoes the ifft's 1/m)
    wc = sfft.ifft(spectra[:, k_lo : k_hi + 1], axis=1) * (2.0 * m / length)
    sq = (wc.real**2 + wc.imag**2).astype(np.float32)
    w_env = (0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(m) / m)).astype(np.float32)
    w2 = w_env**2
    mu = sq.sum(axis=1, keepdims=True) / w2.sum()
    ses = sfft.rfft(sq - mu * w2, n=2 * m, axis=1)
    power = np.mean(ses.real**2 + ses.imag**2, axis=0)
    out: np.ndarray = (np.sqrt(power) * (2.0 / w2.sum())).astype(np.float32)
    return out

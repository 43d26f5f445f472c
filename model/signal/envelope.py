"""Squared envelope spectrum (SES) of a band, and its averaged form for detection.

``squared_envelope_spectrum`` is the public, full-resolution SES that travels with
its frequency axis (``EnvelopeSpectrum``). ``averaged_ses`` is the Welch-averaged
power of the squared envelope used by the evidence search: averaging trades
resolution for a known noise distribution (a scaled chi-square), which is what
lets detection thresholds be set from a false-alarm probability.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from model._validate import band as check_band
from model._validate import positive, signal_1d
from model.signal._filterbank import BandEnvelope, band_envelope, centred_rfft, record_spectrum
from model.signal.whitening import _prewhiten


@dataclass(frozen=True)
class EnvelopeSpectrum:
    """Squared envelope spectrum of one band.

    Attributes
    ----------
    frequency_hz : ndarray, shape (m,)
        Cyclic frequency axis, Hz, from 0 up to the band width.
    amplitude : ndarray, shape (m,)
        One-sided amplitude of the squared envelope at each frequency, in
        (signal unit)^2; a squared envelope ``a^2 (1 + cos 2 pi f t)`` gives
        ``a^2`` at ``f``.
    band_hz : tuple of float
        ``(lo, hi)`` of the band that was demodulated, Hz (snapped to FFT bins).
    fs_hz : float
        Sampling rate of the record, Hz.
    """

    frequency_hz: np.ndarray
    amplitude: np.ndarray
    band_hz: tuple[float, float]
    fs_hz: float

    @property
    def resolution_hz(self) -> float:
        """Spacing of the frequency axis, Hz."""
        return float(self.frequency_hz[1] - self.frequency_hz[0])


def squared_envelope_spectrum(
    samples: np.ndarray,
    *,
    fs_hz: float,
    band_hz: tuple[float, float],
    whiten: bool = False,
) -> EnvelopeSpectrum:
    """Squared envelope spectrum of ``samples`` demodulated in ``band_hz``.

    Parameters
    ----------
    samples : ndarray, shape (n,)
        Record (e.g. acceleration), time on the last axis, n >= 16.
    fs_hz : float
        Sampling rate, Hz, > 0.
    band_hz : (float, float)
        Demodulation band ``(lo, hi)``, Hz, ``0 <= lo < hi <= fs_hz/2``.
    whiten : bool
        Apply cepstral pre-whitening before demodulation.

    Returns
    -------
    EnvelopeSpectrum
        Frequency axis up to the band width, amplitude in (signal unit)^2
        (dimensionless when ``whiten``).

    Notes
    -----
    The band is cut from the record's FFT, brought to base band (complex
    envelope ``c(t)``), and ``SES(alpha) = 2 |FFT{w (|c|^2 - mean)}| / sum(w)``
    with a Hann window ``w``. The band filter is circular; the record edges
    (a few band time constants) are discarded so the wrap-around transient
    does not leak into the spectrum.

    References
    ----------
    Randall R.B., Antoni J., "Rolling element bearing diagnostics - A tutorial",
    MSSP 25 (2011) 485-520.
    """
    fs = positive("fs_hz", fs_hz)
    x = signal_1d("samples", samples)
    lo_hi = check_band("band_hz", band_hz, fs_hz=fs)
    if whiten:
        x = _prewhiten(x)
    env = band_envelope(record_spectrum(x, fs), lo_hi)
    sq = np.abs(env.envelope) ** 2
    sq = sq - sq.mean()
    # Hann window (coherent gain corrected) and 2x zero padding: a line between
    # bins loses at most ~0.1 dB instead of 3.9 dB with a bare FFT.
    w = np.hanning(sq.size)
    n_fft = sfft.next_fast_len(2 * sq.size, real=True)
    amp = np.abs(sfft.rfft(sq * w, n=n_fft)) * (2.0 / w.sum())
    freq = np.arange(amp.size) * (env.fs_hz / n_fft)
    keep = freq <= (env.band_hz[1] - env.band_hz[0])
    return EnvelopeSpectrum(
        frequency_hz=freq[keep], amplitude=amp[keep], band_hz=env.band_hz, fs_hz=fs
    )


@dataclass(frozen=True)
class AveragedSES:
    """Welch-averaged power of a squared envelope, with its noise degrees of freedom.

    ``power`` at a frequency holding only noise is approximately
    ``mean * chi2(dof) / dof``.
    """

    frequency_hz: np.ndarray  # shape (m,)
    power: np.ndarray  # shape (m,), (signal unit)^4 per bin
    dof: float
    band_hz: tuple[float, float]

    @property
    def resolution_hz(self) -> float:
        return float(self.frequency_hz[1] - self.frequency_hz[0])


# Hann window, 50 % overlap: Welch's equivalent degrees of freedom per segment
# pair overlap correlation c = 0.167 (Harris 1978; Welch 1967), dof = 2K/(1+2c^2).
_HANN_OVERLAP_CORR = 0.167


def averaged_ses(env: BandEnvelope, *, segment_s: float) -> AveragedSES:
    """Welch average of the squared envelope of ``env`` over segments of ``segment_s``.

    Hann window, 50 % overlap, the record's mean removed; ``power`` in
    (signal unit)^4, one-sided "spectrum" scaling (a line of amplitude ``a``
    in the squared envelope gives ``a^2 / 2``). Segments that hold a burst
    (a level far above the other segments') are left out of the mean and of
    ``dof`` (``_burst_free_mean``).
    """
    return ses_of_power(
        np.abs(env.envelope) ** 2, fs_hz=env.fs_hz, band_hz=env.band_hz, segment_s=segment_s
    )


def ses_of_power(
    sq: np.ndarray,
    *,
    fs_hz: float,
    band_hz: tuple[float, float],
    segment_s: float,
    max_frequency_hz: float | None = None,
) -> AveragedSES:
    """``averaged_ses`` of a squared envelope already computed (arguments checked).

    With ``max_frequency_hz`` the squared envelope of a wide band is first
    low-passed and resampled (FFT truncation) to 2.5 times that frequency: the
    spectrum below it is unchanged and the averaging costs a fraction.
    """
    if max_frequency_hz is not None and fs_hz > _DECIMATE_ABOVE * max_frequency_hz:
        sq, fs_hz = _resample_low(sq, fs_hz, _DECIMATED_RATE * max_frequency_hz)
    n = sq.size
    # A fast length itself, so that no zero padding correlates the bins the
    # noise law treats as independent.
    nper = int(min(sfft.next_fast_len(max(round(segment_s * fs_hz), 16), real=True), n))
    hop = max(nper // 2, 1)
    # The record mean, not each segment's: the Hann window keeps what is left
    # of a segment's own mean in bins 0-1, which the evidence never uses.
    centred = sq - sq.mean()
    n_seg = (n - nper) // hop + 1
    segs = np.lib.stride_tricks.as_strided(
        centred,
        shape=(n_seg, nper),
        strides=(hop * centred.strides[0], centred.strides[0]),
        writeable=False,
    )
    w, power_scale = _hann_power(nper)
    nfft = nper
    spec = sfft.rfft(segs * w, axis=-1)
    # |X|^2 per segment, in place on the FFT's own output.
    parts = spec.view(np.float64)
    np.multiply(parts, parts, out=parts)
    per_seg = parts[:, 0::2] + parts[:, 1::2]
    mean, n_seg = _burst_free_mean(per_seg)
    power = mean * power_scale
    freq = np.arange(power.size) * (fs_hz / nfft)
    dof = 2.0 * n_seg / (1.0 + 2.0 * _HANN_OVERLAP_CORR**2) if n_seg > 1 else 2.0
    return AveragedSES(frequency_hz=freq, power=power, dof=dof, band_hz=band_hz)


# Hampel identifier: 3 scaled MADs (Hampel 1974; Pearson 2002), the MAD scaled
# to a normal standard deviation. The log-level spread is floored at 0.05, below
# the scatter of the median of n noise bins (1.44 / sqrt(n): 5-10 % for the
# 200-800 bins of a segment), so that a record of near-identical segments does
# not make every small excess an outlier.
_HAMPEL_MADS = 3.0
_MAD_TO_SIGMA = 1.4826
_MIN_LOG_SPREAD = 0.05


def _burst_free_mean(per_seg: np.ndarray) -> tuple[np.ndarray, int]:
    """Mean over segments (rows) of their periodograms, bursts left out; and the count used.

    A segment's level is the median of its bins above bin 1 (a fault's lines
    are few, so the median is the floor's). A segment whose log level lies
    more than ``_HAMPEL_MADS`` scaled median absolute deviations above the
    segments' median (the Hampel identifier) holds a burst: a knock, a sensor
    hit, a dropout's edge. Averaged in, it would dominate the mean, whose bins
    would then scatter like one segment's (``chi2(2)``) at a level the burst
    sets, not by the ``chi2(dof)`` law the detector assumes: the burst would
    hide a fault's lines and loosen the false-alarm control. Level changes
    that many segments share (load-zone and cage modulation, an intermittent
    ball fault) widen the deviation and stay in.
    """
    n_seg, n_bins = per_seg.shape
    if n_seg < 3 or n_bins < 4:
        return per_seg.mean(axis=0), n_seg
    level = np.median(per_seg[:, 2:], axis=1)
    if not np.all(level > 0.0):
        return per_seg.mean(axis=0), n_seg
    log_level = np.log(level)
    centre = float(np.median(log_level))
    spread = _MAD_TO_SIGMA * float(np.median(np.abs(log_level - centre)))
    keep = log_level <= centre + _HAMPEL_MADS * max(spread, _MIN_LOG_SPREAD)
    n_keep = int(keep.sum())
    if n_keep == n_seg:
        return per_seg.mean(axis=0), n_seg
    return per_seg[keep].mean(axis=0), n_keep


# Resample the squared envelope when its rate exceeds 4x the highest frequency
# needed, to 2.5x that frequency (the top 20 % of the new band is left unused).
_DECIMATE_ABOVE = 4.0
_DECIMATED_RATE = 2.5
# Samples dropped at each end after resampling (the seam's ringing).
_RESAMPLE_EDGE = 32


def _resample_low(sq: np.ndarray, fs_hz: float, fs_new_hz: float) -> tuple[np.ndarray, float]:
    n = sq.size
    n_fft = sfft.next_fast_len(n, real=True)
    spec = centred_rfft(sq, n_fft)
    m = sfft.next_fast_len(int(np.ceil(n_fft * fs_new_hz / fs_hz)), real=True)
    low = sfft.irfft(spec[: m // 2 + 1], n=m, overwrite_x=True)
    low *= m / n_fft
    fs_low = fs_hz * m / n_fft
    # The truncated spectrum rings at the circular seam between the record's
    # end and start: drop that stretch at both ends.
    n_low = round(n * m / n_fft)
    edge = min(_RESAMPLE_EDGE, max((n_low - 16) // 2, 0))
    return low[edge : n_low - edge], fs_low


@functools.lru_cache(maxsize=64)
def _hann_power(n: int) -> tuple[np.ndarray, float]:
    """Hann window of ``n`` and its one-sided power scaling ``2 / (sum w)^2``."""
    w = np.hanning(n)
    w.setflags(write=False)
    return w, 2.0 / w.sum() ** 2

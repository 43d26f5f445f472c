"""Amplitude spectrum of a record, with its frequency axis."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from model._lean import hann_periodic
from model._validate import integer, positive, signal_1d


@dataclass(frozen=True)
class Spectrum:
    """One-sided amplitude spectrum.

    Attributes
    ----------
    frequency_hz : ndarray, shape (m,)
        Frequency axis from 0 to ``fs_hz / 2``, Hz.
    amplitude : ndarray, shape (m,)
        Peak amplitude of a sinusoid at each bin, in the record's unit.
    fs_hz : float
        Sampling rate, Hz.
    """

    frequency_hz: np.ndarray
    amplitude: np.ndarray
    fs_hz: float

    @property
    def resolution_hz(self) -> float:
        """Spacing of the frequency axis, Hz."""
        return float(self.frequency_hz[1] - self.frequency_hz[0])


def amplitude_spectrum(samples: np.ndarray, *, fs_hz: float, pad_factor: int = 1) -> Spectrum:
    """Hann-windowed one-sided amplitude spectrum of ``samples``.

    Parameters
    ----------
    samples : array_like, shape (n,)
        Record, n >= 16, finite.
    fs_hz : float
        Sampling rate, Hz, > 0.
    pad_factor : int, default 1
        1: the record's own bins, ``k fs_hz / n``. Above 1: zero padded to at least
        ``pad_factor * n`` samples (a fast FFT length), which interpolates the
        spectrum without adding resolution.

    Returns
    -------
    Spectrum
        A sinusoid of amplitude ``A`` centred on a bin reads ``A`` there, in the
        record's unit (up to 1.42 dB less between bins: the Hann scalloping loss).

    Raises
    ------
    ParameterError
        Naming the invalid argument.

    Notes
    -----
    ``A(f_k) = 2 |FFT{w (x - mean x)}|_k / sum(w)``, ``f_k = k fs_hz / N``, with ``w``
    the periodic (DFT-even) Hann window of length n and N the FFT length: the
    window's coherent gain is divided out, so amplitudes, not powers, are exact.
    """
    fs = positive("fs_hz", fs_hz)
    x = signal_1d("samples", samples)
    pad = integer("pad_factor", pad_factor, minimum=1)
    w = hann_periodic(x.size)
    n_fft = x.size if pad == 1 else sfft.next_fast_len(pad * x.size, real=True)
    amp = np.abs(sfft.rfft((x - x.mean()) * w, n=n_fft)) * 2.0 / w.sum()
    return Spectrum(frequency_hz=sfft.rfftfreq(n_fft, 1.0 / fs), amplitude=amp, fs_hz=fs)

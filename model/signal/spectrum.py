"""Amplitude spectrum of a record, with its frequency axis."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from model._validate import positive, signal_1d
from model.errors import ParameterError


@dataclass(frozen=True)
class Spectrum:
    """One-sided amplitude spectrum.

    Attributes
    ----------
    frequency_hz : ndarray, shape (m,)
        Frequency axis, Hz.
    amplitude : ndarray, shape (m,)
        Peak amplitude of a sinusoid at each bin (Hann window, coherent gain
        corrected), in the record's unit.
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
    """Hann-windowed amplitude spectrum of ``samples``.

    Parameters
    ----------
    samples : ndarray, shape (n,)
        Record, n >= 16.
    fs_hz : float
        Sampling rate, Hz, > 0.
    pad_factor : int
        Zero padding factor >= 1 (interpolates the spectrum, no new resolution).

    Returns
    -------
    Spectrum
        Amplitude per bin in the record's unit.

    Notes
    -----
    ``A(f) = 2 |FFT{w x}| / sum(w)`` with ``w`` the Hann window.
    """
    fs = positive("fs_hz", fs_hz)
    x = signal_1d("samples", samples)
    if not isinstance(pad_factor, (int, np.integer)) or pad_factor < 1:
        raise ParameterError(f"pad_factor must be an integer >= 1, got {pad_factor!r}")
    w = np.hanning(x.size)
    n_fft = sfft.next_fast_len(int(pad_factor) * x.size, real=True)
    amp = np.abs(sfft.rfft((x - x.mean()) * w, n=n_fft)) * (2.0 / w.sum())
    freq = np.arange(amp.size) * (fs / n_fft)
    return Spectrum(frequency_hz=freq, amplitude=amp, fs_hz=fs)

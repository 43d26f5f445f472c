"""Cepstral pre-whitening: remove discrete lines and the transfer path's colour.

Setting the real cepstrum to zero everywhere but at quefrency zero is the same
as dividing the spectrum by its magnitude (Sawalhi & Randall 2011; Borghesani,
Pennacchi, Randall, Sawalhi & Ricci, MSSP 36 (2013) 370-384). What is left is
a flat spectrum whose phases still hold the impulsive, cyclostationary part of
the signal, while discrete shaft, gear and electrical lines lose their
dominance.
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

from model._validate import signal_1d

# Magnitudes below this share of the median are not divided by (numerical floor
# for zero padding and exact zeros; not a tuning knob).
_MAGNITUDE_FLOOR = 1e-12


def cepstral_prewhiten(samples: np.ndarray) -> np.ndarray:
    """Return the cepstrally pre-whitened record.

    Parameters
    ----------
    samples : ndarray, shape (n,)
        Record, any unit; at least 16 finite samples.

    Returns
    -------
    ndarray, shape (n,)
        Whitened record, unit variance scale (dimensionless).

    Notes
    -----
    ``x_w = IFFT( X(f) / |X(f)| )``, the real-cepstrum edit that keeps only the
    zero-quefrency term. The mean is removed first.

    References
    ----------
    Borghesani P. et al., "Application of cepstrum pre-whitening for the
    diagnosis of bearing faults under variable speed conditions", MSSP 36 (2013).
    """
    x = signal_1d("samples", samples)
    return _prewhiten(x)


def _prewhiten(x: np.ndarray) -> np.ndarray:
    n = x.size
    n_fft = sfft.next_fast_len(n, real=True)
    spec = sfft.rfft(x - x.mean(), n=n_fft)
    mag = np.abs(spec)
    floor = _MAGNITUDE_FLOOR * max(float(np.median(mag)), np.finfo(float).tiny)
    spec = spec / np.maximum(mag, floor)
    spec[0] = 0.0
    out = sfft.irfft(spec, n=n_fft)[:n]
    std = out.std()
    return out / std if std > 0 else out

"""Shaft-speed refinement from the shaft-rate lines of the spectrum.

The given rpm may be nominal and several percent off. Rotating machines show
lines at the shaft rate and its first harmonics (unbalance, misalignment,
runout); the speed whose harmonic comb ``h f`` (h = 1..H) stands highest above
the local noise floor within ``+/- search_fraction`` of nominal is taken.

The comb score is the sum of ``ln R`` (R = power over local floor, clipped at
1) so that consistent harmonics beat a single strong line that happens to sit
in range (a mains line is one line, not a comb at the shaft rate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.ndimage as ndi

from model.errors import ParameterError
from model.signal._filterbank import RecordSpectrum, record_spectrum
from model.signal._validate import positive, signal_1d

# Harmonics of the shaft rate used.
N_SHAFT_HARMONICS = 4
# The 1x line must stand this far (power ratio) above the floor, and so must the
# comb on average: 10 dB, beyond the 1e-4 quantile of a chi2(2)/2 noise bin
# (ln 1e4 = 9.2 -> 9.6 dB), i.e. no noise bin passes by chance in the range.
MIN_LINE_RATIO = 10.0
# Bins of the moving median used for the floor (odd).
_FLOOR_BINS = 61


@dataclass(frozen=True)
class SpeedEstimate:
    """Refined shaft speed.

    Attributes
    ----------
    shaft_speed_hz : float
        Estimated shaft speed, Hz (the nominal value when ``refined`` is False).
    uncertainty_hz : float
        One standard uncertainty, Hz (half the search range / sqrt 3 when not
        refined: uniform over the range).
    nominal_hz : float
        Speed given by the caller, Hz.
    refined : bool
        False when no significant shaft comb was found.
    n_harmonics_found : int
        Shaft harmonics above ``MIN_LINE_RATIO``.
    """

    shaft_speed_hz: float
    uncertainty_hz: float
    nominal_hz: float
    refined: bool
    n_harmonics_found: int


def refine_speed(
    samples: np.ndarray,
    *,
    fs_hz: float,
    nominal_hz: float,
    search_fraction: float = 0.1,
) -> SpeedEstimate:
    """Refine the shaft speed from shaft-rate lines near ``nominal_hz``.

    Parameters
    ----------
    samples : ndarray, shape (n,)
        Raw (not whitened) record, n >= 256.
    fs_hz : float
        Sampling rate, Hz, > 0.
    nominal_hz : float
        Nominal shaft speed, Hz, > 0, with ``(1 + search_fraction) * H * nominal``
        below fs/2.
    search_fraction : float
        Half-width of the search range relative to nominal, (0, 0.3].

    Returns
    -------
    SpeedEstimate

    Notes
    -----
    ``f = argmax_f sum_h ln max(R(h f), 1)``; accepted when ``R(f) >= 10``, at
    least one more harmonic has ``R >= 10`` and the mean of ``ln R`` over the
    comb is >= ln 10 / 2. The uncertainty is the
    frequency resolution ``fs/n`` divided by ``sqrt(12) * h_max`` (the highest
    harmonic found constrains f most).
    """
    fs = positive("fs_hz", fs_hz)
    x = signal_1d("samples", samples, min_length=256)
    f_nom = positive("nominal_hz", nominal_hz)
    if not 0.0 < search_fraction <= 0.3:
        raise ParameterError(f"search_fraction must be in (0, 0.3], got {search_fraction!r}")
    f_top = N_SHAFT_HARMONICS * f_nom * (1 + search_fraction)
    if f_top >= fs / 2:
        raise ParameterError(f"nominal_hz = {f_nom:g} is too high for fs_hz = {fs:g}")
    return refine_from_spectrum(
        record_spectrum(x, fs), nominal_hz=f_nom, search_fraction=search_fraction
    )


def refine_from_spectrum(
    raw: RecordSpectrum, *, nominal_hz: float, search_fraction: float = 0.1
) -> SpeedEstimate:
    """``refine_speed`` on a record's FFT (arguments already checked)."""
    f_nom = nominal_hz
    res = raw.resolution_hz
    unc_nominal = search_fraction * f_nom / np.sqrt(3.0)
    fallback = SpeedEstimate(f_nom, unc_nominal, f_nom, False, 0)
    if f_nom * (1 - search_fraction) < 8 * res:
        return fallback
    f_top = N_SHAFT_HARMONICS * f_nom * (1 + search_fraction)
    n_keep = min(int(f_top / res) + _FLOOR_BINS + 2, raw.bins.size - 1)
    b = raw.bins[: n_keep + 1]
    # Hann window applied in the frequency domain: X_w[k] = X[k]/2 - (X[k-1] + X[k+1])/4.
    hann = 0.5 * b[1:-1] - 0.25 * (b[:-2] + b[2:])
    power = np.concatenate(([0.0], np.abs(hann) ** 2))
    floor = ndi.median_filter(power, size=_FLOOR_BINS, mode="nearest") / np.log(2.0)
    ratio = power / np.maximum(floor, np.finfo(float).tiny)
    step = res / N_SHAFT_HARMONICS
    grid = np.arange(f_nom * (1 - search_fraction), f_nom * (1 + search_fraction), step)
    h = np.arange(1, N_SHAFT_HARMONICS + 1)
    idx = np.clip(np.rint(grid[:, None] * h[None, :] / res).astype(int), 0, ratio.size - 1)
    # A line between two bins: the larger neighbour (Hann main lobe spans both).
    r = np.maximum(ratio[idx], ratio[np.minimum(idx + 1, ratio.size - 1)])
    log_r = np.log(np.maximum(r, 1.0))
    score = log_r.sum(axis=1)
    best = int(np.argmax(score))
    found = log_r[best] >= np.log(MIN_LINE_RATIO)
    # The 1x line and at least one more harmonic: a lone line in range is not
    # a shaft comb (mains, a structural mode, a fault line's neighbour).
    if not found[0] or found.sum() < 2 or log_r[best].mean() < 0.5 * np.log(MIN_LINE_RATIO):
        return fallback
    h_max = int(h[found].max())
    unc = res / (np.sqrt(12.0) * h_max)
    return SpeedEstimate(float(grid[best]), float(unc), f_nom, True, int(found.sum()))

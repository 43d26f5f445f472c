"""Shaft-speed refinement from the shaft-rate lines of the spectrum.

The given rpm may be nominal and several percent off. Rotating machines show
lines at the shaft rate and its first harmonics (unbalance, misalignment,
runout); the speed whose harmonic comb ``h f`` (h = 1..H) stands highest above
the local noise floor within ``+/- search_fraction`` of nominal is taken.

The comb score is the sum of ``ln R`` (R = power over local floor, clipped at
1) so that consistent harmonics beat a single strong line that happens to sit
in range (a mains line is one line, not a comb at the shaft rate).

Standing above the noise floor is not enough where the spectrum is full of
other lines (fault-frequency harmonics, contact-resonance lines: a record
without unbalance has no shaft line at all, yet some comb in range always hits
lines). A comb must also stand out from the spectrum's own line population:
each harmonic's rank among the bins of the searched span gives
``u_h`` (uniform when the comb's positions are no more special than any other
bins), Fisher's ``-2 sum ln u_h ~ chi2(2H)``, corrected (Bonferroni) for the
distinct comb positions searched, must reach ``ROBUST_P`` - the same level as
the robustness check of the fault evidence (``model.signal.evidence``).
Otherwise the nominal speed is returned, flagged. Candidates within a decade
of the best are ambiguous; the one nearest nominal is taken.

A speed that changes during the record smears every line, shaft and fault alike:
``block_speeds`` refines the speed in consecutive blocks of the record and
``speed_range`` reports the range a change spans (an estimate that no other block
supports is left out).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft
import scipy.ndimage as ndi

from model._lean import chi2_logsf
from model._validate import in_range, positive, signal_1d
from model.errors import ParameterError
from model.signal._filterbank import RecordSpectrum, record_spectrum
from model.signal.evidence import ROBUST_P

# Harmonics of the shaft rate used.
N_SHAFT_HARMONICS = 4
# The 1x line must stand this far (power ratio) above the floor, and so must the
# comb on average: 10 dB, beyond the 1e-4 quantile of a chi2(2)/2 noise bin
# (ln 1e4 = 9.2 -> 9.6 dB), i.e. no noise bin passes by chance in the range.
MIN_LINE_RATIO = 10.0
# Bins of the moving median used for the floor (odd).
_FLOOR_BINS = 61
# Candidates within this many decades of the best p-value are ambiguous; the
# one nearest nominal is taken (a likelihood ratio of 10, as MARGIN_DECADES).
_AMBIGUITY_DECADES = 1.0
# Blocks of ``block_speeds``: at least this many shaft turns each (the 4th harmonic's
# bin is then 1/128 of the speed, below 1 %), at most ``_MAX_SPEED_BLOCKS`` of them,
# at least ``_MIN_SPEED_BLOCKS`` refined for a range.
_MIN_BLOCK_REVOLUTIONS = 32.0
_MAX_SPEED_BLOCKS = 8
_MIN_SPEED_BLOCKS = 3
# The blocks are refined on the record low-passed and resampled to this many samples
# per nominal shaft turn: the shaft comb and its floor window lie far below the cut.
_BLOCK_SAMPLES_PER_TURN = 16.0
# A block's speed counts towards the range's ends only if another refined block lies
# within this share of the range from it: a lone wrong pick is not a speed change.
_SUPPORT_SHARE = 0.75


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
    Candidates ``f`` on a grid of ``fs / (H n)``: accepted when ``R(f) >= 10``,
    at least one more harmonic has ``R >= 10``, the mean of ``ln R`` over the
    comb is >= ln 10 / 2 and the comb's line-population p-value (module
    docstring) is <= ``ROBUST_P``. Of the accepted, those within a decade of
    the best p-value are ambiguous and the one nearest ``nominal_hz`` is kept
    (among equal scores ``sum_h ln max(R(h f), 1)`` too). The uncertainty is the
    frequency resolution ``fs/n`` divided by ``sqrt(12) * h_max`` (the highest
    harmonic found constrains f most).
    """
    fs = positive("fs_hz", fs_hz)
    x = signal_1d("samples", samples, min_length=256)
    f_nom = positive("nominal_hz", nominal_hz)
    in_range("search_fraction", search_fraction, 0.0, 0.3, low_open=True, high_open=False)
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
    fallback = SpeedEstimate(f_nom, float(unc_nominal), f_nom, False, 0)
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
    idx = np.clip(np.rint(grid[:, None] * h[None, :] / res).astype(int), 0, ratio.size - 2)
    # A line between two bins: the larger neighbour (Hann main lobe spans both).
    r = np.maximum(ratio[idx], ratio[idx + 1])
    log_r = np.log(np.maximum(r, 1.0))
    found = log_r >= np.log(MIN_LINE_RATIO)
    # Against the noise floor: the 1x line and at least one more harmonic (a
    # lone line in range is not a shaft comb: mains, a structural mode, a fault
    # line's neighbour), and the comb on average.
    floor_ok = (
        found[:, 0]
        & (found.sum(axis=1) >= 2)
        & (log_r.mean(axis=1) >= 0.5 * np.log(MIN_LINE_RATIO))
    )
    n_grid = max(2.0 * search_fraction * f_nom * N_SHAFT_HARMONICS / res, 1.0)
    log10_p = _line_population_log10_p(ratio, idx, r, f_nom, search_fraction, res) + np.log10(
        n_grid
    )
    ok = floor_ok & (log10_p <= np.log10(ROBUST_P))
    if not ok.any():
        return fallback
    # Ambiguity (a second comb within a decade of the best, not its neighbour
    # on the grid): the candidate nearest the nominal speed.
    best_p = float(log10_p[ok].min())
    close = ok & (log10_p <= best_p + _AMBIGUITY_DECADES)
    cand = np.flatnonzero(close)
    score = log_r.sum(axis=1)
    # Group contiguous grid points (one comb seen at neighbouring positions),
    # keep each group's best score, then the group nearest nominal.
    # Within a group, positions of equal score (the bins do not tell them
    # apart) are ambiguous too: the one nearest nominal again.
    groups = np.split(cand, np.flatnonzero(np.diff(cand) > N_SHAFT_HARMONICS) + 1)
    heads = [_nearest(g[score[g] >= score[g].max() - 1e-9], grid, f_nom) for g in groups]
    best = _nearest(np.array(heads), grid, f_nom)
    h_max = int(h[found[best]].max())
    unc = res / (np.sqrt(12.0) * h_max)
    return SpeedEstimate(float(grid[best]), float(unc), f_nom, True, int(found[best].sum()))


def low_rate(raw: RecordSpectrum, *, nominal_hz: float) -> tuple[np.ndarray, float]:
    """The record of ``raw`` low-passed and resampled to ``_BLOCK_SAMPLES_PER_TURN``
    samples per nominal turn (FFT truncation), and its sampling rate, Hz.

    The shaft comb and its floor window lie far below the cut. Blocks of one record
    (equal lengths) get the same rate: their low-rate records can be joined.
    """
    m = min(
        sfft.next_fast_len(
            int(np.ceil(raw.n_fft * _BLOCK_SAMPLES_PER_TURN * nominal_hz / raw.fs_hz))
        ),
        raw.n_fft,
    )
    n_bins = min(m // 2 + 1, raw.bins.size)
    low = sfft.irfft(raw.bins[:n_bins], n=m) * (m / raw.n_fft)
    return low[: round(raw.n_samples * m / raw.n_fft)], raw.fs_hz * m / raw.n_fft


def block_speeds(
    raw: RecordSpectrum, *, nominal_hz: float, search_fraction: float = 0.1
) -> list[float | None]:
    """Shaft speed, Hz, of each of consecutive equal blocks of the record (None: not refined).

    ``block_speeds_of`` the record's ``low_rate`` version.
    """
    low, fs_low = low_rate(raw, nominal_hz=nominal_hz)
    return block_speeds_of(
        low,
        fs_low,
        duration_s=raw.n_samples / raw.fs_hz,
        nominal_hz=nominal_hz,
        search_fraction=search_fraction,
    )


def block_speeds_of(
    low: np.ndarray,
    fs_low: float,
    *,
    duration_s: float,
    nominal_hz: float,
    search_fraction: float = 0.1,
) -> list[float | None]:
    """Shaft speeds of consecutive equal blocks of a ``low_rate`` record of ``duration_s``.

    At most ``_MAX_SPEED_BLOCKS`` blocks of at least ``_MIN_BLOCK_REVOLUTIONS`` turns,
    each block's speed refined as ``refine_from_spectrum`` does for a whole record
    (None where it is not). Empty when the record holds fewer than
    ``_MIN_SPEED_BLOCKS`` such blocks.
    """
    revs = duration_s * nominal_hz
    n_blocks = int(min(_MAX_SPEED_BLOCKS, revs // _MIN_BLOCK_REVOLUTIONS))
    if n_blocks < _MIN_SPEED_BLOCKS:
        return []
    length = low.size // n_blocks
    speeds: list[float | None] = []
    for b in range(n_blocks):
        est = refine_from_spectrum(
            record_spectrum(low[b * length : (b + 1) * length], fs_low),
            nominal_hz=nominal_hz,
            search_fraction=search_fraction,
        )
        speeds.append(est.shaft_speed_hz if est.refined else None)
    return speeds


def speed_range(speeds: Sequence[float | None]) -> tuple[float, float] | None:
    """Lowest and highest of the refined ``block_speeds``, Hz, wrong picks left out.

    ``None`` when fewer than ``_MIN_SPEED_BLOCKS`` blocks refined (too short, or no
    shaft comb to follow). An end of the range that no other refined block supports
    (none within ``_SUPPORT_SHARE`` of the range from it) is a wrong pick, not a speed
    change: it is left out, and the range taken again.
    """
    return _supported_range([s for s in speeds if s is not None])


def _supported_range(speeds: list[float]) -> tuple[float, float] | None:
    """(min, max) of ``speeds`` once ends no other value supports are dropped."""
    v = sorted(speeds)
    while len(v) >= _MIN_SPEED_BLOCKS:
        span = v[-1] - v[0]
        if span <= 0.0:
            return v[0], v[-1]
        reach = _SUPPORT_SHARE * span
        lone = [i for i, o in ((0, 1), (-1, -2)) if abs(v[i] - v[o]) > reach]
        if not lone:
            return v[0], v[-1]
        # the end farther from its neighbour first
        i = max(lone, key=lambda j: abs(v[j] - v[1 if j == 0 else -2]))
        v.pop(i)
    return None


def _line_population_log10_p(
    ratio: np.ndarray,
    idx: np.ndarray,
    r: np.ndarray,
    f_nom: float,
    search_fraction: float,
    res: float,
) -> np.ndarray:
    """log10 Fisher p-value of each candidate comb against the spectrum's own lines.

    ``u_h`` is the share of the span's bins (``(1 - s) f_nom`` to
    ``H (1 + s) f_nom``, the candidate's own bins excluded) at least as strong
    as harmonic h; ``-2 sum ln u_h ~ chi2(2H)`` when the comb's positions are
    no more special than any other bins. Shape (n_grid,), not yet corrected
    for the search.
    """
    lo = max(int(f_nom * (1 - search_fraction) / res), 1)
    hi = min(int(np.ceil(N_SHAFT_HARMONICS * f_nom * (1 + search_fraction) / res)) + 2, ratio.size)
    span = np.sort(ratio[lo:hi])
    n_span = span.size
    # Bins at least as strong as each harmonic, over the whole span.
    n_ge = n_span - np.searchsorted(span, r, side="left")
    # Minus the candidate's own bins (the two bins of each line and one either side).
    own_idx = idx[:, :, None] + np.arange(-1, 3)[None, None, :]
    own_idx = own_idx.reshape(idx.shape[0], -1)
    own_in = (own_idx >= lo) & (own_idx < hi)
    own_r = np.where(own_in, ratio[np.clip(own_idx, 0, ratio.size - 1)], -np.inf)
    n_own_ge = (own_r[:, None, :] >= r[:, :, None]).sum(axis=2)
    n_other = max(n_span - own_idx.shape[1], 1)
    u = (1.0 + np.maximum(n_ge - n_own_ge, 0)) / (1.0 + n_other)
    fisher = -2.0 * np.log(u).sum(axis=1)
    log_sf = chi2_logsf(fisher, 2 * N_SHAFT_HARMONICS)
    return log_sf / np.log(10.0)


def _nearest(cand: np.ndarray, grid: np.ndarray, f_nom: float) -> int:
    """The index among ``cand`` whose grid speed is nearest ``f_nom``."""
    return int(cand[np.argmin(np.abs(grid[cand] - f_nom))])

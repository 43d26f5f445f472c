"""Measured evidence: fault-frequency line families in an averaged envelope spectrum.

The contract between the signal analysis and the diagnosis: ``FamilyEvidence`` (one
per family, its ``HarmonicLine``s and their ``Sideband``s). Each bin of the averaged
SES divided by its local noise floor, ``R = P / floor``, follows ``chi2(dof) / dof``
under noise, and is scored ``s = -ln P(chi2(dof) > dof R)``, which is ``Exp(1)`` under
noise. A comb's statistic, the sum of its T terms' scores, then follows
``Gamma(T, 1)``: that is where ``log10_p`` comes from, the search over slip positions,
bands and families paid for by Bonferroni. Real spectra hold machine lines this law
does not know, so ``robust_log10_p`` asks the same without the strongest line.

References
----------
Randall R.B., Antoni J., "Rolling element bearing diagnostics - A tutorial", MSSP 25
(2011) 485-520.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np
import scipy.ndimage as ndi
import scipy.special as special

from model._lean import chi2_ppf
from model._validate import in_range, integer, non_negative, positive
from model.errors import ParameterError
from model.signal.envelope import AveragedSES

FAMILIES = ("outer", "inner", "ball")

# A family is "significant" below this false-alarm probability per record and
# family (after the search correction); a design choice, Neyman-Pearson style.
FALSE_ALARM_PROBABILITY = 1e-3
# Without its strongest line a family must still reach this probability.
ROBUST_P = 0.01
# Slip of the cage relative to kinematics: 1-2 % typical, up to ~5 %
# (Randall & Antoni 2011; Patil et al. 2010 measured 4.5-5.6 % at light load).
DEFAULT_SLIP_TOLERANCE = 0.02
# A bin is a line above this quantile of its noise law chi2(dof)/dof.
DETECTION_QUANTILE = 0.999
# Bins of the moving median that estimates the local noise floor (odd).
_FLOOR_BINS = 41
# Half-width, in bins, of the neighbourhood in which a line is "coincident".
_COINCIDENCE_BINS = 1.0
# A line on a shaft harmonic this many times above the other harmonics' median is
# not explained by the shaft series (10 dB).
_SHAFT_OUTLIER = 10.0
# Decoy fundamentals span this range of multiples of the fault frequency.
_DECOY_RANGE = (0.35, 2.5)
# ... in geometric steps of 1 % (about 200 positions before the avoided ones).
_DECOY_STEP = 0.01
# Largest score of one bin (p = e^-700, just above the smallest double).
_MAX_SCORE = 700.0


@dataclass(frozen=True)
class Sideband:
    """A modulation sideband at ``k f* + order * spacing_hz``.

    ``order`` m is a signed int (-M..M, not 0); ``spacing_hz`` is f_r (inner) or FTF
    (ball); ``amplitude`` the power in the averaged SES ((signal unit)^4, or
    dimensionless^2 for a whitened record); ``snr_db`` over the local noise floor.
    """

    order: int
    spacing_hz: float
    found_hz: float
    amplitude: float
    snr_db: float


@dataclass(frozen=True)
class HarmonicLine:
    """The k-th harmonic of a fault family as found in the averaged SES.

    ``expected_hz`` is ``k f_fault`` at the refined speed, ``found_hz`` the strongest
    bin within one bin of ``k f*`` of the fitted comb; ``coincident`` is True when the
    line sits on a shaft harmonic and so was not counted; ``sidebands`` is empty for
    the outer race.
    """

    harmonic: int
    expected_hz: float
    found_hz: float
    amplitude: float
    snr_db: float
    coincident: bool
    sidebands: tuple[Sideband, ...] = ()


@dataclass(frozen=True)
class FamilyEvidence:
    """Everything measured about one fault family.

    ``fault_hz`` is the kinematic fundamental (BPFO, BPFI or 2 x BSF), ``found_fault_hz``
    the fitted f* within the slip tolerance, ``modulation_hz`` 0, f_r or FTF;
    ``statistic`` the sum of the comb's term scores, ``n_hits`` its terms above the
    detection threshold; ``log10_p`` the log10 false-alarm probability after the search
    correction (0: no evidence); ``significant`` whether it is below
    ``FALSE_ALARM_PROBABILITY``, and below ``ROBUST_P`` without its strongest term;
    ``term_hz`` and ``term_scores`` every term of the fitted comb, harmonic by harmonic,
    carrier then sidebands, coincident ones scored at their noise mean 1.
    """

    family: str
    fault_hz: float
    found_fault_hz: float
    modulation_hz: float
    band_hz: tuple[float, float]
    harmonics: tuple[HarmonicLine, ...]
    statistic: float
    n_hits: int
    n_terms: int
    dof: float
    log10_p: float
    significant: bool
    term_hz: tuple[float, ...] = ()
    term_scores: tuple[float, ...] = ()

    @property
    def strongest_term(self) -> float:
        """The largest score among the comb's counted terms (0 without terms)."""
        return max(self.term_scores, default=0.0)

    def amplitudes(self) -> np.ndarray:
        """Line powers at k = 1..K, shape (K,)."""
        return np.array([h.amplitude for h in self.harmonics])

    def snr_db(self) -> np.ndarray:
        """Line SNRs at k = 1..K, dB, shape (K,)."""
        return np.array([h.snr_db for h in self.harmonics])

    def sideband_amplitudes(self) -> np.ndarray:
        """Sideband powers, shape (K, 2M), orders -M..-1, 1..M; (K, 0) if none."""
        return np.array(
            [[s.amplitude for s in h.sidebands] for h in self.harmonics], dtype=float
        ).reshape(len(self.harmonics), -1)


@dataclass(frozen=True)
class NormalisedSES:
    """An averaged SES divided by its local noise floor (mean 1 under noise).

    ``detected`` marks bins above the detection threshold; ``line_rate`` is the
    share of detected bins up to ``max_frequency_hz`` (the empirical chance
    that a comb term hits a line that is not its own).
    """

    frequency_hz: np.ndarray
    power: np.ndarray
    ratio: np.ndarray
    detected: np.ndarray
    line_rate: float
    dof: float
    band_hz: tuple[float, float]
    score: np.ndarray
    # bins a shaft harmonic and its flanks occupy (``without_shaft_lines``)
    shaft_bins: np.ndarray | None = None

    @property
    def resolution_hz(self) -> float:
        return float(self.frequency_hz[1] - self.frequency_hz[0])


@functools.lru_cache(maxsize=256)
def detection_ratio(dof: float) -> float:
    """Normalised power above which a bin counts as a line (``DETECTION_QUANTILE``)."""
    return float(chi2_ppf(DETECTION_QUANTILE, dof) / dof)


@functools.lru_cache(maxsize=256)
def _median_to_mean(dof: float) -> float:
    """Median of ``chi2(dof) / dof``: turns a median floor into a mean floor."""
    return float(chi2_ppf(0.5, dof) / dof)


def normalise_ses(ses: AveragedSES, *, max_frequency_hz: float) -> NormalisedSES:
    """Divide ``ses`` by a moving-median estimate of its noise floor.

    Parameters
    ----------
    ses : AveragedSES
        Averaged squared envelope spectrum.
    max_frequency_hz : float
        Highest frequency needed, Hz (> 0); the spectrum is cut above it plus
        half the floor window.

    Returns
    -------
    NormalisedSES
        ``ratio`` follows ``chi2(dof)/dof`` where only noise is present.
    """
    f_max = positive("max_frequency_hz", max_frequency_hz)
    df = ses.resolution_hz
    n = min(ses.power.size, int(f_max / df) + _FLOOR_BINS + 2)
    power = ses.power[:n]
    med = ndi.median_filter(power, size=_FLOOR_BINS, mode="nearest")
    # Median of chi2(dof)/dof, so that floor estimates the mean.
    med_to_mean = _median_to_mean(ses.dof)
    floor = np.maximum(med / med_to_mean, np.finfo(float).tiny)
    ratio = power / floor
    # The DC region holds the envelope's mean leakage, not evidence.
    ratio[:2] = 1.0
    detected = ratio > detection_ratio(ses.dof)
    n_rate = max(min(int(f_max / df) + 1, n), 3)
    rate = max(float(detected[2:n_rate].mean()), 1.0 - DETECTION_QUANTILE)
    score = np.minimum(-_chi2_logsf(ratio * ses.dof, ses.dof), _MAX_SCORE)
    score[:2] = 1.0
    return NormalisedSES(
        frequency_hz=ses.frequency_hz[:n],
        power=power,
        ratio=ratio,
        detected=detected,
        line_rate=rate,
        dof=ses.dof,
        band_hz=ses.band_hz,
        score=score,
    )


def _chi2_logsf(x: np.ndarray, dof: float) -> np.ndarray:
    """``ln P(X > x)`` for ``X ~ chi2(dof)``, elementwise, finite far in the tail.

    ``Q(dof/2, x/2)`` (the regularised upper incomplete gamma function); where it
    underflows, the leading term of its asymptotic expansion (as ``gamma_logsf``).
    A direct ufunc: ``scipy.stats.chi2.logsf`` costs several times more per call.
    """
    a = 0.5 * dof
    z = 0.5 * np.asarray(x, dtype=float)
    q = special.gammaincc(a, z)
    tiny = q <= 1e-300
    out = np.log(np.where(tiny, 1.0, q))
    if tiny.any():
        zt = z[tiny]
        out[tiny] = (a - 1.0) * np.log(zt) - zt - special.gammaln(a)
    return out


def without_shaft_lines(nses: NormalisedSES, shaft_speed_hz: float) -> NormalisedSES:
    """``nses`` with the bins that shaft harmonics occupy scored at their noise mean.

    A shaft line is no evidence of a fault, nor is its flank: a line that wanders
    with the speed or leaks through the averaging window spreads over several
    bins, and a fault order within a few bins of a shaft order (2 x BSF = 3.98 x
    on a 6203) would otherwise be "found" on that flank. Each harmonic
    ``m f_r`` claims its flanks: the bins around it that stand above the
    detection threshold and fall monotonically away from it (at least +/-
    ``_COINCIDENCE_BINS``, at most a quarter of an order; a rise is another
    line). Their scores become 1; their ``ratio`` is kept for display.
    """
    df = nses.resolution_hz
    n = nses.score.size
    f_end = float(nses.frequency_hz[-1])
    if shaft_speed_hz <= 2 * df:
        return nses
    max_w = max(int(0.25 * shaft_speed_hz / df), 1)
    r = nses.ratio
    line = r > detection_ratio(nses.dof)
    score = nses.score.copy()
    shaft = np.zeros(n, dtype=bool)
    guard = int(np.ceil(_COINCIDENCE_BINS))
    for c in np.rint(np.arange(shaft_speed_hz, f_end, shaft_speed_hz) / df).astype(int):
        lo = max(c - guard, 0)
        hi = min(c + guard, n - 1)
        # the flank falls monotonically from the line; a rise is another line
        while lo > 0 and c - lo < max_w and line[lo - 1] and r[lo - 1] < r[lo]:
            lo -= 1
        while hi < n - 1 and hi - c < max_w and line[hi + 1] and r[hi + 1] < r[hi]:
            hi += 1
        score[lo : hi + 1] = 1.0
        shaft[lo : hi + 1] = True
    return replace(nses, score=score, shaft_bins=shaft)


def search_family(
    nses: NormalisedSES,
    *,
    family: str,
    fault_hz: float,
    shaft_speed_hz: float,
    modulation_hz: float = 0.0,
    n_harmonics: int = 3,
    n_sidebands: int = 0,
    slip_tolerance: float = DEFAULT_SLIP_TOLERANCE,
    n_searches: int = 1,
) -> FamilyEvidence:
    """Fit a harmonic comb (with sidebands) to a normalised SES and score it.

    Parameters
    ----------
    nses : NormalisedSES
        Normalised averaged SES (``normalise_ses``).
    family : {"outer", "inner", "ball"}
        Fault family the comb stands for.
    fault_hz : float
        Kinematic fault frequency at the refined speed, Hz (> 0).
    shaft_speed_hz : float
        Shaft speed f_r, Hz (> 0); lines within one bin of m * f_r are not
        counted (a shaft line alone must not make a call).
    modulation_hz : float
        Sideband spacing, Hz (f_r inner, FTF ball); >= 0.
    n_harmonics : int
        Harmonics k = 1..K in the comb (K >= 1); those beyond the spectrum
        are dropped.
    n_sidebands : int
        Sidebands per side, M >= 0 (ignored when ``modulation_hz`` is 0).
    slip_tolerance : float
        Relative search range of the fundamental, in (0, 0.2].
    n_searches : int
        Number of other searches (bands) to correct the false-alarm
        probability for, >= 1.

    Returns
    -------
    FamilyEvidence
        The best comb f* in ``fault_hz * (1 +/- slip_tolerance)``.

    Notes
    -----
    ``S(f*) = sum_k [s(k f*) + sum_{0<|m|<=M} s(k f* + m f_m)]`` with ``s`` the bin
    scores; terms within one bin of a shaft harmonic count as their noise mean, 1.
    Under noise ``S ~ Gamma(T, 1)`` (T terms) and ``p = n_grid * n_searches * P(S > S(f*))``
    with ``n_grid`` the number of distinct comb positions (Bonferroni).
    """
    if family not in FAMILIES:
        raise ParameterError(f"family must be one of {FAMILIES}, got {family!r}")
    f0 = positive("fault_hz", fault_hz)
    fr = positive("shaft_speed_hz", shaft_speed_hz)
    comb = _comb(
        nses,
        family,
        f0,
        fr,
        non_negative("modulation_hz", modulation_hz),
        integer("n_harmonics", n_harmonics, minimum=1),
        integer("n_sidebands", n_sidebands, minimum=0),
        in_range("slip_tolerance", slip_tolerance, 0.0, 0.2, low_open=True, high_open=False),
        integer("n_searches", n_searches, minimum=1),
    )
    return comb_evidence(comb)


@dataclass(frozen=True)
class CombFit:
    """The best comb position of one family in one spectrum (before line details)."""

    nses: NormalisedSES
    family: str
    fault_hz: float
    modulation_hz: float
    f_star: float
    ks: np.ndarray
    orders: np.ndarray
    coincident: np.ndarray
    statistic: float
    n_hits: int
    n_terms: int
    log10_p: float
    term_scores: np.ndarray  # score of every term at f_star, coincident ones at 1


def _comb(
    nses: NormalisedSES,
    family: str,
    f0: float,
    fr: float,
    modulation_hz: float,
    n_harmonics: int,
    n_sidebands: int,
    slip_tolerance: float,
    n_searches: int,
) -> CombFit:
    """Best comb position: vectorised over the slip grid and the terms."""
    df = nses.resolution_hz
    ks, orders, grid, idx, coincident, n_grid = _comb_layout(
        df,
        nses.ratio.size,
        float(nses.frequency_hz[-1]),
        f0,
        fr,
        modulation_hz,
        n_harmonics,
        n_sidebands,
        slip_tolerance,
    )
    if ks.size == 0:
        empty = np.zeros(0, dtype=bool)
        return CombFit(
            nses,
            family,
            f0,
            modulation_hz,
            f0,
            np.arange(1, 1),
            orders,
            empty,
            0.0,
            0,
            0,
            0.0,
            np.zeros(0),
        )
    score = np.where(coincident, 1.0, nses.score[idx])
    stat = score.sum(axis=1)
    best = int(np.argmax(stat))
    n_terms = int(idx.shape[1])
    n_hits = int((nses.detected[idx[best]] & ~coincident[best]).sum())
    log_sf = gamma_logsf(float(stat[best]), float(n_terms), 1.0)
    log10_p = min(0.0, (log_sf + np.log(n_grid * n_searches)) / np.log(10.0))
    return CombFit(
        nses,
        family,
        f0,
        modulation_hz,
        float(grid[best]),
        ks,
        orders,
        coincident[best],
        float(stat[best]),
        n_hits,
        n_terms,
        float(log10_p),
        score[best],
    )


@functools.lru_cache(maxsize=128)
def _comb_layout(
    df: float,
    n_bins: int,
    f_last: float,
    f0: float,
    fr: float,
    modulation_hz: float,
    n_harmonics: int,
    n_sidebands: int,
    slip_tolerance: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Where a comb's terms fall on a spectrum's bins, for every slip position.

    ``(ks, orders, grid, idx, coincident, n_grid)``: depends on the spectrum
    only through its axis, so the bands of one level share it (cached).
    """
    m_sb = n_sidebands if modulation_hz > 0 else 0
    orders = _orders(m_sb)
    k_max = _harmonics_reached(f_last, df, f0, modulation_hz, m_sb, n_harmonics, slip_tolerance)
    if k_max < 1:
        none = np.zeros((0, 0), dtype=int)
        return np.arange(1, 1), orders, np.zeros(0), none, none.astype(bool), 0
    ks = np.arange(1, k_max + 1)
    grid = _slip_grid(f0, df, k_max, slip_tolerance)
    idx, coincident = _term_bins(_term_hz(grid[:, None], ks, orders, modulation_hz), df, n_bins, fr)
    n_grid = _n_grid(f0, df, k_max, slip_tolerance)
    for a in (ks, orders, grid, idx, coincident):
        a.setflags(write=False)
    return ks, orders, grid, idx, coincident, n_grid


def _orders(m_sb: int) -> np.ndarray:
    """Sideband orders of a comb's terms: the carrier, then -m_sb..m_sb without 0."""
    return np.array([0] + [m for m in range(-m_sb, m_sb + 1) if m != 0])


def _harmonics_reached(
    f_last: float,
    df: float,
    f0: float,
    modulation_hz: float,
    m_sb: int,
    n_harmonics: int,
    slip_tolerance: float,
) -> int:
    """How many of a comb's ``n_harmonics`` (with their sidebands) the spectrum holds
    below its last floor window, at the top of the slip range."""
    f_top = f_last - (_FLOOR_BINS // 2) * df
    return int(
        min(n_harmonics, np.floor((f_top - m_sb * modulation_hz) / (f0 * (1 + slip_tolerance))))
    )


def _slip_grid(f0: float, df: float, k_max: int, slip_tolerance: float) -> np.ndarray:
    """Fundamentals searched: ``f0 (1 +/- slip)`` in steps that move the top harmonic by
    half a bin."""
    step = df / (2.0 * k_max)
    return np.arange(f0 * (1 - slip_tolerance), f0 * (1 + slip_tolerance) + step, step)


def _n_grid(f0: float, df: float, k_max: int, slip_tolerance: float) -> int:
    """Independent positions of a slip grid (the search's multiplicity)."""
    return max(round(2 * slip_tolerance * f0 * k_max / df), 1)


def _term_bins(
    freqs: np.ndarray, df: float, n_bins: int, fr: float
) -> tuple[np.ndarray, np.ndarray]:
    """The bin of each term and whether it is coincident with a shaft harmonic (counted
    at its noise mean: a shaft line is no evidence of a fault)."""
    idx = np.clip(np.rint(freqs / df).astype(int), 0, n_bins - 1)
    shaft_dist = np.abs(freqs - np.rint(freqs / fr) * fr)
    return idx, shaft_dist <= _COINCIDENCE_BINS * df


def _term_hz(
    f_star: float | np.ndarray, ks: np.ndarray, orders: np.ndarray, modulation_hz: float
) -> np.ndarray:
    """Frequency of every (harmonic, order) term, harmonic by harmonic: ``k f* + m f_mod``.

    ``f_star`` may be a column of slip positions (one row of terms each).
    """
    return f_star * np.repeat(ks, orders.size) + np.tile(orders, ks.size) * modulation_hz


def decoy_rank(
    fit: CombFit,
    *,
    shaft_speed_hz: float,
    slip_tolerance: float,
    avoid_hz: tuple[float, ...],
) -> tuple[float, int]:
    """How the fitted comb ranks among decoy combs of the same shape in the same spectrum.

    A decoy is the comb with its fundamental moved to an order that is neither
    a fault order nor a harmonic or half of one (``avoid_hz`` times 1/2, 1, 2,
    3), from 0.35 to 2.5 times the fault frequency in steps of 1 %, each
    searched over its own slip window and scored by the same law, without its
    strongest term as the family is (``robust_log10_p``). Under the
    null (no fault) the fault comb is one more comb among them, so the share of
    decoys at least as significant is a p-value that calibrates itself on each
    spectrum: on a spectrum full of machine lines many decoys score high too.
    Returns ``((1 + n_at_least) / (1 + n_decoys), n_decoys)``.
    """
    nses = fit.nses
    if fit.n_terms == 0:
        return 1.0, 0
    df = nses.resolution_hz
    n_sb = int(np.max(np.abs(fit.orders))) if fit.orders.size else 0
    step = 1.0 + _DECOY_STEP
    factors = step ** np.arange(
        np.floor(np.log(_DECOY_RANGE[0]) / np.log(step)),
        np.ceil(np.log(_DECOY_RANGE[1]) / np.log(step)) + 1,
    )
    avoid = np.array([r * f for f in avoid_hz for r in (1 / 2, 1.0, 2.0, 3.0)])

    f_d = fit.fault_hz * factors
    if avoid.size:
        near = np.min(np.abs(avoid[:, None] - f_d[None, :]), axis=0)
        f_d = f_d[near >= slip_tolerance * f_d + 2.0 * df]
    own, *scored = _best_comb_log_p(
        nses,
        [fit.fault_hz, *f_d.tolist()],
        shaft_speed_hz=shaft_speed_hz,
        modulation_hz=fit.modulation_hz,
        n_harmonics=int(fit.ks.size),
        n_sidebands=n_sb,
        slip_tolerance=slip_tolerance,
    )
    if own is None:
        return 1.0, 0  # the band does not reach this comb's harmonics
    decoys = [d for d in scored if d is not None]
    n_decoys = len(decoys)
    at_least = sum(decoy <= own for decoy in decoys)
    return (1.0 + at_least) / (1.0 + n_decoys), n_decoys


def _best_comb_log_p(
    nses: NormalisedSES,
    fundamentals: list[float],
    *,
    shaft_speed_hz: float,
    modulation_hz: float,
    n_harmonics: int,
    n_sidebands: int,
    slip_tolerance: float,
) -> list[float | None]:
    """ln p of the best comb at each fundamental over its own slip grid, judged as the
    family is: without its strongest term (one line is no comb). None where the band
    holds fewer than ``min(n_harmonics, 2)`` of its harmonics.

    The layout is ``_comb_layout``'s, but the slip grids of all fundamentals that reach
    the same number of harmonics are stacked into one array, so that a few array
    operations score them all (``decoy_rank`` scores some 200).
    """
    df = nses.resolution_hz
    f_last = float(nses.frequency_hz[-1])
    m_sb = n_sidebands if modulation_hz > 0 else 0
    orders = _orders(m_sb)
    groups: dict[int, list[tuple[int, float]]] = {}
    for j, f0 in enumerate(fundamentals):
        k_max = _harmonics_reached(f_last, df, f0, modulation_hz, m_sb, n_harmonics, slip_tolerance)
        if k_max >= min(n_harmonics, 2):
            groups.setdefault(k_max, []).append((j, f0))
    out: list[float | None] = [None] * len(fundamentals)
    for k_max, members in groups.items():
        grids = [_slip_grid(f0, df, k_max, slip_tolerance) for _, f0 in members]
        freqs = _term_hz(
            np.concatenate(grids)[:, None], np.arange(1, k_max + 1), orders, modulation_hz
        )
        idx, coincident = _term_bins(freqs, df, nses.ratio.size, shaft_speed_hz)
        terms = np.where(coincident, 1.0, nses.score[idx])
        row_stat = terms.sum(axis=1) - terms.max(axis=1)
        best = np.maximum.reduceat(row_stat, np.cumsum([0] + [g.size for g in grids[:-1]]))
        for (j, f0), stat in zip(members, best, strict=True):
            out[j] = gamma_logsf(float(stat) + 1.0, float(idx.shape[1]), 1.0) + float(
                np.log(_n_grid(f0, df, k_max, slip_tolerance))
            )
    return out


def line_on_shaft_harmonic(
    nses: NormalisedSES, *, fault_hz: float, shaft_speed_hz: float, slip_tolerance: float
) -> float | None:
    """Where a fault's search window holds a line the record cannot tell from a shaft line.

    The window ``fault_hz (1 +/- slip_tolerance)``: its strongest bin stands out
    (above the detection threshold), is one a shaft harmonic occupies, and stands
    ``_SHAFT_OUTLIER`` times above the median of the other shaft harmonics' lines.
    A shaft series explains a line as strong as its other members; a line far
    above them, on a harmonic's bins, may be the fault's or the shaft's. Returns
    that bin, Hz, or None.
    """
    if nses.shaft_bins is None:
        return None
    df = nses.resolution_hz
    n = nses.ratio.size
    lo = max(int(np.floor(fault_hz * (1 - slip_tolerance) / df)), 2)
    hi = min(int(np.ceil(fault_hz * (1 + slip_tolerance) / df)) + 1, n)
    if hi <= lo:
        return None
    j = lo + int(np.argmax(nses.ratio[lo:hi]))
    if not (nses.shaft_bins[j] and nses.detected[j]):
        return None
    m_here = round(float(nses.frequency_hz[j]) / shaft_speed_hz)
    others = [
        float(np.max(nses.ratio[max(c - 1, 0) : c + 2]))
        for m in range(1, int(nses.frequency_hz[-1] / shaft_speed_hz) + 1)
        if m != m_here and (c := round(m * shaft_speed_hz / df)) < n - 1
    ]
    typical = max(float(np.median(others)) if others else 1.0, 1.0)
    if nses.ratio[j] < _SHAFT_OUTLIER * typical:
        return None
    return float(nses.frequency_hz[j])


def comb_evidence(comb: CombFit) -> FamilyEvidence:
    """The ``FamilyEvidence`` of a fitted comb (line details, robustness)."""
    nses = comb.nses
    if comb.n_terms == 0:
        return _empty(comb.family, comb.fault_hz, comb.modulation_hz, nses)
    lines = _lines(
        nses,
        comb.f_star,
        comb.fault_hz,
        comb.ks,
        comb.modulation_hz,
        comb.coincident,
        comb.orders,
    )
    ev = FamilyEvidence(
        family=comb.family,
        fault_hz=comb.fault_hz,
        found_fault_hz=comb.f_star,
        modulation_hz=comb.modulation_hz,
        band_hz=nses.band_hz,
        harmonics=lines,
        statistic=comb.statistic,
        n_hits=comb.n_hits,
        n_terms=comb.n_terms,
        dof=nses.dof,
        log10_p=comb.log10_p,
        significant=False,
        term_hz=tuple(_term_hz(comb.f_star, comb.ks, comb.orders, comb.modulation_hz).tolist()),
        term_scores=tuple(comb.term_scores.tolist()),
    )
    robust = comb.log10_p <= np.log10(FALSE_ALARM_PROBABILITY) and robust_log10_p(ev) <= np.log10(
        ROBUST_P
    )
    return replace(ev, significant=bool(robust))


def gamma_logsf(x: float, shape: float, scale: float) -> float:
    """``ln P(X > x)`` for ``X ~ Gamma(shape, scale)``, finite far in the tail.

    Where the regularised incomplete gamma function underflows (strong lines),
    the leading term of its asymptotic expansion,
    ``(a - 1) ln z - z - ln Gamma(a)`` with ``z = x / scale``, takes over.
    """
    q = float(special.gammaincc(shape, x / scale))
    if q > 1e-300:
        return float(np.log(q))
    z = x / scale
    return float((shape - 1.0) * np.log(z) - z - special.gammaln(shape))


def robust_log10_p(ev: FamilyEvidence) -> float:
    """``log10_p`` of ``ev`` recomputed without its strongest counted line.

    Evidence that vanishes when one line is removed rests on that line alone
    (a machine line that happens to sit in the search window), so the
    diagnosis ranks families by this value. The line removed is the comb's own
    strongest term (``strongest_term``), replaced by its noise mean, not the
    strongest reported peak: those are searched +/- 1 bin around the terms and
    can be far stronger than any term (a shaft harmonic's flank).
    """
    if ev.n_terms < 2 or ev.log10_p >= 0.0:
        return 0.0
    return log10_p_at(ev, ev.statistic - ev.strongest_term + 1.0)


def carrier_log10_p(ev: FamilyEvidence) -> float:
    """``log10_p`` of the comb's carriers ``k f*`` alone (its sidebands left out).

    A race or ball defect that passes through the load zone is modulated, but
    the mean of the load-zone modulation is positive (Hertzian load
    distribution, Harris & Kotzalas 2007, ch. 7), so the carrier of every
    harmonic carries at least as much as each sideband. Sidebands without
    carriers are a machine's lines at +/- the modulation, not that signature.
    Same search correction as ``ev.log10_p``; equal to it for an outer comb.
    """
    terms = _terms_by_harmonic(ev)
    return 0.0 if terms is None else _terms_log10_p(ev, terms[:, 0])


def sideband_log10_p(ev: FamilyEvidence) -> float:
    """``log10_p`` of the comb's sidebands ``k f* +/- m f_mod`` alone (carriers left out).

    The modulation is what a modulated family has of its own (inner race: f_r, the
    defect through the load zone; ball: FTF, the ball's turn through it): its carriers
    ``k f*`` are what a steady impact train at that rate gives too. Same search
    correction as ``ev.log10_p``; 0 for a comb without sidebands (the outer race).
    """
    terms = _terms_by_harmonic(ev)
    if terms is None or terms.shape[1] < 2:
        return 0.0
    return _terms_log10_p(ev, terms[:, 1:])


def _terms_by_harmonic(ev: FamilyEvidence) -> np.ndarray | None:
    """The comb's term scores, one row per harmonic (carrier first), or None without
    evidence."""
    k = len(ev.harmonics)
    if k == 0 or ev.n_terms == 0 or ev.log10_p >= 0.0:
        return None
    return np.asarray(ev.term_scores).reshape(k, ev.n_terms // k)


def _terms_log10_p(ev: FamilyEvidence, scores: np.ndarray) -> float:
    """``log10_p`` of some of the comb's terms alone: their own noise law
    (``Gamma(size, 1)``), the search correction of ``ev.log10_p``."""
    scores = np.ravel(scores)
    correction = ev.log10_p * np.log(10.0) - gamma_logsf(ev.statistic, float(ev.n_terms), 1.0)
    log_sf = gamma_logsf(float(scores.sum()), float(scores.size), 1.0)
    return float(min(0.0, (log_sf + correction) / np.log(10.0)))


def log10_p_at(ev: FamilyEvidence, statistic: float) -> float:
    """``log10_p`` that ``ev`` would have with comb statistic ``statistic``.

    The same noise law (``Gamma(n_terms, 1)``) and the same search
    correction as ``ev.log10_p``: for the statistic with some terms counted at
    their noise mean instead (robustness, lines another comb explains).
    """
    shape = float(ev.n_terms)
    scale = 1.0
    correction = ev.log10_p * np.log(10.0) - gamma_logsf(ev.statistic, shape, scale)
    return float(min(0.0, (gamma_logsf(statistic, shape, scale) + correction) / np.log(10.0)))


def _lines(
    nses: NormalisedSES,
    f_star: float,
    f0: float,
    ks: np.ndarray,
    mod_hz: float,
    coincident_row: np.ndarray,
    orders: np.ndarray,
) -> tuple[HarmonicLine, ...]:
    n_o = orders.size
    # Every (harmonic, order) term at once: shape (K, n_o), order 0 first.
    f_terms = ks[:, None] * f_star + orders[None, :] * mod_hz
    found, amp, snr = _peaks(nses, f_terms)
    lines = []
    sb_cols = sorted(range(1, n_o), key=lambda j: orders[j])
    for i, k in enumerate(ks):
        sbs = tuple(
            Sideband(int(orders[j]), mod_hz, float(found[i, j]), float(amp[i, j]), float(snr[i, j]))
            for j in sb_cols
        )
        lines.append(
            HarmonicLine(
                harmonic=int(k),
                expected_hz=float(k * f0),
                found_hz=float(found[i, 0]),
                amplitude=float(amp[i, 0]),
                snr_db=float(snr[i, 0]),
                coincident=bool(coincident_row[i * n_o]),
                sidebands=sbs,
            )
        )
    return tuple(lines)


def _peaks(nses: NormalisedSES, f_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Largest bin within one bin of each ``f_hz``: (found_hz, power, snr_db), same shape."""
    df = nses.resolution_hz
    last = nses.ratio.size - 1
    i = np.clip(np.rint(f_hz / df).astype(int), 1, last - 1)
    cand = i[..., None] + np.array([-1, 0, 1])
    j = np.take_along_axis(cand, np.argmax(nses.ratio[cand], axis=-1)[..., None], -1)[..., 0]
    snr = 10.0 * np.log10(np.maximum(nses.ratio[j], 1e-12))
    return nses.frequency_hz[j], nses.power[j], snr


def _empty(family: str, f0: float, mod: float, nses: NormalisedSES) -> FamilyEvidence:
    return FamilyEvidence(
        family=family,
        fault_hz=f0,
        found_fault_hz=f0,
        modulation_hz=float(mod),
        band_hz=nses.band_hz,
        harmonics=(),
        statistic=0.0,
        n_hits=0,
        n_terms=0,
        dof=nses.dof,
        log10_p=0.0,
        significant=False,
    )

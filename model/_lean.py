"""The few ``scipy.stats``, ``scipy.signal`` and ``scipy.optimize`` functions the
diagnosis and the simulator call, without them.

Importing ``scipy.signal`` or ``scipy.stats`` loads about 45 MiB of modules (stats,
optimize, linalg, interpolate, sparse) into the server and every diagnosis worker, for
a window, a peak picker and four distribution functions; ``scipy.optimize`` alone takes
a tenth of a second to import in every process that builds a signature library, for
one scalar root finder. These evaluate the same expressions as scipy
(``scipy.stats.chi2`` and ``norm`` at loc 0, scale 1; ``scipy.signal.windows.hann``,
``hilbert`` and ``find_peaks`` with ``distance``; ``scipy.optimize.brentq``) on
``scipy.special``, ``scipy.fft`` and numpy, so the results are the same to the bit
(``tests/model/test_lean.py`` compares them). The calibration fit, which runs in a
process of its own, imports scipy's modules there.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import scipy.fft as sfft
import scipy.special as special

# scipy.optimize.brentq's defaults.
BRENTQ_MAXITER = 100
_BRENTQ_MIN_RTOL = 4.0 * float(np.finfo(float).eps)

# Rounds of the vectorised peak selection before the rest is decided one by one.
_VECTOR_ROUNDS = 8


def chi2_ppf(q: float, dof: float) -> float:
    """Quantile ``q`` of the chi-square distribution with ``dof`` degrees of freedom."""
    return float(2 * special.gammaincinv(dof / 2, q))


def chi2_logsf(x: npt.ArrayLike, dof: float) -> np.ndarray:
    """Natural log of the chi-square survival function: from the upper tail above the
    median, from the lower one below it (the accurate side of each)."""
    x = np.asarray(x, dtype=np.float64)
    median = chi2_ppf(0.5, dof)
    with np.errstate(divide="ignore"):
        return np.where(
            x > median, np.log(special.chdtrc(dof, x)), np.log1p(-special.chdtr(dof, x))
        )


def norm_sf(z: float) -> float:
    """Upper tail of the standard normal distribution."""
    return float(special.ndtr(-z))


def norm_isf(p: float) -> float:
    """The standard normal quantile whose upper tail is ``p``."""
    return float(-special.ndtri(p))


def hann_periodic(n: int) -> np.ndarray:
    """The periodic (DFT-even) Hann window of length ``n``: ``hann(n, sym=False)``."""
    if n <= 1:
        return np.ones(n)
    fac = np.linspace(-np.pi, np.pi, n + 1)
    w = np.zeros(n + 1)
    w += 0.5 * np.cos(0 * fac)
    w += 0.5 * np.cos(fac)
    return w[:-1]


def analytic_signal(x: np.ndarray) -> np.ndarray:
    """The analytic signal of a real 1-D ``x`` (``scipy.signal.hilbert``): its FFT with
    the negative frequencies zeroed and the positive ones doubled, transformed back."""
    n = x.shape[-1]
    if n <= 0:
        raise ValueError("x must not be empty")
    spectrum = sfft.fft(x, n)
    if n % 2 == 0:
        spectrum[1 : n // 2] *= 2.0
        spectrum[n // 2 + 1 : n] = 0.0
    else:
        spectrum[1 : (n + 1) // 2] *= 2.0
        spectrum[(n + 1) // 2 : n] = 0.0
    return np.asarray(sfft.ifft(spectrum))


def local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of the local maxima of ``x``; a flat top counts once, at its middle.

    A sample (or a run of equal samples) is a maximum when both neighbours are lower;
    the first and last samples never are.
    """
    x = np.asarray(x)
    if x.size < 3:
        return np.empty(0, dtype=np.intp)
    rise = x[1:] > x[:-1]
    if np.all(x[1:] != x[:-1]):  # no flat run: the common case, without the run table
        return np.flatnonzero(rise[:-1] & ~rise[1:]) + 1
    starts = np.flatnonzero(np.r_[True, x[1:] != x[:-1]])
    ends = np.r_[starts[1:] - 1, x.size - 1]
    v = x[starts]
    top = np.r_[False, (v[1:-1] > v[:-2]) & (v[1:-1] > v[2:]), False]
    return np.asarray((starts[top] + ends[top]) // 2, dtype=np.intp)


def _window_max(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``max(values[lo[i]:hi[i]])`` for every ``i`` (non-empty windows), by a sparse table."""
    width = hi - lo
    levels = max(int(np.max(width)).bit_length(), 1)
    table = np.full((levels, values.size), np.iinfo(values.dtype).min, dtype=values.dtype)
    table[0] = values
    for k in range(1, levels):
        step = 1 << (k - 1)
        np.maximum(table[k - 1, :-step], table[k - 1, step:], out=table[k, :-step])
    level = np.floor(np.log2(width)).astype(np.intp)
    return np.maximum(table[level, lo], table[level, hi - (1 << level)])


def find_peaks(x: np.ndarray, *, distance: float) -> np.ndarray:
    """The local maxima of ``x`` at least ``distance`` samples apart, higher ones first.

    The greedy rule of ``scipy.signal.find_peaks``: peaks are taken from the highest
    down (ties in ``np.argsort`` order), each removing the lower peaks closer than
    ``distance``. A peak that is the highest of the undecided ones within its reach is
    kept by that rule, and removes its neighbours: a few vectorised rounds of that
    decide almost every peak; the rest, typically none, are decided one by one.
    """
    if distance < 1:
        raise ValueError(f"distance must be >= 1, got {distance}")
    x = np.asarray(x)
    peaks = local_maxima(x)
    if peaks.size < 2:
        return peaks
    reach = math.ceil(distance)
    rank = np.empty(peaks.size, dtype=np.intp)
    rank[np.argsort(x[peaks].astype(np.float64))] = np.arange(peaks.size)
    keep = np.zeros(peaks.size, dtype=bool)
    open_ = np.ones(peaks.size, dtype=bool)
    for _ in range(_VECTOR_ROUNDS):
        idx = np.flatnonzero(open_)
        if idx.size == 0:
            return peaks[keep]
        at = peaks[idx]
        lo = np.searchsorted(at, at - reach, side="right")
        hi = np.searchsorted(at, at + reach, side="left")
        won = _window_max(rank[idx], lo, hi) == rank[idx]
        keep[idx[won]] = True
        # every open peak within reach of a kept one is lower: it goes
        cover = np.bincount(lo[won], minlength=idx.size + 1) - np.bincount(
            hi[won], minlength=idx.size + 1
        )
        open_[idx[np.cumsum(cover[:-1]) > 0]] = False
    rest = np.flatnonzero(open_)
    if rest.size:
        # long chains of rising peaks within reach: the greedy rule itself, highest first
        lo = np.searchsorted(peaks, peaks[rest] - reach, side="right").tolist()
        hi = np.searchsorted(peaks, peaks[rest] + reach, side="left").tolist()
        for i in np.argsort(-rank[rest], kind="stable").tolist():
            j = int(rest[i])
            if open_[j]:
                keep[j] = True
                open_[lo[i] : hi[i]] = False
    return peaks[keep]


def brentq(
    f: Callable[[float], float],
    a: float,
    b: float,
    *,
    xtol: float = 2e-12,
    rtol: float = _BRENTQ_MIN_RTOL,
    maxiter: int = BRENTQ_MAXITER,
) -> float:
    """A root of ``f`` in the bracket [a, b] by Brent's method (Brent 1973, ch. 4).

    The iteration of ``scipy.optimize.brentq`` (inverse quadratic or secant
    interpolation, bisection when a step would not shrink the bracket enough),
    the same operations in the same order, so the same root to the bit.

    Raises
    ------
    ValueError
        If ``f(a)`` and ``f(b)`` have the same sign, a tolerance is too small, or no
        convergence in ``maxiter`` iterations.
    """
    if xtol <= 0.0:
        raise ValueError(f"xtol too small ({xtol:g} <= 0)")
    if rtol < _BRENTQ_MIN_RTOL:
        raise ValueError(f"rtol too small ({rtol:g} < {_BRENTQ_MIN_RTOL:g})")
    x_pre, x_cur = float(a), float(b)
    f_pre, f_cur = _value(f, x_pre), _value(f, x_cur)
    if f_pre == 0.0:
        return x_pre
    if f_cur == 0.0:
        return x_cur
    if math.copysign(1.0, f_pre) == math.copysign(1.0, f_cur):
        raise ValueError("f(a) and f(b) must have different signs")
    x_blk = f_blk = s_pre = s_cur = 0.0
    for _ in range(maxiter):
        if (
            f_pre != 0.0
            and f_cur != 0.0
            and (math.copysign(1.0, f_pre) != math.copysign(1.0, f_cur))
        ):
            x_blk, f_blk = x_pre, f_pre
            s_pre = s_cur = x_cur - x_pre
        if abs(f_blk) < abs(f_cur):
            x_pre, x_cur, x_blk = x_cur, x_blk, x_cur
            f_pre, f_cur, f_blk = f_cur, f_blk, f_cur
        delta = (xtol + rtol * abs(x_cur)) / 2.0
        s_bis = (x_blk - x_cur) / 2.0
        if f_cur == 0.0 or abs(s_bis) < delta:
            return x_cur
        if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
            if x_pre == x_blk:  # interpolate
                s_try = -f_cur * (x_cur - x_pre) / (f_cur - f_pre)
            else:  # extrapolate
                d_pre = (f_pre - f_cur) / (x_pre - x_cur)
                d_blk = (f_blk - f_cur) / (x_blk - x_cur)
                s_try = -f_cur * (f_blk * d_blk - f_pre * d_pre) / (d_blk * d_pre * (f_blk - f_pre))
            if 2.0 * abs(s_try) < min(abs(s_pre), 3.0 * abs(s_bis) - delta):
                s_pre, s_cur = s_cur, s_try  # a good short step
            else:
                s_pre = s_cur = s_bis
        else:
            s_pre = s_cur = s_bis
        x_pre, f_pre = x_cur, f_cur
        x_cur += s_cur if abs(s_cur) > delta else (delta if s_bis > 0.0 else -delta)
        f_cur = _value(f, x_cur)
    raise ValueError(f"brentq: no convergence in {maxiter} iterations")


def _value(f: Callable[[float], float], x: float) -> float:
    value = float(f(x))
    if math.isnan(value):
        raise ValueError(f"the function value at x = {x!r} is NaN: the solver cannot go on")
    return value

"""``model._lean`` against the scipy functions it stands in for, to the bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as ssig
import scipy.stats as sstats

from model import _lean


@pytest.mark.parametrize("n", [*range(0, 12), 255, 1000, 12_000, 480_000])
def test_hann_is_scipys_periodic_hann(n: int) -> None:
    assert np.array_equal(_lean.hann_periodic(n), ssig.windows.hann(n, sym=False))


@pytest.mark.parametrize("dof", [1.0, 2.0, 2.5, 8.0, 64.0, 1000.0])
def test_chi2_and_norm_are_scipys(dof: float) -> None:
    for q in (1e-6, 0.001, 0.5, 0.99, 0.999, 1 - 1e-9):
        assert _lean.chi2_ppf(q, dof) == sstats.chi2.ppf(q, dof)
    x = np.r_[0.0, np.geomspace(1e-6, 5e3, 200), np.inf]
    assert np.array_equal(_lean.chi2_logsf(x, dof), sstats.chi2.logsf(x, dof))
    for z in (-40.0, -3.0, 0.0, 1.5, 8.0, 40.0):
        assert _lean.norm_sf(z) == sstats.norm.sf(z)
    for p in (1e-300, 1e-9, 1e-3, 0.3, 0.5):
        assert _lean.norm_isf(p) == sstats.norm.isf(p)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 255, 256, 1001])
def test_analytic_signal_is_scipys_hilbert(n: int) -> None:
    x = np.random.default_rng(n).normal(size=n)
    assert np.array_equal(_lean.analytic_signal(x), ssig.hilbert(x))


def _signals(rng: np.random.Generator):
    for trial in range(1200):
        n = int(rng.integers(0, 300))
        kind = trial % 5
        if kind == 0:
            yield rng.normal(size=n)
        elif kind == 1:  # ties and flat tops everywhere
            yield rng.integers(0, 4, size=n).astype(float)
        elif kind == 2:  # a rising ripple: long chains of peaks within reach
            yield np.sin(np.arange(n) * 0.9) * (1.0 + np.arange(n) / 50.0)
        elif kind == 3:
            yield np.round(rng.normal(size=n), 1)
        else:
            yield np.convolve(rng.normal(size=n + 1) ** 2, np.ones(5), "same")


def test_find_peaks_is_scipys_with_distance() -> None:
    rng = np.random.default_rng(0)
    for x in _signals(rng):
        assert np.array_equal(_lean.local_maxima(x), ssig.find_peaks(x)[0])
        distance = float(rng.integers(1, 40)) + float(rng.choice([0.0, 0.5]))
        assert np.array_equal(
            _lean.find_peaks(x, distance=distance), ssig.find_peaks(x, distance=distance)[0]
        ), (x, distance)


def test_find_peaks_on_a_long_envelope() -> None:
    rng = np.random.default_rng(1)
    x = np.convolve(rng.normal(size=200_000) ** 2, np.ones(8) / 8, "same")
    for distance in (1, 7, 300, 5000):
        expected = ssig.find_peaks(x, distance=distance)[0]
        assert np.array_equal(_lean.find_peaks(x, distance=distance), expected)


def test_find_peaks_on_a_rising_staircase_of_peaks() -> None:
    # every peak is higher than the one before and within reach of it: the vectorised
    # rounds decide only a few, the rest is the greedy rule one peak at a time
    n = 60_000
    x = np.arange(n) * 1e-3 + np.tile([0.0, 1.0, 0.0], n // 3)
    expected = ssig.find_peaks(x, distance=300)[0]
    assert expected.size > 100
    assert np.array_equal(_lean.find_peaks(x, distance=300), expected)


def test_find_peaks_rejects_a_distance_below_one() -> None:
    with pytest.raises(ValueError, match="distance"):
        _lean.find_peaks(np.zeros(10), distance=0.5)


def _brent_cases():
    yield lambda x: x**3 - 2.0 * x - 5.0, 2.0, 3.0, {}
    yield lambda x: math.cos(x) - x, 0.0, 1.0, {"xtol": 1e-14}
    yield lambda x: math.exp(x) - 1e6, -5.0, 40.0, {"rtol": 1e-13}
    yield lambda x: (x - 1e-6) * 1e12, 0.0, 1e-3, {"xtol": 1e-18, "rtol": 1e-13}
    yield lambda x: math.tanh(50.0 * (x - 0.3)), -1.0, 1.0, {}
    yield lambda x: x - 0.25, 0.25, 1.0, {}  # a root on the bracket's edge
    yield lambda x: 1.0 if x > 0.7 else -1.0, 0.0, 1.0, {}  # a step: bisection only


@pytest.mark.parametrize("case", list(_brent_cases()))
def test_brentq_is_scipys(case) -> None:
    import scipy.optimize as sopt

    f, a, b, kw = case
    assert _lean.brentq(f, a, b, **kw) == sopt.brentq(f, a, b, **kw)


def test_brentq_says_what_is_wrong() -> None:
    with pytest.raises(ValueError, match="different signs"):
        _lean.brentq(lambda x: x * x + 1.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="rtol too small"):
        _lean.brentq(lambda x: x, -1.0, 1.0, rtol=1e-17)
    with pytest.raises(ValueError, match="xtol too small"):
        _lean.brentq(lambda x: x, -1.0, 1.0, xtol=0.0)
    with pytest.raises(ValueError, match="NaN"):
        _lean.brentq(lambda x: math.nan if x > 0.1 else -1.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="no convergence in 3"):
        _lean.brentq(lambda x: math.cos(x) - x, 0.0, 1.0, xtol=1e-15, maxiter=3)

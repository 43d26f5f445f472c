"""Defect length from the entry-to-exit time of the rolling element.

A ball that reaches a sharp-edged defect loses its support at the entry edge
(de-stressing: a step-like event that rings the structure weakly) and strikes
the exit edge (re-stressing: an impulse that rings it strongly). Their
separation ``dt`` is set by the defect length and the rolling speed
(Epps 1991; Sawalhi & Randall, MSSP 25 (2011) 846-870).

Kinematics (outer race fixed, pure rolling, ``gamma = d cos(alpha) / D``)
-----------------------------------------------------------------------
The ball centre turns at the cage speed ``omega_c = omega (1 - gamma) / 2``.
Relative to the outer race the contact point runs along the raceway (radius
``R_o = D (1 + gamma) / 2``) at ``omega_c R_o``; relative to the inner race
(radius ``R_i = D (1 - gamma) / 2``, turning at ``omega``) at
``(omega - omega_c) R_i``. Both equal::

    v_rel = omega D (1 - gamma^2) / 4

(the races roll on the ball without slip, so the ball's contact trace has one
speed on either race). ``model.bearing.fault_frequencies`` gives the same
``omega_c``.

Ball-size geometry
------------------
The ball of radius ``r`` pivots on the entry edge; it touches the exit edge of
a defect of length ``L`` when its centre is equidistant from both edges, i.e.
when it has travelled ``L / 2`` past the entry edge (the drop there is
``r - sqrt(r^2 - L^2 / 4)``, the same finite-ball geometry as the simulator;
the defect must be deeper than that drop: a 0.28 mm deep notch under a
7.94 mm ball up to L ~ 3 mm). Hence::

    dt = L / (2 v_rel),     L = 2 v_rel dt

Measurement
-----------
1. The record is band-passed to the impact band, from the lower edge of the
   band the diagnosis chose up to ``_TOP_OF_BAND`` of Nyquist (the separation
   needs bandwidth), through a Gaussian window (no sidelobes: a brick wall's
   sinc precursors of each exit would sit where the entry is searched).
2. Impacts: peaks of the squared envelope at least 0.6 fault periods apart;
   the stronger half is kept (``_KEPT_SHARE``).
3. Each pass' squared envelope around its impact is upsampled
   (``_UPSAMPLE``, FFT interpolation, exact for the band-limited envelope),
   aligned on its steepest rise (the exit onset) and scaled by that rise.
4. The exit onset's width ``sigma`` (Gaussian equivalent) is the larger of the
   band window's and the one measured after the onset, where no entry lies.
5. The entry is the largest local rise of the envelope's derivative over its
   neighbours one ``sigma`` away (> 0 at a separate onset, < 0 on the exit's
   convex flank), at ``dt`` in ``[4 sigma, dt_max]`` before the exit;
   ``dt_max`` is the time for ``_MAX_LENGTH_M`` (or 0.3 fault periods).
6. Significance without selection bias: ``dt`` is picked on the even passes
   and tested on the odd ones (one-sided t-test over passes), and vice versa;
   both p-values must be below ``DETECTION_P``, and ``dt`` must lie at least
   6 sigma before the exit (nearer, the maximum is an unresolved entry's
   tail).
7. The 80 % interval: a bootstrap over passes (``_N_BOOTSTRAP``, fixed seed),
   widened by ``sigma`` each side (overlapping flanks bias an onset's location
   by about its width; seen on the synthetic pairs).

Resolution
----------
The smallest resolvable ``dt`` is ``6 sigma``; ``sigma`` is at least
``4 / (2 pi B sqrt 2)``. At 12 kHz, with impacts ringing a 3.5 kHz mode, that is
~0.6 ms, i.e. ``L`` >= ~2.2 mm at 1800 rpm on a 6205. Upsampling refines where
a resolvable separation lies (to ~1 / (8 fs)) but cannot separate closer
onsets. The CWRU EDM notches (0.18-0.71 mm, ``dt`` 0.05-0.2 ms, 0.6-2.4
samples at 12 kHz) lie below it by a factor 3-12: this method cannot size them.

What it achieves (figures measured after the constants were fixed)
------------------------------------------------------------------
* Synthetic entry (quadrature ringing, 0.4 of the exit) + exit impulse pairs
  through a 3.5 kHz mode, 1 % slip jitter, 0 dB SNR, 12 kHz, 4 s
  (``tests/model/diagnosis/test_entry_exit.py``): 2.6-3.8 mm recovered within
  the interval, estimates 5-7 % low, Spearman 1.0, both races; exit impulses
  alone, noise alone, and a 0.5 mm (unresolvable) pair are not detected. A
  2.2 mm pair is at the limit (not detected).
* The project simulator (half-sine dip, finite ball, 6205, 230 N, 2 s): no
  size is recovered (Spearman -0.7 to 0.2 over 0.5-3 mm at 48 and 12 kHz),
  and 5 of the 12 records at 12 kHz give a significant, wrong ``dt``: the smooth
  dip has no step-like entry and the simulated response has its own
  consistent envelope structure before the main onset, which the split-half
  test does not tell from an entry.
* CWRU, 71 correctly classified race faults at bcm-diag-1.1.0 (labels
  used only to score): 20 "detected", all at 1.5-4 mm (MAE 2.4 mm on them,
  Spearman 0.10); over all 71, used where detected and the signature estimate
  elsewhere: Spearman -0.04, coverage_80 0.72, MAE 0.85 mm, against 0.17,
  0.97, 0.27 mm for the signature estimate alone. It is therefore not used
  by ``classify``. The false detections show the same limitation as the
  simulator: a consistent pre-onset envelope feature is not necessarily an
  entry.

What would be needed for CWRU-sized defects: records at >= 48 kHz with a
broadband impact response (the 12 kHz records cannot hold the separation) and
a model of the single event's own envelope shape to deconvolve it (cepstral
editing or a fitted two-event model), so that only a second event counts.

All constants are set from the physics above or the synthetic tests, before
any evaluation on measured data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.fft as sfft
import scipy.signal as ssig
import scipy.stats as sstats

from model.errors import ParameterError
from model.signal._validate import band as band_pair
from model.signal._validate import positive as _positive
from model.signal._validate import signal_1d

__all__ = ["DETECTION_P", "EntryExitEstimate", "estimate_entry_exit", "rolling_speed_m_s"]

# One-sided false-alarm probability per half of the passes (both must pass).
DETECTION_P = 0.01
# Upper edge of the impact band, share of Nyquist (clear of the anti-alias roll-off).
_TOP_OF_BAND = 0.9
# The band window is a Gaussian of standard deviation B / _BAND_SIGMAS.
_BAND_SIGMAS = 4.0
# The entry is searched from this many onset standard deviations before the
# exit (the exit's own Gaussian flank is convex beyond one, negligible beyond
# four) and located only 2 more beyond (a maximum nearer is an unresolved
# entry's tail): the smallest resolvable dt is 6 sigma.
_SEARCH_SIGMAS = 4.0
_EDGE_SIGMAS = 2.0
# Upsampling factor of each pass' envelope.
_UPSAMPLE = 8
# Share of detected impacts kept (the strongest: inner-race passes outside the
# load zone are weak and carry only noise).
_KEPT_SHARE = 0.5
# Minimum passes for a measurement (the split-half test needs both halves).
_MIN_PASSES = 16
# Largest defect length searched, m (ball diameters are ~5-25 mm; the finite-ball
# geometry above holds below ~ the ball radius).
_MAX_LENGTH_M = 4.0e-3
_N_BOOTSTRAP = 200
_SEED = 20110101
_FAMILIES = ("outer", "inner")


@dataclass(frozen=True)
class EntryExitEstimate:
    """Entry-to-exit measurement and the defect length it implies.

    Attributes
    ----------
    detected : bool
        True when the entry event is significant (split-half test, see module).
    size_mm : float
        ``L = 2 v_rel dt`` in mm (NaN when nothing could be measured).
    interval_mm : tuple of float
        80 % bootstrap interval of ``size_mm``, mm.
    dt_s : float
        Entry-to-exit time, s.
    dt_interval_s : tuple of float
        80 % bootstrap interval of ``dt_s``, s.
    rolling_speed_m_s : float
        ``v_rel``, m/s.
    resolution_s : float
        Smallest separable ``dt`` in this band, s.
    p_value : float
        Larger of the two split-half p-values.
    n_passes : int
        Ball passes averaged.
    band_hz : tuple of float
        Impact band used, Hz.
    note : str
        What the estimate rests on.
    """

    detected: bool
    size_mm: float
    interval_mm: tuple[float, float]
    dt_s: float
    dt_interval_s: tuple[float, float]
    rolling_speed_m_s: float
    resolution_s: float
    p_value: float
    n_passes: int
    band_hz: tuple[float, float]
    note: str


def rolling_speed_m_s(geometry: Any, *, shaft_speed_hz: float) -> float:
    """Speed of the ball's contact trace along either raceway, m/s.

    Parameters
    ----------
    geometry : BearingGeometry
        The bearing (``pitch_diameter_m``, ``diameter_ratio``).
    shaft_speed_hz : float
        Shaft (inner-race) speed, Hz, > 0.

    Returns
    -------
    float
        ``v_rel = omega D (1 - gamma^2) / 4`` with ``omega = 2 pi f_r``, m/s.

    Raises
    ------
    ParameterError
        If ``geometry`` lacks the fields or ``shaft_speed_hz`` is not > 0.
    """
    _check_geometry(geometry)
    fr = _positive("shaft_speed_hz", shaft_speed_hz)
    gamma = float(geometry.diameter_ratio)
    return math.tau * fr * float(geometry.pitch_diameter_m) * (1.0 - gamma**2) / 4.0


def estimate_entry_exit(
    samples: np.ndarray,
    *,
    fs_hz: float,
    band_hz: tuple[float, float],
    family: str,
    fault_frequency_hz: float,
    geometry: Any,
    shaft_speed_hz: float,
    probability: float = 0.8,
) -> EntryExitEstimate:
    """Defect length from the ensemble-averaged entry-to-exit time.

    Parameters
    ----------
    samples : ndarray, shape (n,)
        Housing acceleration, any unit, finite; at least 16 fault periods.
    fs_hz : float
        Sampling rate, Hz, > 0.
    band_hz : tuple of float
        ``(lo, hi)`` demodulation band of the diagnosis, Hz, ``0 <= lo < hi <= fs/2``;
        the impact band runs from ``lo`` up to 0.9 of Nyquist.
    family : {"outer", "inner"}
        Which race the defect is on.
    fault_frequency_hz : float
        Detected impact rate (BPFO or BPFI), Hz, > 0.
    geometry : BearingGeometry
        The bearing.
    shaft_speed_hz : float
        Shaft speed, Hz, > 0.
    probability : float, default 0.8
        Mass of the bootstrap interval, in (0, 1).

    Returns
    -------
    EntryExitEstimate

    Raises
    ------
    ParameterError
        Naming the first invalid argument.

    Notes
    -----
    ``L = 2 v_rel dt`` with ``v_rel = omega D (1 - gamma^2) / 4`` (module docstring).

    References
    ----------
    Sawalhi N., Randall R.B., "Vibration response of spalled rolling element
    bearings: observations, simulations and signal processing techniques to
    track the spall size", MSSP 25 (2011) 846-870.
    Epps I.K., PhD thesis, University of Canterbury (1991).
    """
    fs = _positive("fs_hz", fs_hz)
    x = signal_1d("samples", samples)
    lo, hi = _band(band_hz, fs)
    if family not in _FAMILIES:
        raise ParameterError(f"family must be one of {_FAMILIES}, got {family!r}")
    f_fault = _positive("fault_frequency_hz", fault_frequency_hz)
    v = rolling_speed_m_s(geometry, shaft_speed_hz=shaft_speed_hz)
    if isinstance(probability, bool) or not isinstance(probability, int | float):
        raise ParameterError(f"probability must be a number in (0, 1), got {probability!r}")
    if not 0.0 < float(probability) < 1.0:
        raise ParameterError(f"probability must be in (0, 1), got {probability!r}")
    period = 1.0 / f_fault
    if x.size < _MIN_PASSES * period * fs:
        raise ParameterError(
            f"samples must span at least {_MIN_PASSES} fault periods "
            f"({_MIN_PASSES * period:.3g} s), got {x.size} samples at {fs:g} Hz"
        )

    top = max(_TOP_OF_BAND * fs / 2.0, hi)
    band = (lo, top)
    bw = top - lo
    sigma_e = _onset_sigma_s(bw)
    resolution = (_SEARCH_SIGMAS + _EDGE_SIGMAS) * sigma_e
    dt_max = min(_MAX_LENGTH_M / (2.0 * v), 0.3 * period)
    env = _squared_envelope(x, fs, band)
    passes, fs_up = _aligned_passes(env, fs, period, dt_max + 3.0 * resolution)
    empty = (math.nan, math.nan)
    if passes.shape[0] < _MIN_PASSES or dt_max <= resolution:
        why = (
            f"only {passes.shape[0]} ball passes found"
            if passes.shape[0] < _MIN_PASSES
            else f"band {lo:.0f}-{top:.0f} Hz resolves dt >= {resolution * 1e3:.2f} ms only"
        )
        return EntryExitEstimate(
            False, math.nan, empty, math.nan, empty, v, resolution, 1.0,
            int(passes.shape[0]), band, f"entry-exit not measured: {why}",
        )  # fmt: skip

    pre = (passes.shape[1] - 1) // 2
    lags = (pre - np.arange(passes.shape[1])) / fs_up  # time before the exit onset, s
    raw_deriv = np.gradient(passes, axis=1)
    # The exit onset's width as measured: the signal's own spectrum within the
    # band (a resonance narrower than the band) can make it wider than sigma_e.
    sigma_e = max(sigma_e, _onset_width_s(raw_deriv.mean(axis=0), pre, fs_up))
    resolution = (_SEARCH_SIGMAS + _EDGE_SIGMAS) * sigma_e
    window = (lags >= _SEARCH_SIGMAS * sigma_e) & (lags <= dt_max)
    if not np.any(window):
        return EntryExitEstimate(
            False, math.nan, empty, math.nan, empty, v, resolution, 1.0,
            int(passes.shape[0]), band,
            f"entry-exit not measured: the exit onset ({sigma_e * 1e3:.2f} ms wide) "
            f"leaves no resolvable dt up to {dt_max * 1e3:.2f} ms",
        )  # fmt: skip
    # Local rise of the envelope's derivative over its neighbours one onset
    # width away: > 0 at a separate onset, < 0 on the exit's convex flank.
    deriv = _bump(raw_deriv, max(round(sigma_e * fs_up), 1))
    p_even = _half_test(deriv[0::2], deriv[1::2], window)
    p_odd = _half_test(deriv[1::2], deriv[0::2], window)
    p = max(p_even, p_odd)
    dt = _entry_lag(deriv.mean(axis=0), lags, window)
    rng = np.random.default_rng(_SEED)
    boot = np.empty(_N_BOOTSTRAP)
    n = deriv.shape[0]
    for b in range(_N_BOOTSTRAP):
        idx = rng.integers(0, n, size=n)
        boot[b] = _entry_lag(deriv[idx].mean(axis=0), lags, window)
    tail = 0.5 * (1.0 - float(probability))
    # A band-limited onset is located to about its own width when flanks
    # overlap (the bias seen on synthetic pairs): one sigma added each side.
    step = sigma_e + 1.0 / fs_up
    dt_lo = max(float(np.quantile(boot, tail)) - step, 0.0)
    dt_hi = float(np.quantile(boot, 1.0 - tail)) + step
    # A maximum on the window's short edge is the tail of an unresolved entry
    # (or of the exit flank), not a located one.
    at_edge = dt < resolution
    detected = p < DETECTION_P and not at_edge
    size_mm = 2.0 * v * dt * 1e3
    interval = (2.0 * v * dt_lo * 1e3, 2.0 * v * dt_hi * 1e3)
    if detected:
        note = (
            f"entry-to-exit time {dt * 1e3:.3f} ms (80 %: {dt_lo * 1e3:.3f}-{dt_hi * 1e3:.3f} ms) "
            f"from the averaged squared envelope of {n} passes in {lo:.0f}-{top:.0f} Hz "
            f"(split-half p = {p:.1e}); L = 2 v dt, v = {v:.2f} m/s"
        )
    else:
        note = (
            f"entry event not resolved (at the resolution limit) or not significant "
            f"(split-half p = {p:.2g}, {n} passes, "
            f"{lo:.0f}-{top:.0f} Hz resolves dt >= {resolution * 1e3:.2f} ms, "
            f"L >= {2.0 * v * resolution * 1e3:.2f} mm)"
        )
    return EntryExitEstimate(
        detected=detected,
        size_mm=size_mm,
        interval_mm=interval,
        dt_s=dt,
        dt_interval_s=(dt_lo, dt_hi),
        rolling_speed_m_s=v,
        resolution_s=resolution,
        p_value=p,
        n_passes=n,
        band_hz=band,
        note=note,
    )


def _squared_envelope(x: np.ndarray, fs: float, band: tuple[float, float]) -> np.ndarray:
    """|analytic band signal|^2 through a Gaussian band window (no sidelobes).

    A brick-wall band puts sinc precursors of every exit impact where the entry
    is searched; a Gaussian window of standard deviation ``B / 4`` (truncated at
    the band edges) has a Gaussian onset of standard deviation
    ``sigma_t = 1 / (2 pi B / 4)`` and none. The squared envelope's spectrum spans
    +/- B < fs: no aliasing at fs.
    """
    n_fft = sfft.next_fast_len(x.size)
    spec = sfft.fft(x - x.mean(), n=n_fft)
    f = sfft.fftfreq(n_fft, 1.0 / fs)
    lo, hi = band
    centre, sigma_f = 0.5 * (lo + hi), (hi - lo) / _BAND_SIGMAS
    w = np.where((f >= lo) & (f <= hi), np.exp(-0.5 * ((f - centre) / sigma_f) ** 2), 0.0)
    z = sfft.ifft(2.0 * spec * w)[: x.size]
    return np.abs(z) ** 2


def _onset_sigma_s(bandwidth_hz: float) -> float:
    """Standard deviation of the squared envelope's onset (Gaussian band window), s."""
    sigma_t = _BAND_SIGMAS / (math.tau * bandwidth_hz)
    return sigma_t / math.sqrt(2.0)


def _aligned_passes(
    env: np.ndarray, fs: float, period_s: float, half_span_s: float
) -> tuple[np.ndarray, float]:
    """Upsampled squared-envelope segments, each aligned on its steepest rise."""
    fs_up = fs * _UPSAMPLE
    half = math.ceil(half_span_s * fs) + 2
    peaks, _ = ssig.find_peaks(env, distance=max(int(0.6 * period_s * fs), 1), height=0.0)
    peaks = peaks[(peaks >= 2 * half) & (peaks < env.size - 2 * half)]
    if peaks.size == 0:
        return np.empty((0, 2 * half * _UPSAMPLE + 1)), fs_up
    heights = env[peaks]
    keep = heights >= np.quantile(heights, 1.0 - _KEPT_SHARE)
    peaks = peaks[keep]
    n_up = 2 * half * _UPSAMPLE + 1
    out = np.empty((peaks.size, n_up))
    for i, k in enumerate(peaks):
        seg = env[k - 2 * half : k + 2 * half]
        up = ssig.resample(seg, seg.size * _UPSAMPLE)
        centre = 2 * half * _UPSAMPLE
        # Exit onset: steepest rise within one resolution span before the peak.
        d = np.diff(up[centre - half * _UPSAMPLE : centre + 1])
        onset = centre - half * _UPSAMPLE + int(np.argmax(d))
        seg_up = up[onset - (n_up - 1) // 2 : onset + (n_up - 1) // 2 + 1]
        if seg_up.size != n_up:
            seg_up = np.resize(seg_up, n_up)
        # Normalise each pass by its exit onset rise: strong passes do not dominate.
        scale = float(np.max(d))
        out[i] = seg_up / scale if scale > 0 else seg_up
    return out, fs_up


def _onset_width_s(mean_deriv: np.ndarray, onset: int, fs_up: float) -> float:
    """Gaussian-equivalent sigma of the exit onset from its derivative's half width.

    Measured after the onset (later times, higher index), where no entry event
    lies: the half-maximum point of a Gaussian lobe is 1.177 sigma from its peak.
    """
    peak = mean_deriv[onset]
    if peak <= 0:
        return 0.0
    after = mean_deriv[onset:]
    below = np.flatnonzero(after < 0.5 * peak)
    n = int(below[0]) if below.size else after.size
    return n / fs_up / math.sqrt(2.0 * math.log(2.0))


def _bump(d: np.ndarray, w: int) -> np.ndarray:
    """``d(i) - (d(i - w) + d(i + w)) / 2`` along the last axis (edges: 0)."""
    out = np.zeros_like(d)
    out[..., w:-w] = d[..., w:-w] - 0.5 * (d[..., : -2 * w] + d[..., 2 * w :])
    return out


def _entry_lag(mean_deriv: np.ndarray, lags: np.ndarray, window: np.ndarray) -> float:
    """Lag of the largest derivative in the window, refined by a parabola."""
    idx = np.flatnonzero(window)
    i = int(idx[np.argmax(mean_deriv[idx])])
    lag = float(lags[i])
    if 0 < i < mean_deriv.size - 1:
        a, b, c = mean_deriv[i - 1], mean_deriv[i], mean_deriv[i + 1]
        den = a - 2.0 * b + c
        if den < 0:
            # Vertex offset in index steps (lags decrease with index).
            delta = min(max(0.5 * (a - c) / den, -0.5), 0.5)
            lag -= delta * (lags[i] - lags[i + 1])
    return lag


def _half_test(pick: np.ndarray, test: np.ndarray, window: np.ndarray) -> float:
    """One-sided p that ``test`` passes rise at the lag ``pick`` passes choose."""
    idx = np.flatnonzero(window)
    i = int(idx[np.argmax(pick.mean(axis=0)[idx])])
    vals = test[:, i]
    sd = float(vals.std(ddof=1))
    if vals.size < 2 or sd == 0.0:
        return 1.0
    t = float(vals.mean()) / (sd / math.sqrt(vals.size))
    return float(sstats.t.sf(t, df=vals.size - 1))


def _band(value: Any, fs: float) -> tuple[float, float]:
    lo, hi = band_pair("band_hz", value, fs_hz=fs)
    if lo >= _TOP_OF_BAND * fs / 2.0:
        raise ParameterError(
            f"band_hz lower edge must be below {_TOP_OF_BAND} x Nyquist "
            f"= {_TOP_OF_BAND * fs / 2:g} Hz, got {value!r}"
        )
    return lo, hi


def _check_geometry(geometry: Any) -> None:
    for attr in ("pitch_diameter_m", "diameter_ratio"):
        if not hasattr(geometry, attr):
            raise ParameterError(f"geometry must be a BearingGeometry, got {geometry!r}")

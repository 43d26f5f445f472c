"""Entry-to-exit time of a rolling element over a localized defect.

A ball that meets a defect changes its load twice, where it enters and where it is
reloaded at the far edge; each change rings the structure, so a ball pass holds two
onsets of energy in the band, ``dt`` apart (the Hertzian simulator of
``model.bearing`` shows the same pair, ``L / v`` apart). ``measure_entry_exit``
averages the strongest ball passes of the band's squared envelope, aligned on each
other, and takes ``dt`` as the separation of two significant onsets that each half of
the passes repeats, the stronger the later: the exit's impact rings the band more than
the ball's unloading into the defect (the simulator's entry rises by about a quarter of
its exit; Sawalhi & Randall 2011), and a strong onset followed by a weaker one is an
impact and its echo in the structure. The two must also be two events: the first
rings down (to ``e^-2`` of its height, the ringing time's criterion) before the
second rises; a later onset on a response still ringing or still growing belongs to
that response (a real structure's several paths and modes). Separable delays lie
between ``4 / B`` (two onset widths for each onset, B the band width) and 0.4 fault
periods (the next pass). The constants were set on simulated records only; the
ring-down criterion is the one ``tau`` is defined by.

References
----------
Sawalhi N., Randall R.B., "Vibration response of spalled rolling element bearings:
observations, simulations and signal processing techniques to track the spall size",
MSSP 25 (2011) 846-870.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from model import _validate as check
from model._lean import find_peaks, norm_isf, norm_sf
from model.bearing.geometry import BearingGeometry
from model.errors import ParameterError
from model.signal._filterbank import RecordSpectrum, band_envelope

__all__ = [
    "DETECTION_P",
    "EventTiming",
    "contact_speed_m_s",
    "measure_entry_exit",
    "rolling_speed_m_s",
    "sizing_span_s",
]

# False-alarm probability of an onset (over the segment searched).
DETECTION_P = 0.01
# Smallest separable delay, in onset widths 1 / B (two widths for each onset).
_ONSET_WIDTHS = 4.0
# Smallest rise, share of the strongest, that counts as an event of the pass.
_MIN_RISE_SHARE = 0.1
# Rounds of template alignment of the passes.
_ALIGN_ROUNDS = 2
# Share of detected passes kept (the strongest).
_KEPT_SHARE = 0.5
# Fewest passes for a measurement (each half-estimate needs a few).
MIN_PASSES = 16
# Passes averaged at most (more add nothing but time).
_MAX_PASSES = 100
# Longest delay searched, share of a fault period (two passes must not overlap).
_MAX_PERIOD_SHARE = 0.4
# Most of the first event left between two onsets that still count as two events: the
# squared envelope's e^-2 (amplitude 1/e), the criterion of the ringing time ``tau``.
_SEPARATE_SHARE = math.exp(-2.0)
_FAMILIES = ("outer", "inner", "ball")


@dataclass(frozen=True)
class EventTiming:
    """Entry-to-exit delay measured on one record.

    Attributes
    ----------
    detected : bool
        True when two onsets are significant at ``DETECTION_P``, repeated in both
        halves of the passes, and separate events (the first rings down between them).
    dt_s : float
        Entry-to-exit delay, s (NaN when not measured).
    dt_interval_s : tuple of float
        Its interval (the timing width each side), s.
    resolution_s : float
        Smallest delay the band and the ringing let this record separate, s.
    max_delay_s : float
        Longest delay searched, s.
    decay_s : float
        Ringing time ``tau`` of the synchronous-averaged squared envelope, s.
    p_value : float
        False-alarm probability of the peak.
    n_passes : int
        Ball passes averaged.
    band_hz : tuple of float
        Band, Hz.
    note : str
        What was measured, or why not.
    """

    detected: bool
    dt_s: float
    dt_interval_s: tuple[float, float]
    resolution_s: float
    max_delay_s: float
    decay_s: float
    p_value: float
    n_passes: int
    band_hz: tuple[float, float]
    note: str


def rolling_speed_m_s(geometry: BearingGeometry, *, shaft_speed_hz: float) -> float:
    """Speed of the ball's contact trace along either raceway (pure rolling), m/s.

    Parameters
    ----------
    geometry : BearingGeometry
        The bearing (``pitch_diameter_m``, ``diameter_ratio``).
    shaft_speed_hz : float
        Shaft (inner-race) speed, Hz, > 0.

    Returns
    -------
    float
        ``v = omega D (1 - gamma^2) / 4`` with ``omega = 2 pi f_r``, m/s: the cage
        speed times the outer raceway radius, equal to the inner race's relative
        speed times its radius.

    Raises
    ------
    ParameterError
        If ``geometry`` lacks the fields or ``shaft_speed_hz`` is not > 0.
    """
    check.instance("geometry", geometry, BearingGeometry)
    fr = check.positive("shaft_speed_hz", shaft_speed_hz)
    gamma = float(geometry.diameter_ratio)
    return math.tau * fr * float(geometry.pitch_diameter_m) * (1.0 - gamma**2) / 4.0


def contact_speed_m_s(geometry: BearingGeometry, *, family: str, fault_hz: float) -> float:
    """Contact speed over the defect from the measured fault rate (slip included), m/s.

    Parameters
    ----------
    geometry : BearingGeometry
    family : {"outer", "inner", "ball"}
        Where the defect is.
    fault_hz : float
        Measured impact rate, Hz, > 0: BPFO, BPFI, or 2 x BSF for a ball.

    Returns
    -------
    float
        ``2 pi f R / Z`` on a race of radius ``R`` (``Z`` passes per relative turn),
        ``pi f r`` on a ball of radius ``r`` (two impacts per spin), m/s.

    Raises
    ------
    ParameterError
        For an unknown family, bad geometry or ``fault_hz`` not > 0.
    """
    check.instance("geometry", geometry, BearingGeometry)
    f = check.positive("fault_hz", fault_hz)
    if family == "outer":
        return math.tau * f * float(geometry.outer_raceway_radius_m) / int(geometry.n_balls)
    if family == "inner":
        return math.tau * f * float(geometry.inner_raceway_radius_m) / int(geometry.n_balls)
    if family == "ball":
        return math.pi * f * float(geometry.ball_radius_m)
    raise ParameterError(f"family must be one of {_FAMILIES}, got {family!r}")


def sizing_span_s(fault_hz: float) -> float:
    """Record length that holds the passes ``measure_entry_exit`` uses at most, s."""
    return (_MAX_PASSES / _KEPT_SHARE + 2.0) / check.positive("fault_hz", fault_hz)


def measure_entry_exit(
    spectrum: RecordSpectrum,
    *,
    band_hz: tuple[float, float],
    fault_hz: float,
    max_delay_s: float | None = None,
) -> EventTiming:
    """Entry-to-exit delay from the onsets of the synchronous-averaged passes.

    Parameters
    ----------
    spectrum : RecordSpectrum
        FFT of the record (``model.signal._filterbank.record_spectrum``), not
        whitened: the onsets are those of the structure's own response.
    band_hz : tuple of float
        ``(lo, hi)`` band, Hz, ``0 <= lo < hi <= fs / 2``.
    fault_hz : float
        Measured impact rate, Hz, > 0.
    max_delay_s : float, optional
        Longest delay searched, s, > 0; at most 0.4 fault periods (the default).

    Returns
    -------
    EventTiming

    Raises
    ------
    ParameterError
        Naming the first invalid argument.

    Notes
    -----
    Ball passes are the squared envelope's peaks at least 0.6 fault periods apart, the
    stronger half kept (at most ``_MAX_PASSES``); each is scaled by its peak, aligned
    on the running average by cross-correlation (two rounds) and averaged. Onsets are
    rises over one onset width ``1 / B``, tested over the passes (one-sided z,
    Bonferroni over the segment): the strongest (the exit), and the farthest other
    before it within ``dt_max`` of at least ``_MIN_RISE_SHARE`` of it (the entry).
    ``dt`` is their separation; it counts when ``4 / B <= dt <= dt_max``, each half
    of the passes shows the same pair on its own, and the averaged envelope between
    them falls to ``e^-2`` of the first event's height above its floor
    (``_lingering``). The interval is ``2 / B`` plus one envelope sample each side.
    """
    if not isinstance(spectrum, RecordSpectrum):
        raise ParameterError(f"spectrum must be a RecordSpectrum, got {type(spectrum).__name__}")
    fs = spectrum.fs_hz
    lo, hi = check.band("band_hz", band_hz, fs_hz=fs)
    f0 = check.positive("fault_hz", fault_hz)
    period = 1.0 / f0
    dt_max = _MAX_PERIOD_SHARE * period
    if max_delay_s is not None:
        dt_max = min(dt_max, check.positive("max_delay_s", max_delay_s))
    env = band_envelope(spectrum, (lo, hi))
    fs_env = env.fs_hz
    bw = env.band_hz[1] - env.band_hz[0]
    power = env.power()
    half = max(math.ceil(dt_max * 1.25 * fs_env), 8)
    peaks = _passes(power, fs_env, period, half)
    nan2 = (math.nan, math.nan)
    if peaks.size < MIN_PASSES:
        return EventTiming(
            False, math.nan, nan2, _ONSET_WIDTHS / bw, dt_max, math.nan, 1.0, int(peaks.size),
            env.band_hz,
            f"entry-exit not measured: {peaks.size} ball passes, {MIN_PASSES} needed",
        )  # fmt: skip
    idx = _aligned(power, peaks, half)
    seg = power[idx]
    seg /= np.maximum(seg.max(axis=1, keepdims=True), np.finfo(float).tiny)
    mean_pass = seg.mean(axis=0)
    tau = _decay_s(mean_pass, half, fs_env)
    resolution = _ONSET_WIDTHS / bw
    if resolution >= dt_max:
        return EventTiming(
            False, math.nan, nan2, resolution, dt_max, tau, 1.0, int(peaks.size), env.band_hz,
            f"entry-exit not resolvable: the band ({bw:.0f} Hz) separates delays >= "
            f"{resolution * 1e3:.2f} ms only, longer than the {dt_max * 1e3:.2f} ms searched",
        )  # fmt: skip
    max_lag = int(dt_max * fs_env)
    onsets, p = _onsets(seg, fs_env, bw, max_lag=max_lag)
    width = _ONSET_WIDTHS / (2.0 * bw) + 1.0 / fs_env
    dt = (onsets[-1] - onsets[0]) / fs_env if onsets.size >= 2 else 0.0
    # Split-half check: each half of the passes must show the same pair on its own.
    halves = [_onsets(seg[k::2], fs_env, bw, max_lag=max_lag)[0] for k in (0, 1)]
    repeated = all(h.size >= 2 and abs((h[-1] - h[0]) / fs_env - dt) <= width for h in halves)
    lingering = _lingering(mean_pass, onsets) if onsets.size >= 2 else 0.0
    separate = lingering <= _SEPARATE_SHARE
    detected = onsets.size >= 2 and dt >= resolution and repeated and separate
    dt_lo, dt_hi = max(dt - width, 0.0), dt + width
    band_txt = f"{env.band_hz[0]:.0f}-{env.band_hz[1]:.0f} Hz"
    if detected:
        note = (
            f"entry-to-exit delay {dt * 1e3:.3f} ms ({dt_lo * 1e3:.3f}-{dt_hi * 1e3:.3f} ms) "
            f"between the first and last of {onsets.size} significant onsets of the "
            f"synchronous-averaged squared envelope of {peaks.size} passes in {band_txt} "
            f"(p = {p:.1e}); resolves >= {resolution * 1e3:.2f} ms, ringing tau {tau * 1e3:.2f} ms"
        )
    else:
        if onsets.size < 2 or dt < resolution:
            seen = f"{onsets.size} significant onsets"
        elif not separate:
            seen = (
                f"a pair {dt * 1e3:.2f} ms apart whose first event does not die away before "
                f"the second: the envelope between them stays at {lingering:.2f} of the "
                "first's height, one response rather than an entry and an exit"
            )
        else:
            seen = f"a pair {dt * 1e3:.2f} ms apart not repeated in both halves of the passes"
        note = (
            f"no separate entry and exit events at >= {resolution * 1e3:.2f} ms "
            f"({seen}, {peaks.size} passes in {band_txt}, ringing tau {tau * 1e3:.2f} ms)"
        )
    return EventTiming(
        detected=detected,
        dt_s=dt if detected else math.nan,
        dt_interval_s=(dt_lo, dt_hi) if detected else nan2,
        resolution_s=resolution,
        max_delay_s=dt_max,
        decay_s=tau,
        p_value=p,
        n_passes=int(peaks.size),
        band_hz=env.band_hz,
        note=note,
    )


def _aligned(power: np.ndarray, peaks: np.ndarray, half: int) -> np.ndarray:
    """Segment indices ``(n_passes, 2 half + 1)``, each pass aligned on the template.

    Aligning on each pass' own peak mixes passes whose strongest event is the
    entry with those whose is the exit; two rounds of cross-correlation with the
    running average (shifts up to half the segment) align them on the whole event.
    """
    span = np.arange(-half, half + 1)
    shifts = np.zeros(peaks.size, dtype=int)
    lo, hi = 2 * half, power.size - 2 * half - 1
    peaks = peaks[(peaks >= lo) & (peaks <= hi)]
    shifts = shifts[: peaks.size]
    n_fft = sfft.next_fast_len(2 * span.size)
    max_shift = half // 2
    for _ in range(_ALIGN_ROUNDS):
        seg = power[(peaks + shifts)[:, None] + span[None, :]]
        seg = seg / np.maximum(seg.max(axis=1, keepdims=True), np.finfo(float).tiny)
        tmpl = seg.mean(axis=0)
        xc = sfft.irfft(
            sfft.rfft(seg, n_fft, axis=1) * np.conj(sfft.rfft(tmpl, n_fft))[None, :], n_fft, axis=1
        )
        lags = np.r_[np.arange(0, max_shift + 1), np.arange(-max_shift, 0)]
        cols = np.mod(lags, n_fft)
        shifts = shifts + lags[np.argmax(xc[:, cols], axis=1)]
        shifts = np.clip(shifts, -half, half)
    return (peaks + shifts)[:, None] + span[None, :]


def _onsets(seg: np.ndarray, fs: float, bw: float, *, max_lag: int) -> tuple[np.ndarray, float]:
    """The strongest rise of the averaged squared envelope and the farthest other
    significant one up to ``max_lag`` samples before it (sorted), with the larger p.

    A rise is the difference of the envelope one onset width apart, tested over
    passes (one-sided z, Bonferroni over the segment); rises closer than two
    onset widths count as one. A rise counts as an event of the pass only if it is
    at least ``_MIN_RISE_SHARE`` of the strongest: on simulated records the entry
    rises by about a quarter of the exit, while small ripples of the ringing
    (significant over hundreds of passes) stay below a tenth. Only a rise before the
    strongest can be the entry: one after it is the strongest event's echo (on the
    simulator's records the later of two onsets is the stronger, README).
    """
    h = max(round(fs / bw), 1)
    d = seg[:, 2 * h :] - seg[:, : -2 * h]
    n = d.shape[0]
    mean = d.mean(axis=0)
    se = d.std(axis=0, ddof=1) / math.sqrt(n)
    z = np.where(se > 0, mean / np.maximum(se, np.finfo(float).tiny), 0.0)
    z_crit = norm_isf(DETECTION_P / z.size)
    local = np.r_[False, (z[1:-1] >= z[:-2]) & (z[1:-1] > z[2:]), False]
    cand = np.flatnonzero(local & (z > z_crit))
    kept: list[int] = []
    for c in cand:
        if kept and c - kept[-1] < 2 * h:
            if z[c] > z[kept[-1]]:
                kept[-1] = int(c)
            continue
        kept.append(int(c))
    if not kept:
        return np.empty(0, dtype=int), 1.0
    main = max(kept, key=lambda c: mean[c])
    others = [
        c for c in kept
        if 0 < main - c <= max_lag and mean[c] >= _MIN_RISE_SHARE * mean[main]
    ]  # fmt: skip
    if not others:
        return np.asarray([main + h]), min(norm_sf(z[main]) * z.size, 1.0)
    other = max(others, key=lambda c: abs(c - main))
    p = min(norm_sf(min(z[main], z[other])) * z.size, 1.0)
    return np.sort(np.asarray([main, other])) + h, p


def _lingering(mean_power: np.ndarray, onsets: np.ndarray) -> float:
    """How much of the first event is left when the averaged envelope is lowest between
    two onsets: ``(valley - floor) / (first peak - floor)``, the floor the segment's least.

    An entry and an exit are two events: the first rings down before the second rises
    (on the Hertzian simulator's defects the envelope falls back to the floor between
    them). A later onset on a response that is still ringing, or still growing, is
    part of that one response (the structure's paths and modes), not a second event.
    1 when the envelope never falls below where the first onset rose to.
    """
    floor = float(mean_power.min())
    between = mean_power[onsets[0] : onsets[-1]]
    valley = int(np.argmin(between))
    top = float(between[: valley + 1].max()) - floor
    if top <= 0.0:
        return 1.0
    return float(between[valley] - floor) / top


def _passes(power: np.ndarray, fs: float, period_s: float, half: int) -> np.ndarray:
    """Peak indices of the stronger half of the ball passes, clear of the edges."""
    peaks = find_peaks(power, distance=max(int(0.6 * period_s * fs), 1))
    peaks = peaks[(peaks >= half) & (peaks < power.size - half)]
    if peaks.size == 0:
        return peaks
    heights = power[peaks]
    peaks = peaks[heights >= np.quantile(heights, 1.0 - _KEPT_SHARE)]
    if peaks.size > _MAX_PASSES:
        peaks = peaks[np.argsort(power[peaks])[::-1][:_MAX_PASSES]]
    return np.sort(peaks)


def _decay_s(mean_power: np.ndarray, centre: int, fs: float) -> float:
    """Amplitude ``1/e`` time of the averaged squared envelope after its peak, s.

    The squared envelope falls as ``exp(-2 t / tau)``: ``tau`` is where it is
    ``e^-2`` of the peak above the level at the segment's end (the noise and the
    neighbouring passes).
    """
    after = mean_power[centre:]
    floor = float(np.min(after))
    top = float(after[0]) - floor
    if top <= 0:
        return 0.0
    below = np.flatnonzero(after - floor < top * math.exp(-2.0))
    n = int(below[0]) if below.size else after.size
    return n / fs

"""Reduction of a simulated defect response to its scale-free envelope pattern.

The high-passed acceleration of the defective minus the healthy run is the impulsive
force on the housing; its squared envelope, read at ``k f_fault`` and
``k f_fault +/- f_mod``, relative to the strongest harmonic, is what a housing
accelerometer can check whatever its transfer path.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.fft as sfft

from model.diagnosis.signatures.library import N_HARMONICS, REL_FLOOR
from model.errors import SimulationError

# High-pass of the simulated acceleration: 3 x the rotor-bearing mode, 8th order. The
# lightly damped mode (c = 200 N s/m, ~0.5 % of critical) rings ~100 times the direct
# response; (1/3)^8 = -76 dB leaves it well below the impacts.
HIGHPASS_OVER_NATURAL = 3.0
HIGHPASS_ORDER = 8


def highpass_hz(natural_hz: float, fs_hz: float, fault_hz: float) -> float:
    """Cut-off that keeps the impacts and drops the quasi-static load-zone motion.

    Above the rotor-bearing mode the rotor is mass controlled and its acceleration is
    the impulsive force on the housing; below it the acceleration follows the slow
    displacement pattern, which a structural resonance would not see.
    """
    cut = HIGHPASS_OVER_NATURAL * natural_hz
    return float(min(max(cut, 20.0 * fault_hz), 0.25 * fs_hz))


@functools.lru_cache(maxsize=64)
def _analytic_gain(n_fft: int, cut_hz: float, fs_hz: float) -> np.ndarray:
    """Gain on the ``rfft`` bins whose inverse FFT is the analytic signal of the record,
    high-passed forward and backward by the Butterworth filter.

    The bilinear-transform Butterworth high-pass of order N has
    ``|H|^2 = 1 / (1 + (tan(pi f_c / f_s) / tan(pi f / f_s))^(2N))`` (Oppenheim &
    Schafer, Discrete-Time Signal Processing, 3rd ed., sec. 7.3), and a forward and
    backward pass applies ``|H|^2`` at zero phase; the positive frequencies are
    doubled and the negative ones left out (Marple 1999). Designed once per length
    and cut-off: a library's cases share a few.
    """
    f = np.arange(n_fft // 2 + 1) / n_fft  # cycles per sample
    with np.errstate(divide="ignore", over="ignore"):
        ratio = math.tan(math.pi * cut_hz / fs_hz) / np.tan(np.pi * f)
        gain = 1.0 / (1.0 + ratio ** (2 * HIGHPASS_ORDER))
    gain[1 : (n_fft + 1) // 2] *= 2.0
    gain.flags.writeable = False
    return gain


@functools.lru_cache(maxsize=16)
def _line_basis(
    n: int, dt_s: float, fault_hz: float, modulation_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of 2 pi f t at the carriers k f_fault and both sidebands, one row
    each, over ``n`` samples ``dt_s`` apart; the loads of one hypothesis share them."""
    lines = np.arange(1, N_HARMONICS + 1) * fault_hz
    freqs = np.concatenate([lines, lines - modulation_hz, lines + modulation_hz])
    phase = 2.0 * np.pi * np.outer(freqs, np.arange(n) * dt_s)
    cos, sin = np.cos(phase), np.sin(phase)
    cos.flags.writeable = sin.flags.writeable = False
    return cos, sin


def patterns(
    excitations: np.ndarray,
    *,
    fs_hz: float,
    fault_hz: float,
    modulation_hz: float,
    highpass_hz: float,
) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    """Harmonic and sideband amplitudes of the squared envelope of the impacts, per row.

    The squared envelope ``|analytic(high-passed excitation)|^2`` of each row of
    ``excitations`` (shape ``(m, n)``) is projected on ``exp(-2 pi i f t)`` at k f_fault
    and k f_fault +/- f_mod under a Hann window, which is the squared envelope spectrum
    read exactly at the kinematic lines (the simulator does not slip).

    The rows share the rate, the lines and the high-pass (a library's sizes of one
    hypothesis and load do), so the filter, the analytic signal and the resampling run
    along the last axis of the stack, and the projection basis is computed once. Each
    row's numbers are those of a stack of that row alone: the same filters and
    transforms, and the same summation order of the projections.
    """
    n_time = excitations.shape[-1]
    n_fft = sfft.next_fast_len(n_time)
    spectrum = sfft.rfft(excitations, n=n_fft, axis=-1)
    spectrum *= _analytic_gain(n_fft, float(highpass_hz), float(fs_hz))
    # the negative frequencies left at zero: ifft pads the one-sided bins to n_fft
    analytic = sfft.ifft(spectrum, n=n_fft, axis=-1, overwrite_x=True)[..., :n_time]
    del spectrum
    envelope = analytic.real**2 + analytic.imag**2
    del analytic
    # The lines of interest lie below (N + 1) f_fault + f_mod: resample to a rate 8 times
    # that (the band kept whole, nothing above it) before the direct projections, which
    # cost O(n) each.
    top_hz = (N_HARMONICS + 1) * fault_hz + modulation_hz
    q = max(1, int(fs_hz / (8.0 * top_hz)))
    dt_s = 1.0 / fs_hz
    if q > 1:
        n_kept = -(-n_time // q)
        envelope = sfft.irfft(
            sfft.rfft(envelope, axis=-1)[..., : n_kept // 2 + 1], n=n_kept, axis=-1
        ) * (n_kept / n_time)
        dt_s = n_time / (n_kept * fs_hz)
    envelope = envelope - envelope.mean(axis=-1, keepdims=True)
    n = envelope.shape[-1]
    weighted = envelope * np.hanning(n)
    cos, sin = _line_basis(n, dt_s, float(fault_hz), float(modulation_hz))
    out = []
    for row in weighted:
        # Elementwise products, not a BLAS matrix-vector call: this is tiny, and a
        # threaded BLAS on a busy machine costs more than the arithmetic.
        amp = np.hypot((cos * row).sum(axis=1), (sin * row).sum(axis=1))
        carriers = amp[:N_HARMONICS]
        sides = 0.5 * (amp[N_HARMONICS : 2 * N_HARMONICS] + amp[2 * N_HARMONICS :])
        norm = float(carriers.max())
        if not math.isfinite(norm) or norm <= 0.0:
            raise SimulationError("the simulated defect produced no impacts (flat envelope)")
        rel_h = np.maximum(carriers / norm, REL_FLOOR)
        rel_s = np.maximum(sides / norm, REL_FLOOR)
        out.append((tuple(float(v) for v in rel_h), tuple(float(v) for v in rel_s)))
    return out

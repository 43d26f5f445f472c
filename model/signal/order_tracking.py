"""Order tracking without a tachometer: a record whose speed changes, resampled in angle.

Fault lines sit at fixed orders of the shaft, not at fixed frequencies: when the speed
moves during a record, they smear in any spectrum over time. Resampled at equal
increments of shaft angle, the record holds them as lines again. The angle comes from
the vibration itself, as the unwrapped phase of the analytic signal of the band that
holds the once-per-turn line, whose sweep the block speeds (``speed.block_speeds``)
bound (Bonnardot, Randall and Guillet 2005, who take it from a gear-mesh harmonic; the
shaft's own line is used here). The phase is trusted only if it reproduces the
speed of every block whose shaft comb refined.

References
----------
Bonnardot, F., El Badaoui, M., Randall, R. B., Daniere, J., Guillet, F. (2005). Use of
the acceleration signal of a gearbox in order to perform angular resampling (with
limited speed fluctuation). Mechanical Systems and Signal Processing 19(4), 766-785.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from model.signal._filterbank import RecordSpectrum

# Margin of the once-per-turn band beyond the block speeds' range, each side: the
# blocks' means fall short of the sweep's ends by up to half a block's change.
_BAND_MARGIN = 0.05
# A block's mean speed from the tracked angle must match its refined speed this
# closely (a quarter bin of a 32-turn block's spectrum is 0.8 %).
_BLOCK_AGREEMENT = 0.015


@dataclass(frozen=True)
class AngleResampled:
    """A record resampled at equal shaft-angle increments.

    Attributes
    ----------
    samples : ndarray, shape (n,)
        The record at ``n`` equal angle steps (as many samples as it had).
    mean_speed_hz : float
        Turns per second over the record: the samples read at ``fs_hz`` are the
        record as a shaft turning steadily at this speed would give it.
    min_speed_hz, max_speed_hz : float
        Lowest and highest tracked speed, over the blocks, Hz.
    """

    samples: np.ndarray
    mean_speed_hz: float
    min_speed_hz: float
    max_speed_hz: float


def shaft_angle_rad(raw: RecordSpectrum, *, band_hz: tuple[float, float]) -> np.ndarray:
    """Unwrapped phase, rad, of the analytic signal of ``band_hz`` at every sample, from 0."""
    df = raw.resolution_hz
    lo = max(int(np.ceil(band_hz[0] / df)), 1)
    hi = min(int(np.floor(band_hz[1] / df)), raw.bins.size - 1)
    analytic = np.zeros(raw.n_fft, dtype=complex)
    analytic[lo : hi + 1] = raw.bins[lo : hi + 1]
    phase = np.unwrap(np.angle(sfft.ifft(analytic)[: raw.n_samples]))
    return phase - phase[0]


def angle_resampled(
    raw: RecordSpectrum, block_speeds_hz: list[float | None]
) -> AngleResampled | None:
    """The record of ``raw`` resampled in shaft angle, or None if the angle cannot be trusted.

    ``block_speeds_hz`` are the speeds of consecutive equal blocks of the record (None
    where a block's shaft comb did not refine). The once-per-turn band spans their
    range plus ``_BAND_MARGIN`` each side and must stay below twice its lower edge (the
    second harmonic outside it). The tracked angle is accepted when every refined
    block's mean tracked speed is within ``_BLOCK_AGREEMENT`` of its refined speed.
    The samples are interpolated linearly between the record's own.
    """
    refined = [s for s in block_speeds_hz if s is not None]
    if len(refined) < 2:
        return None
    band = (min(refined) * (1 - _BAND_MARGIN), max(refined) * (1 + _BAND_MARGIN))
    if band[1] >= 2 * band[0]:
        return None
    angle = shaft_angle_rad(raw, band_hz=band)
    n = raw.n_samples
    fs = raw.fs_hz
    length = n // len(block_speeds_hz)
    tracked = []
    for b, speed in enumerate(block_speeds_hz):
        turns = (angle[(b + 1) * length - 1] - angle[b * length]) / (2 * np.pi)
        mean = turns * fs / (length - 1)
        tracked.append(mean)
        if speed is not None and abs(mean - speed) > _BLOCK_AGREEMENT * speed:
            return None
    # Where noise outweighs the line for a moment its phase can step back: the angle
    # never turns backwards.
    angle = np.maximum.accumulate(angle)
    x = sfft.irfft(raw.bins, n=raw.n_fft)[:n]
    even = np.linspace(0.0, float(angle[-1]), n)
    t = np.arange(n, dtype=float)
    samples = np.interp(np.interp(even, angle, t), t, x)
    mean_speed = float(angle[-1]) / (2 * np.pi) * fs / (n - 1)
    return AngleResampled(
        samples=samples,
        mean_speed_hz=mean_speed,
        min_speed_hz=float(min(tracked)),
        max_speed_hz=float(max(tracked)),
    )

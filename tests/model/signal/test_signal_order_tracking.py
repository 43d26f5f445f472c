"""Order tracking from the once-per-turn line: known angles, sharp lines, refusals."""

from __future__ import annotations

import numpy as np
import pytest
from bcm_synthetic import ramp_angle

from model.signal._filterbank import record_spectrum
from model.signal.order_tracking import angle_resampled, shaft_angle_rad
from model.signal.speed import block_speeds

FS = 12_000.0
DURATION_S = 10.0


def _ramp(
    rng: np.random.Generator, fr_start: float, fr_end: float
) -> tuple[np.ndarray, np.ndarray]:
    """Noise and four shaft harmonics on a shaft whose speed moves linearly; and its angle."""
    t, angle = ramp_angle(fs_hz=FS, duration_s=DURATION_S, fr_start_hz=fr_start, fr_end_hz=fr_end)
    x = 0.5 * rng.standard_normal(t.size)
    for h, a in ((1, 1.0), (2, 0.5), (3, 0.3), (4, 0.2)):
        x += a * np.sin(h * angle + h)
    return x, angle - angle[0]


def test_the_once_per_turn_phase_is_the_shaft_angle(rng: np.random.Generator) -> None:
    x, angle = _ramp(rng, 22.5, 27.5)
    tracked = shaft_angle_rad(record_spectrum(x, FS), band_hz=(20.0, 30.0))
    # away from the ends, where the band's cut rings
    inner = slice(int(0.5 * FS), int((DURATION_S - 0.5) * FS))
    drift = (tracked - angle)[inner]
    assert np.ptp(drift) / (2 * np.pi) < 0.05  # turns, over 250 of them


def _line_share(x: np.ndarray, f_hz: float, half_width_hz: float) -> float:
    """Share of the power within 2 Hz of ``f_hz`` that lies within ``half_width_hz``."""
    p = np.abs(np.fft.rfft(x * np.hanning(x.size))) ** 2
    f = np.fft.rfftfreq(x.size, 1 / FS)
    near = np.abs(f - f_hz) <= 2.0
    return float(p[np.abs(f - f_hz) <= half_width_hz].sum() / p[near].sum())


def test_resampled_in_angle_the_harmonics_are_lines_again(rng: np.random.Generator) -> None:
    x, _ = _ramp(rng, 22.5, 27.5)
    raw = record_spectrum(x, FS)
    blocks = block_speeds(raw, nominal_hz=25.0, search_fraction=0.12)
    out = angle_resampled(raw, blocks)
    assert out is not None
    assert out.mean_speed_hz == pytest.approx(25.0, rel=0.005)
    assert out.min_speed_hz < 23.5 < 26.5 < out.max_speed_hz
    # the 4th harmonic sweeps 90-110 Hz in the record; resampled, it is one line
    assert _line_share(x, 4 * out.mean_speed_hz, 0.3) < 0.3
    assert _line_share(out.samples, 4 * out.mean_speed_hz, 0.3) > 0.9


def test_an_angle_that_does_not_reproduce_the_block_speeds_is_refused(
    rng: np.random.Generator,
) -> None:
    x, _ = _ramp(rng, 22.5, 27.5)
    raw = record_spectrum(x, FS)
    blocks = block_speeds(raw, nominal_hz=25.0, search_fraction=0.12)
    assert angle_resampled(raw, blocks) is not None
    # the same record with its block speeds in the reverse order: no angle gives both
    assert angle_resampled(raw, blocks[::-1]) is None
    assert angle_resampled(raw, [None] * len(blocks)) is None

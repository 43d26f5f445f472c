"""Shaft-speed refinement: the true speed from shaft lines, nominal as flagged fallback."""

from __future__ import annotations

import numpy as np
import pytest
from bcm_synthetic import ramp_angle

from model.errors import ParameterError
from model.signal._filterbank import record_spectrum
from model.signal.speed import _supported_range, block_speeds, refine_speed, speed_range

FS = 12_000.0


def _record(rng: np.random.Generator, fr: float, duration_s: float = 10.0) -> np.ndarray:
    t = np.arange(int(FS * duration_s)) / FS
    x = rng.standard_normal(t.size)
    for h, a in ((1, 0.3), (2, 0.15), (3, 0.08)):
        x += a * np.sin(2 * np.pi * h * fr * t + h)
    return x


@pytest.mark.parametrize("offset", [-0.08, -0.05, 0.05, 0.08])
def test_refined_speed_within_half_percent(rng: np.random.Generator, offset: float) -> None:
    fr = 28.7
    est = refine_speed(_record(rng, fr), fs_hz=FS, nominal_hz=fr * (1 + offset))
    assert est.refined
    assert abs(est.shaft_speed_hz - fr) / fr < 0.005
    assert 0 < est.uncertainty_hz < 0.005 * fr


def test_no_shaft_line_falls_back_to_nominal(rng: np.random.Generator) -> None:
    est = refine_speed(rng.standard_normal(int(FS * 5)), fs_hz=FS, nominal_hz=25.0)
    assert not est.refined
    assert est.shaft_speed_hz == 25.0
    assert est.uncertainty_hz == pytest.approx(0.1 * 25.0 / np.sqrt(3))


def test_single_mains_line_is_not_a_shaft_comb(rng: np.random.Generator) -> None:
    t = np.arange(int(FS * 10)) / FS
    x = rng.standard_normal(t.size) + 0.5 * np.sin(2 * np.pi * 60.0 * t)
    est = refine_speed(x, fs_hz=FS, nominal_hz=29.0)
    assert not est.refined


def test_refine_speed_rejects_bad_arguments() -> None:
    with pytest.raises(ParameterError, match="nominal_hz"):
        refine_speed(np.ones(4096), fs_hz=FS, nominal_hz=-1.0)
    with pytest.raises(ParameterError, match="search_fraction"):
        refine_speed(np.ones(4096), fs_hz=FS, nominal_hz=30.0, search_fraction=0.9)
    with pytest.raises(ParameterError, match="nominal_hz"):
        refine_speed(np.ones(4096), fs_hz=FS, nominal_hz=2000.0)


def _ramp_record(
    rng: np.random.Generator, fr_start: float, fr_end: float, duration_s: float = 10.0
) -> np.ndarray:
    """Noise and the first three shaft harmonics of a shaft whose speed moves linearly."""
    t, angle = ramp_angle(fs_hz=FS, duration_s=duration_s, fr_start_hz=fr_start, fr_end_hz=fr_end)
    x = rng.standard_normal(t.size)
    for h, a in ((1, 0.3), (2, 0.15), (3, 0.08)):
        x += a * np.sin(h * angle + h)
    return x


def test_speed_range_follows_a_ramp(rng: np.random.Generator) -> None:
    # 22.5 -> 27.5 Hz over 10 s: eight blocks of ~31 turns, each refined near its own
    # mean speed; the outer blocks' means are 22.8 and 27.2 Hz.
    x = _ramp_record(rng, 22.5, 27.5)
    lo, hi = speed_range(
        block_speeds(record_spectrum(x, FS), nominal_hz=25.0, search_fraction=0.12)
    )
    assert lo == pytest.approx(22.8, abs=0.25)
    assert hi == pytest.approx(27.2, abs=0.25)


def test_speed_range_of_a_steady_shaft_is_narrow(rng: np.random.Generator) -> None:
    # Each block's estimate sits on a grid of a quarter bin (0.7 % here): a steady
    # shaft spreads over a few steps, well inside the 10 % a diagnosis flags.
    fr = 28.7
    lo, hi = speed_range(block_speeds(record_spectrum(_record(rng, fr), FS), nominal_hz=29.5))
    assert lo <= fr <= hi
    assert hi - lo < 0.03 * fr


def test_speed_range_needs_blocks_it_can_refine(rng: np.random.Generator) -> None:
    # 2 s at 25 Hz hold 50 turns: fewer than three blocks of 32
    short = _record(rng, 25.0, duration_s=2.0)
    assert block_speeds(record_spectrum(short, FS), nominal_hz=25.0) == []
    # no shaft comb at all
    noise = rng.standard_normal(int(FS * 10))
    assert speed_range(block_speeds(record_spectrum(noise, FS), nominal_hz=25.0)) is None


def test_a_lone_block_estimate_is_not_a_speed_change() -> None:
    assert _supported_range([25.0, 25.1, 24.9, 25.0, 28.0]) == (24.9, 25.1)
    # a real change: each end has a neighbour within 3/4 of the range
    assert _supported_range([22.8, 23.4, 24.7, 26.0, 27.2]) == (22.8, 27.2)
    assert _supported_range([25.0, 28.0]) is None

"""Shaft-speed refinement: the true speed from shaft lines, nominal as flagged fallback."""

from __future__ import annotations

import numpy as np
import pytest

from model.errors import ParameterError
from model.signal.speed import refine_speed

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

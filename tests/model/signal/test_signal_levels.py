"""Overall levels against analytic signals, and the ISO 20816-3 zone boundaries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from model.errors import ParameterError
from model.signal.levels import (
    ISO20816_BOUNDARIES_MM_S,
    STANDARD_GRAVITY_M_S2,
    iso20816_zone,
    vibration_levels,
)

FS_HZ = 12_000.0


class _Blocks:
    """An array seen as a BlockSource (as a stored record is)."""

    def __init__(self, x: np.ndarray) -> None:
        self._x = x

    @property
    def n_samples(self) -> int:
        return self._x.size

    def read(self, start: int, stop: int) -> np.ndarray:
        return self._x[start:stop].astype(np.float32)


def _sine_of_velocity(v_rms_mm_s: float, f_hz: float, duration_s: float = 2.3) -> np.ndarray:
    """Acceleration (m/s^2) of a sine whose velocity has RMS ``v_rms_mm_s``."""
    t = np.arange(round(FS_HZ * duration_s)) / FS_HZ
    amplitude = v_rms_mm_s * 1e-3 * math.sqrt(2) * 2 * math.pi * f_hz
    return amplitude * np.sin(2 * np.pi * f_hz * t + 0.3)


@pytest.mark.parametrize("f_hz", [12.5, 50.0, 159.2, 733.3, 990.0])
def test_sine_of_known_velocity_gives_its_rms_velocity_within_1_percent(f_hz: float) -> None:
    levels = vibration_levels(_sine_of_velocity(4.0, f_hz), fs_hz=FS_HZ)
    assert levels.rms_velocity_mm_s == pytest.approx(4.0, rel=0.01)


def test_units_of_g_are_converted_to_m_s2() -> None:
    x = _sine_of_velocity(4.0, 120.0)
    in_g = vibration_levels(x / STANDARD_GRAVITY_M_S2, fs_hz=FS_HZ, scale_to_m_s2=9.80665)
    direct = vibration_levels(x, fs_hz=FS_HZ)
    assert in_g.rms_velocity_mm_s == pytest.approx(direct.rms_velocity_mm_s, rel=1e-9)
    assert in_g.rms_m_s2 == pytest.approx(direct.rms_m_s2, rel=1e-9)


def test_a_sine_outside_the_velocity_band_adds_nothing() -> None:
    inside = _sine_of_velocity(4.0, 200.0)
    outside = _sine_of_velocity(4.0, 3000.0)
    levels = vibration_levels(inside + outside, fs_hz=FS_HZ)
    assert levels.rms_velocity_mm_s == pytest.approx(4.0, rel=0.01)


def test_sine_statistics_rms_peak_crest_kurtosis_and_envelope() -> None:
    t = np.arange(round(FS_HZ * 2.0)) / FS_HZ
    amplitude = 3.0
    x = 0.7 + amplitude * np.sin(2 * np.pi * 2500.0 * t)  # a DC offset is left out
    levels = vibration_levels(_Blocks(x), fs_hz=FS_HZ, band_hz=(2000.0, 3000.0))
    assert levels.rms_m_s2 == pytest.approx(amplitude / math.sqrt(2), rel=1e-6)
    assert levels.peak_m_s2 == pytest.approx(amplitude, rel=1e-4)
    assert levels.crest_factor == pytest.approx(math.sqrt(2), rel=1e-4)
    assert levels.kurtosis == pytest.approx(1.5, rel=1e-4)
    # a sine's envelope is its amplitude
    assert levels.envelope_rms_m_s2 == pytest.approx(amplitude, rel=0.01)


def test_gaussian_noise_has_kurtosis_3(rng: np.random.Generator) -> None:
    levels = vibration_levels(rng.standard_normal(400_000), fs_hz=FS_HZ)
    assert levels.kurtosis == pytest.approx(3.0, abs=0.05)
    assert levels.rms_m_s2 == pytest.approx(1.0, rel=0.01)
    assert levels.envelope_rms_m_s2 is None


def test_rejects_bad_arguments() -> None:
    x = np.ones(1000)
    with pytest.raises(ParameterError, match="fs_hz"):
        vibration_levels(x, fs_hz=0.0)
    with pytest.raises(ParameterError, match="band_hz"):
        vibration_levels(x, fs_hz=FS_HZ, band_hz=(500.0, 100.0))
    with pytest.raises(ParameterError, match="finite"):
        vibration_levels(np.array([np.nan] * 100), fs_hz=FS_HZ)


@pytest.mark.parametrize(
    ("group", "support", "velocity", "zone"),
    [
        (2, "rigid", 1.4, "A"),  # on the A/B boundary: still A
        (2, "rigid", 1.41, "B"),
        (2, "rigid", 2.8, "B"),
        (2, "rigid", 2.81, "C"),
        (2, "rigid", 4.5, "C"),
        (2, "rigid", 4.51, "D"),
        (1, "flexible", 10.9, "C"),
        (1, "flexible", 11.1, "D"),
        (2, "flexible", 2.2, "A"),
        (1, "rigid", 4.6, "C"),
    ],
)
def test_iso20816_zone_boundaries(group: int, support: str, velocity: float, zone: str) -> None:
    assert iso20816_zone(velocity, machine_group=group, support=support) == zone


def test_iso20816_zone_is_none_when_the_class_or_speed_is_outside_its_scope() -> None:
    assert iso20816_zone(3.0, machine_group=None, support="rigid") is None
    assert iso20816_zone(3.0, machine_group=2, support=None) is None
    assert iso20816_zone(3.0, machine_group=2, support="rigid", rpm=300.0) is None
    with pytest.raises(ParameterError, match="machine_group"):
        iso20816_zone(3.0, machine_group=3, support="rigid")
    assert set(ISO20816_BOUNDARIES_MM_S) == {
        (1, "rigid"),
        (1, "flexible"),
        (2, "rigid"),
        (2, "flexible"),
    }

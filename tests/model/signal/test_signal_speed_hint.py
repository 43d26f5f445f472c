"""The hint for a shaft speed given in the wrong unit: a 30 Hz shaft comb typed as
rpm=30 is found at 60 x nominal; a record without shaft lines gives no hint."""

from __future__ import annotations

import numpy as np
import pytest

from model.signal.speed_hint import speed_unit_hint

FS_HZ = 12_000.0


def _shaft_comb(rng: np.random.Generator, shaft_hz: float, duration_s: float = 4.0):  # type: ignore[no-untyped-def]
    t = np.arange(round(FS_HZ * duration_s)) / FS_HZ
    x = sum(np.sin(2 * np.pi * h * shaft_hz * t + h) / h for h in range(1, 5))
    return x + 0.5 * rng.standard_normal(t.size)


def test_hz_typed_as_rpm_is_found_at_60_times_nominal(rng: np.random.Generator) -> None:
    x = _shaft_comb(rng, 29.95)
    found = speed_unit_hint(x, fs_hz=FS_HZ, nominal_hz=30.0 / 60.0)
    assert found == pytest.approx(29.95, abs=0.05)


def test_rpm_60_times_too_high_is_found_at_one_sixtieth(rng: np.random.Generator) -> None:
    x = _shaft_comb(rng, 25.0)
    found = speed_unit_hint(x, fs_hz=FS_HZ, nominal_hz=25.0 * 60.0)
    assert found == pytest.approx(25.0, abs=0.05)


def test_noise_gives_no_hint(rng: np.random.Generator) -> None:
    assert speed_unit_hint(rng.standard_normal(48_000), fs_hz=FS_HZ, nominal_hz=0.5) is None

"""Entry-to-exit delay on synthetic entry-step / exit-impulse pairs of known delay."""

from __future__ import annotations

import math

import numpy as np
import pytest

from model.bearing import get_bearing
from model.bearing.kinematics import fault_frequencies
from model.diagnosis.entry_exit import (
    contact_speed_m_s,
    measure_entry_exit,
    rolling_speed_m_s,
)
from model.errors import ParameterError
from model.signal._filterbank import record_spectrum
from tests.model.signal.bcm_synthetic import entry_exit_record, impulse_train_record

FS_HZ = 51_200.0
RATE_HZ = 36.0
BAND_HZ = (4000.0, 8000.0)


@pytest.fixture(scope="module")
def geometry():  # type: ignore[no-untyped-def]
    return get_bearing("6205-2RS JEM SKF")


def test_contact_speed_from_the_fault_rate_is_the_rolling_speed_without_slip(geometry) -> None:
    fr = 29.95
    ff = fault_frequencies(geometry, shaft_speed_hz=fr)
    v = rolling_speed_m_s(geometry, shaft_speed_hz=fr)
    assert v == pytest.approx(math.tau * ff.ftf_hz * geometry.outer_raceway_radius_m, rel=1e-12)
    assert contact_speed_m_s(geometry, family="outer", fault_hz=ff.bpfo_hz) == pytest.approx(v)
    assert contact_speed_m_s(geometry, family="inner", fault_hz=ff.bpfi_hz) == pytest.approx(v)
    # a ball defect meets the races twice per spin, at the ball's surface speed
    ball = contact_speed_m_s(geometry, family="ball", fault_hz=2 * ff.bsf_hz)
    assert ball == pytest.approx(math.tau * ff.bsf_hz * geometry.ball_radius_m)
    # 2 % slip shows in the measured rate, hence in the speed
    assert contact_speed_m_s(geometry, family="outer", fault_hz=0.98 * ff.bpfo_hz) == (
        pytest.approx(0.98 * v)
    )


@pytest.mark.parametrize("delay_ms", [1.5, 3.0, 6.0])
def test_known_delay_of_a_step_and_impulse_pair_is_recovered(delay_ms: float) -> None:
    rng = np.random.default_rng(int(delay_ms * 10))
    x = entry_exit_record(
        rng, fs_hz=FS_HZ, duration_s=2.0, rate_hz=RATE_HZ, delay_s=delay_ms * 1e-3, snr_db=0.0
    )
    timing = measure_entry_exit(record_spectrum(x, FS_HZ), band_hz=BAND_HZ, fault_hz=RATE_HZ)
    assert timing.detected, timing.note
    low, high = timing.dt_interval_s
    assert low <= delay_ms * 1e-3 <= high, timing
    assert timing.dt_s == pytest.approx(delay_ms * 1e-3, abs=0.2e-3)
    assert timing.resolution_s == pytest.approx(4.0 / 4000.0, rel=0.05)
    assert "entry-to-exit delay" in timing.note


def test_exit_impulses_alone_give_no_entry_exit_pair() -> None:
    rng = np.random.default_rng(5)
    x = impulse_train_record(
        rng, fs_hz=FS_HZ, duration_s=2.0, rate_hz=RATE_HZ, snr_db=0.0, resonance_hz=6000.0,
        damping_ratio=0.1,
    )  # fmt: skip
    timing = measure_entry_exit(record_spectrum(x, FS_HZ), band_hz=BAND_HZ, fault_hz=RATE_HZ)
    assert not timing.detected
    assert math.isnan(timing.dt_s)
    assert "no separate entry and exit" in timing.note


@pytest.mark.parametrize("delay_ms", [1.5, 3.0])
def test_an_impact_and_its_weaker_echo_are_no_entry_exit_pair(delay_ms: float) -> None:
    # The structure's reflection of each impact, 40 % of it and delay_ms later: the same
    # two onsets per pass as an entry and an exit, but the stronger first. An entry
    # (the ball unloading into the defect) rings the band less than the exit's impact
    # (on the Hertzian simulator's defects the later onset is the stronger), so this
    # is one event and its echo: no size from it.
    rng = np.random.default_rng(int(delay_ms * 10))
    impacts = impulse_train_record(
        rng, fs_hz=FS_HZ, duration_s=2.0, rate_hz=RATE_HZ, snr_db=40.0, resonance_hz=6000.0,
        damping_ratio=0.1,
    )  # fmt: skip
    lag = round(delay_ms * 1e-3 * FS_HZ)
    x = impacts.copy()
    x[lag:] += 0.4 * impacts[:-lag]
    x += rng.standard_normal(x.size) * math.sqrt(np.mean(x**2))  # 0 dB
    timing = measure_entry_exit(record_spectrum(x, FS_HZ), band_hz=BAND_HZ, fault_hz=RATE_HZ)
    assert not timing.detected, timing.note
    assert "no separate entry and exit" in timing.note
    # the same pair with the order of entry and exit (the weaker first) is measured
    y = impacts.copy()
    y[:-lag] += 0.4 * impacts[lag:]
    y += rng.standard_normal(y.size) * math.sqrt(np.mean(y**2))
    timing = measure_entry_exit(record_spectrum(y, FS_HZ), band_hz=BAND_HZ, fault_hz=RATE_HZ)
    assert timing.detected, timing.note
    assert timing.dt_s == pytest.approx(delay_ms * 1e-3, abs=0.2e-3)


@pytest.mark.parametrize("delay_ms", [1.5, 3.0])
def test_an_exit_on_the_entry_s_ringing_is_no_separate_pair(delay_ms: float) -> None:
    # A lightly damped mode (tau = 1 / (zeta omega) = 5.3 ms) still rings from the
    # entry when the exit comes: one response with two onsets, which a real
    # structure's paths and modes also make. The record cannot tell it from an entry
    # and an exit, so it gives no size.
    rng = np.random.default_rng(int(delay_ms * 10))
    kw = {"fs_hz": FS_HZ, "duration_s": 2.0, "rate_hz": RATE_HZ, "snr_db": 10.0}
    x = entry_exit_record(rng, delay_s=delay_ms * 1e-3, damping_ratio=0.005, **kw)
    timing = measure_entry_exit(record_spectrum(x, FS_HZ), band_hz=BAND_HZ, fault_hz=RATE_HZ)
    assert not timing.detected, timing.note
    assert "does not die away before the second" in timing.note
    # the same ringing with the exit 10 ms after the entry (2 tau: e^-4 is left) is a pair
    x = entry_exit_record(rng, delay_s=10e-3, damping_ratio=0.005, **kw)
    timing = measure_entry_exit(record_spectrum(x, FS_HZ), band_hz=BAND_HZ, fault_hz=RATE_HZ)
    assert timing.detected, timing.note
    assert timing.dt_s == pytest.approx(10e-3, abs=0.3e-3)


def test_plain_noise_gives_no_entry_exit_pair() -> None:
    x = np.random.default_rng(2).standard_normal(int(2 * FS_HZ))
    timing = measure_entry_exit(record_spectrum(x, FS_HZ), band_hz=BAND_HZ, fault_hz=RATE_HZ)
    assert not timing.detected


def test_too_few_passes_are_not_measured() -> None:
    rng = np.random.default_rng(3)
    x = entry_exit_record(
        rng, fs_hz=FS_HZ, duration_s=0.5, rate_hz=RATE_HZ, delay_s=3e-3, snr_db=10.0
    )
    timing = measure_entry_exit(record_spectrum(x, FS_HZ), band_hz=BAND_HZ, fault_hz=RATE_HZ)
    assert not timing.detected
    assert timing.n_passes < 16
    assert "not measured" in timing.note


def test_rejects_invalid_arguments(geometry) -> None:
    spec = record_spectrum(np.zeros(int(FS_HZ)), FS_HZ)
    with pytest.raises(ParameterError, match="spectrum"):
        measure_entry_exit(np.zeros(100), band_hz=BAND_HZ, fault_hz=RATE_HZ)  # type: ignore[arg-type]
    for band in ((8000.0, 4000.0), (1000.0, 30000.0), "wide"):
        with pytest.raises(ParameterError, match="band_hz"):
            measure_entry_exit(spec, band_hz=band, fault_hz=RATE_HZ)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="fault_hz"):
        measure_entry_exit(spec, band_hz=BAND_HZ, fault_hz=0.0)
    with pytest.raises(ParameterError, match="max_delay_s"):
        measure_entry_exit(spec, band_hz=BAND_HZ, fault_hz=RATE_HZ, max_delay_s=-1.0)
    with pytest.raises(ParameterError, match="family"):
        contact_speed_m_s(geometry, family="cage", fault_hz=10.0)
    with pytest.raises(ParameterError, match="geometry"):
        contact_speed_m_s("6205", family="outer", fault_hz=10.0)
    with pytest.raises(ParameterError, match="shaft_speed_hz"):
        rolling_speed_m_s(geometry, shaft_speed_hz=0.0)

"""Entry-to-exit size estimate on synthetic entry-step / exit-impulse pairs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import spearmanr

from model.bearing import get_bearing
from model.bearing.kinematics import fault_frequencies
from model.diagnosis.entry_exit import (
    EntryExitEstimate,
    estimate_entry_exit,
    rolling_speed_m_s,
)
from model.errors import ParameterError

SHAFT_HZ = 29.95
FS_HZ = 12_000.0
RESONANCE_HZ = 3_500.0


@pytest.fixture(scope="module")
def geometry():  # type: ignore[no-untyped-def]
    return get_bearing("6205-2RS JEM SKF")


def _pairs(
    length_m: float,
    geometry,  # type: ignore[no-untyped-def]
    *,
    family: str,
    rng: np.random.Generator,
    entry_ratio: float = 0.4,
    zeta: float = 0.05,
    snr_db: float = 0.0,
    duration_s: float = 4.0,
) -> tuple[np.ndarray, float]:
    """Entry (de-stressing, step-like: ringing in quadrature) then exit impulse per pass.

    Passes jitter by 1 % of a period (slip); the separation is L / (2 v_rel).
    """
    ff = fault_frequencies(geometry, shaft_speed_hz=SHAFT_HZ)
    f0 = ff.bpfo_hz if family == "outer" else ff.bpfi_hz
    dt = length_m / (2.0 * rolling_speed_m_s(geometry, shaft_speed_hz=SHAFT_HZ))
    n = int(duration_s * FS_HZ)
    x = np.zeros(n)
    wn = math.tau * RESONANCE_HZ
    wd = wn * math.sqrt(1.0 - zeta**2)
    n_ring = int(0.01 * FS_HZ)
    t_k = 0.01
    while t_k < duration_s - 0.02:
        for t0, amp, phase in ((t_k - dt, -entry_ratio, math.pi / 2), (t_k, 1.0, 0.0)):
            i0 = math.floor(t0 * FS_HZ)
            tt = (np.arange(n_ring) - (t0 * FS_HZ - i0)) / FS_HZ
            ring = amp * np.exp(-zeta * wn * tt) * np.sin(wd * tt + phase)
            x[i0 : i0 + n_ring] += np.where(tt >= 0.0, ring, 0.0)
        t_k += (1.0 + 0.01 * rng.standard_normal()) / f0
    noise_power = np.mean(x**2) / 10.0 ** (snr_db / 10.0)
    return x + rng.standard_normal(n) * math.sqrt(noise_power), f0


def _estimate(x: np.ndarray, f0: float, geometry, family: str) -> EntryExitEstimate:  # type: ignore[no-untyped-def]
    return estimate_entry_exit(
        x,
        fs_hz=FS_HZ,
        band_hz=(1000.0, 2000.0),
        family=family,
        fault_frequency_hz=f0,
        geometry=geometry,
        shaft_speed_hz=SHAFT_HZ,
    )


def test_rolling_speed_is_the_contact_trace_speed_on_either_race(geometry) -> None:
    ff = fault_frequencies(geometry, shaft_speed_hz=SHAFT_HZ)
    omega_c = math.tau * ff.ftf_hz
    omega = math.tau * SHAFT_HZ
    v = rolling_speed_m_s(geometry, shaft_speed_hz=SHAFT_HZ)
    assert v == pytest.approx(omega_c * geometry.outer_raceway_radius_m, rel=1e-12)
    assert v == pytest.approx((omega - omega_c) * geometry.inner_raceway_radius_m, rel=1e-12)
    assert rolling_speed_m_s(geometry, shaft_speed_hz=2 * SHAFT_HZ) == pytest.approx(2 * v)


@pytest.mark.parametrize("family", ["outer", "inner"])
def test_resolvable_lengths_are_recovered_within_the_interval(geometry, family) -> None:
    rng = np.random.default_rng(11)
    lengths_mm = (2.6, 3.0, 3.4, 3.8)
    estimates = []
    for length_mm in lengths_mm:
        x, f0 = _pairs(length_mm * 1e-3, geometry, family=family, rng=rng, zeta=0.1)
        est = _estimate(x, f0, geometry, family)
        assert est.detected, (length_mm, est.note)
        low, high = est.interval_mm
        assert low <= length_mm <= high, (length_mm, est)
        assert abs(est.size_mm - length_mm) < 0.25 * length_mm
        assert "entry-to-exit time" in est.note
        estimates.append(est.size_mm)
    assert spearmanr(estimates, lengths_mm).statistic > 0.9


def test_exit_impulses_alone_give_no_entry(geometry) -> None:
    rng = np.random.default_rng(5)
    x, f0 = _pairs(1.0e-3, geometry, family="outer", rng=rng, entry_ratio=0.0)
    est = _estimate(x, f0, geometry, "outer")
    assert not est.detected
    assert "not resolved" in est.note


def test_unresolvable_short_defect_is_not_reported_as_detected(geometry) -> None:
    # 0.5 mm at 12 kHz: dt ~ 0.14 ms, below the ~0.6 ms the band can separate.
    rng = np.random.default_rng(8)
    x, f0 = _pairs(0.5e-3, geometry, family="outer", rng=rng)
    est = _estimate(x, f0, geometry, "outer")
    assert not est.detected
    assert est.resolution_s > 0.5e-3 / (2.0 * est.rolling_speed_m_s)
    assert est.n_passes >= 16


def test_plain_noise_gives_no_entry(geometry) -> None:
    rng = np.random.default_rng(2)
    f0 = fault_frequencies(geometry, shaft_speed_hz=SHAFT_HZ).bpfo_hz
    est = _estimate(rng.standard_normal(int(4 * FS_HZ)), f0, geometry, "outer")
    assert not est.detected


def test_rejects_invalid_arguments(geometry) -> None:
    x = np.zeros(int(4 * FS_HZ))
    good = dict(
        fs_hz=FS_HZ,
        band_hz=(1000.0, 2000.0),
        family="outer",
        fault_frequency_hz=107.0,
        geometry=geometry,
        shaft_speed_hz=SHAFT_HZ,
    )
    bad = [
        ("fs_hz", -1.0),
        ("band_hz", (2000.0, 1000.0)),
        ("band_hz", (1000.0, 7000.0)),
        ("band_hz", "wide"),
        ("family", "ball"),
        ("fault_frequency_hz", 0.0),
        ("geometry", "6205"),
        ("shaft_speed_hz", float("nan")),
        ("probability", 1.0),
    ]
    for name, value in bad:
        with pytest.raises(ParameterError, match=name):
            estimate_entry_exit(x, **{**good, name: value})  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="samples"):
        estimate_entry_exit(np.zeros((2, 100)), **good)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="samples"):
        estimate_entry_exit(np.full(1000, np.nan), **good)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="samples must span"):
        estimate_entry_exit(np.zeros(100), **good)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="shaft_speed_hz"):
        rolling_speed_m_s(geometry, shaft_speed_hz=0.0)

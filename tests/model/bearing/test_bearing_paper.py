"""Against Patil et al. (2010): 6305, 100 N, 1200 rpm, 0.1 mm deep defects, paper as written.

What the faithful implementation shows, and where it differs from the paper, is
explained in the docstring of ``model.bearing.simulate``.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import signal

from model.bearing import (
    BearingGeometry,
    SimulationResult,
    fault_frequencies,
    line_amplitude,
    simulate_batch,
    simulate_response,
    static_load_distribution,
)
from model.signal import amplitude_spectrum

F_R = 20.0


def _harmonics(
    result: SimulationResult, base_hz: float, n: int, *, field: str = "acceleration_x"
) -> np.ndarray:
    spec = amplitude_spectrum(getattr(result, field), fs_hz=result.fs_hz)
    freq, amp = spec.frequency_hz, spec.amplitude
    return np.array(
        [line_amplitude(freq, amp, k * base_hz, half_width_hz=1.5) for k in range(1, n + 1)]
    )


@pytest.fixture(scope="module")
def bpfo(paper_bearing: BearingGeometry) -> float:
    return fault_frequencies(paper_bearing, shaft_speed_hz=F_R).bpfo_hz


@pytest.fixture(scope="module")
def bpfi(paper_bearing: BearingGeometry) -> float:
    return fault_frequencies(paper_bearing, shaft_speed_hz=F_R).bpfi_hz


def test_outer_defect_lines_sit_at_bpfo_harmonics(outer_length_runs, bpfo: float) -> None:  # type: ignore[no-untyped-def]
    result = outer_length_runs[1]
    spec = amplitude_spectrum(result.acceleration_x, fs_hz=result.fs_hz)
    freq, amp = spec.frequency_hz, spec.amplitude
    band = (freq > 20.0) & (freq < 450.0)
    peaks, _ = signal.find_peaks(np.where(band, amp, 0.0))
    strongest = peaks[np.argsort(amp[peaks])[::-1][:6]]
    # Every strong line below 450 Hz is a BPFO harmonic (1 Hz bins).
    orders = freq[strongest] / bpfo
    assert np.all(np.abs(orders - np.round(orders)) * bpfo <= 1.0)


def test_outer_defect_amplitude_grows_with_length(outer_length_runs, bpfo: float) -> None:  # type: ignore[no-untyped-def]
    totals = [float(np.sum(_harmonics(r, bpfo, 8))) for r in outer_length_runs]
    assert all(a < b for a, b in itertools.pairwise(totals))
    assert totals[-1] > 5 * totals[0]


def test_outer_defect_acceleration_lines_rise_towards_the_contact_resonance(
    outer_length_runs, bpfo: float, paper_bearing: BearingGeometry
) -> None:  # type: ignore[no-untyped-def]
    # The paper's largest line is 2 x BPFO; here the acceleration lines rise with order
    # up to the contact resonance, and in displacement BPFO itself leads.
    result = outer_length_runs[1]
    lines = _harmonics(result, bpfo, 8)
    assert np.all(np.diff(lines) > 0)
    k_r = static_load_distribution(paper_bearing, load_n=100.0).radial_stiffness_n_per_m
    resonance_hz = np.sqrt(k_r / 3.0) / (2 * np.pi)
    spec = amplitude_spectrum(result.acceleration_x, fs_hz=result.fs_hz)
    freq, amp = spec.frequency_hz, spec.amplitude
    band = freq < 2000.0
    assert freq[band][np.argmax(amp[band])] == pytest.approx(resonance_hz, rel=0.1)
    displacement = _harmonics(result, bpfo, 4, field="displacement_x")
    assert np.argmax(displacement) == 0


def test_outer_defect_is_loudest_under_the_load(
    paper_bearing: BearingGeometry, paper_case, bpfo: float
) -> None:  # type: ignore[no-untyped-def]
    positions = (0.0, 45.0, 90.0, 135.0, 180.0)
    cases = [paper_case("outer", 1e-3, p) for p in positions]
    results = simulate_batch(paper_bearing, cases, duration_s=0.5, finite_ball=False)
    rms = [float(np.std(r.acceleration_x)) for r in results]
    assert rms[0] > rms[1] > rms[2] > rms[3]
    # Out of the load zone (zero clearance: |angle| > 90 deg) the defect carries no ball load.
    assert rms[4] <= rms[3] * (1 + 1e-6)
    harmonics = [float(np.sum(_harmonics(r, bpfo, 5))) for r in results]
    assert harmonics[0] > harmonics[1] > harmonics[2]


def test_healthy_bearing_vibrates_at_bpfo_only(
    paper_bearing: BearingGeometry, paper_case, bpfo: float, bpfi: float
) -> None:  # type: ignore[no-untyped-def]
    result = simulate_response(paper_bearing, paper_case(None), duration_s=1.0)
    spec = amplitude_spectrum(result.acceleration_x, fs_hz=result.fs_hz)
    freq, amp = spec.frequency_hz, spec.amplitude
    varying_compliance = line_amplitude(freq, amp, bpfo, half_width_hz=1.5)
    assert varying_compliance > 100 * np.median(amp)
    assert line_amplitude(freq, amp, bpfi, half_width_hz=1.5) < 1e-3 * varying_compliance


@pytest.fixture(scope="module")
def inner_run(paper_bearing: BearingGeometry, paper_case) -> SimulationResult:  # type: ignore[no-untyped-def]
    return simulate_response(
        paper_bearing, paper_case("inner", 2e-3), duration_s=2.0, finite_ball=False
    )


def _strong_lines(
    result: SimulationResult, field: str, low: float, high: float, n: int
) -> np.ndarray:
    spec = amplitude_spectrum(getattr(result, field), fs_hz=result.fs_hz)
    freq, amp = spec.frequency_hz, spec.amplitude
    band = (freq > low) & (freq < high)
    peaks, _ = signal.find_peaks(np.where(band, amp, 0.0))
    return freq[peaks[np.argsort(amp[peaks])[::-1][:n]]]


def test_inner_defect_lines_are_bpfi_harmonics_with_shaft_sidebands(
    inner_run: SimulationResult, bpfi: float
) -> None:
    lines = _strong_lines(inner_run, "displacement_x", 40.0, 450.0, 12)
    # Each strong line is k BPFI + m f_r for small k, |m| <= 3 (0.5 Hz bins).
    for line in lines:
        fits = [abs(line - (k * bpfi + m * F_R)) for k in range(1, 6) for m in range(-3, 4)]
        assert min(fits) <= 0.5, line
    for target in (bpfi, bpfi - F_R, bpfi + F_R):
        assert np.min(np.abs(lines - target)) <= 0.5, target


def test_paper_inner_race_frequencies(inner_run: SimulationResult, bpfi: float) -> None:
    acceleration = _strong_lines(inner_run, "acceleration_x", 40.0, 450.0, 12)
    displacement = _strong_lines(inner_run, "displacement_x", 40.0, 450.0, 12)
    # 88.79 Hz is BPFI and 353.3 Hz is 4 x BPFI: both are strong simulated lines.
    assert np.min(np.abs(displacement - 88.79)) <= 0.01 * 88.79
    assert np.min(np.abs(acceleration - 353.3)) <= 0.01 * 353.3
    # 308.9 Hz (BPFI + 11 f_r) and 397.7 Hz (about 2 BPFI + 11 f_r) are eleven shaft
    # orders from their carrier: not among the strong lines here, whose neighbours are
    # 4 BPFI - 2 f_r (312.8 Hz) and 4 BPFI + 2 f_r / 5 BPFI - 2 f_r (392.8 / 401 Hz).
    for paper_hz in (308.9, 397.7):
        assert np.min(np.abs(acceleration - paper_hz)) > 2.0
    for near in (4 * bpfi - 2 * F_R, 4 * bpfi + 2 * F_R, 5 * bpfi - 2 * F_R):
        assert np.min(np.abs(acceleration - near)) <= 0.5


def test_long_faithful_defects_throw_the_rotor_off_its_balls(outer_length_runs) -> None:  # type: ignore[no-untyped-def]
    # 0.1 mm dips at 100 N: up to 0.5 mm the rotor stays on the loaded balls; from 1 mm
    # it is thrown across the clearance-free bearing (x < 0), the chaotic regime the
    # simulate module docstring describes.
    lowest = [float(np.min(r.displacement_x)) for r in outer_length_runs]
    assert lowest[0] > 0.0 and lowest[1] > 0.0
    assert lowest[2] < 0.0 and lowest[3] < 0.0

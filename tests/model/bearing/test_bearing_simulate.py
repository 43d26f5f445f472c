"""The simulator driver: arguments, results, finite-ball correction, ball defects, summary."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from scipy import signal

from model.bearing import (
    BearingGeometry,
    Defect,
    SimulationCase,
    effective_defect_depth,
    fault_frequencies,
    get_bearing,
    line_amplitude,
    simulate_batch,
    simulate_response,
    summarize_simulation,
)
from model.errors import ParameterError
from model.signal import amplitude_spectrum


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"race": "cage"}, "race"),
        ({"length_m": 0.0}, "length_m"),
        ({"length_m": -1e-3}, "length_m"),
        ({"depth_m": 0.0}, "depth_m"),
        ({"depth_m": math.nan}, "depth_m"),
        ({"position_rad": math.inf}, "position_rad"),
        ({"position_rad": "0"}, "position_rad"),
    ],
)
def test_defect_rejects_invalid_fields(kwargs: dict[str, object], match: str) -> None:
    fields: dict[str, object] = {"race": "outer", "length_m": 1e-3, "depth_m": 1e-4, **kwargs}
    with pytest.raises(ParameterError, match=match):
        Defect(**fields)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"shaft_speed_hz": 0.0}, "shaft_speed_hz"),
        ({"load_n": -1.0}, "load_n"),
        ({"load_n": 0.0}, "load_n"),
        ({"defect": "outer"}, "defect"),
        ({"rotor_mass_kg": 0.0}, "rotor_mass_kg"),
        ({"damping_n_s_per_m": -1.0}, "damping_n_s_per_m"),
        ({"radial_clearance_m": -1e-6}, "radial_clearance_m"),
        ({"load_deflection_factor_n_m15": 0.0}, "load_deflection_factor_n_m15"),
        ({"cage_angle_rad": math.nan}, "cage_angle_rad"),
    ],
)
def test_case_rejects_invalid_fields(kwargs: dict[str, object], match: str) -> None:
    fields: dict[str, object] = {"shaft_speed_hz": 20.0, "load_n": 100.0, **kwargs}
    with pytest.raises(ParameterError, match=match):
        SimulationCase(**fields)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": 1e-5}, "duration_s"),
        ({"fs_hz": -1.0}, "fs_hz"),
        ({"transient_s": -0.1}, "transient_s"),
        ({"finite_ball": 1}, "finite_ball"),
        ({"max_step_deg": 0.0}, "max_step_deg"),
        ({"max_step_s": -1.0}, "max_step_s"),
        ({"initial_state": "rest"}, "initial_state"),
        ({"initial_state": [0.0, 0.0]}, "initial_state"),
        ({"initial_state": [math.nan, 0.0, 0.0, 0.0]}, "initial_state"),
        ({"timestep": 1e-6}, "timestep"),
        ({"n_threads": 0}, "n_threads"),
    ],
)
def test_simulate_rejects_invalid_options(
    paper_bearing: BearingGeometry, options: dict[str, object], match: str
) -> None:
    case = SimulationCase(20.0, 100.0)
    with pytest.raises(ParameterError, match=match):
        simulate_response(paper_bearing, case, **options)


def test_simulate_rejects_invalid_geometry_cases_and_defects(
    paper_bearing: BearingGeometry,
) -> None:
    case = SimulationCase(20.0, 100.0)
    with pytest.raises(ParameterError, match="geometry"):
        simulate_batch("6305", [case])  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="cases"):
        simulate_batch(paper_bearing, [])
    with pytest.raises(ParameterError, match="cases"):
        simulate_batch(paper_bearing, case)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"cases\[1\]"):
        simulate_batch(paper_bearing, [case, None])  # type: ignore[list-item]
    with pytest.raises(ParameterError, match="case"):
        simulate_response(paper_bearing, None)  # type: ignore[arg-type]
    # A defect longer than the ball spacing is outside the model.
    too_long = SimulationCase(20.0, 100.0, Defect("outer", 30e-3, 1e-4))
    with pytest.raises(ParameterError, match="length_m"):
        simulate_response(paper_bearing, too_long)


def test_result_shapes_units_and_transient(paper_bearing: BearingGeometry) -> None:
    result = simulate_response(
        paper_bearing, SimulationCase(20.0, 100.0), duration_s=0.25, fs_hz=12_000.0
    )
    assert result.n_samples == 3000
    assert result.duration_s == pytest.approx(0.25)
    # Default transient: 10 M / c = 0.15 s for the paper's rotor.
    assert result.start_time_s == pytest.approx(0.15)
    assert result.time_s[0] == pytest.approx(0.15)
    assert np.all(np.diff(result.time_s) == pytest.approx(1 / 12_000.0))
    # 0.1 deg at 1200 rpm is 13.9 us; a whole number of steps per 1/12 kHz.
    assert result.time_step_s <= 0.1 / 360 / 20.0
    assert (1 / 12_000.0) / result.time_step_s == pytest.approx(
        round((1 / 12_000.0) / result.time_step_s)
    )
    # x is the static deflection under 100 N: micrometres.
    assert 1e-6 < float(np.mean(result.displacement_x)) < 1e-5
    with pytest.raises(ValueError):
        result.acceleration_x[0] = 1.0


def test_finite_ball_depth_limits() -> None:
    # r = 5.65 mm over L = 0.5 mm drops at most 5.5 um; a 0.1 mm dip needs L >= 2.1 mm.
    ball = BearingGeometry(name="r5.65", n_balls=7, ball_diameter_m=11.3e-3, pitch_diameter_m=44e-3)
    short = Defect("outer", 0.5e-3, 0.1e-3)
    assert effective_defect_depth(ball, short, finite_ball=True) == pytest.approx(5.5e-6, rel=0.02)
    assert effective_defect_depth(ball, short, finite_ball=False) == 0.1e-3
    assert effective_defect_depth(ball, Defect("outer", 2.0e-3, 0.1e-3), finite_ball=True) < 0.1e-3
    assert effective_defect_depth(ball, Defect("outer", 2.2e-3, 0.1e-3), finite_ball=True) == 0.1e-3
    with pytest.raises(ParameterError, match="finite_ball"):
        effective_defect_depth(ball, short, finite_ball="yes")  # type: ignore[arg-type]


def test_finite_ball_softens_short_defects(paper_bearing: BearingGeometry, paper_case) -> None:  # type: ignore[no-untyped-def]
    case = paper_case("outer", 0.3e-3)
    faithful, finite = (
        simulate_response(paper_bearing, case, duration_s=0.5, finite_ball=flag)
        for flag in (False, True)
    )
    assert finite.defect_depth_m < 0.1 * faithful.defect_depth_m
    assert np.std(finite.acceleration_x) < 0.5 * np.std(faithful.acceleration_x)


def test_ball_defect_strikes_at_two_bsf_modulated_at_the_cage_rate() -> None:
    geometry = get_bearing("6205-2RS JEM SKF")
    case = SimulationCase(30.0, 500.0, Defect("ball", 0.5e-3, 20e-6))
    result = simulate_response(geometry, case, duration_s=2.0)
    freqs = fault_frequencies(geometry, shaft_speed_hz=30.0)
    acc = result.acceleration_x
    envelope = np.abs(signal.hilbert(acc - acc.mean()))
    spec = amplitude_spectrum(envelope, fs_hz=result.fs_hz)
    freq, amp = spec.frequency_hz, spec.amplitude
    two_bsf = line_amplitude(freq, amp, freqs.two_bsf_hz, half_width_hz=0.5)
    floor = float(np.median(amp[(freq > 20) & (freq < 500)]))
    assert two_bsf > 10 * floor
    # Ball 0 passes through the load zone once per cage turn.
    assert line_amplitude(freq, amp, freqs.ftf_hz, half_width_hz=0.5) > 10 * floor
    sideband = line_amplitude(freq, amp, freqs.two_bsf_hz + freqs.ftf_hz, half_width_hz=0.5)
    assert sideband > 10 * floor


def test_inner_defect_modulates_at_the_shaft_rate_outer_does_not(
    paper_bearing: BearingGeometry,
) -> None:
    freqs = fault_frequencies(paper_bearing, shaft_speed_hz=20.0)
    cases = [
        SimulationCase(20.0, 100.0, Defect(race, 0.5e-3, 20e-6)) for race in ("outer", "inner")
    ]
    outer, inner = simulate_batch(paper_bearing, cases, duration_s=1.0)
    shaft_lines = []
    for result in (outer, inner):
        acc = result.acceleration_x
        spec = amplitude_spectrum(np.abs(signal.hilbert(acc - acc.mean())), fs_hz=result.fs_hz)
        freq, amp = spec.frequency_hz, spec.amplitude
        shaft_lines.append(
            line_amplitude(freq, amp, freqs.shaft_speed_hz, half_width_hz=0.5)
            / np.max(amp[freq > 5])
        )
    assert shaft_lines[1] > 0.1
    assert shaft_lines[0] < 0.01


def test_summary_is_json_ready_and_names_the_fault_lines(
    paper_bearing: BearingGeometry, paper_case
) -> None:  # type: ignore[no-untyped-def]
    result = simulate_response(paper_bearing, paper_case("outer", 1e-3), duration_s=0.5)
    summary = summarize_simulation(result, paper_bearing, n_lines=3)
    text = json.dumps(summary)
    assert json.loads(text)["n_samples"] == result.n_samples
    assert summary["fs_hz"] == result.fs_hz
    assert summary["fault_frequencies_hz"]["bpfo"] == pytest.approx(51.8)
    assert len(summary["spectral_lines"]) == 3
    amplitudes = [line["amplitude"] for line in summary["envelope_lines"]]
    assert amplitudes == sorted(amplitudes, reverse=True)
    # The strongest envelope line of an outer-race defect is BPFO (2 Hz bins).
    assert summary["envelope_lines"][0]["frequency_hz"] == pytest.approx(51.8, abs=2.0)
    with pytest.raises(ParameterError, match="n_lines"):
        summarize_simulation(result, paper_bearing, n_lines=0)
    with pytest.raises(ParameterError, match="result"):
        summarize_simulation(None, paper_bearing)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="envelope_max_hz"):
        summarize_simulation(result, paper_bearing, envelope_max_hz=-1.0)


def test_paper_start_settles_to_the_equilibrium_start(
    paper_bearing: BearingGeometry, paper_case
) -> None:  # type: ignore[no-untyped-def]
    # Starting at the paper's x0 = y0 = 1 um, the free decay (c / 2M = 33 /s) is gone
    # after 0.6 s: the kept record matches the one started in equilibrium.
    case = paper_case("outer", 0.5e-3)
    kept = {
        start: simulate_response(
            paper_bearing, case, duration_s=0.2, transient_s=0.6, initial_state=start
        )
        for start in ("paper", "equilibrium")
    }
    difference = kept["paper"].acceleration_x - kept["equilibrium"].acceleration_x
    assert np.std(difference) < 1e-3 * np.std(kept["equilibrium"].acceleration_x)
    assert kept["paper"].start_time_s == pytest.approx(0.6)


def test_spectrum_helpers() -> None:
    fs = 1000.0
    t = np.arange(1000) / fs
    spec = amplitude_spectrum(0.3 * np.sin(2 * np.pi * 50.0 * t), fs_hz=fs)
    freq, amp = spec.frequency_hz, spec.amplitude
    assert line_amplitude(freq, amp, 50.0, half_width_hz=1.0) == pytest.approx(0.3, rel=1e-6)
    with pytest.raises(ParameterError, match="samples"):
        amplitude_spectrum(np.zeros((2, 5)), fs_hz=fs)
    with pytest.raises(ParameterError, match="fs_hz"):
        amplitude_spectrum(np.zeros(8), fs_hz=0.0)
    with pytest.raises(ParameterError, match="target_hz"):
        line_amplitude(freq, amp, -1.0, half_width_hz=1.0)
    with pytest.raises(ParameterError, match="half_width_hz"):
        line_amplitude(freq, amp, 50.0, half_width_hz=0.0)
    with pytest.raises(ParameterError, match="target_hz"):
        line_amplitude(freq, amp, 5000.0, half_width_hz=1.0)


def test_clearance_strengthens_the_varying_compliance_vibration(
    paper_bearing: BearingGeometry,
) -> None:
    # Fewer balls share the load across a gap, so the stiffness varies more as they pass.
    freqs = fault_frequencies(paper_bearing, shaft_speed_hz=20.0)
    clearances = (0.0, 2e-6, 5e-6)
    cases = [SimulationCase(20.0, 100.0, radial_clearance_m=c) for c in clearances]
    results = simulate_batch(paper_bearing, cases, duration_s=1.0)
    lines = []
    for result, clearance in zip(results, clearances, strict=True):
        # The rotor sinks by the clearance on top of the Hertz deflection.
        assert np.mean(result.displacement_x) > clearance + 3e-6
        spec = amplitude_spectrum(result.acceleration_x, fs_hz=result.fs_hz)
        freq, amp = spec.frequency_hz, spec.amplitude
        lines.append(line_amplitude(freq, amp, freqs.bpfo_hz, half_width_hz=1.5))
    assert lines[0] < lines[1] < lines[2]


def test_finite_ball_response_grows_with_length_for_both_races(
    paper_bearing: BearingGeometry,
) -> None:
    # What sizing relies on: with the correction on, a longer defect lets the ball drop
    # deeper and for longer, so the response keeps growing over 0.2-2 mm.
    lengths = (0.2e-3, 0.5e-3, 1e-3, 2e-3)
    for race in ("outer", "inner"):
        cases = [SimulationCase(20.0, 100.0, Defect(race, length, 0.1e-3)) for length in lengths]
        results = simulate_batch(paper_bearing, cases, duration_s=0.5)
        rms = [float(np.std(r.acceleration_x)) for r in results]
        assert all(a < b for a, b in itertools.pairwise(rms)), race
